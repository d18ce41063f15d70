"""The report's figures a reader can read, and a report folder small enough to mail.

Tick labels are plain numbers (never mathtext source), one colour and line
style per controller in every figure, at most eight legend entries per axis,
the time plot centred on the worst event; the time-series CSVs are gzip at 9
digits, chosen by ``[report] timeseries``; the progress bar counts cases.
"""

from __future__ import annotations

import gzip
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

import study_fakes
from workbench.cli.main import main
from workbench.errors import InputError
from workbench.iso import seat_effective_amplitude_transmissibility
from workbench.naming import literal_text
from workbench.report import document, write_report
from workbench.report.document import CSV_DIGITS, MARGIN_KEYS, report_figures, timeseries_path
from workbench.report.figures import (MAX_LEGEND_ENTRIES, bode_figure, controller_styles, front_figure, psd_figure,
                                      style_of, time_history_figure, usage_figure)
from workbench.simulation.result import SimulationResult
from workbench.study import load_study, run_study
from workbench.study.schema import parse_study


def _draw(fig):
    with literal_text():  # as the report draws and saves
        FigureCanvasAgg(fig).draw()
    return fig


def _legend_count(ax) -> int:
    """Entries of every legend drawn on an axis."""
    legends = [c for c in ax.get_children() if type(c).__name__ == "Legend"]
    return sum(len(leg.get_texts()) for leg in legends)


def _tick_texts(ax):
    return [t.get_text() for t in ax.get_xticklabels() + ax.get_yticklabels()
            + ax.get_xticklabels(minor=True) + ax.get_yticklabels(minor=True)]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """A small study (passive and the fake damper, EM1 and a bump, ideal and a friction truth), written."""
    folder = tmp_path_factory.mktemp("figs")
    with pytest.MonkeyPatch.context() as mp:
        study_fakes.install(mp, front=study_fakes.fake_front)
        study_fakes.write_study(folder / "s.toml", duration_s=3.0,
                                inputs=['name = "EM1"\nkind = "iso7096"\nclass = "EM1"',
                                        'name = "bump"\nkind = "bump"\nduration_s = 3.0'],
                                extra='\n[[truths]]\nname = "ideal"\n\n[[truths]]\nname = "rough"\n'
                                      'effects = ["suspension-friction:force_n=20"]\n')
        run = run_study(load_study(folder / "s.toml"), progress=False)
        # The figures the report drew and saved as its PNGs are the ones inspected (kept as write_report
        # builds them, rather than built and drawn a second time: drawing is most of a report's cost).
        figs = {}

        def kept(run, metrics, **options):
            figs.update(report_figures(run, metrics, **options))
            return figs

        mp.setattr(document, "report_figures", kept)
        metrics, paths = write_report(run, folder / "out")
    assert figs and {f"figures/{stem}.png" for stem in figs} <= {p.relative_to(folder / "out").as_posix()
                                                                   for p in paths}
    for fig, _ in figs.values():
        FigureCanvasAgg(fig)  # an Agg canvas, for a renderer to measure text with
    return SimpleNamespace(out=folder / "out", metrics=metrics, paths=paths, run=run, figs=figs)


# ---------------------------------------------------------------------------- figures


def test_log_tick_labels_are_numbers_not_mathtext():
    f = np.geomspace(0.5, 20.0, 50)
    resp = {"passive": {c: 1.0 / (1.0 + 1j * f) for c in ("head_acc", "seat_acc", "stroke")}}
    fig = _draw(bode_figure(f, resp, "t"))
    texts = [t for ax in fig.axes for t in _tick_texts(ax) if t]
    assert texts and not any("mathdefault" in t or "$" in t for t in texts)
    phase = fig.axes[3]  # the bottom row carries the shared frequency axis' labels
    for tick in phase.get_xticklabels() + fig.axes[0].get_yticklabels():  # each major label is its tick's value
        if tick.get_text():
            position = tick.get_position()
            value = position[0] if tick in phase.get_xticklabels() else position[1]
            assert float(tick.get_text()) == pytest.approx(value, rel=1e-9)
    assert {"1", "10"} <= {t.get_text() for t in phase.get_xticklabels()}
    assert {"2", "5"} <= {t.get_text() for t in phase.get_xticklabels(minor=True)}  # 1.6 decades: 2, 5 labelled


def test_diagnosis_gap_spectra_tick_labels_are_numbers():
    from workbench.rig.gap import BAND_CENTRES_HZ
    from workbench.rig.report import gap_figures

    nb = len(BAND_CENTRES_HZ)
    diag = SimpleNamespace(effects=[], run_names=["run $1$"], route="coherent",
                           nominal_gap=np.geomspace(1.0, 300.0, 3 * nb).reshape(1, 3, nb),
                           noise_floor=np.ones((1, 3, nb)))
    (fig,) = gap_figures(diag)
    _draw(fig)
    texts = [t for ax in fig.axes for t in _tick_texts(ax) if t]
    assert texts and not any("mathdefault" in t or "$" in t for t in texts)
    assert all(float(t) > 0 for t in texts)


def test_controller_styles_unique_and_passive_black():
    names = ["passive"] + [f"c{i}" for i in range(25)]
    styles = controller_styles(names)
    pairs = [(s["color"], s["ls"]) for s in styles.values()]
    assert len(set(pairs)) == len(names)
    assert styles["passive"]["color"] == "k"
    assert style_of("c1 (designed on heavy)", styles) == styles["c1"]
    assert style_of("c12 [rough]", styles) == styles["c12"]  # the longest name that prefixes the label
    assert controller_styles(reversed(names))["c3"] != styles["c3"]  # by study order, not by name


def test_one_colour_per_controller_in_every_figure_and_short_legends(report):
    seen: dict[str, set] = {}
    for stem, (fig, _) in report.figs.items():
        for ax in fig.axes:
            assert _legend_count(ax) <= MAX_LEGEND_ENTRIES, stem
            assert not any("mathdefault" in t for t in _tick_texts(ax)), stem
            for line in ax.get_lines():
                label = line.get_label()
                if label in ("passive", "damper"):
                    seen.setdefault(label, set()).add((line.get_color(), line.get_linestyle()))
    styles = controller_styles(["passive", "damper"])
    assert seen["passive"] == {("k", "-")}
    assert seen["damper"] == {(styles["damper"]["color"], styles["damper"]["ls"])}
    # Bode, time and PSD figures for both inputs and truths (the Bode on the truth needs a response there).
    assert {"bode_EM1_fitted", "time_EM1", "time_EM1_rough", "time_bump", "psd_EM1", "psd_bump", "usage",
            "front_EM1"} <= set(report.figs)


def test_front_groups_28_points_into_at_most_8_entries():
    names = ["passive", "skyhook", "lqg", "mpc"]
    truths = ["ideal", "realistic"] + [f"realistic: part {i} only" for i in range(5)]
    points, where = {}, {}
    rng = np.random.default_rng(0)
    for n in names:
        for t in truths:
            label = n if t == "ideal" else f"{n} [{t}]"
            points[label] = (float(rng.uniform(0.005, 0.02)), float(rng.uniform(0.2, 1.0)))
            where[label] = (t, "only" in t)
    front = study_fakes.fake_front(None, 6)
    fig = _draw(front_figure(front, points, "EM1", styles=controller_styles(names), truths=where))
    (ax,) = fig.axes
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert len(points) == 28 and len(texts) <= MAX_LEGEND_ENTRIES
    assert set(names) <= set(texts) and "truth: realistic" in texts
    # Many controllers: named beside their points, the legend still short.
    many = [f"k{i}" for i in range(12)]
    fig = _draw(front_figure(front, {n: (0.01, 0.5) for n in many}, styles=controller_styles(many),
                             truths={n: ("ideal", False) for n in many}))
    (ax,) = fig.axes
    assert _legend_count(ax) <= MAX_LEGEND_ENTRIES
    assert {t.get_text() for t in ax.texts} >= set(many)


def _result(t, seat, name="x"):
    zeros = np.zeros_like(t)
    return SimulationResult(t, {"head_acc": seat, "seat_acc": seat, "stroke": zeros, "force": zeros},
                            {"head_acc": "m/s^2", "seat_acc": "m/s^2", "stroke": "m", "force": "N"},
                            controller_name=name, sample_time_s=float(t[1] - t[0]))


@pytest.mark.parametrize("t_spike, window", [(37.0, (32.0, 42.0)), (58.5, (50.0, 60.0)), (1.0, (0.0, 10.0))])
def test_time_plot_centres_on_the_largest_seat_acc_and_names_its_window(t_spike, window):
    t = np.arange(0.0, 60.0 + 1e-9, 0.01)
    calm = np.cos(2 * np.pi * 2.0 * t)  # its crests at every half second: the spike stays where it is put
    spike = calm + 3.0 * np.exp(-0.5 * ((t - t_spike) / 0.05) ** 2)
    runaway = 1e3 * np.exp(-0.5 * ((t - 5.0) / 0.05) ** 2)  # 1000x the passive peak: clipped, not centred on
    fig = _draw(time_history_figure({"passive": _result(t, calm), "damper": _result(t, spike),
                                     "wild": _result(t, runaway)}, 0.05, 1000.0, "EM1"))
    assert fig.axes[0].get_xlim() == pytest.approx(window, abs=0.02)
    title = fig._suptitle.get_text()
    assert f"{window[0]:.1f}–{window[1]:.1f} s" in title and "damper" in title and f"{t_spike:.2f} s" in title
    assert _legend_count(fig.axes[0]) <= MAX_LEGEND_ENTRIES


def test_psd_figure_matches_welch_and_marks_the_band():
    from scipy import signal as sg

    t = np.arange(0.0, 40.0, 0.002)
    y = np.sin(2 * np.pi * 5.0 * t)
    fig = _draw(psd_figure({"ideal": {"passive": _result(t, y)}}, "EM1"))
    ax = fig.axes[0]
    (line,) = ax.get_lines()
    f, p = line.get_xdata(), line.get_ydata()
    assert f[np.argmax(p)] == pytest.approx(5.0, abs=0.13)  # 8 s segments: 0.125 Hz bins
    fs = 1.0 / np.median(np.diff(t))
    f_ref, p_ref = sg.welch(y, fs=fs, window="hann", nperseg=4000, noverlap=2000)
    np.testing.assert_allclose(p, p_ref[(f_ref >= 0.25) & (f_ref <= 40.0) & (p_ref > 0)], rtol=1e-12)
    band = [p for p in ax.patches if type(p).__name__ in ("Rectangle", "Polygon")]
    assert band and "4–6 Hz" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_usage_chart_labels_do_not_overlap(report):
    fig = _draw(report.figs["usage"][0])  # laid out as a reader's screen draws it
    renderer = fig.canvas.get_renderer()
    labels = [t for t in fig.axes[0].get_yticklabels() if t.get_text()]
    boxes = [t.get_window_extent(renderer) for t in labels]
    assert len(boxes) == len([m for m in report.metrics["cases"] if m["status"] == "ok"])
    for a, b in zip(boxes, boxes[1:]):
        assert not a.overlaps(b)


# ---------------------------------------------------------------------------- CSVs


def test_csv_gzip_roundtrip_at_9_digits(report):
    assert CSV_DIGITS == 9
    for c in report.run.cases:
        entry = next(m for m in report.metrics["cases"] if m["case_id"] == c.case.case_id)
        path = report.out / entry["timeseries"]
        assert path.name.endswith(".csv.gz")
        with gzip.open(path, "rt") as fh:
            head = [next(fh) for _ in range(12)]
        skip = next(i for i, line in enumerate(head) if line.startswith("time_s")) + 1
        table = np.loadtxt(path, delimiter=",", skiprows=skip)  # numpy reads .gz itself
        expected = np.column_stack([c.result.time_s, *c.result.channels.values()])
        np.testing.assert_allclose(table, expected, rtol=1e-8, atol=1e-300)
        back = SimulationResult.from_csv(path)  # the workbench's own reader takes .csv.gz too
        np.testing.assert_allclose(back.channel("seat_acc"), c.result.channels["seat_acc"], rtol=1e-8)


def test_metrics_come_from_the_records_not_the_csvs(report):
    for c in report.run.cases:
        entry = next(m for m in report.metrics["cases"] if m["case_id"] == c.case.case_id)
        fs = 1.0 / c.result.sample_time_s
        exact = seat_effective_amplitude_transmissibility(c.result.channels["seat_acc"],
                                                          c.result.channels["floor_acc"], fs, "Wk")
        assert entry["seat_value"] == exact.seat_rms  # bit for bit: the 9-digit CSV does not enter
        assert entry["stroke_rms_m"] == float(np.sqrt(np.mean(np.square(c.result.channels["stroke"]))))


def test_timeseries_none_writes_no_csv_and_null_paths(tmp_path, monkeypatch):
    study_fakes.install(monkeypatch)
    # The time series' files, not the figures (built, not drawn: the module's report draws them) or a front.
    study_fakes.skip_drawing(monkeypatch)
    study_fakes.write_study(tmp_path / "s.toml", duration_s=1.5, extra='\n[report]\ntimeseries = "none"\n',
                            front_points=0)
    spec = load_study(tmp_path / "s.toml")
    assert spec.report_timeseries == "none"
    metrics, paths = write_report(run_study(spec, progress=False), tmp_path / "out")
    assert all(c["timeseries"] is None for c in metrics["cases"])
    assert not (tmp_path / "out" / "timeseries").exists()
    assert not any(p.suffix == ".gz" for p in paths)
    on_disk = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert [c["timeseries"] for c in on_disk["cases"]] == [None] * len(on_disk["cases"])


def test_main_leaves_out_ablation_and_population_cases():
    ok = SimpleNamespace(time_s=[0.0])
    spec = SimpleNamespace(report_timeseries="main")

    def case_run(nominal=True, ablation_of=None, result=ok):
        truth = SimpleNamespace(ablation_of=ablation_of)
        occ = SimpleNamespace(nominal=nominal)
        return SimpleNamespace(result=result, case=SimpleNamespace(case_id="c1", occupant=occ, truth=truth))

    assert timeseries_path(spec, case_run()) == "timeseries/c1.csv.gz"
    assert timeseries_path(spec, case_run(nominal=False)) is None
    assert timeseries_path(spec, case_run(ablation_of="realistic")) is None
    assert timeseries_path(spec, case_run(result=None)) is None
    every = SimpleNamespace(report_timeseries="all")
    assert timeseries_path(every, case_run(nominal=False, ablation_of="realistic")) == "timeseries/c1.csv.gz"


def test_bad_timeseries_value_is_one_line_naming_file_and_key(tmp_path, capsys, monkeypatch):
    text = '[study]\nname = "x"\n[report]\ntimeseries = "some"\n'
    with pytest.raises(InputError, match=r"s\.toml: \[report\] 'timeseries' must be one of 'all', 'main', 'none'"):
        parse_study(text, tmp_path / "s.toml")
    with pytest.raises(InputError, match=r"\[report\] unknown key 'digits'"):
        parse_study('[study]\nname = "x"\n[report]\ndigits = 9\n', tmp_path / "s.toml")
    study_fakes.install(monkeypatch)
    study_fakes.write_study(tmp_path / "s.toml", extra='\n[report]\ntimeseries = "some"\n')
    status = main(["study", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out"), "--workers", "1",
                   "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "s.toml" in err[0] and "'timeseries'" in err[0]
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------- margins


def test_margins_of_active_cases_obey_the_sensitivity_bounds(report):
    for entry in report.metrics["cases"]:
        m = entry["margins"]
        if entry["controller"] == "passive":
            assert m is None
            continue
        assert set(m) == set(MARGIN_KEYS) | {"stable"} and m["stable"]
        ms = m["sensitivity_peak"]
        # Classical bounds from |S| peak Ms: GM >= Ms / (Ms - 1), PM >= 2 arcsin(1 / (2 Ms)) (grid: 1 % slack).
        if m["gain_margin_db"] is not None and ms > 1.0:
            assert 10 ** (m["gain_margin_db"] / 20) >= 0.99 * ms / (ms - 1.0)
        if m["phase_margin_deg"] is not None:
            assert m["phase_margin_deg"] >= 0.99 * math.degrees(2 * math.asin(min(1.0, 1.0 / (2 * ms))))
            # The delay margin is the phase margin over its crossover frequency.
            assert m["delay_margin_s"] == pytest.approx(math.radians(m["phase_margin_deg"])
                                                        / (2 * math.pi * m["crossover_hz"]), rel=1e-9)
    html = (report.out / "index.html").read_text()
    assert "Stability margins at the actuator input" in html and 'data-key="margins.sensitivity_peak"' in html


# ---------------------------------------------------------------------------- run


def test_progress_bar_counts_cases_and_advances_inline(tmp_path, monkeypatch):
    import tqdm

    bars = []

    class Recording(tqdm.tqdm):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.seen = []
            bars.append(self)

        def update(self, n=1):
            self.seen.append(n)
            return super().update(n)

    monkeypatch.setattr(tqdm, "tqdm", Recording)
    study_fakes.install(monkeypatch)
    study_fakes.write_study(tmp_path / "s.toml", duration_s=1.5, controllers=("passive", "damper"),
                            inputs=['name = "EM1"\nkind = "iso7096"\nclass = "EM1"',
                                    'name = "bump"\nkind = "bump"\nduration_s = 1.5'])
    run = run_study(load_study(tmp_path / "s.toml"), workers=1, progress=True)
    (bar,) = bars
    assert bar.total == len(run.cases) == 4 and bar.unit == "case"
    assert bar.seen == [1, 1, 1, 1] and bar.n == 4


def test_no_front_line_when_the_study_asks_for_none(tmp_path, capsys, monkeypatch):
    study_fakes.install(monkeypatch)
    study_fakes.skip_drawing(monkeypatch)  # what the command says, not its figures (drawn in the module's report)
    study_fakes.write_study(tmp_path / "s.toml", duration_s=1.5)
    text = (tmp_path / "s.toml").read_text().replace("front_points = 5", "front_points = 0")
    (tmp_path / "s.toml").write_text(text)
    status = main(["study", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out"), "--workers", "1",
                   "--no-progress"])
    err = capsys.readouterr().err
    assert status == 0 and "front" not in err
