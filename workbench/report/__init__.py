"""Study reports: ISO 2631-1 metrics per case, figures, metrics.json and a self-contained index.html.

Builds on :mod:`workbench.study` (the run) and :mod:`workbench.iso` (the metrics).  The names below are
imported on first use (PEP 562), so that a submodule (``workbench.report.render``, which a figure-drawing
worker process imports) does not pull in SciPy and python-control through the metrics.
"""
from __future__ import annotations

import importlib

_WHERE = {
    "BAND_HZ": "metrics",
    "EVALUATION_KEYS": "metrics",
    "case_metrics": "metrics",
    "head_transmissibility_max": "metrics",
    "bode_figure": "figures",
    "distribution_figure": "figures",
    "front_figure": "figures",
    "time_history_figure": "figures",
    "usage_figure": "figures",
    "format_number": "html",
    "render_html": "html",
    "ReportPrep": "document",
    "check_output_folder": "document",
    "report_figures": "document",
    "report_metrics": "document",
    "write_report": "document",
}

__all__ = list(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(f"workbench.report.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'workbench.report' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
