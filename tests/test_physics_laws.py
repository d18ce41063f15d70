"""The laws of workbench.physics.laws: one source, four evaluations, and the properties every law must have.

Each law is evaluated on NumPy arrays (``laws``), on Python floats (``laws.SCALAR``), compiled by
Numba (the very functions the truth stepper compiles) and symbolically in CasADi
(``laws.symbolic()``, the SX evaluated at the same points).  They run the same arithmetic in the
same order, so they agree to rounding: 1e-12 relative (plus 1e-12 N absolute, for forces that
cancel to near zero) is a thousand times the differences seen.  The closed forms and invariants
below (odd symmetry, zero inside the travel, monotone, dissipative, a lag's semigroup property) are
the definitions the laws' docstrings state.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import InputError
from workbench.physics import laws
from workbench.physics.stepper import jit
from workbench.rig.effects import Effect
from workbench.simulation.elements import CoulombFriction, EndStop

SYM = laws.symbolic()
RTOL, ATOL = 1e-12, 1e-12
_JIT = {}


def _jit(name):
    """The law compiled by Numba as the truth stepper compiles it (workbench.physics.stepper.jit:
    ``numba.njit(cache=True)``), so a session loads it from Numba's cache instead of compiling it again
    (half this file's time, measured)."""
    if name not in _JIT:
        _JIT[name] = jit(getattr(laws, name))
    return _JIT[name]


def _casadi(name, n_sym, *params, **kw):
    """The CasADi law as a Function of its first ``n_sym`` arguments (SX), the rest fixed."""
    xs = [ca.SX.sym(f"x{i}") for i in range(n_sym)]
    return ca.Function(name, xs, [getattr(SYM, name)(*xs, *params, **kw)])


def _four_ways(name, points, params, kw=None):
    """(numpy on the arrays, Python floats, numba, casadi) of ``name`` at ``points`` (tuple of arrays)."""
    kw = kw or {}
    arrays = [np.asarray(p, dtype=float) for p in points]
    on_arrays = np.asarray(getattr(laws, name)(*arrays, *params, **kw), dtype=float)
    rows = list(zip(*[a.tolist() for a in arrays]))
    scalar = np.array([getattr(laws.SCALAR, name)(*row, *params, **kw) for row in rows], dtype=float)
    jitted = np.array([_jit(name)(*row, *params, **kw) for row in rows], dtype=float)
    f = _casadi(name, len(points), *params, **kw)
    symbolic = np.array([float(f(*row)) for row in rows], dtype=float)
    return on_arrays, scalar, jitted, symbolic


def _assert_four_agree(name, points, params, kw=None):
    ref, *others = _four_ways(name, points, params, kw)
    for other, label in zip(others, ("scalar", "numba", "casadi")):
        np.testing.assert_allclose(other, ref, rtol=RTOL, atol=ATOL, err_msg=f"{name}: {label} against numpy")
    return ref


_points = st.lists(st.floats(-1.0, 1.0), min_size=1, max_size=8)


@settings(max_examples=25, deadline=None)
@given(v=_points, force_n=st.floats(0.1, 500.0), smoothing=st.floats(1e-4, 0.05),
       law=st.sampled_from(laws.FRICTION_LAWS))
def test_friction_one_source_odd_bounded_monotone(v, force_n, smoothing, law):
    """Friction: numpy = floats = numba = CasADi; odd, at most F, non-increasing in the velocity."""
    code = laws.FRICTION_LAWS.index(law)
    vv = np.array(v) * 10 * smoothing
    f = _assert_four_agree("friction_force_n", (vv,), (force_n, smoothing, code))
    np.testing.assert_allclose(laws.friction_force_n(-vv, force_n, smoothing, code), -f, rtol=1e-15, atol=0)
    assert np.all(np.abs(f) <= force_n * (1 + 1e-15))
    grid = np.sort(np.concatenate([vv, np.linspace(-5 * smoothing, 5 * smoothing, 41)]))
    assert np.all(np.diff(laws.friction_force_n(grid, force_n, smoothing, code)) <= 1e-12 * force_n)


@settings(max_examples=25, deadline=None)
@given(s=_points, v=_points, travel=st.floats(1e-3, 0.05), stiffness=st.floats(1e3, 1e6),
       exponent=st.floats(0.2, 5.0), damping=st.sampled_from([0.0, 800.0]), smoothing=st.sampled_from([0.0, 1e-3]))
def test_end_stop_one_source_zero_inside_odd_monotone(s, v, travel, stiffness, exponent, damping, smoothing):
    """End-stop: the four evaluations agree; exact law 0 inside the travel, odd, non-increasing in the stroke."""
    n = min(len(s), len(v))
    ss = np.array(s[:n]) * 3 * travel
    vv = np.array(v[:n])
    kw = dict(damping_n_s_per_m=damping, damping_depth_m=1e-3, smoothing_m=smoothing)
    ref = laws.end_stop_force_n(ss, travel, stiffness, exponent, vv, **kw)
    rows = list(zip(ss.tolist(), vv.tolist()))
    jit = _jit("end_stop_force_n")
    xs, xv = ca.SX.sym("s"), ca.SX.sym("v")
    f = ca.Function("stop", [xs, xv], [SYM.end_stop_force_n(xs, travel, stiffness, exponent, xv, damping, 1e-3,
                                                            smoothing)])
    for (si, vi), r in zip(rows, ref):
        for other in (laws.SCALAR.end_stop_force_n(si, travel, stiffness, exponent, vi, damping, 1e-3, smoothing),
                      jit(si, travel, stiffness, exponent, vi, damping, 1e-3, smoothing), float(f(si, vi))):
            assert other == pytest.approx(r, rel=RTOL, abs=ATOL)
    if smoothing == 0.0:
        inside = np.abs(ss) <= travel
        assert np.all(ref[inside] == 0.0)
        # Odd in (stroke, velocity), and without damping non-increasing in the stroke.
        np.testing.assert_allclose(laws.end_stop_force_n(-ss, travel, stiffness, exponent, -vv, **kw), -ref,
                                   rtol=1e-15, atol=0)
        grid = np.linspace(-3 * travel, 3 * travel, 301)
        assert np.all(np.diff(laws.end_stop_force_n(grid, travel, stiffness, exponent)) <= 0.0)


def test_end_stop_closed_forms_and_the_two_end_stops_are_one():
    """5 mm in: -k 5 mm for any exponent; the simulator's EndStop and the rig's end-stop effect are one law."""
    for e in (0.5, 1.0, 3.0):
        assert laws.end_stop_force_n(0.025, 0.02, 5e4, e) == pytest.approx(-250.0, rel=1e-14)
        assert laws.SCALAR.end_stop_force_n(-0.025, 0.02, 5e4, e) == pytest.approx(250.0, rel=1e-14)
    # Linear stop: -k p at any depth, exactly; damped: the ramp is full at delta, half at delta / 2.
    assert laws.end_stop_force_n(0.03, 0.02, 2e5, 1.0) == -2e5 * (0.03 - 0.02)
    assert laws.end_stop_force_n(0.0205, 0.02, 2e5, 1.0, 0.1, 1000.0, 1e-3) == pytest.approx(
        -2e5 * 0.0005 - 1000.0 * 0.5 * 0.1, rel=1e-12)
    s = np.linspace(-0.05, 0.05, 201)
    for e in (0.6, 1.0, 2.5):
        element = EndStop(0.02, 7e4, exponent=e).force_n({"stroke": s})
        effect = Effect("end-stop", {"travel_m": 0.02, "stiffness_n_per_m": 7e4, "exponent": e}).frame_force_n(s, 0 * s)
        np.testing.assert_array_equal(element, effect)
        assert EndStop(0.02, 7e4, exponent=e).force_n({"stroke": 0.031}) == pytest.approx(effect[162], rel=1e-14)
    with pytest.raises(InputError, match="exponent"):
        EndStop(0.02, 7e4, exponent=0.0)


@settings(max_examples=30, deadline=None)
@given(s=st.floats(-0.06, 0.06), travel=st.floats(0.005, 0.03), width=st.floats(1e-5, 2e-3))
def test_end_stop_smooth_variant_is_within_w_ln2_and_is_the_mpc_softplus(s, travel, width):
    """The smooth variant's penetration is within ``w ln 2`` of the exact one, and is the NLP MPC's former softplus."""
    k = 2e5
    exact = laws.end_stop_force_n(s, travel, k, 1.0)
    smooth = laws.end_stop_force_n(s, travel, k, 1.0, smoothing_m=width)
    assert abs(smooth - exact) <= k * width * math.log(2.0) * (1 + 1e-9)
    x_up, x_down = (s - travel) / width, (-s - travel) / width
    if max(x_up, x_down) < 700:  # where the former log1p(exp(x)) did not overflow
        former = -k * width * (math.log1p(math.exp(x_up)) - math.log1p(math.exp(x_down)))
        assert smooth == pytest.approx(former, rel=1e-12, abs=1e-9)


def test_end_stop_casadi_gradient_finite_inside_the_travel():
    """For an exponent below 1 the CasADi gradient inside the travel is 0, not NaN (the floor at 1e-30 m)."""
    x = ca.SX.sym("s")
    for e in (0.3, 1.0, 2.0):
        force = SYM.end_stop_force_n(x, 0.02, 5e4, e)
        grad = ca.Function("g", [x], [ca.gradient(force, x)])
        assert float(grad(0.0)) == 0.0 and float(grad(-0.019)) == 0.0
        # Past contact: the law's slope, -k e (p / 5 mm)^(e - 1), at p = 5 mm: -k e.
        assert float(grad(0.025)) == pytest.approx(-5e4 * e, rel=1e-12)


@settings(max_examples=25, deadline=None)
@given(d=_points, ratio=st.floats(0.0, 5.0), exponent=st.floats(1.0, 5.0), law=st.sampled_from(laws.CUSHION_LAWS))
def test_cushion_one_source(d, ratio, exponent, law):
    """Cushion hardening: the four evaluations agree; 0 for extension under the compression law."""
    dd = np.array(d) * 0.004
    code = laws.CUSHION_LAWS.index(law)
    f = _assert_four_agree("cushion_force_n", (dd,), (1.2e5, ratio, exponent, code))
    if law == "compression":
        assert np.all(f[dd <= 0] == 0.0)
    assert laws.cushion_force_n(0.001, 1e5, 0.5, exponent, code) == pytest.approx(50.0, rel=1e-14)


@settings(max_examples=25, deadline=None)
@given(c=_points, v=_points, c_min=st.floats(0.0, 500.0), span=st.floats(0.0, 4000.0),
       yield_n=st.sampled_from([0.0, 150.0]))
def test_damper_force_one_source_dissipative_within_its_bounds(c, v, c_min, span, yield_n):
    """The semi-active damper's force: four evaluations agree; F v <= 0; between its forces at c_min and c_max."""
    n = min(len(c), len(v))
    c_max = c_min + span
    cc = c_min + (np.array(c[:n]) + 1.0) / 2.0 * span
    vv = np.array(v[:n]) * 0.3
    f = _assert_four_agree("damper_force_n", (cc, vv), (c_min, c_max, yield_n))
    assert np.all(f * vv <= 1e-12)
    lo = laws.damper_force_n(c_min, vv, c_min, c_max, yield_n)
    hi = laws.damper_force_n(c_max, vv, c_min, c_max, yield_n)
    tol = 1e-9 * (1.0 + np.abs(hi))
    assert np.all((f >= np.minimum(lo, hi) - tol) & (f <= np.maximum(lo, hi) + tol))


@settings(max_examples=25, deadline=None)
@given(x=_points, limit=st.floats(0.1, 10.0), low=st.floats(-5.0, 0.0), width=st.floats(0.0, 5.0))
def test_saturate_and_clip_one_source(x, limit, low, width):
    """Saturation and the coefficient clip: the four evaluations agree; the value, or the nearest bound."""
    xx = np.array(x) * 20.0
    sat = _assert_four_agree("saturate", (xx,), (limit,))
    np.testing.assert_array_equal(sat, np.clip(xx, -limit, limit))
    clipped = _assert_four_agree("clip", (xx,), (low, low + width))
    np.testing.assert_array_equal(clipped, np.clip(xx, low, low + width))


def test_saturate_and_clip_pass_a_nan():
    """A NaN passes through in every evaluation (a non-finite command is still seen as one)."""
    for ops in (laws, laws.SCALAR):
        assert math.isnan(ops.saturate(math.nan, 1000.0)) and math.isnan(ops.clip(math.nan, 1.0, 2.0))
    assert math.isnan(_jit("saturate")(math.nan, 1000.0)) and math.isnan(_jit("clip")(math.nan, 1.0, 2.0))
    assert laws.SCALAR.saturate(1e300, math.inf) == 1e300


@settings(max_examples=25, deadline=None)
@given(target=st.floats(-10, 10), current=st.floats(-10, 10), t1=st.floats(0.0, 0.05), t2=st.floats(0.0, 0.05),
       tau=st.floats(1e-3, 0.2))
def test_lag_one_source_and_semigroup(target, current, t1, t2, tau):
    """The first-order lag: four evaluations agree, and two held steps are one step of their sum (exact lag)."""
    decay = _assert_four_agree("lag_decay", (np.array([t1, t2, t1 + t2]),), (tau,))
    assert decay[0] == pytest.approx(math.exp(-t1 / tau), rel=1e-15)
    one = laws.lag_toward(target, current, decay[2])
    two = laws.lag_toward(target, laws.lag_toward(target, current, decay[0]), decay[1])
    assert two == pytest.approx(one, rel=1e-12, abs=1e-12)
    got = _assert_four_agree("lag_toward", (np.array([target]), np.array([current])), (decay[0],))
    assert min(target, current) - 1e-12 <= got[0] <= max(target, current) + 1e-12


def test_actuator_lag_and_delay_and_the_semi_active_damper_use_the_laws():
    """The actuator's lag rate and its delay in whole sub-steps; the damper's delivered coefficient and force."""
    assert laws.delay_substeps(0.011, 1.0 / 2000.0) == 22 and laws.delay_substeps(0.0, 5e-4) == 0
    assert laws.delay_substeps(0.0013, 5e-4) == 3
    from workbench.seat.actuator import FirstOrderActuator

    # -3 dB at the bandwidth: |wb / (j 2 pi f_b + wb)| = 1 / sqrt(2).
    wb = laws.lag_rate_per_s(20.0)
    assert abs(wb / (2j * math.pi * 20.0 + wb)) == pytest.approx(2 ** -0.5, rel=1e-15)
    assert FirstOrderActuator(bandwidth_hz=20.0).system().poles()[0].real == pytest.approx(-wb, rel=1e-15)
    from workbench.seat.semi_active import SemiActiveDamper

    d = SemiActiveDamper(c_min_ns_per_m=200.0, c_max_ns_per_m=2200.0, time_constant_s=0.02, model="bingham",
                         yield_force_n=100.0)
    assert d.delivered(200.0, 5000.0, 0.02) == pytest.approx(2200.0 - 2000.0 * math.exp(-1.0), rel=1e-15)
    v = np.linspace(-0.2, 0.2, 9)
    np.testing.assert_array_equal(d.force_n(np.full(9, 1200.0), v), laws.damper_force_n(1200.0, v, 200.0, 2200.0, 100.0))
    assert d.force_n(1200.0, 0.1) == pytest.approx(-120.0 - 50.0 * math.tanh(20.0), rel=1e-15)


def test_elements_friction_takes_every_rig_law():
    """The simulator's CoulombFriction is the rig's friction law, any of its shapes."""
    v = np.linspace(-0.02, 0.02, 41)
    for law in laws.FRICTION_LAWS:
        el = CoulombFriction(40.0, 0.005, law=law)
        eff = Effect("suspension-friction", {"force_n": 40.0, "smoothing_mps": 0.005}, law)
        np.testing.assert_array_equal(el.force_n({"stroke_vel": v}), eff.frame_force_n(0 * v, v))
        assert el.force_n({"stroke_vel": 0.003}) == pytest.approx(float(eff.frame_force_n(0.0, 0.003)), rel=1e-15)
    with pytest.raises(InputError, match="law"):
        CoulombFriction(40.0, law="coulomb")
