"""controllers.margins evaluates the loop gain's frequency response in blocks of points: the same solve at each
point as python-control's frequency_response (without slycot), so the two agree to rounding."""

from __future__ import annotations

import control
import numpy as np

from controllers.lqg import design_lqg
from controllers.margins import _grid, _response, loop_gain, loop_margins, margin_summary
from workbench.seat.coupling import coupled_vertical_plant
from workbench.seat.design_context import DesignContext

RATE_HZ = 500.0


def test_batched_response_is_python_controls():
    """The default LQG's loop (61 states) on the margins' 3000-point grid: equal to 1e-12 of the peak."""
    lqg = design_lqg(DesignContext(controller_rate_hz=RATE_HZ))
    lg = loop_gain(coupled_vertical_plant(), lqg.small_signal_law(), lqg.measurement_names, RATE_HZ)
    w = _grid(RATE_HZ, 3000)
    want = np.squeeze(control.frequency_response(lg, w).complex)
    got = _response(lg, w)
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))
    summary = margin_summary(coupled_vertical_plant(), lqg.small_signal_law(), lqg.measurement_names, RATE_HZ)
    margins = loop_margins(coupled_vertical_plant(), lqg.small_signal_law(), lqg.measurement_names, RATE_HZ,
                           n_points=3000)
    assert summary["phase_margin_deg"] == margins["phase_margin_deg"]
    peak = float(np.max(np.abs(1.0 / (1.0 + want))))
    assert abs(summary["sensitivity_peak"] - peak) <= 1e-12 * peak
