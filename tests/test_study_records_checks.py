"""Records a study cannot judge are refused before anything runs: one line naming the file and the key or
input, exit status 2, nothing written.

Before these checks:
- a study of 0.5 s ran and called every case, passive's included, ``unstable`` ("a metric (signal: 249
  samples (0.498 s) is shorter than the 1 s running r.m.s. window) is not finite") and "worse than passive";
- a ``shocks`` input with ``background = "none"`` whose record held no shock crashed the report with a
  traceback (``ZeroDivisionError``: the seat's aw over the still floor's).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import study_fakes
from workbench.cli.main import main
from workbench.errors import InputError
from workbench.iso.evaluation import RUNNING_RMS_WINDOW_S, evaluate_acceleration
from workbench.study import load_study, run_study
from workbench.study.inputs import study_records
from workbench.study.schema import check_record_duration

STILL_RIDE = ('name = "quiet"\nkind = "shocks"\nbackground = "none"\nrate_per_min = 0.5\npeak_mps2 = 10.0\n'
              'pulse_s = 0.05\npolarity = "up"')


def _write(tmp_path, duration_s=2.0, inputs=None, name="x.toml") -> str:
    study_fakes.write_study(tmp_path / name, controllers=("passive",), inputs=inputs, duration_s=duration_s,
                            front_points=0)
    return tmp_path / name


def test_the_window_is_iso_2631_1s_one_second():
    """ISO 2631-1 6.3.3: the MTVV's running r.m.s. integrates over tau = 1 s."""
    assert RUNNING_RMS_WINDOW_S == 1.0


@pytest.mark.parametrize("duration_s", [0.5, 1.0, 1.003])
def test_a_study_too_short_for_the_mtvv_is_refused(tmp_path, duration_s):
    path = _write(tmp_path, duration_s)
    with pytest.raises(InputError) as err:
        load_study(path)
    msg = str(err.value)
    assert msg == (f"{path}: [study] 'duration_s' = {duration_s:g} s is too short: the record must hold ISO "
                   f"2631-1's 1 s running r.m.s. window (MTVV) after its first sample, so at least 1.004 s at "
                   f"floor_rate_hz = 250 Hz")


def test_an_inputs_own_duration_is_checked_too(tmp_path):
    path = _write(tmp_path, 4.0, inputs=['name = "bump"\nkind = "bump"\nduration_s = 0.8'])
    with pytest.raises(InputError) as err:
        load_study(path)
    assert str(err.value).startswith(f"{path}: [inputs #1] 'bump': 'duration_s' = 0.8 s is too short")


def test_the_shortest_duration_accepted_runs_and_judges_every_case(tmp_path):
    """1.004 s at 250 Hz: the record spans 1 s from its first sample, and every case is judged ("ok")."""
    path = _write(tmp_path, 1.004)
    from workbench.report import report_metrics
    run = run_study(load_study(path), workers=1, progress=False)
    cases = report_metrics(run)["cases"]
    assert [c["status"] for c in cases] == ["ok"]
    assert np.isfinite(cases[0]["seat"]["mtvv_mps2"])


@settings(max_examples=30, deadline=None)
@given(st.sampled_from([100.0, 200.0, 250.0, 500.0, 1000.0]), st.sampled_from([1, 2, 4]),
       st.integers(20, 3000))
def test_the_limit_is_where_the_evaluation_can_take_the_record(floor_rate_hz, multiple, n):
    """Property: a duration of ``n`` floor samples is refused exactly when the record simulated from it at the
    study's rate (``(n - 1) x multiple + 1`` samples from its first, the floor held between) is too short for
    the evaluation's running r.m.s., or within one study sample of it (the check reads only the floor rate)."""
    rate = floor_rate_hz * multiple
    if rate < 200.0:
        rate *= 2
        multiple *= 2
    duration_s = n / floor_rate_hz
    try:
        check_record_duration("x", duration_s, floor_rate_hz)
        refused = False
    except InputError:
        refused = True
    t = np.arange((n - 1) * multiple + 1) / rate
    try:
        evaluate_acceleration(np.sin(2 * np.pi * 5.0 * t), rate, "Wk")
        fits = True
    except InputError:
        fits = False
    assert fits or refused
    if refused:
        assert t[-1] < RUNNING_RMS_WINDOW_S  # not refused where the record spans the window


def test_a_shock_ride_with_no_shock_and_no_background_is_refused(tmp_path, capsys):
    path = _write(tmp_path, 2.0, inputs=[STILL_RIDE])
    spec = load_study(path)  # its record is drawn from the seed when the study runs
    with pytest.raises(InputError) as err:
        study_records(spec)
    assert str(err.value) == (f"{path}: [inputs #1] 'quiet': the floor never moves: no shock falls within the "
                              f"record and background = \"none\" (a shock needs its pulse and recovery inside it: "
                              f"raise duration_s or rate_per_min)")
    out = tmp_path / "out"
    assert main(["study", "run", str(path), "--out", str(out), "--no-progress"]) == 2
    cap = capsys.readouterr()
    assert cap.err.strip().splitlines() == [f"error: {err.value}"] and "Traceback" not in cap.err
    assert not out.exists()


def test_a_still_recorded_floor_and_a_short_one_are_refused(tmp_path):
    t = np.arange(1000) / 500.0
    (tmp_path / "zero.csv").write_text("time_s,floor_acc_mps2\n" + "".join(f"{x:.6f},0\n" for x in t))
    path = _write(tmp_path, 4.0, inputs=['name = "rec"\nkind = "csv"\npath = "zero.csv"'])
    with pytest.raises(InputError) as err:
        study_records(load_study(path))
    assert str(err.value) == (f"{path}: [inputs #1] 'rec': the floor never moves: its acceleration is below "
                              f"1e-06 m/s^2 throughout")
    short = t[:400]
    (tmp_path / "short.csv").write_text("time_s,floor_acc_mps2\n"
                                        + "".join(f"{x:.6f},{np.sin(30 * x):.6f}\n" for x in short))
    path = _write(tmp_path, 4.0, inputs=['name = "rec"\nkind = "csv"\npath = "short.csv"'], name="y.toml")
    with pytest.raises(InputError) as err:
        study_records(load_study(path))
    assert str(err.value) == (f"{path}: [inputs #1] 'rec': the record spans 0.798 s, shorter than ISO 2631-1's "
                              f"1 s running r.m.s. window (MTVV)")


def test_a_shock_ride_over_a_background_keeps_running_without_shocks(tmp_path):
    """The background moves the floor: a ride too short for a shock is still a ride (its 'shocks' list empty)."""
    ride = STILL_RIDE.replace('background = "none"', 'background = "EM1"')
    records = study_records(load_study(_write(tmp_path, 2.0, inputs=[ride])))
    assert records["quiet"].shocks == () and np.any(records["quiet"].acc_mps2)


def test_a_road_event_must_fit_in_the_record(tmp_path):
    """A bump or pothole whose road event (``length_m / speed_mps`` from ``start_s``) does not end inside the
    record is refused, as a half-sine pulse outside it already was, with the file and input first.  Before, a
    bump at 7.99 s of an 8 s study ran on its first 10 ms and called the LQG "worse than passive"."""
    from workbench.iso.excitation import bump_excitation, pothole_excitation
    with pytest.raises(InputError, match=r"^bump: the road event \[7.99, 8.0525\] s .* is outside the record$"):
        bump_excitation(0.1, 0.5, 8.0, duration_s=8.0, fs_hz=250.0, start_s=7.99)
    with pytest.raises(InputError, match=r"^pothole: the road event \[-0.1, "):
        pothole_excitation(0.05, 0.5, 8.0, duration_s=8.0, fs_hz=250.0, start_s=-0.1)
    ex = bump_excitation(0.1, 0.5, 8.0, duration_s=8.0, fs_hz=250.0, start_s=7.9)  # ends at 7.9625 s: whole
    assert np.any(ex.acc_mps2)
    path = _write(tmp_path, 8.0, inputs=['name = "late"\nkind = "bump"\nheight_m = 0.1\nlength_m = 0.5\n'
                                         'speed_mps = 8.0\nstart_s = 7.99'])
    with pytest.raises(InputError) as err:
        study_records(load_study(path))
    assert str(err.value).startswith(f"{path}: [inputs #1] 'late': bump: the road event [7.99, 8.0525] s")
    path = _write(tmp_path, 8.0, inputs=['name = "p"\nkind = "shock"\npeak_mps2 = 10.0\npulse_s = 0.05\n'
                                         'start_s = 9.0'], name="y.toml")
    with pytest.raises(InputError) as err:
        study_records(load_study(path))
    assert str(err.value) == f"{path}: [inputs #1] 'p': half-sine shock: pulse [9, 9.05] s is outside the record"


def test_a_shock_pulse_of_fewer_than_four_floor_samples_is_refused(tmp_path):
    """A `shock` of 4 ms at 250 Hz fell between the floor samples: its record was round-off (4e-12 m/s^2), every
    case "ok", SEAT values of 1e10 (the realistic sensor noise over a still floor), as a `shocks` ride's pulse
    already was refused."""
    path = _write(tmp_path, 4.0, inputs=['name = "p"\nkind = "shock"\npeak_mps2 = 12.0\npulse_s = 0.004'])
    with pytest.raises(InputError) as err:
        load_study(path)
    assert str(err.value) == (f"{path}: [inputs #1] 'pulse_s' = 0.004 s is shorter than 4 samples of the study's "
                              f"floor_rate_hz = 250 Hz")


def test_a_floor_of_round_off_is_still(tmp_path):
    t = np.arange(1000) / 500.0
    (tmp_path / "tiny.csv").write_text("time_s,floor_acc_mps2\n" + "".join(f"{x:.6f},1e-9\n" for x in t))
    path = _write(tmp_path, 4.0, inputs=['name = "rec"\nkind = "csv"\npath = "tiny.csv"'])
    with pytest.raises(InputError, match=r"'rec': the floor never moves: its acceleration is below 1e-06 m/s\^2"):
        study_records(load_study(path))


@pytest.mark.parametrize("times, message", [
    (np.r_[np.arange(100) * 0.004, 0.401 + np.arange(900) * 0.004],
     "'rec': floor signal: time_s: non-uniform time step at sample 100"),
    (np.arange(2000) * 0.001, "'rec': controller rate 500 Hz is not an integer multiple of the floor signal rate "
                              "1000 Hz"),
    (np.arange(1000)[::-1] * 0.004, "'rec': floor signal: time_s: time is not increasing at sample 1"),
])
def test_a_recorded_floor_the_simulation_cannot_take_is_bad_input(tmp_path, capsys, times, message):
    """A csv record with a non-uniform step, at a rate the study's does not divide, or running backwards: every
    case "failed", exit 1 and a report written; now one line when the study runs, exit 2, nothing written."""
    (tmp_path / "rec.csv").write_text("time_s,floor_acc_mps2\n"
                                      + "".join(f"{x:.6f},{np.sin(20.0 * x):.6f}\n" for x in times))
    path = _write(tmp_path, 4.0, inputs=['name = "rec"\nkind = "csv"\npath = "rec.csv"'])
    out = tmp_path / "out"
    assert main(["study", "run", str(path), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {path}: [inputs #1] ") and message in err[0], err
    assert not out.exists()


def test_a_fade_in_as_long_as_a_faded_record_is_refused(tmp_path):
    path = _write(tmp_path, 4.0)  # EM1, faded in over fade_in_s
    path.write_text(path.read_text().replace("front_points = 0", "front_points = 0\nfade_in_s = 4.0"))
    with pytest.raises(InputError) as err:
        load_study(path)
    assert str(err.value) == (f"{path}: [study] 'fade_in_s' = 4 s is not shorter than the record of input "
                              f"'EM1' (4 s): a iso7096 record is faded in over fade_in_s, and all of it would "
                              f"be the fade")
    # a shock has no fade, and neither does a shocks ride without a background
    pulse = 'name = "p"\nkind = "shock"\npeak_mps2 = 12.0\npulse_s = 0.05'
    path = _write(tmp_path, 4.0, inputs=[pulse, STILL_RIDE.replace("rate_per_min = 0.5", "rate_per_min = 30")],
                  name="y.toml")
    path.write_text(path.read_text().replace("front_points = 0", "front_points = 0\nfade_in_s = 5.0"))
    assert load_study(path).fade_in_s == 5.0


def test_a_shock_beyond_any_seat_is_warned_and_a_passive_seat_it_drives_off_is_failed_not_unstable(tmp_path):
    """A 100 m/s^2, 300 ms pulse (a 19 m/s velocity step) ran the passive seat past the simulator's 1 m stroke
    bound on the ideal truth: it was called "unstable" and "worse than passive" (a stable seat, worse than
    itself).  A passive seat only dissipates, so it is "failed" with why, and the pulse is warned of at load."""
    from workbench.report import report_metrics

    path = _write(tmp_path, 3.0, inputs=['name = "big"\nkind = "shock"\npeak_mps2 = 100.0\npulse_s = 0.3\n'
                                         'start_s = 0.5'])
    spec = load_study(path)
    assert spec.warnings == (f"{path}: [inputs #1] 'big' velocity change 2 |peak_mps2| pulse_s / pi = 19.0986: a cab "
                             f"floor shock's velocity change 2 A T / pi is 0-10 m/s",)
    (case,) = report_metrics(run_study(spec, workers=1, progress=False))["cases"]
    assert case["status"] == "failed" and case["worse_than_passive"] is None
    assert case["error"].startswith("the floor drove the seat past the simulator's bound (diverged: |stroke| = ")
    assert case["error"].endswith("): a passive seat cannot go unstable, the input is beyond what the simulation "
                                  "takes on this truth")
    assert case["divergence"]["quantity"] == "stroke" and case["divergence"]["bound"] == 1.0
    assert case["seat_vdv_ratio_to_passive"] is None and case["head_transmissibility_4_6hz_db_below_passive"] is None


def test_a_daily_exposure_shorter_than_the_record_is_warned(tmp_path):
    """A day's exposure of 3.6 s against an 8 s record: the daily VDV came out below the record's own VDV, with
    no word (daily_exposure_h is the A(8), daily VDV and Dzd td)."""
    path = _write(tmp_path, 8.0)
    path.write_text(path.read_text().replace("front_points = 0", "front_points = 0\ndaily_exposure_h = 0.001"))
    assert load_study(path).warnings == (f"{path}: [study] daily_exposure_h = 0.001: a day's exposure shorter than "
                                         f"the 8 s record puts the daily VDV and Dzd below the record's own",)
