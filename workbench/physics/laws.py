"""The plant's nonlinear laws, each written once, over an array namespace.

Every law here is arithmetic on its arguments and calls to the array
namespace ``xp`` (``xp.tanh``, ``xp.arctan``, ``xp.maximum``, ``xp.minimum``,
``xp.abs``, ``xp.sign``, ``xp.exp``, ``xp.log1p``), with a law picked by an
integer code and branches only on parameters (never on the state), so one
source evaluates four ways:

* on NumPy arrays: ``xp`` is the module global :data:`xp` = ``numpy`` (the
  diagnosis's regressors, :meth:`workbench.rig.effects.Effect.frame_force_n`,
  the simulator's elements on a record);
* on floats inside the compiled truth stepper: :mod:`workbench.physics.stepper`
  compiles these very functions with ``numba.njit`` (Numba resolves the module
  global ``xp`` to NumPy at compile time);
* on Python floats in a per-sample Python loop: :data:`SCALAR`, the same
  functions with ``xp`` bound to :class:`ScalarOps` (``math`` and the builtins,
  ten times faster than NumPy's ufuncs on one float);
* symbolically in CasADi (``SX`` or ``MX``): :func:`symbolic`, the same functions
  with ``xp`` bound to :mod:`workbench.physics.casadi_ops` (the clairvoyant
  bounds, the end-stop NLP MPC).

:func:`over` builds such a namespace of the laws for any ``xp`` module: it
re-binds the functions' code to a copy of this module's globals with ``xp``
replaced, so there is one body per law, not one per namespace.  A law does
not call another law (a Numba-compiled law could not call a plain Python
function); each is self-contained.

The forms are chosen to be finite, with finite derivatives, in every
namespace: a power law ``k p (|p| / p_ref)^(e-1)`` takes ``|p|`` floored at
:data:`PENETRATION_FLOOR_M` inside the power, so it is 0 (not ``0 * inf``) at
zero penetration for an exponent below 1 and its CasADi gradient is 0, not
NaN, inside the travel.  The floor changes the force only below 1e-30 m.
"""

from __future__ import annotations

import math
import types

import numpy as np

__all__ = [
    "CUSHION_LAWS",
    "CUSHION_REFERENCE_M",
    "FRICTION_LAWS",
    "LAWS",
    "PENETRATION_FLOOR_M",
    "REFERENCE_DEFLECTION_M",
    "SCALAR",
    "ScalarOps",
    "YIELD_SMOOTHING_MPS",
    "clip",
    "cubic_stiffness_force_n",
    "cushion_force_n",
    "damper_force_n",
    "delay_substeps",
    "end_stop_force_n",
    "friction_force_n",
    "lag_decay",
    "lag_rate_per_s",
    "lag_toward",
    "over",
    "saturate",
    "symbolic",
]

#: The array namespace the laws call; NumPy here (and in the compiled stepper).
xp = np

#: Penetration at which end-stop laws of any exponent agree, m.
REFERENCE_DEFLECTION_M = 0.005
#: Compression at which cushion laws of any exponent agree, m: about the r.m.s.
#: seat-buttock compression of the fitted occupant under EM1 (1.1 mm).
CUSHION_REFERENCE_M = 0.001
#: Smallest ``|p|`` inside an end-stop's power, m: keeps ``(|p| / p_ref)^(e-1)`` finite at contact.
PENETRATION_FLOOR_M = 1e-30
#: Friction laws, in the order of their integer codes (``FRICTION_LAWS.index(name)``).
FRICTION_LAWS = ("tanh", "arctan", "sat")
#: Cushion laws, in the order of their integer codes.
CUSHION_LAWS = ("symmetric", "compression")
#: Velocity over which a semi-active (Bingham) damper's sign function is smoothed, m/s.
YIELD_SMOOTHING_MPS = 0.005


def friction_force_n(stroke_vel_mps, force_n, smoothing_mps, law):
    """Smoothed Coulomb friction on the seat frame, N.

    ``-F shape(v / v_s)`` with shape ``tanh`` (code 0), ``2/pi arctan`` (1) or
    ``sat``, linear up to the smoothing velocity then constant (2).  Every
    shape is odd and non-decreasing, so the force opposes the velocity and is
    bounded by ``F``.

    Parameters
    ----------
    stroke_vel_mps : float, ndarray or casadi expression
        Stroke velocity ``v``, m/s.
    force_n : float
        Coulomb force ``F``, N.
    smoothing_mps : float
        Smoothing velocity ``v_s``, m/s (> 0).
    law : int
        Index in :data:`FRICTION_LAWS`.

    Returns
    -------
    float, ndarray or casadi expression
    """
    x = stroke_vel_mps / smoothing_mps
    if law == 0:
        shape = xp.tanh(x)
    elif law == 1:
        shape = 2.0 / math.pi * xp.arctan(x)
    else:
        shape = xp.minimum(xp.maximum(x, -1.0), 1.0)
    return -force_n * shape


def end_stop_force_n(stroke_m, travel_m, stiffness_n_per_m, exponent, stroke_vel_mps=0.0,
                     damping_n_s_per_m=0.0, damping_depth_m=1e-3, smoothing_m=0.0):
    """Bump-stop force on the seat frame beyond ``+-travel_m``, N: the one end-stop law.

    With the penetration ``p`` past the travel (``s - L`` above, ``s + L``
    below, 0 in between)::

        F = -k p (|p| / 5 mm)^(e-1) - c v min(|p| / delta, 1)

    ``k`` is the stiffness at 5 mm (:data:`REFERENCE_DEFLECTION_M`; for
    ``e = 1``, a linear stop, the stiffness at any depth), ``e`` the exponent.
    The damping ``c`` builds up linearly over the first ``delta`` of
    penetration, so the force is continuous at contact (a Kelvin-Voigt buffer
    would jump by ``c v`` and pull the frame back as it leaves the stop).

    Smooth variant: with ``smoothing_m = w > 0`` the penetration is the
    softplus ``p = w (sp((s - L) / w) - sp((-s - L) / w))``, ``sp(x) =
    ln(1 + e^x)`` (written overflow-free), which tends to the exact ``p`` as
    ``w -> 0`` and is smooth everywhere (its error is at most ``w ln 2``, at
    contact).  An NLP needs it (:class:`controllers.mpc_casadi.CasadiNlpMpc`):
    the exact law's kink at contact stalls a Newton step; a simulation uses the
    exact law (``w = 0``, the default).

    Parameters
    ----------
    stroke_m : float, ndarray or casadi expression
        Stroke ``s``, m.
    travel_m : float
        Free travel ``L`` each way, m (> 0).
    stiffness_n_per_m : float
        Stiffness ``k`` at 5 mm penetration, N/m.
    exponent : float
        Exponent ``e`` (> 0; 1 is a linear stop).
    stroke_vel_mps : float, ndarray or casadi expression
        Stroke velocity ``v``, m/s (read only when damped).
    damping_n_s_per_m : float
        Damping ``c`` once the penetration exceeds ``damping_depth_m``, N s/m (>= 0).
    damping_depth_m : float
        Penetration ``delta`` over which the damping ramps from 0 to ``c``, m (> 0).
    smoothing_m : float
        Softplus width ``w`` of the smooth variant, m; 0: the exact law.

    Returns
    -------
    float, ndarray or casadi expression
        0 inside the travel (exact law), opposite to the penetration outside.
    """
    if smoothing_m > 0.0:
        up = (stroke_m - travel_m) / smoothing_m
        down = (-stroke_m - travel_m) / smoothing_m
        pen = smoothing_m * ((xp.maximum(up, 0.0) + xp.log1p(xp.exp(-xp.abs(up))))
                             - (xp.maximum(down, 0.0) + xp.log1p(xp.exp(-xp.abs(down)))))
    else:
        pen = xp.maximum(stroke_m - travel_m, 0.0) + xp.minimum(stroke_m + travel_m, 0.0)
    mag = xp.maximum(xp.abs(pen), PENETRATION_FLOOR_M) / REFERENCE_DEFLECTION_M
    force = -stiffness_n_per_m * pen * mag ** (exponent - 1.0)
    if damping_n_s_per_m > 0.0:
        force = force - damping_n_s_per_m * xp.minimum(xp.abs(pen) / damping_depth_m, 1.0) * stroke_vel_mps
    return force


def cushion_force_n(compression_m, k1_n_per_m, ratio, exponent, law):
    """Extra seat-buttock force of a hardening cushion (up on the lower torso, down on the frame), N.

    ``k1 ratio (|d| / 1 mm)^(e-1) d`` for the compression ``d``
    (:data:`CUSHION_REFERENCE_M`): law ``symmetric`` (code 0) both ways,
    ``compression`` (1) only for ``d > 0``.

    Parameters
    ----------
    compression_m : float, ndarray or casadi expression
        Compression ``d``, m.
    k1_n_per_m : float
        The nominal interface stiffness, N/m.
    ratio : float
        Secant-stiffness rise at 1 mm, as a fraction of ``k1``.
    exponent : float
        Exponent ``e`` (> 0).
    law : int
        Index in :data:`CUSHION_LAWS`.

    Returns
    -------
    float, ndarray or casadi expression
    """
    mag = xp.abs(compression_m) / CUSHION_REFERENCE_M
    force = k1_n_per_m * ratio * CUSHION_REFERENCE_M * xp.sign(compression_m) * mag ** exponent
    if law == 1:
        force = force * xp.maximum(xp.sign(compression_m), 0.0)
    return force


def cubic_stiffness_force_n(stroke_m, cubic_stiffness_n_per_m3):
    """A hardening (cubic) suspension spring's force beyond its linear part, N: ``-k3 s^3``.

    Written ``-k3 s s s`` (products, no power), so it is the same float in every namespace.

    Parameters
    ----------
    stroke_m : float, ndarray or casadi expression
        Stroke ``s``, m.
    cubic_stiffness_n_per_m3 : float
        Cubic coefficient ``k3``, N/m^3 (> 0: hardening).

    Returns
    -------
    float, ndarray or casadi expression
    """
    return -cubic_stiffness_n_per_m3 * stroke_m * stroke_m * stroke_m


def saturate(value, limit):
    """``value`` clipped to ``[-limit, limit]`` (an actuator's or a controller's force limit).

    Written ``min(max(v, -L), L)``, ``v`` first, so a NaN passes through in
    every namespace (a non-finite command is still seen as one).

    Parameters
    ----------
    value : float, ndarray or casadi expression
    limit : float
        ``inf``: never clipped.

    Returns
    -------
    float, ndarray or casadi expression
    """
    return xp.minimum(xp.maximum(value, -limit), limit)


def clip(value, low, high):
    """``value`` clipped to ``[low, high]``: a semi-active damper's coefficient bounds ``[c_min, c_max]``.

    ``min(max(v, low), high)``, ``v`` first (a NaN passes through).

    Parameters
    ----------
    value : float, ndarray or casadi expression
    low, high : float
        The bounds (``low <= high``).

    Returns
    -------
    float, ndarray or casadi expression
    """
    return xp.minimum(xp.maximum(value, low), high)


def lag_decay(elapsed_s, time_constant_s):
    """How much of a first-order lag's initial gap is left after ``elapsed_s``: ``exp(-t / tau)``.

    Parameters
    ----------
    elapsed_s : float or ndarray
        Time since the command was applied, s (>= 0).
    time_constant_s : float
        The lag's time constant ``tau``, s (> 0).

    Returns
    -------
    float or ndarray
        The ``decay`` of :func:`lag_toward`.
    """
    return xp.exp(-elapsed_s / time_constant_s)


def lag_toward(target, current, decay):
    """One exact step of a first-order lag held on ``target``: ``target + (current - target) decay``.

    With ``decay`` = :func:`lag_decay` of the step, this is the damper's
    delivered coefficient (and any first-order lag held on a command); it is a
    convex combination of the two, so it never leaves their interval.

    Parameters
    ----------
    target : float, ndarray or casadi expression
        The held command.
    current : float, ndarray or casadi expression
        The lagged value at the start of the step.
    decay : float or ndarray
        ``exp(-dt / tau)`` over the step.

    Returns
    -------
    float, ndarray or casadi expression
    """
    return target + (current - target) * decay


def damper_force_n(coefficient_ns_per_m, stroke_vel_mps, c_min_ns_per_m, c_max_ns_per_m, yield_force_n):
    """A semi-active damper's force on the seat frame, N (positive up): viscous, or Bingham with a yield force.

    ``F = -(c v + F_y(c) tanh(v / v_y))``, ``F_y(c) = yield_force_n (c - c_min) / (c_max - c_min)``
    (the full yield force when ``c_max = c_min``), ``v_y`` = :data:`YIELD_SMOOTHING_MPS`; a
    yield force of 0 is the viscous damper ``-c v``.  Affine in ``c`` at a given velocity,
    and ``F v <= 0`` for ``c`` in ``[c_min, c_max]``: the damper's force bounds at a velocity
    are this law at ``c_min`` and at ``c_max``.

    Parameters
    ----------
    coefficient_ns_per_m : float, ndarray or casadi expression
        Delivered coefficient ``c``, N*s/m.
    stroke_vel_mps : float, ndarray or casadi expression
        Stroke velocity ``v``, frame minus floor, m/s.
    c_min_ns_per_m, c_max_ns_per_m : float
        The coefficient range, N*s/m.
    yield_force_n : float
        Yield force at ``c_max``, N (0: viscous).

    Returns
    -------
    float, ndarray or casadi expression
    """
    force = -coefficient_ns_per_m * stroke_vel_mps
    if yield_force_n > 0.0:
        span = c_max_ns_per_m - c_min_ns_per_m
        share = (coefficient_ns_per_m - c_min_ns_per_m) / span if span > 0.0 else 1.0
        force = force - yield_force_n * share * xp.tanh(stroke_vel_mps / YIELD_SMOOTHING_MPS)
    return force


def lag_rate_per_s(bandwidth_hz):
    """The rate ``wb = 2 pi f_b`` of a first-order lag ``x' = wb (u - x)`` of -3 dB bandwidth ``f_b``, 1/s.

    An actuator's force lag (:class:`workbench.seat.actuator.FirstOrderActuator`, the rig's
    ``actuator-lag`` effect in :meth:`workbench.rig.model.RunModel.from_rig`): its time constant is
    ``1 / wb``, and held over a step ``dt`` it is :func:`lag_toward` by :func:`lag_decay` ``(dt, 1 / wb)``.

    Parameters
    ----------
    bandwidth_hz : float
        The -3 dB bandwidth, Hz (> 0).

    Returns
    -------
    float
    """
    return 2.0 * math.pi * bandwidth_hz


def delay_substeps(delay_s, substep_s):
    """An actuator's pure delay as a whole number of sub-steps (the nearest), for a sub-step ``substep_s``.

    Parameters
    ----------
    delay_s : float
        The delay, s (>= 0).
    substep_s : float
        The sub-step, s (> 0).

    Returns
    -------
    int
    """
    return int(round(delay_s / substep_s))


#: The laws :func:`over` re-binds (every function above).
LAWS = ("friction_force_n", "end_stop_force_n", "cushion_force_n", "cubic_stiffness_force_n", "saturate", "clip",
        "lag_decay", "lag_toward", "damper_force_n", "lag_rate_per_s", "delay_substeps")


def over(ops) -> types.SimpleNamespace:
    """The laws with ``xp`` bound to ``ops``: the same code, another array namespace.

    Parameters
    ----------
    ops : module or object
        Provides ``tanh, arctan, maximum, minimum, abs, sign, exp, log1p`` for the
        values the laws will see (NumPy's names and meanings).

    Returns
    -------
    types.SimpleNamespace
        One attribute per name of :data:`LAWS`, and the constants of this module.
    """
    env = dict(globals())
    env["xp"] = ops
    out = {name: value for name, value in env.items() if name.isupper() and isinstance(value, (float, tuple))}
    for name in LAWS:
        fn = globals()[name]
        rebound = types.FunctionType(fn.__code__, env, name, fn.__defaults__, fn.__closure__)
        rebound.__doc__, rebound.__kwdefaults__ = fn.__doc__, fn.__kwdefaults__
        env[name] = out[name] = rebound
    return types.SimpleNamespace(**out)


class ScalarOps:
    """The namespace of :data:`SCALAR`: ``math`` and the builtins under NumPy's names, for Python floats.

    ``maximum(v, b)`` is ``max(v, b)``, which returns a NaN ``v`` (the laws put the value first).
    A float overflow raises ``OverflowError`` here (NumPy would return ``inf``).
    """

    tanh = staticmethod(math.tanh)
    arctan = staticmethod(math.atan)
    exp = staticmethod(math.exp)
    log1p = staticmethod(math.log1p)
    abs = staticmethod(abs)
    maximum = staticmethod(max)
    minimum = staticmethod(min)

    @staticmethod
    def sign(x):
        """-1.0, 0.0 or 1.0 (NaN for a NaN)."""
        return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else x))


#: The laws on Python floats (a per-sample Python loop).
SCALAR = over(ScalarOps)
_SYMBOLIC = []


def symbolic() -> types.SimpleNamespace:
    """The laws on CasADi expressions (``SX`` or ``MX``): :func:`over` :mod:`workbench.physics.casadi_ops`.

    Imports CasADi on the first call.
    """
    if not _SYMBOLIC:
        from workbench.physics import casadi_ops

        _SYMBOLIC.append(over(casadi_ops))
    return _SYMBOLIC[0]
