"""Coupled seat-human plants against an independent direct solve of the coupled M, C, K.

The reference assembles [seat frame (+ pan) + human] in ABSOLUTE coordinates by
hand and solves (K + jwC - w^2 M) X = F with numpy at every frequency at once;
python-control is not used for it.  The plant under test is the relative-
coordinate interconnection, so agreement also checks the coordinate change.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.seat.actuator import DelayedActuator, FirstOrderActuator
from workbench.seat.coupling import (FORE_AFT_OUTPUTS, VERTICAL_OUTPUTS, coupled_fore_aft_plant,
                                coupled_vertical_plant, rigid_fore_aft_plant, rigid_vertical_plant)
from workbench.errors import InputError
from workbench.human.fore_aft import fore_aft_matrices
from workbench.human.vertical import vertical_matrices
from workbench.human.parameter_files import resolve_parameter_file
from workbench.human.parameters import ForeAftParameters, VerticalParameters
from workbench.seat.suspension import CushionParameters, ForeAftSeatParameters, VerticalSeatParameters

PAPER = resolve_parameter_file("paper")
HUMAN_V = PAPER.vertical
HUMAN_X = PAPER.fore_aft
F_HZ = np.geomspace(0.05, 100.0, 300)
W = 2 * np.pi * F_HZ


def _solve(M, C, K, rhs):
    """Batched (K + jwC - w^2 M) X = rhs over W; rhs shape (nf, n)."""
    A = K[None] + 1j * W[:, None, None] * C[None] - (W**2)[:, None, None] * M[None]
    return np.linalg.solve(A, rhs[..., None])[..., 0]


def direct_vertical(human: VerticalParameters, seat: VerticalSeatParameters, cushion=None):
    """Reference FRFs {(input, output): complex (nf,)} for inputs floor_acc and force."""
    Mh, Ch, Kh = vertical_matrices(human)
    ns = 1 if cushion is None else 2
    n = ns + 5
    M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    M[ns:, ns:], C[ns:, ns:], K[ns:, ns:] = Mh, Ch, Kh
    M[0, 0] = seat.ms
    C[0, 0] += seat.cs
    K[0, 0] += seat.ks
    contact = 0  # the coordinate the human's k1, c1 attach to
    if cushion is not None:
        M[1, 1] = cushion.mp
        for X, v in ((C, cushion.cc), (K, cushion.kc)):
            X[0, 0] += v
            X[1, 1] += v
            X[0, 1] -= v
            X[1, 0] -= v
        contact = 1
    # Human k1, c1 between the contact coordinate and z1 (Kh already has k1 on z1).
    for X, v in ((C, human.c1), (K, human.k1)):
        X[contact, contact] += v
        X[contact, ns] -= v
        X[ns, contact] -= v
    out = {}
    s1 = human.k1 + 1j * W * human.c1
    for inp in ("floor_acc", "force"):
        rhs = np.zeros((W.size, n), dtype=complex)
        if inp == "floor_acc":
            zf = -1.0 / W**2  # unit floor acceleration = floor displacement -1/w^2
            rhs[:, 0] = (seat.ks + 1j * W * seat.cs) * zf
        else:
            zf = np.zeros_like(W)
            rhs[:, 0] = 1.0
        X = _solve(M, C, K, rhs)
        acc = -(W**2)[:, None] * X
        out[inp, "head_acc"] = acc[:, ns + 4]
        out[inp, "seat_acc"] = acc[:, 0]
        out[inp, "pan_acc"] = acc[:, contact]
        out[inp, "stroke"] = X[:, 0] - zf
        out[inp, "stroke_vel"] = 1j * W * (X[:, 0] - zf)
        out[inp, "body_force"] = s1 * (X[:, contact] - X[:, ns])
        for i in range(5):
            out[inp, f"z{i + 1}"] = X[:, ns + i] - zf
    return out


def direct_fore_aft(human: ForeAftParameters, seat: ForeAftSeatParameters):
    Mh, Ch, Kh = fore_aft_matrices(human)
    M, C, K = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
    M[1:, 1:], C[1:, 1:], K[1:, 1:] = Mh, Ch, Kh  # Kh[0, 0] holds kb
    M[0, 0] = seat.ms
    for X, v_seat, v_back in ((C, seat.cs, human.cb), (K, seat.ks, human.kb)):
        X[0, 0] += v_seat + v_back
        X[0, 1] -= v_back
        X[1, 0] -= v_back
    out = {}
    sb = human.kb + 1j * W * human.cb
    for inp in ("floor_acc", "force"):
        rhs = np.zeros((W.size, 3), dtype=complex)
        if inp == "floor_acc":
            zf = -1.0 / W**2
            rhs[:, 0] = (seat.ks + 1j * W * seat.cs) * zf
        else:
            zf = np.zeros_like(W)
            rhs[:, 0] = 1.0
        X = _solve(M, C, K, rhs)
        out[inp, "head_acc"] = -(W**2) * (X[:, 1] + human.ln * X[:, 2])
        out[inp, "seat_acc"] = -(W**2) * X[:, 0]
        out[inp, "stroke"] = X[:, 0] - zf
        out[inp, "body_force"] = sb * (X[:, 0] - X[:, 1])
        out[inp, "x1"] = X[:, 1] - zf
        out[inp, "theta"] = X[:, 2]
    return out


def _frf(plant):
    resp = control.frequency_response(plant, W, squeeze=False)
    H = np.asarray(resp.complex)  # (n_out, n_in, nf)
    return {(i, o): H[plant.output_labels.index(o), plant.input_labels.index(i)]
            for i in plant.input_labels for o in plant.output_labels}


def _max_rel_err(got, ref):
    """Largest |got - ref| / |ref|; an all-zero reference must be matched exactly."""
    got, ref = np.asarray(got), np.asarray(ref)
    mask = np.abs(ref) > 0
    if not mask.any():
        return float(np.max(np.abs(got)))
    return float(np.max(np.abs(got[mask] - ref[mask]) / np.abs(ref[mask])))


@pytest.mark.parametrize("cushion", [None, CushionParameters()], ids=["no_cushion", "cushion"])
def test_vertical_plant_matches_direct_solve(cushion):
    seat = VerticalSeatParameters()
    ref = direct_vertical(HUMAN_V, seat, cushion)
    got = _frf(coupled_vertical_plant(HUMAN_V, seat, cushion=cushion))
    worst = {k: _max_rel_err(got[k], ref[k]) for k in ref}
    # Issue: 1e-9 relative.  Both sides are float64 solves of systems with
    # condition numbers ~1e6 over 0.05-100 Hz, so ~1e-10 is expected.
    assert max(worst.values()) < 1e-9, sorted(worst.items(), key=lambda kv: -kv[1])[:3]


def test_fore_aft_plant_matches_direct_solve():
    seat = ForeAftSeatParameters()
    ref = direct_fore_aft(HUMAN_X, seat)
    got = _frf(coupled_fore_aft_plant(HUMAN_X, seat))
    worst = {k: _max_rel_err(got[k], ref[k]) for k in ref}
    assert max(worst.values()) < 1e-9, sorted(worst.items(), key=lambda kv: -kv[1])[:3]


def test_plant_signal_names():
    plant = coupled_vertical_plant(HUMAN_V)
    assert plant.input_labels == ["floor_acc", "force"]
    assert tuple(plant.output_labels) == VERTICAL_OUTPUTS
    fa = coupled_fore_aft_plant(HUMAN_X)
    assert tuple(fa.output_labels) == FORE_AFT_OUTPUTS
    # The stroke is a state in the relative form (the simulator relies on this).
    assert "seat_frame_disp" in plant.state_labels


@pytest.mark.parametrize("builder,human", [
    (lambda h, **k: coupled_vertical_plant(h, **k), HUMAN_V),
    (lambda h, **k: coupled_vertical_plant(h, cushion=CushionParameters(), **k), HUMAN_V),
    (lambda h, **k: coupled_fore_aft_plant(h, **k), HUMAN_X),
    (lambda h, **k: rigid_vertical_plant(h, **k), HUMAN_V),
    (lambda h, **k: rigid_fore_aft_plant(h, **k), HUMAN_X),
], ids=["vertical", "vertical_cushion", "fore_aft", "rigid_vertical", "rigid_fore_aft"])
def test_displacement_variant_consistent(builder, human):
    """H_disp + jw H_vel = -w^2 H_acc for every output the two variants share."""
    acc = _frf(builder(human, input="acceleration"))
    disp_plant = builder(human, input="displacement")
    assert disp_plant.input_labels == ["floor_disp", "floor_vel", "force"]
    disp = _frf(disp_plant)
    for out in disp_plant.output_labels:
        ref = -(W**2) * acc["floor_acc", out]
        got = disp["floor_disp", out] + 1j * W * disp["floor_vel", out]
        # Two state-space evaluations of equally conditioned systems; absolute
        # floor on |ref| because rigid-seat strokes are exactly zero.
        scale = np.maximum(np.abs(ref), 1e-12 * np.max(np.abs(ref)) + 1e-300)
        assert np.max(np.abs(got - ref) / scale) < 1e-8, out
        np.testing.assert_allclose(disp["force", out], acc["force", out], rtol=1e-8, atol=1e-14)


def test_rigid_plant_reference():
    plant = rigid_vertical_plant(HUMAN_V)
    H = _frf(plant)
    # Rigid seat: seat acceleration is the floor's, no stroke, force does nothing.
    np.testing.assert_allclose(H["floor_acc", "seat_acc"], 1.0, atol=1e-15)
    assert np.max(np.abs(H["floor_acc", "stroke"])) == 0.0
    assert np.max(np.abs(H["force", "head_acc"])) == 0.0
    # And head_acc / floor_acc is the human's STHT (closed form, human_vertical).
    from workbench.human.vertical import vertical_response
    stht = vertical_response(HUMAN_V, F_HZ).stht
    assert _max_rel_err(H["floor_acc", "head_acc"], stht) < 1e-9


def test_actuator_enters_in_series():
    act = FirstOrderActuator(bandwidth_hz=8.0)
    ideal = _frf(coupled_vertical_plant(HUMAN_V))
    assert "actuator_force" not in coupled_vertical_plant(HUMAN_V).output_labels  # reserved by the simulator
    lag = _frf(coupled_vertical_plant(HUMAN_V, actuator=act))
    g = act.frequency_response(F_HZ, delay="none")
    assert _max_rel_err(lag["force", "stroke"], ideal["force", "stroke"] * g) < 1e-9
    delayed = coupled_vertical_plant(HUMAN_V, actuator=DelayedActuator(8.0, 0.01, 3))
    no_pade = coupled_vertical_plant(HUMAN_V, actuator=DelayedActuator(8.0, 0.01, 3), pade=False)
    assert delayed.nstates == no_pade.nstates + 3  # the Padé states are left to the simulator


# Log-uniform positive parameters over two decades around the paper's values.
_scale = st.floats(min_value=0.1, max_value=10.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None)
@given(scales=st.lists(_scale, min_size=17, max_size=17), ms=st.floats(5.0, 60.0),
       fn=st.floats(0.5, 5.0), zeta=st.floats(0.02, 2.0))
def test_property_vertical_stable_and_unit_dc_transmissibility(scales, ms, fn, zeta):
    human = VerticalParameters.from_vector(HUMAN_V.as_vector() * np.asarray(scales))
    seat = VerticalSeatParameters.from_natural_frequency(fn, zeta, ms=ms, occupant_mass_kg=human.total_mass_kg)
    plant = coupled_vertical_plant(human, seat)
    eig = np.linalg.eigvals(plant.A)
    assert np.max(eig.real) < 0.0
    # T(jw) - 1 = O((w / w_min)^2); at w = 1e-4 of the slowest mode it is ~1e-8.
    w_low = 1e-4 * np.min(np.abs(eig))
    t = control.frequency_response(plant[plant.output_labels.index("seat_acc"), 0], [w_low, 2 * w_low, 3 * w_low])
    assert np.max(np.abs(t.complex - 1.0)) < 1e-6
    assert abs(control.dcgain(plant)[plant.output_labels.index("seat_acc"), 0] - 1.0) < 1e-9


@settings(max_examples=40, deadline=None)
@given(scales=st.lists(_scale, min_size=10, max_size=10), ms=st.floats(5.0, 60.0),
       fn=st.floats(0.5, 5.0), zeta=st.floats(0.02, 2.0))
def test_property_fore_aft_stable_and_unit_dc_transmissibility(scales, ms, fn, zeta):
    human = ForeAftParameters.from_vector(HUMAN_X.as_vector()[:5] * np.asarray(scales[:5]),
                                          HUMAN_X.as_vector()[5:] * np.asarray(scales[5:]))
    # Precondition of stability: the neck must hold the head up (kt > m5 g ln).
    from hypothesis import assume
    assume(human.kt > 1.01 * human.m5 * 9.80665 * human.ln)
    k = ms * (2 * np.pi * fn) ** 2
    seat = ForeAftSeatParameters(ms=ms, ks=k, cs=2 * zeta * np.sqrt(k * (ms + human.total_mass_kg)))
    plant = coupled_fore_aft_plant(human, seat)
    eig = np.linalg.eigvals(plant.A)
    assert np.max(eig.real) < 0.0
    w_low = 1e-4 * np.min(np.abs(eig))
    t = control.frequency_response(plant[plant.output_labels.index("seat_acc"), 0], [w_low, 2 * w_low, 3 * w_low])
    assert np.max(np.abs(t.complex - 1.0)) < 1e-6


def test_bad_inputs():
    with pytest.raises(InputError, match="input must be"):
        coupled_vertical_plant(HUMAN_V, input="velocity")
    with pytest.raises(InputError, match="actuator"):
        coupled_vertical_plant(HUMAN_V, actuator="ideal")
    with pytest.raises(InputError, match="cushion needs a suspended seat"):
        coupled_vertical_plant(HUMAN_V, "rigid", cushion=CushionParameters())
    with pytest.raises(InputError, match="kt"):
        coupled_fore_aft_plant(HUMAN_X.replace(kt=5.0))
    with pytest.raises(InputError, match="VerticalParameters"):
        coupled_vertical_plant(HUMAN_X)
    with pytest.raises(InputError, match="'ms' must be positive"):
        coupled_vertical_plant(HUMAN_V, VerticalSeatParameters(ms=0.0))
