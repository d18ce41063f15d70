"""Frequency responses and Bode plots (workbench.seat.response)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from workbench.seat.coupling import coupled_vertical_plant  # noqa: E402
from workbench.errors import InputError  # noqa: E402
from workbench.human.vertical import vertical_response  # noqa: E402
from workbench.human.parameter_files import resolve_parameter_file  # noqa: E402
from workbench.seat.suspension import VerticalSeatParameters  # noqa: E402
from workbench.seat.response import (TRANSFER_FUNCTIONS, plot_bode, reference_responses,  # noqa: E402
                                     seat_frequency_response)

PAPER = resolve_parameter_file("paper")
F_HZ = np.geomspace(0.1, 50.0, 400)


def test_passive_transmissibility_against_condensed_formula():
    """floor -> seat = (ks + jw cs) / (ks + jw cs - w^2 (ms + APM)), APM from the closed form."""
    seat = VerticalSeatParameters()
    resp = seat_frequency_response(coupled_vertical_plant(PAPER.vertical, seat), F_HZ)
    w = 2 * np.pi * F_HZ
    apm = vertical_response(PAPER.vertical, F_HZ).apm
    sf = seat.ks + 1j * w * seat.cs
    t = sf / (sf - w**2 * (seat.ms + apm))
    # State space vs closed form: independent float64 computations, ~1e-12 expected.
    np.testing.assert_allclose(resp["floor_to_seat"], t, rtol=1e-9)
    np.testing.assert_allclose(resp["floor_to_head"], t * vertical_response(PAPER.vertical, F_HZ).stht, rtol=1e-9)
    np.testing.assert_allclose(resp["floor_to_stroke"], (t - 1) / -(w**2), rtol=1e-9)


def test_reference_cases():
    cases = reference_responses(F_HZ, PAPER.vertical)
    assert set(cases) == {"rigid", "passive"}
    # Rigid seat: the frame follows the floor exactly.
    np.testing.assert_allclose(cases["rigid"]["floor_to_seat"], 1.0, atol=1e-15)
    # Passive seat: resonance near the 1.5 Hz design, isolation well above it.
    mag = cases["passive"].magnitude("floor_to_seat")
    f_peak = F_HZ[np.argmax(mag)]
    assert 1.0 < f_peak < 2.0
    assert mag[F_HZ > 10.0].max() < 0.25
    assert cases["passive"].to_frd("floor_to_seat").ninputs == 1
    fa = reference_responses(F_HZ, PAPER.fore_aft, axis="fore_aft")
    np.testing.assert_allclose(fa["rigid"]["floor_to_seat"], 1.0, atol=1e-15)


def test_bode_plot_returns_figure_and_axes():
    cases = reference_responses(F_HZ, PAPER.vertical)
    fig, axes = plot_bode(cases, ["floor_to_seat", "floor_to_head", "force_to_head"])
    assert axes.shape == (2, 3)
    assert len(axes[0, 0].get_lines()) == 2   # rigid and passive
    assert len(axes[0, 2].get_lines()) == 1   # the rigid case has no force path
    ydata = axes[0, 0].get_lines()[1].get_ydata()
    np.testing.assert_allclose(ydata, cases["passive"].magnitude("floor_to_seat"))
    plt.close(fig)


def test_bad_requests():
    plant = coupled_vertical_plant(PAPER.vertical)
    with pytest.raises(InputError, match="unknown transfer function"):
        seat_frequency_response(plant, F_HZ, ["floor_to_knee"])
    with pytest.raises(InputError, match="no signal pair"):
        seat_frequency_response(plant, F_HZ, {"x": ("floor_disp", "head_acc")})
    with pytest.raises(InputError, match="frequency_hz"):
        seat_frequency_response(plant, [0.0, 1.0])
    assert set(seat_frequency_response(plant, F_HZ).responses) == set(TRANSFER_FUNCTIONS)
