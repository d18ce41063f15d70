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
    assert str(err.value) == f"{path}: [inputs #1] 'rec': the floor never moves: its acceleration is zero throughout"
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
