"""A small study end to end: every reported number against an independent recomputation.

* SEAT and aw from each case's CSV with the ISO module (ISO 10326-1 SEAT via
  seat_effective_amplitude_transmissibility, a path the report does not use);
* the passive head transmissibility against python-control's frequency
  response of the continuous plant (the sampled loop's triangle hold of the
  floor costs sinc^2(f T) - 1 ~ -5e-4 at 6 Hz and 500 Hz);
* the sampled damper u = -c v against the continuous seat with cs + c (the
  zero-order hold's half-period lag: ~1 % here);
* the numbers in index.html against metrics.json.
"""

from __future__ import annotations

import json
from html.parser import HTMLParser

import numpy as np
import pytest

import study_fakes
from workbench.iso import evaluate_acceleration, seat_effective_amplitude_transmissibility
from workbench.report import format_number, write_report
from workbench.report.metrics import SPINE_KEYS
from test_iso_spine import _dz_lsim
from workbench.seat.design_context import DesignContext
from workbench.seat.suspension import VerticalSeatParameters
from workbench.simulation.result import SimulationResult
from workbench.study import load_study, run_study


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    with pytest.MonkeyPatch.context() as mp:
        study_fakes.install(mp, front=study_fakes.fake_front)
        study_fakes.write_study(folder / "s.toml", inputs=['kind = "iso7096"\nclass = "EM1"',
                                                            'kind = "bump"\nduration_s = 3.0'],
                                occupants=['name = "fitted"', 'name = "paper"\nparameters = "paper"\ndesign_on = "fitted"'])
        run = run_study(load_study(folder / "s.toml"), progress=False)
        calls = list(study_fakes.CALLS)
        metrics, paths = write_report(run, folder / "out")
    return folder / "out", metrics, paths, run, calls


def test_every_case_ran_and_designs_were_shared(report):
    out, metrics, _, run, calls = report
    assert [c["status"] for c in metrics["cases"]] == ["ok"] * 8
    # damper designed once per input on 'fitted' (not once per case: 4 damper cases)
    assert len(calls) == 2
    assert set(metrics) == {"study", "cases", "truths", "redesigns", "fronts", "inputs", "provenance", "warnings"}
    assert metrics["warnings"] == []  # nothing implausible in this study
    # the model's own mass and the body mass it stands for (the one rule: model = 0.736 body)
    masses = {c["occupant"]: (c["occupant_mass_kg"], c["body_mass_kg"]) for c in metrics["cases"]}
    assert masses["fitted"] == pytest.approx((55.2, 75.0), rel=1e-12)
    assert masses["paper"] == pytest.approx((53.1, 53.1 / 0.736), rel=1e-12)
    exact = dict.fromkeys(("acc_noise_mps2", "acc_bias_mps2", "stroke_noise_m", "stroke_bias_m"), 0.0)
    assert metrics["truths"] == {"ideal": {"effects": [], "sensors": exact, "force_limit_n": None,
                                           "source": "preset", "preset": "ideal"}}
    assert metrics["redesigns"] == []
    assert list(metrics["fronts"]) == ["EM1"]      # fronts only for ISO 7096 inputs
    assert metrics["fronts"]["EM1"] == study_fakes.fake_front(None, 5)
    assert (out / "figures" / "front_EM1.png").is_file()
    assert metrics["provenance"]["seed"] == 3
    assert metrics["provenance"]["parameter_sets"][0]["sha256"]


# The CSVs carry 9 significant digits (the metrics come from the in-memory records): a metric recomputed
# from them agrees to about 1e-9 per sample, 1e-7 with headroom for the weighting filters and ratios.
REL_CSV = 1e-7


def test_seat_and_aw_recomputed_from_csv(report):
    out, metrics, *_ = report
    for case in metrics["cases"]:
        res = SimulationResult.from_csv(out / case["timeseries"])
        assert res.column_names[:8] == ("time_s", "floor_acc_mps2", "seat_acc_mps2", "head_acc_mps2",
                                        "stroke_m", "stroke_vel_mps", "force_n", "force_cmd_n")
        assert res.column_names[8:] == ("damper_force_n", "damper_coefficient_ns_per_m", "floor_acc_meas_mps2",
                                        "seat_acc_meas_mps2", "stroke_meas_m")
        fs = 1.0 / res.sample_time_s
        seat = seat_effective_amplitude_transmissibility(res.channel("seat_acc"), res.channel("floor_acc"), fs, "Wk")
        assert seat.seat_rms == pytest.approx(case["seat_value"], rel=REL_CSV)
        assert seat.seat_vdv == pytest.approx(case["seat_value_vdv"], rel=REL_CSV)
        for where in ("seat", "head", "floor"):
            ev = evaluate_acceleration(res.channel(f"{where}_acc"), fs, "Wk", "z",
                                       exposure_duration_s=8 * 3600).to_dict()
            for key, value in case[where].items():
                if key in SPINE_KEYS:
                    continue
                if isinstance(value, str):
                    assert ev[key] == value, (where, key)
                else:
                    assert ev[key] == pytest.approx(value, rel=REL_CSV), (where, key)
        stroke, force = res.channel("stroke"), res.channel("force")
        assert np.sqrt(np.mean(stroke ** 2)) == pytest.approx(case["stroke_rms_m"], rel=REL_CSV)
        assert np.max(np.abs(stroke)) == pytest.approx(case["stroke_max_m"], rel=REL_CSV)
        assert np.sqrt(np.mean(force ** 2)) == pytest.approx(case["force_rms_n"], rel=REL_CSV, abs=1e-12)
        assert np.max(np.abs(force)) == pytest.approx(case["force_max_n"], rel=REL_CSV, abs=1e-12)
        assert case["limit_violations"] == {"stroke_samples": int(np.sum(np.abs(stroke) > case["stroke_limit_m"])),
                                            "force_samples": int(np.sum(np.abs(force) > case["force_limit_n"])),
                                            "samples": len(res)}


def test_iso_2631_5_recomputed_from_csv(report):
    """Dz within 1 % of continuous lsim of Formula 1 on each case's CSV; the Annex C chain in closed form."""
    out, metrics, *_ = report
    assert metrics["provenance"]["shock_exposure"] == {"start_age_y": 20.0, "years": 40, "days_per_year": 240.0}
    for case in metrics["cases"]:
        res = SimulationResult.from_csv(out / case["timeseries"])
        fs = 1.0 / res.sample_time_s
        seat = case["seat"]
        assert set(SPINE_KEYS) <= set(seat) and not set(SPINE_KEYS) & set(case["head"])
        x = res.channel("seat_acc")
        assert seat["dz_mps2"] == pytest.approx(_dz_lsim(x, fs), rel=0.01), case["case_id"]
        td, tm = 8 * 3600.0, len(res) / fs
        assert seat["dzd_mps2"] == pytest.approx(seat["dz_mps2"] * (td / tm) ** (1 / 6), rel=1e-12)
        assert seat["sd_mpa"] == pytest.approx(0.029 * seat["dzd_mps2"], rel=1e-12)   # male by default
        ages = 20.0 + np.arange(40)
        r = seat["sd_mpa"] * 240.0 ** (1 / 6) * np.sum((6.75 - 0.052 * ages - 0.029 * 9.81) ** -6.0) ** (1 / 6)
        assert seat["r_factor"] == pytest.approx(r, rel=1e-12)
        assert seat["injury_probability"] == pytest.approx(1 - np.exp(-(r / 1.613) ** 2.799), rel=1e-12)


def _continuous_head_max(seat, human="default"):
    f = np.linspace(4.0, 6.0, 41)
    plant = DesignContext(human=human, seat=seat).plant()
    h = plant(2j * np.pi * f)[list(plant.output_labels).index("head_acc"), 0]
    return float(np.max(np.abs(h)))


def test_head_transmissibility_against_continuous_plant(report):
    _, metrics, *_ = report
    by = {(c["controller"], c["input"], c["occupant"]): c for c in metrics["cases"]}
    passive = by[("passive", "EM1", "fitted")]["head_transmissibility_4_6hz_max"]
    assert passive == pytest.approx(_continuous_head_max(VerticalSeatParameters()), rel=1e-3)
    assert by[("passive", "EM1", "paper")]["head_transmissibility_4_6hz_max"] == pytest.approx(
        _continuous_head_max(VerticalSeatParameters(), "paper"), rel=1e-3)
    seat = VerticalSeatParameters()
    damped = _continuous_head_max(seat.replace(cs=seat.cs + 300.0))
    assert by[("damper", "EM1", "fitted")]["head_transmissibility_4_6hz_max"] == pytest.approx(damped, rel=2e-2)


class _Cells(HTMLParser):
    def __init__(self):
        super().__init__()
        self.cells, self._open, self.imgs = [], None, 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.imgs += 1
            assert a["src"].startswith("data:image/png;base64,")
        if tag == "td" and "data-key" in a:
            self._open = [a, ""]

    def handle_data(self, data):
        if self._open is not None:
            self._open[1] += data

    def handle_endtag(self, tag):
        if tag == "td" and self._open is not None:
            self.cells.append(tuple(self._open))
            self._open = None


def test_html_numbers_equal_metrics_json(report):
    out, metrics, paths, *_ = report
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk["cases"] == metrics["cases"]
    parser = _Cells()
    parser.feed((out / "index.html").read_text())
    by_id = {c["case_id"]: c for c in on_disk["cases"]}
    assert len(parser.cells) >= 8 * (10 + 15)
    for attrs, text in parser.cells:
        value = by_id[attrs["data-case"]]
        for part in attrs["data-key"].split("."):
            value = value[part]
        assert json.loads(attrs["data-value"]) == value
        assert text == format_number(value, float(attrs["data-scale"]))
    figures = [p for p in paths if p.suffix == ".png"]
    assert parser.imgs == len(figures) >= 5


def test_finite_but_diverged_record_is_an_unstable_case(report):
    """Values near 1e200 are finite, their squares are not: no metrics, flagged unstable, naming the stroke."""
    from workbench.report import case_metrics
    from workbench.study.runner import CaseRun

    _, _, _, run, _ = report
    good = run.cases[0]
    res = good.result
    huge = SimulationResult(res.time_s, {k: v * 1e200 if k == "stroke" else v for k, v in res.channels.items()},
                            res.channel_units, sample_time_s=res.sample_time_s)
    entry = case_metrics(CaseRun(good.case, result=huge, response=good.response, response_source="linear law"),
                         run.setup, run.frequency_hz, 8.0, "timeseries/x.csv")
    assert entry["status"] == "unstable" and "error" not in entry
    assert entry["unstable"]["reason"].startswith("simulation diverged: stroke_rms_m is not finite")
    assert "seat_value" not in entry and entry["timeseries"] == "timeseries/x.csv"
    json.dumps(entry, allow_nan=False)


def test_a_run_stopped_at_its_bound_is_unstable_with_where_and_no_metric(report):
    """A record the simulator stopped at its divergence bound: status, time, quantity and bound, no number.  An
    active seat's is ``unstable``; a passive seat's is ``failed`` (it only dissipates: its floor drove it there)."""
    from workbench.report import case_metrics
    from workbench.report.metrics import seat_kind
    from workbench.simulation.result import Divergence
    from workbench.study.runner import CaseRun

    _, _, _, run, _ = report
    for good in (next(c for c in run.cases if seat_kind(c) == "active"),
                 next(c for c in run.cases if seat_kind(c) == "passive")):
        res = good.result
        n = 100
        div = Divergence(float(res.time_s[n]), n, "stroke", 1.25, 1.0)
        stopped = SimulationResult(res.time_s[:n], {k: v[:n] for k, v in res.channels.items()}, res.channel_units,
                                   sample_time_s=res.sample_time_s, divergence=div)
        entry = case_metrics(CaseRun(good.case, result=stopped, response=good.response,
                                     response_source="linear law"), run.setup, run.frequency_hz, 8.0,
                             "timeseries/x.csv")
        where = {"time_s": float(res.time_s[n]), "sample": n, "quantity": "stroke", "value": 1.25, "bound": 1.0}
        if seat_kind(good) == "active":
            assert entry["status"] == "unstable"
            assert {k: entry["unstable"][k] for k in where} == where
        else:
            assert entry["status"] == "failed" and entry["divergence"] == where
            assert entry["error"].startswith("the floor drove the seat past the simulator's bound (diverged: ")
        assert "seat_value" not in entry and "head" not in entry and "stroke_rms_m" not in entry


def test_fallback_count_in_metrics_json(tmp_path, monkeypatch):
    """An MPC case carries its controller's fallback count into metrics.json; a linear one has null.

    The MPC's solver is made to fail on every 7th call, so the count is known in advance:
    the run steps the controller once per sample, ceil(samples / 7) failures."""
    from controllers.mpc_osqp import design_mpc_osqp

    built = []

    def design_flaky_mpc(context, **options):
        mpc = design_mpc_osqp(context, **options)
        solve, calls = mpc._solve, []

        def flaky(x0, u_prev_kn):
            calls.append(None)
            if len(calls) % 7 == 1:
                return False, np.full(mpc.horizon, np.nan)
            return solve(x0, u_prev_kn)

        mpc._solve = flaky
        built.append(mpc)
        return mpc

    study_fakes.install(monkeypatch)
    monkeypatch.setitem(study_fakes.FACTORIES, "flaky-mpc", design_flaky_mpc)
    # The count in metrics.json and the CSVs: the figures are built, not drawn (the module's report draws
    # them), and there is no front (neither its analysis nor its figure).
    study_fakes.skip_drawing(monkeypatch)
    study_fakes.write_study(tmp_path / "s.toml", controllers=("passive", "damper", "flaky-mpc"), duration_s=2.0,
                            front_points=0)
    write_report(run_study(load_study(tmp_path / "s.toml"), progress=False), tmp_path / "out")
    cases = {c["controller"]: c for c in json.loads((tmp_path / "out" / "metrics.json").read_text())["cases"]}
    assert all(c["status"] == "ok" for c in cases.values()), cases
    # The run designs it once; the report designs it again for its margins, never stepping that copy.
    mpc = built[0]
    assert len(built) == 2 and built[1].fallback_count == 0
    samples = cases["flaky-mpc"]["limit_violations"]["samples"]
    assert type(cases["flaky-mpc"]["fallback_count"]) is int
    assert cases["flaky-mpc"]["fallback_count"] == mpc.fallback_count == -(-samples // 7) > 0
    assert cases["damper"]["fallback_count"] is None and cases["passive"]["fallback_count"] is None
    # The count travels with the case's CSV too.
    res = SimulationResult.from_csv(tmp_path / "out" / cases["flaky-mpc"]["timeseries"])
    assert res.fallback_count == mpc.fallback_count
    assert SimulationResult.from_csv(tmp_path / "out" / cases["damper"]["timeseries"]).fallback_count is None


def test_figures_drawn_on_workers_write_the_same_report(report, tmp_path, monkeypatch):
    """write_report(workers=2) draws the figures on two processes: every file byte for byte the one-process
    report's; a figure that does not pickle (a lambda formatter) is drawn here instead, the same bytes."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter

    from workbench.report.document import _made
    from workbench.report.render import png_bytes, render_pngs
    from workbench.pool import process_pool

    out, _, paths, run, _ = report
    study_fakes.install(monkeypatch, front=study_fakes.fake_front)  # the report reads the damper's command kind
    _, paths2 = write_report(run, tmp_path / "out2", workers=2)
    assert sorted(p.relative_to(tmp_path / "out2") for p in paths2) == sorted(p.relative_to(out) for p in paths)
    for p in paths:
        assert (tmp_path / "out2" / p.relative_to(out)).read_bytes() == p.read_bytes(), p.name

    def local_figure():
        fig = Figure(figsize=(3, 2))
        ax = fig.subplots()
        ax.plot([1, 2, 3], [3, 1, 2])
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, pos=None: f"<{v:g}>"))
        return fig

    pool, close = process_pool(1, "spawn")
    try:
        futures = render_pngs({"local": local_figure()}, pool)
        with pytest.raises(Exception):
            futures["local"].result()  # the lambda does not pickle
        assert _made(futures["local"], png_bytes, local_figure()) == png_bytes(local_figure())
    finally:
        close()
