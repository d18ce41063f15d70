"""The report's figures: each function takes computed data and returns a matplotlib figure.

Compute-then-plot: nothing here simulates or evaluates; the numbers come from
:mod:`workbench.study.runner` and :mod:`workbench.report.metrics`.

Every figure of one report draws a controller in the same colour and line
style: :func:`controller_styles` builds the mapping once from the study's
controller names, and every figure function takes it as ``styles`` (a label
is matched to its controller by :func:`style_of`).  Log axes carry plain tick
labels (``10``, ``0.5``), never mathtext: the report draws with
``text.parse_math`` off so that user labels stay literal
(:func:`workbench.naming.literal_text`), and matplotlib's default log
formatter writes ``$\\mathdefault{10^{1}}$``.  No legend holds more than
:data:`MAX_LEGEND_ENTRIES` entries; beyond that, lines are labelled directly.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from workbench.naming import plain_log_ticks
from workbench.report.layout import fit_margins, fixed_title, log_ticks
from workbench.report.metrics import BAND_HZ

__all__ = [
    "MAX_LEGEND_ENTRIES",
    "bode_figure",
    "controller_styles",
    "distribution_figure",
    "front_figure",
    "plain_log_ticks",
    "psd_figure",
    "style_of",
    "time_history_figure",
    "robustness_figure",
    "largest_seat_event",
    "usage_figure",
    "waterfall_figure",
]

#: The most entries a figure's legend holds (per axis).
MAX_LEGEND_ENTRIES = 8

# Colour-blind-safe-ish qualitative colours (matplotlib's tab10 without grey),
# combined with line styles when a study has more controllers than colours.
_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf")
_LINESTYLES = ("-", "--", "-.", ":")
_PASSIVE = {"color": "k", "ls": "-", "lw": 2.0}


def controller_styles(names) -> dict:
    """One colour and line style per controller, the same in every figure of a report.

    Parameters
    ----------
    names : iterable of str
        The study's controller names, in study order.  A name containing
        ``passive`` (the passive seat) is drawn black; the others take the
        colours in order, then the colours again with the next line style.

    Returns
    -------
    dict of str to dict
        ``name -> {"color", "ls", "lw"}`` (matplotlib keyword arguments).
    """
    out, i = {}, 0
    for name in dict.fromkeys(names):
        if "passive" in name.lower() and not any(v == _PASSIVE for v in out.values()):
            out[name] = dict(_PASSIVE)
            continue
        out[name] = {"color": _COLOURS[i % len(_COLOURS)], "ls": _LINESTYLES[(i // len(_COLOURS)) % len(_LINESTYLES)],
                     "lw": 1.4}
        i += 1
    return out


def style_of(label: str, styles: dict | None) -> dict:
    """The style of a figure label: its controller's (the longest controller name the label starts with).

    Figure labels are a controller's name, possibly followed by what sets the
    case apart (``"lqg (designed on heavy)"``).  A label of no known controller
    gets a neutral grey.
    """
    if not styles:
        return {}
    best = max((n for n in styles if label == n or label.startswith(n + " ")), key=len, default=None)
    return dict(styles[best]) if best is not None else {"color": "0.5", "ls": "-", "lw": 1.0}


def _legend(ax, fontsize: float = 8, **kwargs) -> None:
    """A legend of at most MAX_LEGEND_ENTRIES entries; lines beyond that are labelled at their right end instead."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    if len(handles) <= MAX_LEGEND_ENTRIES:
        ax.legend(handles, labels, fontsize=fontsize, **kwargs)
        return
    for h, label in zip(handles, labels):
        if isinstance(h, Line2D) and len(h.get_xdata()):
            x, y = np.asarray(h.get_xdata(), float), np.asarray(h.get_ydata(), float)
            ok = np.isfinite(x) & np.isfinite(y)
            if ok.any():
                ax.annotate(label, (x[ok][-1], y[ok][-1]), xytext=(3, 0), textcoords="offset points",
                            fontsize=6, color=h.get_color(), va="center", annotation_clip=True)


def _band(ax, label: bool = False) -> None:
    ax.axvspan(*BAND_HZ, color="0.88", zorder=0, label="4–6 Hz" if label else None)


_BODE_ROWS = (("head_acc", "floor → head", "|H| (m/s² per m/s²)"),
              ("seat_acc", "floor → seat", "|H| (m/s² per m/s²)"),
              ("stroke", "floor → stroke", "|H| (m per m/s²)"))


#: The Bode figure's margins (figure fractions of its 12 x 6.5 in), room for the tick labels, axis labels and title.
_BODE_GRID = {"left": 0.062, "right": 0.99, "bottom": 0.085, "top": 0.9, "wspace": 0.26, "hspace": 0.07}


def bode_figure(frequency_hz, responses: dict, title: str = "", styles: dict | None = None,
                sources: dict | None = None) -> Figure:
    """Magnitude and phase of floor→head, floor→seat and floor→stroke, one line per controller.

    Parameters
    ----------
    frequency_hz : ndarray
    responses : dict
        Label -> {channel: complex response}: every case that has a response
        (linear law, an MPC's small-signal law, a semi-active seat's
        describing function).
    title : str
    styles : dict, optional
        From :func:`controller_styles`.
    sources : dict, optional
        Label -> where its response comes from (shown in the legend when not the linear law).

    Returns
    -------
    matplotlib.figure.Figure
    """
    # Fixed margins, not a layout engine: every Bode figure has the same labels, and constrained layout
    # (two passes over six log axes' tick labels) was half of its drawing time.
    fig = Figure(figsize=(12, 6.5))
    axes = fig.subplots(2, 3, sharex=True, gridspec_kw=_BODE_GRID)
    f = np.asarray(frequency_hz)
    sources = sources or {}
    for col, (chan, name, unit) in enumerate(_BODE_ROWS):
        mag, ph = axes[0, col], axes[1, col]
        _band(mag, label=col == 0)
        _band(ph)
        for label, resp in responses.items():
            if chan not in resp:
                continue
            h = np.asarray(resp[chan])
            style = style_of(label, styles) or ({"color": "k", "lw": 2.0} if label.startswith("passive") else {})
            src = sources.get(label, "")
            text = label if src in ("", "linear law") else f"{label} ({src})"
            mag.loglog(f, np.abs(h), label=text, **style)
            ph.semilogx(f, np.degrees(np.unwrap(np.angle(h))), **style)
        fixed_title(mag, name)
        mag.set_ylabel(unit)
        ph.set_ylabel("phase (deg)")
        ph.set_xlabel("frequency (Hz)")
        mag.grid(True, which="both", alpha=0.3)
        ph.grid(True, which="both", alpha=0.3)
        if len(f):
            mag.set_xlim(f[0], f[-1])
        log_ticks(mag, "y")
    log_ticks(axes[0, 0], "x")  # one x axis, shared by the six
    _legend(axes[0, 0], fontsize=7)
    if title:
        fig.suptitle(title)
    return fig


#: Markers of the front's points by truth: the ideal truth, each other study truth, the ablation's parts.
_TRUTH_MARKERS = ("o", "s", "D", "^", "v", "P")
_PART_MARKER = "x"


def front_figure(front: list | None, points: dict, title: str = "", note: str = "", styles: dict | None = None,
                 truths: dict | None = None) -> Figure:
    """Head aw against r.m.s. stroke: the limit-of-linear-control front and each case's point.

    Points are grouped, not listed: the colour says the controller (one
    legend entry each, or the name written beside its point when there are
    many controllers), the marker the truth (a study truth each; every part
    of an ablation alone shares one small marker).

    Parameters
    ----------
    front : list of dict or None
        Points ``{"stroke_rms_m", "head_aw_mps2", ...}`` in order of growing stroke.
    points : dict
        Label -> (stroke_rms_m, head_aw_mps2) of its case.
    title : str
    note : str
        Shown when there is no front.
    styles : dict, optional
        From :func:`controller_styles`.
    truths : dict, optional
        Label -> (truth name, is an ablation part); without it every point is one truth.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(7.5, 5.2))
    ax = fig.subplots()
    truths = truths or {}
    if front:
        s = [1e3 * p["stroke_rms_m"] for p in front]
        a = [p["head_aw_mps2"] for p in front]
        ax.plot(s, a, "-", color="0.6", lw=2)
    elif note:
        ax.text(0.02, 0.02, f"no front: {note}", transform=ax.transAxes, fontsize=8, wrap=True)
    study_truths = list(dict.fromkeys(t for t, part in truths.values() if not part))
    marker_of = {t: _TRUTH_MARKERS[i % len(_TRUTH_MARKERS)] for i, t in enumerate(study_truths)}
    controllers: dict[str, dict] = {}
    for k, (label, (stroke, aw)) in enumerate(points.items()):
        style = style_of(label, styles) or {"color": f"C{k % 10}"}
        ctrl = max((n for n in (styles or {}) if label == n or label.startswith(n + " ")), key=len, default=label)
        truth, part = truths.get(label, ("", False))
        marker = _PART_MARKER if part else marker_of.get(truth, "o")
        ax.plot(1e3 * stroke, aw, marker, ms=5 if part else 7, color=style.get("color"), ls="none",
                alpha=0.7 if part else 1.0)
        if not part and ctrl not in controllers:
            controllers[ctrl] = {"style": style, "at": (1e3 * stroke, aw)}
    if front or points:
        ax.set_xscale("log")  # fronts span decades of stroke, and a poor design may sit far off
    handles = [Line2D([], [], color="0.6", lw=2, label="full-information LQR front")] if front else []
    markers = [Line2D([], [], marker=marker_of[t], ls="none", color="0.3", label=f"truth: {t}") for t in study_truths
               if len(study_truths) > 1]
    if any(part for _, part in truths.values()):
        markers.append(Line2D([], [], marker=_PART_MARKER, ls="none", color="0.3", label="one part of a truth alone"))
    room = MAX_LEGEND_ENTRIES - len(handles) - len(markers)
    if len(controllers) <= room:
        handles += [Line2D([], [], marker="o", ls="none", color=c["style"].get("color"), label=n)
                    for n, c in controllers.items()]
    else:  # too many for a legend: each controller's name beside its point
        for n, c in controllers.items():
            ax.annotate(n, c["at"], xytext=(4, 3), textcoords="offset points", fontsize=7,
                        color=c["style"].get("color"))
    handles += markers
    ax.set_xlabel("stroke r.m.s. (mm)")
    ax.set_ylabel("head aw (m/s²)")
    ax.grid(True, which="both", alpha=0.3)
    if front or points:
        log_ticks(ax, "x")
    if handles:
        ax.legend(handles=handles, fontsize=8)
    if title:
        fixed_title(ax, title)
    return fit_margins(fig, [[ax]])


def largest_seat_event(results: dict, runaway_factor: float = 10.0) -> tuple[float, str]:
    """Time and label of the largest |seat acc| among the lines that do not run away.

    A line runs away when its peak is over ``runaway_factor`` times the
    reference (the passive seat's peak when drawn, else the median peak); a
    diverging design is then marked as clipped, not centred on.

    Parameters
    ----------
    results : dict
        Label -> SimulationResult (with a ``seat_acc`` channel).
    runaway_factor : float

    Returns
    -------
    (float, str)
        The event's time (s) and the label of its case (``(0.0, "")`` without results).
    """
    peaks, where = {}, {}
    for label, res in results.items():
        y = np.abs(np.asarray(res.channels["seat_acc"], float))
        if not y.size:
            continue
        y = np.where(np.isfinite(y), y, np.inf)
        i = int(np.argmax(y))
        peaks[label], where[label] = float(y[i]), float(np.asarray(res.time_s)[i])
    if not peaks:
        return 0.0, ""
    passive = [p for label, p in peaks.items() if label.startswith("passive")]
    reference = max(passive) if passive else float(np.median(list(peaks.values())))
    tame = {k: p for k, p in peaks.items() if p <= runaway_factor * reference} or peaks
    label = max(tame, key=tame.get)
    return where[label], label


def time_history_figure(results: dict, stroke_limit_m: float, force_limit_n: float, title: str = "",
                        window_s: float = 10.0, styles: dict | None = None) -> Figure:
    """Head and seat acceleration, stroke and force against time, one line per controller.

    The figure shows ``window_s`` seconds centred on the worst event (the
    largest |seat acc| of a line that does not run away, :func:`largest_seat_event`),
    kept inside the record; the title names the window and the event.

    Parameters
    ----------
    results : dict
        Label -> SimulationResult.
    stroke_limit_m, force_limit_n : float
        Drawn as dashed limits.
    title : str
    window_s : float
        Length of the window shown (the whole record when it is shorter).
    styles : dict, optional
        From :func:`controller_styles`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(11, 8))
    axes = fig.subplots(4, 1, sharex=True)
    rows = (("head_acc", "head acc (m/s²)", 1.0), ("seat_acc", "seat acc (m/s²)", 1.0),
            ("stroke", "stroke (mm)", 1e3), ("force", "force (N)", 1.0))
    limits = {"stroke": 1e3 * stroke_limit_m, "force": force_limit_n}
    t_event, who = largest_seat_event(results)
    starts = [float(np.asarray(r.time_s)[0]) for r in results.values() if len(r.time_s)]
    ends = [float(np.asarray(r.time_s)[-1]) for r in results.values() if len(r.time_s)]
    t_lo, t_hi = (min(starts), max(ends)) if starts else (0.0, window_s)
    whole = t_hi - t_lo <= window_s
    if whole:
        w0, w1 = t_lo, t_hi
    else:
        w0 = min(max(t_event - 0.5 * window_s, t_lo), t_hi - window_s)
        w1 = w0 + window_s
    for ax, (chan, name, scale) in zip(axes, rows):
        peaks = {}
        for label, res in results.items():
            if chan not in res.channels:
                continue
            t = np.asarray(res.time_s)
            keep = (t >= w0) & (t <= w1)
            y = scale * np.asarray(res.channels[chan])[keep]
            peaks[label] = float(np.max(np.abs(y))) if y.size else 0.0
            ax.plot(t[keep], y, label=label, **{"lw": 0.9, **style_of(label, styles)})
        # Scale to the typical line, not to one that runs away: a diverging
        # design is marked as clipped instead of flattening all the others.
        passive = [p for label, p in peaks.items() if label.startswith("passive")]
        reference = max(passive) if passive else (float(np.median(list(peaks.values()))) if peaks else 0.0)
        tame = [p for p in peaks.values() if p <= 10.0 * reference]
        top = 1.1 * max([limits.get(chan, 0.0)] + tame)
        if top > 0:
            ax.set_ylim(-top, top)
        clipped = [label for label, peak in peaks.items() if peak > top]
        if clipped:
            ax.text(0.01, 0.97, "clipped: " + ", ".join(clipped), transform=ax.transAxes, va="top", fontsize=8,
                    color="r")
        if chan in limits:
            ax.axhline(limits[chan], color="r", ls="--", lw=0.8)
            ax.axhline(-limits[chan], color="r", ls="--", lw=0.8)
        if who:
            ax.axvline(t_event, color="0.4", lw=0.7, ls=":")
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[0].set_xlim(w0, w1)
    _legend(axes[0], ncol=4, loc="upper right")
    axes[-1].set_xlabel("time (s)" + ("" if whole else f", window {w0:.1f}–{w1:.1f} s"))
    shown = "the whole record" if whole else f"{w1 - w0:.0f} s of {t_hi - t_lo:.0f} s"
    event = f"largest |seat acc|: {who} at {t_event:.2f} s (dotted)" if who else ""
    centred = ", centred on the " if not whole else "; "
    fig.suptitle(f"{title + ': ' if title else ''}{shown} ({w0:.1f}–{w1:.1f} s){centred if who else ''}{event}")
    return fit_margins(fig, axes[:, None])


def psd_figure(panels: dict, title: str = "", styles: dict | None = None, nperseg_s: float = 8.0) -> Figure:
    """Seat-acceleration power spectral density (Welch), one line per controller, one panel per truth.

    Parameters
    ----------
    panels : dict
        Panel title (a truth) -> {label -> SimulationResult}.
    title : str
    styles : dict, optional
        From :func:`controller_styles`.
    nperseg_s : float
        Welch segment length, s (Hann window, half overlap; a shorter record uses its whole length).

    Returns
    -------
    matplotlib.figure.Figure
        Log-log PSD in (m/s²)²/Hz against frequency, the 4–6 Hz band shaded.
    """
    from scipy import signal as sg

    n = max(1, len(panels))
    fig = Figure(figsize=(min(5.5 * n + 1.0, 16), 4.4))
    axes = fig.subplots(1, n, sharey=True, squeeze=False)[0]
    top_p = 0.0
    for k, (ax, (panel, results)) in enumerate(zip(axes, panels.items())):
        _band(ax, label=k == 0)
        top_f = 0.0
        for label, res in results.items():
            y = np.asarray(res.channels["seat_acc"], float)
            t = np.asarray(res.time_s, float)
            if y.size < 16 or not np.all(np.isfinite(y)):
                continue
            fs = 1.0 / float(np.median(np.diff(t)))
            nper = int(min(y.size, round(nperseg_s * fs)))
            f, pxx = sg.welch(y, fs=fs, window="hann", nperseg=nper, noverlap=nper // 2)
            keep = (f >= 0.25) & (f <= min(40.0, 0.5 * fs)) & (pxx > 0)
            ax.loglog(f[keep], pxx[keep], label=label, **{"lw": 1.1, **style_of(label, styles)})
            if keep.any():
                top_f, top_p = max(top_f, float(f[keep][-1])), max(top_p, float(np.max(pxx[keep])))
        fixed_title(ax, str(panel))
        ax.set_xlabel("frequency (Hz)")
        ax.grid(True, which="both", alpha=0.3)
        if top_f > 0:
            ax.set_xlim(0.25, top_f)
            log_ticks(ax, "x")
    if top_p > 0:  # shared: seven decades below the highest peak, what a reader can compare
        axes[0].set_ylim(top_p * 1e-7, top_p * 3.0)
        log_ticks(axes[0], "y")
    axes[0].set_ylabel("seat acc PSD ((m/s²)²/Hz)")
    _legend(axes[0], fontsize=7, loc="lower left")
    if title:
        fig.suptitle(title)
    return fit_margins(fig, axes[None, :])


def usage_figure(cases: list, title: str = "", styles: dict | None = None) -> Figure:
    """Stroke and force use as fractions of their limits (r.m.s. and largest), one row per case.

    Horizontal bars, one row per case, so every case's label has a line of
    its own however many cases there are; the bar's colour is its controller's.

    Parameters
    ----------
    cases : list of dict
        metrics.json case entries with ``status == "ok"``.
    title : str
    styles : dict, optional
        From :func:`controller_styles`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = len(cases)
    fig = Figure(figsize=(11, max(3.0, 0.32 * n + 1.6)))
    axes = fig.subplots(1, 2, sharey=True)
    several = len({c["occupant"] for c in cases}) > 1
    labels = [f"{c['controller']} · {c['input']}" + (f" · {c['truth']}" if c.get("truth", "ideal") != "ideal" else "")
              + (f" · {c['occupant']}" if several else "") for c in cases]
    y = np.arange(n)
    colours = [style_of(c["controller"], styles).get("color", "C0") for c in cases]
    for ax, (what, limit) in zip(axes, (("stroke", "stroke_limit_m"), ("force", "force_limit_n"))):
        unit = "m" if what == "stroke" else "n"
        rms = np.array([c[f"{what}_rms_{unit}"] / c[limit] for c in cases])
        peak = np.array([c[f"{what}_max_{unit}"] / c[limit] for c in cases])
        ax.barh(y + 0.2, peak, 0.38, color=colours, alpha=0.35, edgecolor=colours)
        ax.barh(y - 0.2, rms, 0.38, color=colours)
        ax.axvline(1.0, color="r", ls="--", lw=1)
        fixed_title(ax, f"{what} use (fraction of its limit)")
        top = float(np.max(peak, initial=0.0))
        if what == "stroke":
            for i, c in enumerate(cases):
                if c.get("endstop_contact_samples"):
                    ax.text(max(peak[i], 1.0) * 1.02, i + 0.2, f"{c['endstop_contact_samples']} contacts",
                            va="center", fontsize=6, color="r")
            ax.set_xlim(0, max(1.35, 1.35 * top))
        else:
            ax.set_xlim(0, max(1.1, 1.1 * top))
        ax.grid(True, axis="x", alpha=0.3)
    axes[0].set_yticks(y, labels, fontsize=7)
    axes[0].set_ylim(n - 0.5, -0.5)
    axes[1].legend(handles=[Patch(color="0.3", label="r.m.s. / limit"),
                            Patch(color="0.3", alpha=0.35, label="largest / limit"),
                            Line2D([], [], color="r", ls="--", label="limit")], fontsize=7, loc="lower right")
    if title:
        fig.suptitle(title)
    return fit_margins(fig, axes[None, :])


def distribution_figure(cases: list, title: str = "") -> Figure:
    """Distributions over an occupant population: SEAT, head aw and stroke r.m.s. per controller.

    Parameters
    ----------
    cases : list of dict
        metrics.json case entries (Monte Carlo occupants) with ``status == "ok"``.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(12, 4.5))
    axes = fig.subplots(1, 3)
    groups: dict[str, list] = {}
    for c in cases:
        groups.setdefault(f"{c['controller']} / {c['input']}", []).append(c)
    names = list(groups)
    for ax, (key, label) in zip(axes, (("seat_value", "SEAT (aw ratio)"),
                                       (("head", "aw_mps2"), "head aw (m/s²)"),
                                       ("stroke_rms_m", "stroke r.m.s. (m)"))):
        data = [[v for v in (c[key[0]][key[1]] if isinstance(key, tuple) else c[key] for c in groups[n])
                 if v is not None] for n in names]
        ax.boxplot(data, showmeans=True)
        ax.set_xticks(np.arange(1, len(names) + 1), names, fontsize=7, rotation=30, ha="right")
        ax.set_ylabel(label)
        ax.grid(True, axis="y", alpha=0.3)
    if title:
        fig.suptitle(title)
    return fit_margins(fig, axes[None, :])


def waterfall_figure(steps: list, title: str = "", color=None) -> Figure:
    """Where the promise goes: SEAT on the ideal truth, with each effect alone, then all together.

    Parameters
    ----------
    steps : list of (label, entry)
        metrics.json case entries in order (ideal first, the full truth last);
        an entry that is not ``status == "ok"`` is drawn as a red hatched bar
        marked with its status, never as a number.
    title : str
    color : matplotlib colour, optional
        The controller's colour (:func:`controller_styles`): the parts light, the full truth solid.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(max(6.0, 1.1 * len(steps) + 2), 4.2))
    ax = fig.subplots()
    ok = [e["seat_value"] for _, e in steps if e.get("status") == "ok"]
    top = max(ok + [1.0]) * 1.15
    for i, (label, e) in enumerate(steps):
        if e.get("status") == "ok":
            last = i == len(steps) - 1
            if color is None:
                ax.bar(i, e["seat_value"], 0.6, color="0.6" if i == 0 else ("C3" if last else "C0"))
            else:
                ax.bar(i, e["seat_value"], 0.6, color="0.6" if i == 0 else color, alpha=1.0 if i == 0 or last else 0.5)
            ax.text(i, e["seat_value"], f"{e['seat_value']:.3f}", ha="center", va="bottom", fontsize=8)
        else:
            ax.bar(i, top * 0.95, 0.6, color="none", edgecolor="r", hatch="//")
            ax.text(i, top * 0.5, e.get("status", "?"), ha="center", va="center", rotation=90, color="r")
    ax.set_xticks(np.arange(len(steps)), [label for label, _ in steps], fontsize=8, rotation=30, ha="right")
    ax.set_ylim(0, top)
    ax.set_ylabel("SEAT (Wk aw seat / floor)")
    ax.grid(True, axis="y", alpha=0.3)
    if title:
        fixed_title(ax, title)
    return fit_margins(fig, [[ax]])


def robustness_figure(cells: dict, rows: list, cols: list, title: str = "") -> Figure:
    """A map of cases: stable or not, stop contacts and SEAT per cell.

    Parameters
    ----------
    cells : dict
        ``(row, col) -> metrics.json case entry``.
    rows, cols : list of str
        Row and column labels in order.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        Green: stable without stop contact (SEAT written); orange: stable with
        stop contacts; red: unstable or failed.
    """
    fig = Figure(figsize=(1.3 * len(cols) + 2.5, 0.55 * len(rows) + 1.8))
    ax = fig.subplots()
    for i, r in enumerate(rows):
        for j, c in enumerate(cols):
            e = cells.get((r, c))
            if e is None:
                continue
            if e.get("status") != "ok":
                color, text = "#e88", e.get("status", "?")
            elif e["endstop_contact_samples"]:
                color, text = "#fc8", f"{e['seat_value']:.2f}\n{e['endstop_contact_samples']} contacts"
            else:
                color, text = "#8d8", f"{e['seat_value']:.2f}"
            ax.add_patch(Rectangle((j, i), 1, 1, facecolor=color, edgecolor="w"))
            ax.text(j + 0.5, i + 0.5, text, ha="center", va="center", fontsize=7)
    ax.set_xlim(0, len(cols))
    ax.set_ylim(len(rows), 0)
    ax.set_xticks(np.arange(len(cols)) + 0.5, cols, fontsize=7, rotation=30, ha="right")
    ax.set_yticks(np.arange(len(rows)) + 0.5, rows, fontsize=7)
    if title:
        fixed_title(ax, title)
    return fit_margins(fig, [[ax]])

