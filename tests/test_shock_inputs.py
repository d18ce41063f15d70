"""The ``shocks`` input kind: a shock ride's statistics, its recovery, its seeding, its report entries, its bad input.

Independent checks: the floor's velocity and displacement come from scipy's
``lsim`` of a double integrator (exact for the linearly interpolated record,
as the simulator reads it), not from the generator's own integrals; the
statistics' tolerances are four standard errors of the estimate (a Poisson
count's ``sqrt(N)``, the median of a normal sample's ``σ sqrt(π/2) / sqrt(N)``,
a binomial share's ``sqrt(p (1 - p) / N)``).
"""

from __future__ import annotations

import io
import json
import math
import sys
from types import ModuleType, SimpleNamespace

import numpy as np
import pytest
import scipy.signal as sg
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import study_fakes
from workbench.cli.main import main
from workbench.iso.excitation import (RECOVERY_PULSES, iso7096_excitation, shock_ride_excitation,
                                      shock_template)
from workbench.report import write_report
from workbench.report.shock_figures import WINDOW_S, shock_figure, worst_event
from workbench.study import load_study, run_study, shipped_studies
from workbench.study.inputs import floor_record
from workbench.study.schema import parse_study

_DOUBLE_INTEGRATOR = sg.StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], np.eye(2), np.zeros((2, 1)))


def _velocity_displacement(acc, fs_hz):
    """Velocity and displacement of the linearly interpolated acceleration, from rest (scipy lsim)."""
    t = np.arange(len(acc)) / fs_hz
    _, y, _ = sg.lsim(_DOUBLE_INTEGRATOR, np.asarray(acc), t)
    return y[:, 1], y[:, 0]


def _ride(duration_s, fs_hz=100.0, **kw):
    args = dict(rate_per_min=6.0, peak_mps2=12.0, peak_spread=0.3, pulse_s=0.06, polarity="both")
    args.update(kw)
    return shock_ride_excitation(args.pop("rate_per_min"), args.pop("peak_mps2"), args.pop("peak_spread"),
                                 args.pop("pulse_s"), duration_s, fs_hz, **args)


@pytest.fixture(scope="module")
def long_ride():
    """A 10 h ride (3600 shocks expected), upward shocks, no background, at 100 Hz."""
    return _ride(36_000.0, polarity="up", seed=11)


def test_rate_is_the_asked_rate(long_ride):
    expected = 6.0 * 36_000.0 / 60.0
    # A Poisson count of this mean has sd sqrt(N) = 60; the renewal process varies less.
    assert abs(len(long_ride.shocks) - expected) < 4.0 * math.sqrt(expected)


def test_median_peak_and_spread(long_ride):
    ln_peak = np.log([e.peak_mps2 for e in long_ride.shocks])
    n = len(ln_peak)
    assert abs(np.median(ln_peak) - math.log(12.0)) < 4.0 * 0.3 * math.sqrt(math.pi / 2.0) / math.sqrt(n)
    assert abs(np.std(ln_peak, ddof=1) - 0.3) < 4.0 * 0.3 / math.sqrt(2.0 * (n - 1))


def test_shocks_never_overlap(long_ride):
    starts = np.array([e.time_s for e in long_ride.shocks])
    span_s = 0.06 * (1.0 + RECOVERY_PULSES)
    # starts are snapped to the 100 Hz grid: half a sample each
    assert np.min(np.diff(starts)) >= span_s - 1.0 / 100.0


@pytest.mark.parametrize("polarity", ["up", "down", "both"])
def test_polarity(polarity):
    ride = _ride(6000.0, polarity=polarity, seed=4, background="none")
    peaks = np.array([e.peak_mps2 for e in ride.shocks])
    n = len(peaks)
    assert n > 400
    up = np.mean(peaks > 0)
    if polarity == "up":
        assert up == 1.0
    elif polarity == "down":
        assert up == 0.0
    else:
        assert abs(up - 0.5) < 4.0 * math.sqrt(0.25 / n)


def test_the_record_holds_the_listed_shocks():
    # 80 ms at 250 Hz: the half-sine's peak is on sample 10 of its 20
    ride = _ride(60.0, fs_hz=250.0, pulse_s=0.08, polarity="both", background="none", seed=2)
    assert ride.shocks
    for e in ride.shocks:
        k = int(round(e.time_s * 250.0))
        assert ride.acc_mps2[k] == 0.0
        assert ride.acc_mps2[k + 10] == pytest.approx(e.peak_mps2, rel=1e-12)
        assert ride.acc_mps2[k + 5] == pytest.approx(e.peak_mps2 * math.sin(math.pi / 4.0), rel=1e-12)


def test_recovery_brings_the_floor_back_to_rest():
    """60 s of upward shocks: zero velocity and displacement after each shock, the excursion bounded."""
    fs = 250.0
    ride = _ride(60.0, fs_hz=fs, rate_per_min=20.0, polarity="up", background="none", seed=5)
    assert len(ride.shocks) >= 10
    v, x = _velocity_displacement(ride.acc_mps2, fs)
    span = int(math.ceil(0.06 * (1.0 + RECOVERY_PULSES) * fs)) + 1
    for e in ride.shocks:
        end = int(round(e.time_s * fs)) + span
        assert abs(v[end]) < 1e-9 and abs(x[end]) < 1e-9
    peak = max(e.peak_mps2 for e in ride.shocks)
    # continuous shape: velocity peaks at 2 A T / pi, the excursion at 1.58 A T^2 (module docstring)
    assert np.max(v) <= 2.0 * peak * 0.06 / math.pi * 1.001
    assert np.max(np.abs(x)) <= 1.58 * peak * 0.06 ** 2 * 1.01
    assert abs(v[-1]) < 1e-9 and abs(x[-1]) < 1e-9


def test_continuous_recovery_shape():
    """At a high rate the sampled shape is the continuous one: b = 1/r, c = -2 (1 + r) / r^2."""
    fs, T = 100_000.0, 0.05
    a = shock_template(T, fs)
    t = np.arange(len(a)) / fs
    r = RECOVERY_PULSES
    tau = t - T
    arg = np.pi * np.clip(tau, 0.0, r * T) / (r * T)
    cont = np.where(t <= T, np.sin(np.pi * np.clip(t, 0, T) / T),
                    np.where(tau < r * T, -np.sin(arg) / r - 2.0 * (1.0 + r) / r ** 2 * np.sin(2.0 * arg), 0.0))
    assert np.max(np.abs(a - cont)) < 1e-3


@settings(max_examples=25, deadline=None)
@given(pulse_s=st.floats(0.005, 0.2), fs_hz=st.floats(100.0, 2000.0))
def test_any_template_ends_at_rest(pulse_s, fs_hz):
    assume(pulse_s * fs_hz >= 4.0)
    a = shock_template(pulse_s, fs_hz)
    v, x = _velocity_displacement(np.concatenate([a, [0.0]]), fs_hz)
    scale_v, scale_x = 2.0 * pulse_s / math.pi, 1.58 * pulse_s ** 2
    assert abs(v[-1]) < 1e-9 * scale_v and abs(x[-1]) < 1e-9 * scale_x
    assert a[0] == 0.0 and a[-1] == 0.0 and np.max(a) <= 1.0


def _spec(tmp_path, body: str, duration_s: float = 30.0):
    text = f'[study]\nname = "s"\nduration_s = {duration_s}\nseed = 3\n\n[[inputs]]\n{body}\n\n' \
           '[[controllers]]\nname = "passive"\n'
    return parse_study(text, tmp_path / "s.toml")


_RIDE = ('name = "ride"\nkind = "shocks"\nbackground = "EM1"\nrate_per_min = 6.0\npeak_mps2 = 12.0\n'
         'peak_spread = 0.3\npulse_s = 0.06\npolarity = "both"')


def test_same_seed_same_record_other_seed_other(tmp_path):
    spec = _spec(tmp_path, _RIDE, 120.0)
    inp = spec.inputs[0]
    assert inp.design_class == "EM1"
    one = floor_record(inp, 0, duration_s=120.0, fs_hz=250.0, seed=3, folder=tmp_path, fade_in_s=1.0)
    two = floor_record(inp, 0, duration_s=120.0, fs_hz=250.0, seed=3, folder=tmp_path, fade_in_s=1.0)
    other = floor_record(inp, 0, duration_s=120.0, fs_hz=250.0, seed=4, folder=tmp_path, fade_in_s=1.0)
    assert np.array_equal(one.acc_mps2, two.acc_mps2) and one.shocks == two.shocks and one.shocks
    assert one.shocks != other.shocks


def test_background_is_the_iso7096_record_faded_and_the_shocks_are_not(tmp_path):
    ride = _spec(tmp_path, _RIDE, 120.0).inputs[0]
    bare = _spec(tmp_path, _RIDE.replace('"EM1"', '"none"'), 120.0).inputs[0]
    em1 = _spec(tmp_path, 'kind = "iso7096"\nclass = "EM1"', 120.0).inputs[0]
    rec = {k: floor_record(i, 0, duration_s=120.0, fs_hz=250.0, seed=3, folder=tmp_path, fade_in_s=1.0)
           for k, i in (("ride", ride), ("bare", bare), ("em1", em1))}
    assert rec["ride"].shocks == rec["bare"].shocks
    assert np.max(np.abs(rec["ride"].acc_mps2 - rec["em1"].acc_mps2 - rec["bare"].acc_mps2)) < 1e-12
    direct = iso7096_excitation("EM1", 120.0, 250.0, seed=3).acc_mps2
    assert rec["em1"].acc_mps2[500:] == pytest.approx(direct[500:], abs=1e-12)


def test_road_background_takes_speed_mps(tmp_path):
    body = _RIDE.replace('"EM1"', '"C"') + "\nspeed_mps = 15.0"
    inp = _spec(tmp_path, body).inputs[0]
    assert inp.values["background"] == "C" and inp.values["speed_mps"] == 15.0
    rec = floor_record(inp, 0, duration_s=30.0, fs_hz=250.0, seed=3, folder=tmp_path, fade_in_s=0.0)
    assert "ISO 8608 class C" in rec.description


def test_metrics_inputs_block_lists_the_shocks(tmp_path, monkeypatch):
    study_fakes.install(monkeypatch)
    import workbench.report.render as render

    drawn = {}  # rendering every figure to PNG takes most of a report's time: only the shock figure here

    def png(fig):
        drawn[id(fig)] = fig
        return b"PNG"

    monkeypatch.setattr(render, "png_bytes", png)
    ride = ('name = "ride"\nkind = "shocks"\nbackground = "none"\nrate_per_min = 45.0\npeak_mps2 = 12.0\n'
            'pulse_s = 0.06\npolarity = "down"')
    study_fakes.write_study(tmp_path / "s.toml", controllers=("passive",), duration_s=8.0,
                            inputs=['kind = "iso7096"\nclass = "EM1"', ride,
                                    'name = "pulse"\nkind = "shock"\npeak_mps2 = -15.0\npulse_s = 0.05\nstart_s = 2.0',
                                    'name = "bump"\nkind = "bump"\nstart_s = 1.5'])
    run = run_study(load_study(tmp_path / "s.toml"), progress=False)
    metrics, _ = write_report(run, tmp_path / "out")
    block = metrics["inputs"]
    assert block["EM1"] == {"kind": "iso7096"}
    # the ride is input #2: seed 3 + 1, the generator's own shocks
    expected = shock_ride_excitation(45.0, 12.0, 0.3, 0.06, 8.0, 250.0, polarity="down", seed=4).shocks
    assert len(expected) >= 3
    assert block["ride"] == {"kind": "shocks", "shocks": [{"time_s": e.time_s, "peak_mps2": e.peak_mps2}
                                                          for e in expected]}
    assert all(s["peak_mps2"] < 0 for s in block["ride"]["shocks"])
    assert block["pulse"] == {"kind": "shock", "shocks": [{"time_s": 2.0, "peak_mps2": -15.0}]}
    bump = run.records["bump"].acc_mps2
    assert block["bump"]["kind"] == "bump" and block["bump"]["shocks"][0]["time_s"] == 1.5
    assert block["bump"]["shocks"][0]["peak_mps2"] == bump[np.argmax(np.abs(bump))]
    on_disk = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert on_disk["inputs"] == block
    assert (tmp_path / "out" / "figures" / "shock_ride.png").is_file()
    shock = [f for f in drawn.values() if len(f.axes) == 5 and "worst event" in f._suptitle.get_text()]
    assert len(shock) == 3  # ride, pulse and bump
    shock[0].savefig(io.BytesIO(), format="png", dpi=20)
    assert not (tmp_path / "out" / "figures" / "shock_EM1.png").exists()
    html = (tmp_path / "out" / "index.html").read_text()
    assert "<h2>Shocks</h2>" in html and 'id="fig-shock_ride"' in html


@pytest.mark.parametrize("line, key", [
    ("rate_per_min = 0.0", "rate_per_min"),
    ("rate_per_min = -6.0", "rate_per_min"),
    ("rate_per_min = 100.0", "rate_per_min"),           # mean gap 0.6 s < 0.66 s of a shock
    ("peak_mps2 = 0.0", "peak_mps2"),
    ("peak_mps2 = -12.0", "peak_mps2"),
    ("peak_spread = 0.0", "peak_spread"),
    ("pulse_s = 0.0", "pulse_s"),
    ("pulse_s = -0.06", "pulse_s"),
    ('background = "EM10"', "background"),
    ('background = "Z"', "background"),
    ('background = "C"', "speed_mps"),                  # a road without its speed
    ('polarity = "sideways"', "polarity"),
    ("pulse_s = 0.012", "pulse_s"),                     # 3 samples at the 250 Hz floor rate
])
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, monkeypatch, line, key):
    study_fakes.install(monkeypatch)
    name = line.split(" = ")[0]
    body = "\n".join(line if ln.startswith(name + " =") else ln for ln in _RIDE.splitlines())
    study_fakes.write_study(tmp_path / "s.toml", controllers=("passive",), inputs=[body])
    status = main(["study", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out"), "--workers", "1",
                   "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and err[0].startswith("error: ") and str(tmp_path / "s.toml") in err[0]
    assert f"'{key}'" in err[0]
    assert not (tmp_path / "out").exists()


def test_speed_mps_refused_without_a_road(tmp_path):
    with pytest.raises(Exception, match="'speed_mps' is only for an ISO 8608 road background"):
        _spec(tmp_path, _RIDE + "\nspeed_mps = 10.0")


def test_shipped_shocks_study_loads():
    """The shipped shocks study as written; its MPC runs at 500 Hz since issue 23's rate change (250 Hz before:
    the MPC's law was then 1.15-1.28x the 500 Hz LQG's seat VDV on the bumps and the pothole)."""
    spec = load_study(shipped_studies()["shocks"])
    assert spec.duration_s == 60.0
    assert [(i.name, i.kind) for i in spec.inputs] == [("shock-ride", "shocks"), ("bigbump", "bump"),
                                                       ("pothole", "pothole"), ("pulse", "shock")]
    ride = spec.inputs[0]
    assert ride.values == {"background": "EM1", "rate_per_min": 6.0, "peak_mps2": 12.0, "peak_spread": 0.3,
                           "pulse_s": 0.06, "polarity": "both"}
    assert spec.inputs[1].values["height_m"] == 0.10 and spec.inputs[1].values["speed_mps"] == 8.0
    assert spec.inputs[3].values == {"peak_mps2": 15.0, "pulse_s": 0.05, "start_s": 1.0}
    assert [t.name for t in spec.truths] == ["ideal", "realistic"]
    assert {c.name: (c.family, c.controller_rate_hz) for c in spec.controllers} == {
        "passive": ("passive", None), "skyhook": ("skyhook", None), "lqg": ("lqg", None),
        "mpc": ("mpc-osqp", 500.0), "semi-mpc": ("semi-mpc", 125.0)}


def _fake_cases(fs_hz=500.0):
    t = np.arange(int(4.0 * fs_hz)) / fs_hz
    cases = {}
    for i, name in enumerate(("passive", "lqg")):
        seat = (i + 1.0) * np.sin(2 * np.pi * 3.0 * t)
        res = SimpleNamespace(time_s=t, channels={"seat_acc": seat, "stroke": 0.01 * (i + 1) * np.cos(t)})
        cases[name] = (res, {"seat": {"dz_mps2": 1.5 + i, "injury_probability": 0.1 * (i + 1)},
                             "endstop_contact_samples": 3 * i})
    return cases


def test_shock_figure_draws_the_spinal_response_and_the_spine_bars(monkeypatch):
    import workbench.iso as iso

    def spinal_response(seat, fs_hz):  # a stand-in with the (Az, rate) return of workbench.iso.spine
        up = np.repeat(np.asarray(seat), 2)
        return 0.5 * up, 2.0 * fs_hz

    fake = ModuleType("workbench.iso.spine")
    fake.spinal_response = spinal_response
    monkeypatch.setitem(sys.modules, "workbench.iso.spine", fake)
    monkeypatch.setattr(iso, "spine", fake, raising=False)
    fig = shock_figure({"ideal": _fake_cases()}, {"time_s": 1.0, "peak_mps2": 12.0}, 0.05, "t")
    acc_ax, spine_ax, stroke_ax, dz_ax, p_ax = fig.axes[:5]
    assert len(spine_ax.lines) == 2
    x, y = spine_ax.lines[1].get_data()
    assert x[0] >= 1.0 + WINDOW_S[0] and x[-1] <= 1.0 + WINDOW_S[1]
    # sample k of the response at 1000 Hz is seat sample k // 2, halved
    k = np.round(x * 1000.0).astype(int)
    assert np.allclose(y, 0.5 * 2.0 * np.sin(2 * np.pi * 3.0 * (k // 2) / 500.0), atol=1e-12)
    assert [p.get_height() for p in dz_ax.patches] == [1.5, 2.5]
    assert [p.get_height() for p in p_ax.patches] == pytest.approx([0.1, 0.2])
    assert sorted(ln.get_ydata()[0] for ln in stroke_ax.lines[2:]) == [-50.0, 50.0]   # the stops, mm


def test_shock_figure_says_why_without_the_spine_module(monkeypatch):
    import workbench.iso as iso

    monkeypatch.setitem(sys.modules, "workbench.iso.spine", None)    # import raises ImportError
    monkeypatch.delattr(iso, "spine", raising=False)
    cases = _fake_cases()
    for _, m in cases.values():
        m["seat"] = {}
    fig = shock_figure({"ideal": cases, "realistic": cases}, {"time_s": 1.0, "peak_mps2": -9.0}, 0.05)
    spine_ax = fig.axes[2]          # row 2 of the first column (axes run row by row)
    assert not spine_ax.lines
    assert "not importable" in " ".join(t.get_text() for t in spine_ax.texts)
    assert "Dz: not in metrics.json" in " ".join(t.get_text() for t in fig.axes[6].texts)
    assert worst_event([{"time_s": 1.0, "peak_mps2": 3.0}, {"time_s": 2.0, "peak_mps2": -4.0}])["time_s"] == 2.0
    assert worst_event([]) is None


def test_shock_figure_draws_each_truths_stops_and_no_spine_off_the_vertical():
    """The stops of each column are its truth's end-stops (a truth whose end-stop effect is at 30 mm on a 60 mm
    seat had its stroke drawn against +-60 mm lines, under a title counting its contacts at 30 mm); off the
    vertical no spinal response is drawn (ISO 2631-5 is vertical only), and the panel says so."""
    cases = _fake_cases()
    fig = shock_figure({"tight": cases, "loose": cases}, {"time_s": 1.0, "peak_mps2": 12.0},
                       {"tight": 0.03, "loose": 0.06})
    stroke_tight, stroke_loose = fig.axes[4], fig.axes[5]  # row 3, columns 1 and 2 (axes run row by row)
    assert sorted(ln.get_ydata()[0] for ln in stroke_tight.lines[2:]) == [-30.0, 30.0]
    assert sorted(ln.get_ydata()[0] for ln in stroke_loose.lines[2:]) == [-60.0, 60.0]
    fig = shock_figure({"ideal": cases}, {"time_s": 1.0, "peak_mps2": 12.0}, 0.05, axis="fore-aft")
    spine_ax = fig.axes[1]
    assert not spine_ax.lines
    assert "ISO 2631-5 is for the vertical axis only (this study's is fore-aft)" in " ".join(
        t.get_text() for t in spine_ax.texts)
