"""The report's figures laid out with fixed margins: nothing leaves the canvas, no axes' labels run into another's.

The margins are computed from the labels' extents (:func:`workbench.report.layout.fit_margins`), not found
by drawing; these tests draw each figure as the report saves it (Agg, at the PNGs' resolution, and at
matplotlib's default one) and measure every drawn text: each tick label, axis label, title, text and legend
lies inside the figure, and an axes' tick labels, axis labels and title overlap neither another axes nor
that axes' labels.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text

import study_fakes
from workbench.naming import literal_text
from workbench.report import document, layout
from workbench.report.figures import (bode_figure, controller_styles, distribution_figure, front_figure, psd_figure,
                                      robustness_figure, time_history_figure, usage_figure, waterfall_figure)
from workbench.report.render import PNG_DPI
from workbench.report.shock_figures import shock_bounds_figure, shock_figure
from workbench.simulation.result import SimulationResult
from workbench.study import load_study, run_study

#: Slack of a containment or overlap check, pixels (Agg rounds a text's extent to whole pixels).
SLACK_PX = 1.0


def _drawn_ticks(axis):
    return axis._update_ticks()  # the ticks the axis draws (those inside its view)


def _axes_texts(ax, renderer) -> dict:
    """The drawn texts of an axes by kind: tick labels, axis labels and title, other texts."""
    ticks = [t.label1 for axis in (ax.xaxis, ax.yaxis) for t in _drawn_ticks(axis)
             if t.label1.get_visible() and t.label1.get_text()]
    labels = [t for t in (ax.xaxis.label, ax.yaxis.label, ax.title, ax._left_title, ax._right_title)
              if t.get_visible() and t.get_text()]
    others = [t for t in ax.texts if t.get_visible() and t.get_text() and not t.get_wrap()
              and (not hasattr(t, "_check_xy") or t._check_xy(renderer))]
    return {"ticks": ticks, "labels": labels, "texts": others}


def _boxes(texts, renderer):
    return [(t.get_text(), t.get_window_extent(renderer)) for t in texts]


def _overlap_px(a, b) -> float:
    """How far two boxes overlap: the smaller of the overlap's width and height, pixels (<= 0: apart)."""
    return min(min(a.x1, b.x1) - max(a.x0, b.x0), min(a.y1, b.y1) - max(a.y0, b.y0))


def check_layout(fig, dpi: float) -> int:
    """Draw ``fig`` at ``dpi`` and assert its layout; return the number of texts checked."""
    fig.set_dpi(dpi)
    with literal_text():  # as the report draws
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
    renderer = canvas.get_renderer()
    page = fig.bbox
    checked = 0

    def inside(name, box):
        assert (box.x0 >= page.x0 - SLACK_PX and box.x1 <= page.x1 + SLACK_PX and box.y0 >= page.y0 - SLACK_PX
                and box.y1 <= page.y1 + SLACK_PX), f"{name!r} at {box.extents} leaves the figure {page.extents}"

    per_axes = {ax: _axes_texts(ax, renderer) for ax in fig.axes}
    boxes = {ax: {kind: _boxes(texts, renderer) for kind, texts in kinds.items()} for ax, kinds in per_axes.items()}
    for ax, kinds in boxes.items():
        for name, box in itertools.chain(*kinds.values()):
            inside(name, box)
            checked += 1
        legend = ax.get_legend()
        if legend is not None:
            inside("legend", legend.get_window_extent(renderer))
            checked += 1
    for legend in fig.legends:
        inside("figure legend", legend.get_window_extent(renderer))
        checked += 1
    suptitle = fig._suptitle if fig._suptitle is not None and fig._suptitle.get_text() else None
    if suptitle is not None:
        inside(suptitle.get_text(), suptitle.get_window_extent(renderer))
        checked += 1
    # One axes' tick labels, axis labels and title against every other axes and its labels.
    for a, b in itertools.permutations(fig.axes, 2):
        own = boxes[a]["ticks"] + boxes[a]["labels"]
        theirs = [("axes", b.get_window_extent(renderer))] + boxes[b]["ticks"] + boxes[b]["labels"]
        for (name, box), (other, obox) in itertools.product(own, theirs):
            assert _overlap_px(box, obox) <= SLACK_PX, f"{name!r} overlaps {other!r} of a neighbouring axes"
    if suptitle is not None:  # the suptitle over everything
        sbox = suptitle.get_window_extent(renderer)
        for ax in fig.axes:
            for name, box in [("axes", ax.get_window_extent(renderer))] + boxes[ax]["ticks"] + boxes[ax]["labels"]:
                assert _overlap_px(sbox, box) <= SLACK_PX, f"the suptitle overlaps {name!r}"
    return checked


# ---------------------------------------------------------------------------- each figure, made-up data

def _result(t, seat, stroke=None, force=None, name="x"):
    zeros = np.zeros_like(t)
    return SimulationResult(t, {"head_acc": 1.2 * seat, "seat_acc": seat, "stroke": zeros if stroke is None else stroke,
                                "force": zeros if force is None else force},
                            {"head_acc": "m/s^2", "seat_acc": "m/s^2", "stroke": "m", "force": "N"},
                            controller_name=name, sample_time_s=float(t[1] - t[0]))


def _records(names, duration_s=20.0, dt_s=0.004):
    t = np.arange(0.0, duration_s, dt_s)
    out = {}
    for k, n in enumerate(names):
        seat = (1.0 + 0.3 * k) * np.sin(2 * np.pi * (1.5 + 0.2 * k) * t) * np.exp(-0.5 * ((t - 7.0) / 3.0) ** 2)
        out[n] = _result(t, seat, stroke=0.01 * (1 + k) * np.cos(2 * np.pi * 1.1 * t), force=300.0 * np.sin(t + k))
    return out


NAMES = ["passive", "skyhook", "lqg (designed on heavy)", "mpc [realistic]"]
MANY = ["passive"] + [f"controller number {i}" for i in range(11)]  # more than a legend holds


def _case(ctrl, inp, truth="ideal", occupant="fitted", k=0):
    return {"status": "ok", "controller": ctrl, "input": inp, "truth": truth, "occupant": occupant,
            "stroke_rms_m": 0.01 + 0.002 * k, "stroke_max_m": 0.03 + 0.01 * k, "stroke_limit_m": 0.05,
            "force_rms_n": 100.0 + 10 * k, "force_max_n": 400.0 + 50 * k, "force_limit_n": 1000.0,
            "endstop_contact_samples": 12 * k if k % 3 == 0 else 0, "seat_value": 0.5 + 0.05 * k,
            "head": {"aw_mps2": 0.3 + 0.01 * k}}


def _figures():
    styles = controller_styles(NAMES)
    f = np.geomspace(0.5, 20.0, 80)
    responses = {n: {c: (1 + 0.2 * k) / (1.0 + 1j * f / (2 + k)) ** (1 + (c == "stroke"))
                     for c in ("head_acc", "seat_acc", "stroke")} for k, n in enumerate(NAMES)}
    yield "bode", bode_figure(f, responses, "EM1, occupant fitted, truth ideal: sampled closed loop", styles,
                              {"mpc [realistic]": "small-signal law"})
    points = {n: (0.004 * (k + 1), 0.8 - 0.1 * k) for k, n in enumerate(NAMES)}
    front = [{"stroke_rms_m": s, "head_aw_mps2": 1.0 / (1 + 300 * s)} for s in np.geomspace(0.002, 0.05, 6)]
    yield "front", front_figure(front, points, "EM1, occupant fitted", styles=styles)
    many_styles = controller_styles(MANY)
    yield "front, names beside the points", front_figure(
        front, {n: (0.002 * (k + 1), 0.9 - 0.05 * k) for k, n in enumerate(MANY)}, "EM1", styles=many_styles,
        truths={n: ("ideal", False) for n in MANY})
    yield "time", time_history_figure(_records(NAMES), 0.05, 1000.0, "EM1, occupant fitted", styles=styles)
    yield "time, lines named at their ends", time_history_figure(_records(MANY), 0.05, 1000.0, "EM1",
                                                                 styles=many_styles)
    yield "psd", psd_figure({"truth ideal": _records(NAMES), "truth realistic": _records(NAMES[:2])},
                            "EM1, occupant fitted: seat acceleration PSD (Welch)", styles)
    cases = [_case(c, i, t, k=k) for k, (c, i, t) in
             enumerate(itertools.product(NAMES, ("EM1", "a bump of a rather long name"), ("ideal", "realistic")))]
    yield "usage", usage_figure(cases, "stroke and force against their limits", styles)
    drawn = [_case(c, "EM1", occupant=f"drawn {j}", k=j) for c in NAMES for j in range(6)]
    yield "distribution", distribution_figure(drawn, "6 drawn occupants")
    steps = [("ideal", _case("lqg", "EM1", k=1)), ("suspension-friction only", _case("lqg", "EM1", k=2)),
             ("actuator-lag only", {"status": "unstable"}), ("realistic", _case("lqg", "EM1", k=4))]
    yield "waterfall", waterfall_figure(steps, "lqg on EM1: ideal -> realistic", color="#1f77b4")
    rows = [f"{c} / EM1" for c in NAMES]
    cols = [f"friction {f_n} N, actuator {a}" for f_n in (0, 40) for a in ("ideal", "20Hz-5ms")]
    cells = {(r, c): (_case("x", "EM1", k=i + j) if (i + j) % 5 else {"status": "unstable"})
             for i, r in enumerate(rows) for j, c in enumerate(cols)}
    yield "robustness", robustness_figure(cells, rows, cols, "stable / stop contacts / SEAT per truth")
    t = np.arange(0.0, 6.0, 0.002)
    bump = lambda k: (3.0 - 0.5 * k) * np.exp(-((t - 1.2) / 0.05) ** 2)  # noqa: E731
    columns = {truth: {n: (_result(t, bump(k), stroke=0.02 * bump(k) / 3.0),
                           {"endstop_contact_samples": k, "seat": {"dz_mps2": 1.0 + k, "injury_probability": 1e-3 * k}})
                       for k, n in enumerate(NAMES)} for truth in ("ideal", "realistic")}
    yield "shock", shock_figure(columns, {"time_s": 1.0, "peak_mps2": -11.2}, 0.05,
                                "bump, occupant fitted: worst event", styles)
    bounds = {inp: {truth: {"from_onset_vdv_mps175": 0.02, "clairvoyant_vdv_mps175": 0.004, "passive_vdv_mps175": 2.0,
                            "controllers": {n: {"vdv_mps175": 1.5 - 0.3 * k} for k, n in enumerate(NAMES)}}
                    for truth in ("ideal", "realistic")} for inp in ("bump", "pothole")}
    yield "shock bounds", shock_bounds_figure(bounds, styles)


FIGURES = dict(_figures())


#: Figures also checked at matplotlib's default resolution (a screen's, the other tests'): those whose margins
#: are set by category names and texts, where hinting at another resolution moves a label the most.
AT_100_DPI = ("usage", "waterfall", "robustness", "time, lines named at their ends", "front, names beside the points")


@pytest.mark.parametrize("name, dpi", [(n, PNG_DPI) for n in FIGURES] + [(n, 100) for n in AT_100_DPI])
def test_every_figure_keeps_its_labels_inside_and_apart(name, dpi):
    assert check_layout(FIGURES[name], dpi) > 0


def test_direct_labels_of_many_lines_fit_right_of_the_axes():
    fig = FIGURES["time, lines named at their ends"]
    check_layout(fig, PNG_DPI)
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    names = [t for t in ax.texts if t.get_text() in MANY]
    assert len(names) == len(MANY)
    assert max(t.get_window_extent(renderer).x1 for t in names) > ax.get_window_extent(renderer).x1  # beyond it
    assert max(t.get_window_extent(renderer).x1 for t in names) <= fig.bbox.x1


# ---------------------------------------------------------------------------- the report's own figures

@pytest.fixture(scope="module")
def report_figures(tmp_path_factory):
    """Every figure :func:`workbench.report.document.report_figures` draws for a small study (built, not saved)."""
    folder = tmp_path_factory.mktemp("layout")
    with pytest.MonkeyPatch.context() as mp:
        study_fakes.install(mp, front=study_fakes.fake_front)
        study_fakes.write_study(folder / "s.toml", duration_s=3.0,
                                inputs=['name = "EM1"\nkind = "iso7096"\nclass = "EM1"',
                                        'name = "bump"\nkind = "bump"\nduration_s = 3.0'],
                                extra='ablation = true\n\n[[truths]]\nname = "ideal"\n\n[[truths]]\nname = "rough"\n'
                                      'effects = ["suspension-friction:force_n=20", "actuator-lag:bandwidth_hz=20"]\n')
        run = run_study(load_study(folder / "s.toml"), progress=False)
        return document.report_figures(run, document.report_metrics(run))


def test_every_report_figure_keeps_its_labels_inside_and_apart(report_figures):
    """One figure of each kind the small study's report draws (the others of a kind differ in data only)."""
    first = {}
    for stem in report_figures:
        first.setdefault(stem.split("_")[0], stem)
    assert {"bode", "time", "psd", "front", "usage", "waterfall", "shock"} <= set(first)
    for stem in first.values():
        fig = report_figures[stem][0]
        try:
            assert check_layout(fig, PNG_DPI) > 0
        except AssertionError as exc:
            raise AssertionError(f"{stem}: {exc}") from None


# ---------------------------------------------------------------------------- the measuring

def test_measured_extent_is_the_drawn_one():
    """text_extent_pt against the text drawn on a figure: within a pixel at either resolution, never smaller."""
    for dpi in layout.MEASURE_DPI:
        fig = Figure(dpi=dpi)
        canvas = FigureCanvasAgg(fig)
        for text, size, rotation in (("passive · bump · realistic", 7, 0), ("suspension-friction only", 8, 30),
                                     ("|H| (m/s² per m/s²)", 10, 90), ("1e-06", 10, 0)):
            t = fig.text(0.5, 0.5, text, fontsize=size, rotation=rotation)
            box = t.get_window_extent(canvas.get_renderer())
            w_pt, h_pt = layout.text_extent_pt(text, t)
            assert 72.0 * box.width / dpi <= w_pt + 1e-9 and 72.0 * box.height / dpi <= h_pt + 1e-9
            assert w_pt * dpi / 72.0 - box.width <= 0.1 * box.width + 1.0  # the other resolution's hinting
            assert h_pt * dpi / 72.0 - box.height <= 0.1 * box.height + 1.0


def test_minor_log_ticks_are_collections_with_the_ticks_positions():
    """log_ticks: 2 and 5 of a decade stay labelled ticks; 3, 4, 6-9 are marks and grid lines; none past 4 decades."""
    fig = Figure()
    ax, wide = fig.subplots(1, 2)
    ax.loglog([0.5, 20.0], [1.0, 10.0])
    ax.grid(True, which="both", alpha=0.3)
    layout.log_ticks(ax, "x")
    (marks, lines) = [c for c in ax.collections]
    want = [m * 10.0 ** d for d in (-1, 0, 1) for m in (3, 4, 6, 7, 8, 9) if 0.5 <= m * 10.0 ** d <= 20.0]
    np.testing.assert_allclose(marks.get_offsets()[:, 0], want, rtol=1e-12)
    np.testing.assert_allclose([seg[0][0] for seg in lines.get_segments()], want, rtol=1e-12)
    assert lines.get_alpha() == 0.3
    labelled = [float(t) for t in ax.xaxis.get_minorticklocs() if 0.5 <= t <= 20.0]
    assert labelled == pytest.approx([0.5, 2.0, 5.0, 20.0])
    wide.loglog([1e-7, 1.0], [1.0, 10.0])
    layout.log_ticks(wide, "x")
    assert len(wide.xaxis.get_minorticklocs()) == 0 and not wide.collections
    ticks = {round(t.get_loc(), 9): t.label1.get_text() for t in ax.xaxis._update_ticks()}
    assert ticks[2.0] == "2" and ticks[5.0] == "5" and ticks[1.0] == "1" and ticks[10.0] == "10"


def test_fit_margins_leaves_labels_that_leave_no_room_to_constrained_layout():
    fig = Figure(figsize=(1.0, 1.0))
    ax = fig.subplots()
    ax.set_yticks([0.0, 1.0], ["a tick label much wider than one inch", "x"])
    assert fig.get_layout_engine() is None
    layout.fit_margins(fig, [[ax]])
    assert type(fig.get_layout_engine()).__name__ == "ConstrainedLayoutEngine"
    roomy = Figure(figsize=(6.0, 4.0))
    ax = roomy.subplots()
    ax.set_yticks([0.0, 1.0], ["a tick label much wider than one inch", "x"])
    layout.fit_margins(roomy, [[ax]])
    assert roomy.get_layout_engine() is None
    assert ax.get_position().x0 * 6.0 * 72.0 >= layout.text_extent_pt("a tick label much wider than one inch",
                                                                        ax.get_yticklabels()[0])[0]


def test_text_extent_of_nothing_is_zero():
    assert layout.text_extent_pt("", Text()) == (0.0, 0.0)
