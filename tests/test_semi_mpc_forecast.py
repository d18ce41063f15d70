"""semi-mpc's bounded floor forecast (issue 23): the shaping filter's state scaled back onto a radius.

The bound and its stationary covariance are checked against independent computations: the
covariance against Van Loan's discretisation of the same noise and a discrete Lyapunov solve, the
bound against its definition (radius min(r, sigma), same direction, the other states untouched).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.design_model import NOISE_INTENSITY
from controllers.semi_mpc import (DEFAULT_FORECAST_SIGMA, bounded_forecast, design_semi_mpc,
                                  stationary_filter_covariance)
from workbench.errors import InputError
from workbench.seat.design_context import DesignContext
from workbench.seat.semi_active import SemiActiveDamper


@pytest.fixture(scope="module")
def context():
    return DesignContext(semi_active=SemiActiveDamper(), controller_rate_hz=100.0)


@pytest.fixture(scope="module")
def mpc(context):
    return design_semi_mpc(context)


def test_stationary_covariance_is_the_sampled_process_fixed_point(mpc):
    """P of the continuous Lyapunov equation is the fixed point of the filter sampled at any period:
    P = Ad P Ad' + Qd, with Qd from Van Loan's block exponential (an independent route)."""
    model = mpc.design.model
    f = model.blocks["filter"]
    a, b = model.a[f, f], model.b_noise[f, :]
    n, period_s = a.shape[0], 0.01
    van_loan = np.zeros((2 * n, 2 * n))
    van_loan[:n, :n], van_loan[:n, n:], van_loan[n:, n:] = -a, NOISE_INTENSITY * b @ b.T, a.T
    e = scipy.linalg.expm(van_loan * period_s)
    ad = e[n:, n:].T
    qd = ad @ e[:n, n:]
    p_ref = scipy.linalg.solve_discrete_lyapunov(ad, qd)
    p = stationary_filter_covariance(model)
    np.testing.assert_allclose(p, p_ref, rtol=1e-6, atol=1e-9 * np.abs(p_ref).max())
    assert np.all(np.linalg.eigvalsh(p) > 0)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), sigma=st.floats(0.5, 10.0), size=st.floats(1e-3, 1e3))
def test_bounded_forecast_is_the_radius_capped_state(seed, sigma, size):
    rng = np.random.default_rng(seed)
    n, f = 9, slice(2, 6)
    m = rng.standard_normal((4, 4))
    precision = m @ m.T + 0.1 * np.eye(4)
    x0 = size * rng.standard_normal(n)
    out = bounded_forecast(x0, f, precision, sigma)
    r = math.sqrt(x0[f] @ precision @ x0[f])
    r_out = math.sqrt(out[f] @ precision @ out[f])
    assert r_out == pytest.approx(min(r, sigma), rel=1e-12)
    keep = np.ones(n, bool)
    keep[f] = False
    np.testing.assert_array_equal(out[keep], x0[keep])
    # same direction: a scale in (0, 1]
    scale = min(1.0, sigma / r)
    np.testing.assert_allclose(out[f], scale * x0[f], rtol=1e-12, atol=0.0)
    np.testing.assert_array_equal(bounded_forecast(x0, f, precision, math.inf), x0)


def test_the_default_bound_and_its_refusals(context, mpc):
    assert mpc.forecast_sigma == DEFAULT_FORECAST_SIGMA == 2.5
    assert design_semi_mpc(context, forecast_sigma=40.0).forecast_sigma == 40.0
    for bad in (0.0, -1.0, True, "3"):
        with pytest.raises(InputError, match="option forecast_sigma must be a positive number"):
            design_semi_mpc(context, forecast_sigma=bad)


def test_the_bound_acts_only_outside_the_radius(mpc, context):
    """The plan from a state inside the radius is the unbounded controller's; from one far outside,
    the plan is the one from the state scaled back (the QP sees only the bounded state)."""
    unbounded = design_semi_mpc(context, forecast_sigma=1.0e3)
    model, f = mpc.design.model, mpc.design.model.blocks["filter"]
    precision = np.linalg.inv(stationary_filter_covariance(model))
    rng = np.random.default_rng(3)
    x0 = np.zeros(mpc.design.sampled.ad.shape[0])
    x0[f] = rng.standard_normal(f.stop - f.start)
    x0[f] *= 1.0 / math.sqrt(x0[f] @ precision @ x0[f])     # radius 1 < 2.5
    guess = np.zeros(mpc.horizon)
    for ctl in (mpc, unbounded):
        ctl.reset()
    a = mpc.plan(x0, 0.1, 0.2, guess)
    b = unbounded.plan(x0, 0.1, 0.2, guess)
    np.testing.assert_allclose(a[2], b[2], atol=1e-12)
    far = x0.copy()
    far[f] *= 20.0                                            # radius 20
    mpc.reset()
    unbounded.reset()
    c = mpc.plan(far, 0.1, 0.2, guess)
    d = unbounded.plan(bounded_forecast(far, f, precision, 2.5), 0.1, 0.2, guess)
    np.testing.assert_allclose(c[2], d[2], atol=1e-12)
