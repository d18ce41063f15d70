"""Reporting a fit: the GOF table and the six-panel figure (compute, then plot)."""

from __future__ import annotations

from typing import Mapping

import numpy as np

from workbench.human.biodynamics import FUNCTIONS, BiodynamicResponse
from workbench.fitting.goodness_of_fit import CURVES, GoodnessOfFit
from workbench.fitting.targets import BiodynamicTargets

__all__ = ["format_gof_table", "plot_fit"]

_LABELS = {"stht": "STHT", "dpmi": "DPMI", "apm": "APM"}
_UNITS = {"stht": "-", "dpmi": "N s/m", "apm": "kg"}


def format_gof_table(rows: Mapping[str, GoodnessOfFit | Mapping[str, float]]) -> str:
    """A plain-text table: one row per curve, one column per model, GOF in percent.

    Parameters
    ----------
    rows : mapping
        Column label -> GoodnessOfFit, or a partial mapping curve -> GOF (e.g. the
        figures a paper reports); missing curves print as ``-``.
    """
    labels = list(rows)
    width = max(12, *(len(label) + 2 for label in labels))
    lines = ["curve".ljust(12) + "".join(label.rjust(width) for label in labels)]
    columns = [r.as_dict() if isinstance(r, GoodnessOfFit) else dict(r) for r in rows.values()]
    for curve in (*CURVES, "mean"):
        cells = []
        for col in columns:
            if curve == "mean":
                value = np.mean([col[c] for c in CURVES]) if all(c in col for c in CURVES) else None
            else:
                value = col.get(curve)
            cells.append(("-" if value is None else f"{100 * value:.2f}").rjust(width))
        lines.append(curve.ljust(12) + "".join(cells))
    return "\n".join(lines)


def plot_fit(targets: BiodynamicTargets, models: Mapping[str, BiodynamicResponse], *, title: str = ""):
    """Six panels: magnitude and phase of STHT, DPMI and APM; targets as markers.

    Parameters
    ----------
    targets : BiodynamicTargets
    models : mapping
        Label -> response evaluated on any frequency grid (a fine grid draws smooth curves).
    title : str

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : ndarray of Axes, shape (2, 3)
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True, constrained_layout=True)
    for j, fn in enumerate(FUNCTIONS):
        ax_m, ax_p = axes[0, j], axes[1, j]
        ax_m.plot(targets.frequency_hz, targets.magnitude[fn], "ko", ms=4, label="target")
        ax_p.plot(targets.frequency_hz, targets.phase_deg[fn], "ko", ms=4, label="target")
        for label, resp in models.items():
            ax_m.plot(resp.frequency_hz, resp.magnitude(fn), label=label)
            ax_p.plot(resp.frequency_hz, resp.phase_deg(fn, targets.phase_deg[fn][0]), label=label)
        ax_m.set_title(f"{_LABELS[fn]} magnitude ({_UNITS[fn]})")
        ax_p.set_title(f"{_LABELS[fn]} phase (deg)")
        ax_p.set_xlabel("frequency (Hz)")
        for ax in (ax_m, ax_p):
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig, axes
