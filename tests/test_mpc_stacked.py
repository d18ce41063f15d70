"""controllers.mpc.stacked_prediction and stacked_cost against a stepped recurrence and a summed cost."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from controllers.mpc import stacked_cost, stacked_prediction


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(1, 5), horizon=st.integers(1, 12))
def test_the_stacked_states_are_the_stepped_ones(seed, n, horizon):
    rng = np.random.default_rng(seed)
    ad, b = rng.normal(size=(n, n)) / n, rng.normal(size=n)
    x0, u = rng.normal(size=n), rng.normal(size=horizon)
    sx, su = stacked_prediction(ad, b, horizon)
    x, stepped = x0.copy(), [x0.copy()]
    for k in range(horizon):
        x = ad @ x + b * u[k]
        stepped.append(x.copy())
    np.testing.assert_allclose(sx @ x0 + su @ u, np.concatenate(stepped), rtol=1e-12, atol=1e-12)


class _Sampled:
    def __init__(self, ad, q, nn, r):
        self.ad, self.cost_q, self.cost_n, self.cost_r = ad, q, nn, r


class _Design:
    def __init__(self, sampled, riccati):
        self.sampled, self.riccati = sampled, riccati


def test_the_stacked_cost_is_the_summed_stage_cost_and_the_terminal_cost():
    rng = np.random.default_rng(3)
    n, horizon = 3, 6
    m = rng.normal(size=(n, n))
    q, p = m @ m.T, np.eye(n) * 2.0
    nn, r = rng.normal(size=(n, 1)), np.array([[0.7]])
    design = _Design(_Sampled(rng.normal(size=(n, n)), q, nn, r), p)
    qbar, nbar, rbar = stacked_cost(design, horizon)
    xs, u = rng.normal(size=(horizon + 1, n)), rng.normal(size=horizon)
    summed = sum(xs[k] @ q @ xs[k] + 2 * xs[k] @ nn[:, 0] * u[k] + r[0, 0] * u[k] ** 2 for k in range(horizon))
    summed += xs[-1] @ p @ xs[-1]
    X = xs.ravel()
    assert abs(X @ qbar @ X + 2 * X @ nbar @ u + u @ rbar @ u - summed) < 1e-10 * max(1.0, abs(summed))
