"""Seat parameter sets and seat systems (workbench.seat.suspension)."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from workbench.errors import InputError
from workbench.seat.suspension import (OCCUPANT_MASS_KG, SEAT_OUTPUTS, CushionParameters, ForeAftSeatParameters,
                            VerticalSeatParameters, fore_aft_seat_system, rigid_seat_system,
                            vertical_seat_system)


def test_defaults_in_documented_ranges():
    seat = VerticalSeatParameters()
    # Issue: frame 15-25 kg, natural frequency with occupant 1.2-2 Hz, stroke +/-40..75 mm.
    assert 15.0 <= seat.ms <= 25.0
    # Derived as 1.5 Hz and zeta 0.3; the stored values are rounded to 0.1 N/m, N*s/m,
    # so they reproduce the targets to ~1e-5 relative.
    assert seat.natural_frequency_hz() == pytest.approx(1.5, rel=1e-5)
    assert seat.damping_ratio() == pytest.approx(0.3, rel=1e-4)
    assert 0.04 <= seat.stroke_limit_m <= 0.075
    fa = ForeAftSeatParameters()
    assert fa.natural_frequency_hz() == pytest.approx(1.5, rel=1e-5)
    c = CushionParameters()
    assert math.sqrt(c.kc / (OCCUPANT_MASS_KG + c.mp)) / (2 * math.pi) == pytest.approx(4.0, rel=1e-5)


def test_from_natural_frequency_round_trip():
    seat = VerticalSeatParameters.from_natural_frequency(1.8, 0.45, ms=18.0, occupant_mass_kg=60.0)
    # Exact algebra, float64 rounding only.
    assert seat.natural_frequency_hz(60.0) == pytest.approx(1.8, rel=1e-12)
    assert seat.damping_ratio(60.0) == pytest.approx(0.45, rel=1e-12)


@pytest.mark.parametrize("cls,field", [
    (VerticalSeatParameters, "ms"), (VerticalSeatParameters, "ks"), (VerticalSeatParameters, "cs"),
    (VerticalSeatParameters, "stroke_limit_m"), (CushionParameters, "mp"), (CushionParameters, "kc"),
    (CushionParameters, "cc"), (ForeAftSeatParameters, "ks"), (ForeAftSeatParameters, "cs"),
])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, "10"])
def test_bad_values_named(cls, field, bad):
    with pytest.raises(InputError) as exc:
        cls(**{field: bad})
    msg = str(exc.value)
    assert cls.__name__ in msg and f"'{field}'" in msg and "\n" not in msg


def test_replace_validates():
    with pytest.raises(InputError, match="'ks' must be positive, got -5 N/m"):
        VerticalSeatParameters().replace(ks=-5.0)


def test_seat_alone_on_rigid_body_is_a_one_dof_isolator():
    """Frame with body_force = 0: stroke / floor_acc = -1 / (s^2 + cs/ms s + ks/ms)."""
    seat = VerticalSeatParameters()
    sys = vertical_seat_system(seat)
    assert sys.input_labels == ["floor_acc", "actuator_force", "body_force"]
    assert tuple(sys.output_labels) == SEAT_OUTPUTS
    w = np.geomspace(0.1, 1000.0, 50)
    s = 1j * w
    H = np.asarray(control.frequency_response(sys, w, squeeze=False).complex)
    ref = -1.0 / (s**2 + seat.cs / seat.ms * s + seat.ks / seat.ms)
    np.testing.assert_allclose(H[4, 0], ref, rtol=1e-12)
    # seat_acc = floor_acc + stroke'' (absolute acceleration of the frame).
    np.testing.assert_allclose(H[2, 0], 1.0 + s**2 * ref, rtol=1e-10)
    # Actuator pushes the frame up: stroke / F = 1 / (ms s^2 + cs s + ks).
    np.testing.assert_allclose(H[4, 1], 1.0 / (seat.ms * s**2 + seat.cs * s + seat.ks), rtol=1e-12)
    # The body force reacts on the frame (opposite sign).
    np.testing.assert_allclose(H[4, 2], -H[4, 1], rtol=1e-12)


def test_absolute_form_matches_relative():
    seat, cushion = VerticalSeatParameters(), CushionParameters()
    rel = vertical_seat_system(seat, cushion, form="relative")
    ab = vertical_seat_system(seat, cushion, form="absolute")
    assert ab.input_labels == ["floor_disp", "floor_vel", "actuator_force", "body_force"]
    w = np.geomspace(0.1, 500.0, 40)
    Hr = np.asarray(control.frequency_response(rel, w, squeeze=False).complex)
    Ha = np.asarray(control.frequency_response(ab, w, squeeze=False).complex)
    acc = -(w**2)
    # Same floor motion in both: relative outputs stroke / stroke_vel / pan_acc agree.
    for out in ("seat_acc", "pan_acc", "stroke", "stroke_vel"):
        i = list(rel.output_labels).index(out)
        np.testing.assert_allclose(Ha[i, 0] + 1j * w * Ha[i, 1], acc * Hr[i, 0], rtol=1e-9)


def test_fore_aft_and_rigid_systems():
    fa = fore_aft_seat_system()
    assert "pan_acc" not in fa.output_labels and fa.nstates == 2
    rigid = rigid_seat_system()
    assert rigid.nstates == 0
    D = np.asarray(rigid.D)
    assert D[list(rigid.output_labels).index("seat_acc"), 0] == 1.0
    assert np.count_nonzero(D) == 2  # seat_acc and pan_acc follow the floor, nothing else moves
    ab = rigid_seat_system(form="absolute", axis="fore_aft")
    assert "seat_acc" not in ab.output_labels
    with pytest.raises(InputError, match="expected VerticalSeatParameters"):
        vertical_seat_system(ForeAftSeatParameters())
