"""Study reports: ISO 2631-1 metrics per case, figures, metrics.json and a self-contained index.html.

Builds on :mod:`workbench.study` (the run) and :mod:`workbench.iso` (the metrics).
"""
from workbench.report.metrics import BAND_HZ
from workbench.report.metrics import EVALUATION_KEYS
from workbench.report.metrics import case_metrics
from workbench.report.metrics import head_transmissibility_max
from workbench.report.figures import bode_figure
from workbench.report.figures import distribution_figure
from workbench.report.figures import front_figure
from workbench.report.figures import time_history_figure
from workbench.report.figures import usage_figure
from workbench.report.html import format_number
from workbench.report.html import render_html
from workbench.report.document import check_output_folder
from workbench.report.document import report_figures
from workbench.report.document import report_metrics
from workbench.report.document import write_report

__all__ = [
    "BAND_HZ",
    "EVALUATION_KEYS",
    "case_metrics",
    "head_transmissibility_max",
    "bode_figure",
    "distribution_figure",
    "front_figure",
    "time_history_figure",
    "usage_figure",
    "format_number",
    "render_html",
    "check_output_folder",
    "report_figures",
    "report_metrics",
    "write_report",
]
