"""The controllable damper's law: dissipation, the coefficient range, the exact lag, bad values."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from workbench.errors import InputError
from workbench.seat import DesignContext, SemiActiveDamper, VerticalSeatParameters

finite = st.floats(-3.0, 3.0, allow_nan=False)
coefficient = st.floats(0.0, 5000.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(c=coefficient, v=finite, model=st.sampled_from(["viscous", "bingham"]))
def test_force_only_dissipates(c, v, model):
    damper = SemiActiveDamper(c_min_ns_per_m=100.0, c_max_ns_per_m=5000.0, model=model,
                              yield_force_n=300.0 if model == "bingham" else 0.0)
    # F v <= 0 for every coefficient in range and every velocity (power into the damper >= 0).
    assert damper.force_n(damper.clip(c), v) * v <= 1e-12


@settings(max_examples=200, deadline=None)
@given(c0=coefficient, cmd=st.floats(-1e4, 1e4, allow_nan=False), t=st.floats(0.0, 1.0))
def test_delivered_stays_in_range(c0, cmd, t):
    damper = SemiActiveDamper()
    c = damper.delivered(damper.clip(c0), cmd, t)
    assert damper.c_min_ns_per_m - 1e-9 <= c <= damper.c_max_ns_per_m + 1e-9


def test_lag_is_first_order():
    damper = SemiActiveDamper(time_constant_s=0.015)
    # After one time constant 1 - 1/e of the step is delivered (closed form).
    c = damper.delivered(150.0, 3000.0, 0.015)
    assert c == pytest.approx(150.0 + (3000.0 - 150.0) * (1 - math.exp(-1)), rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(f=st.floats(-3000.0, 3000.0), v=finite, model=st.sampled_from(["viscous", "bingham"]))
def test_coefficient_for_force_is_nearest(f, v, model):
    damper = SemiActiveDamper(model=model, yield_force_n=200.0 if model == "bingham" else 0.0)
    c = damper.coefficient_for_force(f, v)
    grid = np.linspace(damper.c_min_ns_per_m, damper.c_max_ns_per_m, 2001)
    best = np.abs(damper.force_n(grid, v) - f).min()
    # The affine projection is at least as near as a fine grid (to the grid's step in force).
    step = abs(damper.force_n(grid[1], v) - damper.force_n(grid[0], v))
    assert abs(damper.force_n(c, v) - f) <= best + step + 1e-9


def test_extra_force_is_beyond_c_min():
    damper = SemiActiveDamper(c_min_ns_per_m=150.0)
    assert damper.extra_force_n(150.0, 0.3) == pytest.approx(0.0, abs=1e-12)
    assert damper.extra_force_n(1150.0, 0.3) == pytest.approx(-300.0, rel=1e-12)


@pytest.mark.parametrize("values, words", [
    ({"c_min_ns_per_m": 500.0, "c_max_ns_per_m": 100.0}, "must not exceed"),
    ({"c_min_ns_per_m": -1.0}, "'c_min_ns_per_m' must be non-negative"),
    ({"c_max_ns_per_m": -5.0}, "'c_max_ns_per_m' must be positive"),
    ({"time_constant_s": 0.0}, "'time_constant_s' must be positive"),
    ({"time_constant_s": -0.01}, "'time_constant_s' must be positive"),
    ({"model": "magic"}, "'model' must be one of"),
    ({"yield_force_n": 10.0}, "the viscous model has none"),
    ({"c_max": 1.0}, "semi_active: unknown key 'c_max' (expected: c_min_ns_per_m, "),
    (5.0, "semi_active must be a table"),
])
def test_bad_values_name_file_and_key(values, words):
    where = "study.toml: [seat] semi_active"
    with pytest.raises(InputError) as err:
        SemiActiveDamper.from_table(values, where)
    msg = str(err.value)
    assert msg.startswith(where) and words in msg and "\n" not in msg


def test_design_context_plant_is_the_linear_seat():
    damper = SemiActiveDamper(c_min_ns_per_m=150.0)
    ctx = DesignContext(semi_active=damper)
    base = DesignContext(seat=VerticalSeatParameters().replace(cs=150.0))
    a, b = ctx.plant(), base.plant()
    np.testing.assert_allclose(a.A, b.A, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.B, b.B, rtol=0, atol=1e-12)
    with pytest.raises(InputError, match="vertical axis only"):
        DesignContext(axis="fore-aft", semi_active=damper)
