"""The report's shock figure: the worst event of a shock input, per controller and truth.

Compute-then-plot, as :mod:`workbench.report.figures`: the traces are the
cases' recorded channels, Dz and the injury probability come from metrics.json
(``seat.dz_mps2``, ``seat.injury_probability``, ISO 2631-5), and the only
computation here is the spinal response of each case's seat record, by
:func:`workbench.iso.spine.spinal_response` (``Az`` or ``(Az, rate_hz)``)
when that module is installed (the panel says so when it is not).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from workbench.report.figures import style_of
from workbench.report.layout import fit_margins, fixed_title, legend_height_pt, log_ticks

__all__ = [
    "WINDOW_S",
    "shock_bounds_figure",
    "shock_figure",
    "spinal_response_or_reason",
    "worst_event",
]

#: The drawn window around the worst event's onset: from 0.25 s before to 2 s after, s.
WINDOW_S = (-0.25, 2.0)


def worst_event(shocks: list) -> dict | None:
    """The shock of largest ``|peak_mps2|`` of a metrics.json ``inputs`` entry's list (``None`` if empty)."""
    if not shocks:
        return None
    return max(shocks, key=lambda e: abs(e["peak_mps2"]))


def spinal_response_or_reason(seat_acc_mps2, fs_hz: float):
    """ISO 2631-5 spinal response ``Az(t)`` of a seat acceleration, or why it cannot be drawn.

    Parameters
    ----------
    seat_acc_mps2 : array_like
        The whole record's seat acceleration (the standard removes its mean).
    fs_hz : float

    Returns
    -------
    (ndarray or None, float, str)
        The response, its sample rate (Hz; the module may return it at a higher
        rate than the seat's, as ``(Az, rate_hz)``) and ``""``; or ``None``, 0
        and the reason.
    """
    try:
        from workbench.iso import spine
    except ImportError as exc:
        return None, 0.0, f"workbench.iso.spine is not importable ({type(exc).__name__})"
    fn = getattr(spine, "spinal_response", None)
    if fn is None:
        return None, 0.0, "workbench.iso.spine has no spinal_response"
    try:
        out = fn(np.asarray(seat_acc_mps2, dtype=float), fs_hz)
    except Exception as exc:  # noqa: BLE001 - a figure panel must not stop the report
        return None, 0.0, f"workbench.iso.spine.spinal_response failed: {exc}"
    if isinstance(out, tuple):
        return np.asarray(out[0], dtype=float), float(out[1]), ""
    return np.asarray(out, dtype=float), float(fs_hz), ""


def _bars(ax, labels, values, what: str, unit: str, colours=None) -> None:
    x = np.arange(len(labels))
    have = [v is not None for v in values]
    if not any(have):
        ax.text(0.5, 0.5, f"{what}: not in metrics.json (ISO 2631-5 not computed)", ha="center", va="center",
                transform=ax.transAxes, fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
        return
    ax.bar(x, [v if v is not None else 0.0 for v in values], 0.6,
           color=colours or [f"C{i}" for i in range(len(labels))])
    for i, v in enumerate(values):
        ax.text(i, v or 0.0, "–" if v is None else f"{v:.3g}", ha="center", va="bottom", fontsize=7)
    ax.set_xticks(x, labels, fontsize=7, rotation=30, ha="right")
    ax.set_ylabel(f"{what} {unit}".strip(), fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)


def shock_figure(columns: dict, event: dict, stroke_limit_m, title: str = "",
                 styles: dict | None = None, axis: str = "vertical") -> Figure:
    """Seat acceleration, spinal response and stroke around the worst event; Dz and injury probability bars.

    Parameters
    ----------
    columns : dict
        ``truth -> {controller label -> (SimulationResult, metrics.json case entry)}``; one column
        of panels per truth.
    event : dict
        ``{"time_s", "peak_mps2"}`` of the drawn event (:func:`worst_event`).
    stroke_limit_m : float or dict
        The stops, drawn at ``±stroke_limit_m``; a dict: each column's (truth name -> its end-stops' travel, m).
    title : str
    styles : dict, optional
        The report's controller styles (:func:`workbench.report.figures.controller_styles`): each
        controller in the colour and line style it has in every other figure.
    axis : str, optional
        The study's axis: off the vertical no spinal response is drawn (ISO 2631-5 is vertical only; the
        panel says so), as metrics.json has no ISO 2631-5 values there.

    Returns
    -------
    matplotlib.figure.Figure
        Rows: seat acceleration, spinal response ``Az`` (or why it is not drawn),
        stroke against the stops, ``seat.dz_mps2`` and ``seat.injury_probability``.
    """
    n_col = max(1, len(columns))
    fig = Figure(figsize=(5.5 * n_col + 1, 12))
    axes = np.asarray(fig.subplots(5, n_col, squeeze=False))
    t0 = float(event["time_s"])
    lo, hi = t0 + WINDOW_S[0], t0 + WINDOW_S[1]
    for j, (truth, cases) in enumerate(columns.items()):
        acc_ax, spine_ax, stroke_ax, dz_ax, p_ax = axes[:, j]
        reasons = set()
        for i, (label, (res, _)) in enumerate(cases.items()):
            look = {"color": f"C{i}", **{k: v for k, v in style_of(label, styles).items() if k in ("color", "ls")}}
            t = np.asarray(res.time_s)
            keep = (t >= lo) & (t <= hi)
            seat = np.asarray(res.channels["seat_acc"])
            acc_ax.plot(t[keep], seat[keep], lw=0.9, label=label, **look)
            stroke_ax.plot(t[keep], 1e3 * np.asarray(res.channels["stroke"])[keep], lw=0.9, **look)
            fs = 1.0 / float(t[1] - t[0]) if len(t) > 1 else 1.0
            az, fs_az, why = spinal_response_or_reason(seat, fs) if axis == "vertical" else \
                (None, 0.0, f"ISO 2631-5 is for the vertical axis only (this study's is {axis})")
            if az is None:
                reasons.add(why)
            else:
                t_az = t[0] + np.arange(len(az)) / fs_az
                in_az = (t_az >= lo) & (t_az <= hi)
                spine_ax.plot(t_az[in_az], az[in_az], lw=0.9, **look)
        fixed_title(acc_ax, f"truth {truth}: event at {t0:g} s, floor peak {event['peak_mps2']:.3g} m/s²", fontsize=9)
        acc_ax.set_ylabel("seat acc (m/s²)", fontsize=8)
        acc_ax.legend(fontsize=7)
        spine_ax.set_ylabel("spinal response Az (m/s²)", fontsize=8)
        if reasons:
            spine_ax.text(0.5, 0.5, "spinal response not drawn: " + "; ".join(sorted(reasons)), ha="center",
                          va="center", transform=spine_ax.transAxes, fontsize=7, wrap=True)
        stops = stroke_limit_m.get(truth, max(stroke_limit_m.values())) if isinstance(stroke_limit_m, dict) \
            else stroke_limit_m
        for sign in (1.0, -1.0):
            stroke_ax.axhline(sign * 1e3 * stops, color="r", ls="--", lw=1,
                              label="stops" if sign > 0 else None)
        contacts = ", ".join(f"{label}: {m.get('endstop_contact_samples', 0)}" for label, (_, m) in cases.items())
        stroke_ax.set_ylabel("stroke (mm)", fontsize=8)
        stroke_ax.set_xlabel("time (s)", fontsize=8)
        fixed_title(stroke_ax, f"stop contact samples (whole record): {contacts}", fontsize=7)
        stroke_ax.legend(fontsize=7, loc="lower right")
        for ax in (acc_ax, spine_ax, stroke_ax):
            ax.set_xlim(lo, hi)
            ax.grid(True, alpha=0.3)
        labels = list(cases)
        colours = [style_of(label, styles).get("color", f"C{i}") for i, label in enumerate(labels)]
        _bars(dz_ax, labels, [m.get("seat", {}).get("dz_mps2") for _, m in cases.values()], "Dz", "(m/s²)",
              colours)
        _bars(p_ax, labels, [m.get("seat", {}).get("injury_probability") for _, m in cases.values()],
              "injury probability", "", colours)
    if title:
        fig.suptitle(title)
    return fit_margins(fig, axes)


def shock_bounds_figure(bounds: dict, styles: dict | None = None) -> Figure:
    """Each controller's seat VDV on a shock input against the active bounds, one panel per input.

    Parameters
    ----------
    bounds : dict
        metrics.json ``shock_bounds``: ``input -> truth -> {"from_onset_vdv_mps175",
        "clairvoyant_vdv_mps175", "passive_vdv_mps175", "controllers": {label: {"vdv_mps175"}}}``.
    styles : dict, optional
        The report's controller styles (each controller in its colour).

    Returns
    -------
    matplotlib.figure.Figure
        Per input, a group of bars per truth (the controllers' seat VDV, log scale: the bumps'
        bounds lie decades below any controller), with the from-onset bound (b) as a solid line,
        the clairvoyant bound (a) dotted and 0.70 x passive dashed over each group.
    """
    names = list(bounds)
    fig = Figure(figsize=(6.5, 2.8 * max(1, len(names)) + 0.6))
    axes = np.atleast_1d(fig.subplots(max(1, len(names)), 1, squeeze=False)[:, 0])
    for ax, name in zip(axes, names):
        per_truth = bounds[name]
        references = {row.get("passive_controller") for row in per_truth.values()}  # the passive seat first
        labels = sorted({c for row in per_truth.values() for c in row["controllers"]},
                        key=lambda c: (c not in references, c))
        width = 0.8 / max(1, len(labels))
        ticks = []
        for g, (truth, row) in enumerate(per_truth.items()):
            ticks.append((g, truth))
            for i, label in enumerate(labels):
                c = row["controllers"].get(label)
                if c is None:
                    continue
                x = g - 0.4 + width * (i + 0.5)
                colour = style_of(label, styles).get("color", f"C{i}")
                ax.bar(x, c["vdv_mps175"], width * 0.9, color=colour, label=label if g == 0 else None)
            lo, hi = g - 0.45, g + 0.45
            ax.hlines(row["from_onset_vdv_mps175"], lo, hi, colors="k", lw=1.6,
                      label="(b) from onset" if g == 0 else None)
            ax.hlines(row["clairvoyant_vdv_mps175"], lo, hi, colors="k", lw=1.2, linestyles=":",
                      label="(a) clairvoyant" if g == 0 else None)
            if row.get("passive_vdv_mps175"):
                ax.hlines(0.7 * row["passive_vdv_mps175"], lo, hi, colors="0.4", lw=1.0, linestyles="--",
                          label="0.70 x passive" if g == 0 else None)
        ax.set_yscale("log")
        ax.grid(True, axis="y", which="both", alpha=0.3)
        log_ticks(ax, "y")  # plain labels (10, 0.01), as every log axis of the report
        ax.set_xticks([g for g, _ in ticks], [f"truth {t}" for _, t in ticks], fontsize=8)
        ax.set_ylabel("seat VDV (m/s^1.75)", fontsize=8)
        fixed_title(ax, f"input {name}", fontsize=9)
    # One legend for every panel, below them: inside a panel it covers the bumps' bounds, decades down.
    handles, labels = axes[0].get_legend_handles_labels()
    below_pt = 0.0
    if handles:
        legend = fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=7)
        below_pt = legend_height_pt(fig, legend)
    return fit_margins(fig, axes[:, None], bottom_extra_pt=below_pt)
