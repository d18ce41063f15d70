"""Passive-seat design (workbench.seat.passive_design) against independent computations."""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy.integrate import trapezoid

from workbench.seat.coupling import coupled_vertical_plant
from workbench.errors import InputError
from workbench.human.vertical import vertical_matrices
from workbench.iso.weighting import weighting_response
from workbench.human.parameter_files import resolve_parameter_file
from workbench.seat.passive_design import (design_passive_seat,
                                      design_passive_seat_for_class, em_floor_psd, passive_metrics)
from workbench.seat.suspension import CushionParameters, VerticalSeatParameters

HUMAN = resolve_parameter_file("paper").vertical
F = np.geomspace(0.1, 100.0, 2000)


def direct_metrics(ks, cs, f, psd, seat=VerticalSeatParameters()):
    """aw and stroke r.m.s. by a full (K + jwC - w^2 M) X = F solve in absolute coordinates.

    Batched over design points and frequencies with numpy; no python-control and
    no apparent-mass condensation, so it checks the library's shortcut.
    """
    ks, cs = np.broadcast_arrays(np.asarray(ks, float), np.asarray(cs, float))
    shape = ks.shape
    ks, cs = ks.reshape(-1, 1), cs.reshape(-1, 1)
    w = 2 * np.pi * f
    Mh, Ch, Kh = vertical_matrices(HUMAN)
    M, C, K = np.zeros((6, 6)), np.zeros((6, 6)), np.zeros((6, 6))
    M[0, 0] = seat.ms
    M[1:, 1:], C[1:, 1:], K[1:, 1:] = Mh, Ch, Kh
    for X, v in ((C, HUMAN.c1), (K, HUMAN.k1)):
        X[0, 0] += v
        X[0, 1] -= v
        X[1, 0] -= v
    A = K + 1j * w[:, None, None] * C - (w**2)[:, None, None] * M          # (nf, 6, 6)
    sf = ks + 1j * w * cs                                                   # (np, nf)
    A = np.broadcast_to(A, (ks.shape[0],) + A.shape).copy()
    A[..., 0, 0] += sf
    rhs = np.zeros(A.shape[:-1], dtype=complex)
    zf = -1.0 / w**2                                                        # unit floor acceleration
    rhs[..., 0] = sf * zf
    X = np.linalg.solve(A, rhs[..., None])[..., 0]
    t = X[..., 0] / zf
    stroke = X[..., 0] - zf
    wk2 = np.abs(weighting_response("Wk", f)) ** 2
    aw = np.sqrt(trapezoid(np.abs(t) ** 2 * wk2 * psd, f, axis=-1))
    st = np.sqrt(trapezoid(np.abs(stroke) ** 2 * psd, f, axis=-1))
    return aw.reshape(shape), st.reshape(shape)


def test_metrics_match_direct_solve_and_python_control():
    psd = em_floor_psd("EM3", F)
    ks = np.array([3000.0, 6662.0, 20000.0])
    cs = np.array([100.0, 424.1, 2000.0])
    aw, st = passive_metrics(ks, cs, F, psd, human=HUMAN)
    aw_d, st_d = direct_metrics(ks, cs, F, psd)
    # Same integrand from two exact methods; only float64 rounding differs.
    np.testing.assert_allclose(aw, aw_d, rtol=1e-9)
    np.testing.assert_allclose(st, st_d, rtol=1e-9)
    # And from the interconnected python-control plant, for one point.
    plant = coupled_vertical_plant(HUMAN, VerticalSeatParameters(ks=6662.0, cs=424.1))
    H = np.asarray(control.frequency_response(plant, 2 * np.pi * F, squeeze=False).complex)
    t = H[plant.output_labels.index("seat_acc"), 0]
    s = H[plant.output_labels.index("stroke"), 0]
    wk2 = np.abs(weighting_response("Wk", F)) ** 2
    assert aw[1] == pytest.approx(np.sqrt(trapezoid(np.abs(t) ** 2 * wk2 * psd, F)), rel=1e-9)
    assert st[1] == pytest.approx(np.sqrt(trapezoid(np.abs(s) ** 2 * psd, F)), rel=1e-9)


def test_cushion_pan_metrics_match_python_control():
    cushion = CushionParameters()
    psd = em_floor_psd("EM6", F)
    aw, st = passive_metrics(6662.0, 424.1, F, psd, human=HUMAN, cushion=cushion, output="pan_acc")
    plant = coupled_vertical_plant(HUMAN, VerticalSeatParameters(), cushion=cushion)
    H = np.asarray(control.frequency_response(plant, 2 * np.pi * F, squeeze=False).complex)
    t = H[plant.output_labels.index("pan_acc"), 0]
    s = H[plant.output_labels.index("stroke"), 0]
    wk2 = np.abs(weighting_response("Wk", F)) ** 2
    assert float(aw) == pytest.approx(np.sqrt(trapezoid(np.abs(t) ** 2 * wk2 * psd, F)), rel=1e-9)
    assert float(st) == pytest.approx(np.sqrt(trapezoid(np.abs(s) ** 2 * psd, F)), rel=1e-9)


@pytest.mark.parametrize("em,active", [("EM1", True), ("EM6", False)])
def test_optimum_feasible_and_unbeaten_by_a_coarse_grid(em, active):
    r = design_passive_seat_for_class(em, human=HUMAN, frequency_hz=F)
    assert r.constraint_active is active
    # Constraint met: SLSQP's feasibility tolerance is far below 1e-6 relative.
    assert r.stroke_rms_m <= r.stroke_budget_m * (1 + 1e-6)
    assert r.stroke_budget_m == pytest.approx(VerticalSeatParameters().stroke_limit_m / 3)
    assert r.seat_ratio == pytest.approx(r.aw_mps2 / r.aw_floor_mps2, rel=1e-12)
    # Independent coarse grid over the same box, natural frequency x damping ratio
    # (log-spaced, offset from the design grid).
    mass = VerticalSeatParameters().ms + HUMAN.total_mass_kg
    ks = np.geomspace(*r.ks_bounds, 9)
    zeta = np.geomspace(0.05, 1.5, 11)
    cs = 2 * zeta[None, :] * np.sqrt(ks[:, None] * mass)
    psd = em_floor_psd(em, F)
    aw, st = direct_metrics(ks[:, None], cs, F, psd)
    feasible = st <= r.stroke_budget_m
    assert feasible.any()
    # No feasible grid point is better (1e-9: the two evaluations agree to that).
    assert np.min(aw[feasible]) >= r.aw_mps2 * (1 - 1e-9)
    # The optimum's own metrics, recomputed independently.
    aw_o, st_o = direct_metrics(r.ks, r.cs, F, psd)
    assert float(aw_o) == pytest.approx(r.aw_mps2, rel=1e-9)
    assert r.seat.ks == r.ks and r.seat.cs == r.cs


def test_floor_weighted_rms():
    psd = em_floor_psd("EM6", F)
    r = design_passive_seat(F, psd, human=HUMAN)
    wk2 = np.abs(weighting_response("Wk", F)) ** 2
    assert r.aw_floor_mps2 == pytest.approx(np.sqrt(trapezoid(wk2 * psd, F)), rel=1e-12)


def test_bad_inputs():
    psd = em_floor_psd("EM1", F)
    with pytest.raises(InputError, match="stroke budget"):
        design_passive_seat(F, psd, human=HUMAN, stroke_budget_m=1e-6)
    with pytest.raises(InputError, match="does not match"):
        design_passive_seat(F, psd[:-1], human=HUMAN)
    with pytest.raises(InputError, match="unknown class"):
        em_floor_psd("EM10", F)
    with pytest.raises(InputError, match="ks_bounds"):
        design_passive_seat(F, psd, human=HUMAN, ks_bounds=(5000.0, 1000.0))
    with pytest.raises(InputError, match="increasing"):
        passive_metrics(1.0, 1.0, F[::-1], psd[::-1], human=HUMAN)


def test_search_box_is_the_documented_damping_ratio_range():
    """Every searched seat has 0.05 <= zeta <= 1.5 and 1.2 <= f_n <= 4 Hz with the occupant."""
    r = design_passive_seat_for_class("EM6", human=HUMAN, frequency_hz=F)
    mass = VerticalSeatParameters().ms + HUMAN.total_mass_kg
    ks, cs = r.grid["ks"][:, None], r.grid["cs"]
    zeta = cs / (2 * np.sqrt(ks * mass))
    f_n = np.sqrt(ks / mass) / (2 * np.pi)
    assert zeta.min() == pytest.approx(0.05, rel=1e-12) and zeta.max() == pytest.approx(1.5, rel=1e-12)
    assert f_n.min() == pytest.approx(1.2, rel=1e-12) and f_n.max() == pytest.approx(4.0, rel=1e-12)
    np.testing.assert_allclose(r.grid["damping_ratio"], zeta, rtol=1e-12)
    assert r.damping_ratio_bounds == (0.05, 1.5)
    assert 0.05 * (1 - 1e-9) <= r.damping_ratio <= 1.5 * (1 + 1e-9)


def test_a_damping_ratio_bound_is_reported_and_cs_box_still_works():
    psd = em_floor_psd("EM6", F)
    r = design_passive_seat(F, psd, human=HUMAN, damping_ratio_bounds=(0.5, 1.0))
    assert r.damping_ratio == pytest.approx(0.5, rel=1e-6) and "zeta_min" in r.at_bounds
    box = design_passive_seat(F, psd, human=HUMAN, cs_bounds=(300.0, 900.0))
    assert box.damping_ratio_bounds is None and 300.0 * (1 - 1e-9) <= box.cs <= 900.0 * (1 + 1e-9)
    assert box.cs_bounds == pytest.approx((300.0, 900.0), rel=1e-12)
    with pytest.raises(InputError, match="not both"):
        design_passive_seat(F, psd, human=HUMAN, cs_bounds=(300.0, 900.0), damping_ratio_bounds=(0.1, 1.0))
    with pytest.raises(InputError, match="damping_ratio_bounds"):
        design_passive_seat(F, psd, human=HUMAN, damping_ratio_bounds=(1.0, 0.1))
