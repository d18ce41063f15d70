"""Settings of a simulation run, unit naming and the controller-grid rule.

Everything here is about the *inputs* of a run, checked before any matrix is
built: :class:`SimulationSettings` (controller rate, engine, actuator delay,
sub-steps, ...), :func:`output_unit` (the unit of a plant output from its
name) and :func:`controller_grid` (the resampling rule that puts the floor
signal on the controller grid).  The simulator itself is in
:mod:`workbench.simulation.simulator`, which re-exports these names; import them from
there.
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from workbench.simulation.discretisation import MAX_BLOCK_LENGTH
from workbench.errors import InputError
from workbench.simulation.result import UNIT_SUFFIXES
from workbench.validation import TIME_STEP_TOLERANCE, uniform_sample_rate_hz

__all__ = [
    "DIVERGENCE_FORCE_N",
    "DIVERGENCE_STATE",
    "DIVERGENCE_STROKE_M",
    "PATHS",
    "SimulationSettings",
    "controller_grid",
    "output_unit",
]

#: Accepted values of :attr:`SimulationSettings.path`.
PATHS = ("auto", "fast", "per_sample", "per_sample_python")

# The controller grid t0 + k / rate must stay on the floor signal's times to the
# same tolerance as the times themselves (workbench.validation.TIME_STEP_TOLERANCE
# of a step) over the whole record: a rate ratio off an integer by eps drifts
# (N - 1) eps steps by the last sample, so eps may be at most that tolerance / (N - 1).

# Units of the plant outputs named in the contract; others by name pattern.
_KNOWN_UNITS = {
    "floor_acc": "m/s^2",
    "seat_acc": "m/s^2",
    "head_acc": "m/s^2",
    "stroke": "m",
    "stroke_vel": "m/s",
    "body_force": "N",
}
# Generalised coordinates of the human models (z1..z5, x1 in m; theta in rad).
_COORDINATE_PATTERNS = (
    (re.compile(r"^[xyz]\d*$"), "m"),
    (re.compile(r"^(theta|phi|psi)\d*$|_angle$"), "rad"),
)
_SUFFIX_PATTERNS = (
    ("_acc", "m/s^2"),
    ("_vel", "m/s"),
    ("_force", "N"),
    ("_disp", "m"),
    ("_pos", "m"),
    ("_defl", "m"),
    ("_stroke", "m"),
)


#: Default divergence bound on |stroke|, m (see :class:`SimulationSettings`).
DIVERGENCE_STROKE_M = 1.0
#: Default divergence bound on any force, N.
DIVERGENCE_FORCE_N = 1e5
#: Backstop on every plant state (m, m/s): a run is stopped there even before a channel bound
#: (a plant without a stroke output), long before float overflow.
DIVERGENCE_STATE = 1e6


@dataclass(frozen=True)
class SimulationSettings:
    """Settings of a simulation run (all SI)."""

    controller_rate_hz: float = 1000.0
    """Controller rate, Hz.  Must be n x the floor signal rate (n >= 1 integer)."""
    path: str = "auto"
    """``"auto"`` (fast path when possible), ``"fast"``, ``"per_sample"`` (compiled for a linear or guarded
    law) or ``"per_sample_python"`` (the per-sample loop stepping the controller from Python: the reference)."""
    actuator_delay_s: float = 0.0
    """Exact pure delay of the actuator force, s (any value >= 0, also fractions of a period)."""
    rk4_substeps: int = 4
    """Lawson-RK4 sub-steps per controller period for nonlinear elements (>= 1).

    Fourth order: at 1 kHz, 4 sub-steps (0.25 ms) keep a 2e5 N/m end-stop on a
    20 kg frame to ~1e-9 of the stroke; raise it for stiffer elements or
    slower controller rates."""
    block_length: int | None = None
    """Samples per block of the fast path recursion (1..1024); ``None`` picks a default (32)."""
    output_units: Mapping[str, str] = field(default_factory=dict)
    """Units of plant outputs whose unit cannot be inferred from the name (name -> unit)."""
    plant_description: str | None = None
    """One line describing the plant for the result metadata; built from the plant when ``None``."""
    divergence_stroke_m: float = DIVERGENCE_STROKE_M
    """A run whose |stroke| passes this is stopped there and flagged unstable, m (default 1 m:
    twenty times a seat's +-50 mm travel, a state no seat reaches)."""
    divergence_force_n: float = DIVERGENCE_FORCE_N
    """A run whose commanded, delivered or element force passes this is stopped there and flagged
    unstable, N (default 1e5 N: a hundred times a 1 kN seat actuator)."""

    def __post_init__(self):
        rate = self.controller_rate_hz
        if not (isinstance(rate, numbers.Real) and math.isfinite(rate) and rate > 0):
            raise InputError(f"controller_rate_hz must be a positive finite number, got {rate!r}")
        if self.path not in PATHS:
            raise InputError(f"path must be one of {', '.join(PATHS)}, got {self.path!r}")
        d = self.actuator_delay_s
        if not (isinstance(d, numbers.Real) and math.isfinite(d) and d >= 0):
            raise InputError(f"actuator_delay_s must be finite and >= 0, got {d!r}")
        if not (isinstance(self.rk4_substeps, numbers.Integral) and self.rk4_substeps >= 1):
            raise InputError(f"rk4_substeps must be an integer >= 1, got {self.rk4_substeps!r}")
        if self.block_length is not None and not (
                isinstance(self.block_length, int) and 1 <= self.block_length <= MAX_BLOCK_LENGTH):
            raise InputError(f"block_length must be None or an integer in [1, {MAX_BLOCK_LENGTH}], "
                             f"got {self.block_length!r}")
        for name in ("divergence_stroke_m", "divergence_force_n"):
            v = getattr(self, name)
            if not (isinstance(v, numbers.Real) and math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a positive finite number, got {v!r}")
        for name, unit in self.output_units.items():
            if unit not in UNIT_SUFFIXES:
                raise InputError(f"output_units['{name}'] = '{unit}' is not one of {', '.join(UNIT_SUFFIXES)}")

    @property
    def period_s(self) -> float:
        """Controller period, s."""
        return 1.0 / self.controller_rate_hz



def output_unit(name: str, overrides: Mapping[str, str] | None = None) -> str:
    """Unit of a plant output: from ``overrides``, the contract names, or the name pattern.

    Patterns: ``*_acc`` m/s^2, ``*_vel`` m/s, ``*_force`` N, ``*_disp``,
    ``*_pos``, ``*_defl``, ``*_stroke`` m; coordinates ``z1``, ``x1`` (m) and
    ``theta`` or ``*_angle`` (rad).

    Parameters
    ----------
    name : str
        Output label.
    overrides : mapping of str to str, optional
        Explicit units (see :attr:`SimulationSettings.output_units`).

    Returns
    -------
    str
        A key of :data:`workbench.simulation.result.UNIT_SUFFIXES`.

    Raises
    ------
    InputError
        If the unit cannot be inferred.
    """
    if overrides and name in overrides:
        return overrides[name]
    if name in _KNOWN_UNITS:
        return _KNOWN_UNITS[name]
    for suffix, unit in _SUFFIX_PATTERNS:
        if name.endswith(suffix):
            return unit
    for pattern, unit in _COORDINATE_PATTERNS:
        if pattern.search(name):
            return unit
    raise InputError(
        f"plant output '{name}': unit unknown (names ending _acc, _vel, _force, _disp, _pos, _defl, _angle "
        f"and coordinates z1, x1, theta are recognised); pass SimulationSettings(output_units={{'{name}': 'm'}})"
    )


def controller_grid(time_s, floor_acc_mps2, controller_rate_hz: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Check the floor signal and put it on the controller grid.

    The resampling rule: the controller rate must be ``n`` times the floor
    signal rate (``n >= 1`` integer); the floor is linearly interpolated onto
    the controller grid, which is exactly the triangle hold the simulation
    assumes between floor samples anyway.

    Parameters
    ----------
    time_s : array_like, shape (N,)
        Uniformly spaced, increasing sample times, s.
    floor_acc_mps2 : array_like, shape (N,)
        Floor acceleration, m/s^2.
    controller_rate_hz : float
        Controller rate, Hz.

    Returns
    -------
    t : ndarray, shape (K + 1,)
        Controller instants ``t0 + k / rate``, ``K = (N - 1) n``.
    w : ndarray, shape (K + 1,)
        Floor acceleration at those instants.
    n : int
        Controller samples per floor sample.

    Raises
    ------
    InputError
        Naming what is wrong: shapes, a non-finite value (with its index and
        time), non-increasing or non-uniform time, or rates that do not fit.
    """
    t = np.asarray(time_s, dtype=float)
    w = np.asarray(floor_acc_mps2, dtype=float)
    if t.ndim != 1 or w.ndim != 1:
        raise InputError(f"floor signal: time_s and floor_acc must be 1-D, got shapes {t.shape} and {w.shape}")
    if t.size != w.size:
        raise InputError(f"floor signal: time_s has {t.size} samples but floor_acc has {w.size}")
    if t.size < 2:
        raise InputError(f"floor signal: need at least 2 samples, got {t.size}")
    # The one uniform-time check, shared with the ISO evaluation of a CSV.
    signal_rate = uniform_sample_rate_hz(t, "floor signal: time_s")
    bad = ~np.isfinite(w)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"floor signal: floor_acc[{i}] at t = {t[i]:.6g} s is {w[i]} (not finite)")
    dt = (t[-1] - t[0]) / (t.size - 1)
    ratio = controller_rate_hz * dt
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > TIME_STEP_TOLERANCE * ratio / (t.size - 1):
        raise InputError(
            f"controller rate {controller_rate_hz:g} Hz is not an integer multiple of the floor signal rate "
            f"{signal_rate:.9g} Hz (ratio {ratio:.6g}); resample the floor signal to {controller_rate_hz:g} Hz / n "
            f"or choose a controller rate n x {signal_rate:.9g} Hz"
        )
    K = (t.size - 1) * n
    grid = t[0] + np.arange(K + 1) / controller_rate_hz
    if n == 1:
        return grid, w.copy(), 1
    # Linear interpolation by index (exact fractions j / n, no search).
    frac = np.arange(n) / n
    inner = (w[:-1, None] + (w[1:] - w[:-1])[:, None] * frac[None, :]).reshape(-1)
    return grid, np.append(inner, w[-1]), n
