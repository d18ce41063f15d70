"""Time-domain simulation of a seat plant under a sampled controller.

The plant is a continuous-time python-control ``StateSpace`` with inputs
``floor_acc`` (m/s^2) and ``force`` (N, positive pushes the seat frame up).
The controller runs at the controller rate (1 kHz by default): at each instant
``t_k`` it reads its measurements (sampled just before the force update) and
the force it returns is held (zero-order hold) until ``t_{k+1}``, optionally
after an exact actuator delay.  The floor acceleration is a first-order
(triangle) hold between samples.  See ``docs/simulation.md``.

Two engines give the same numbers (tested to 1e-9):

* **fast path** (linear plant, a controller offering ``linear_law()``, no
  nonlinear elements; delay allowed): the closed loop is discretised exactly
  and run with :func:`workbench.simulation.discretisation.propagate`, which has no Python
  loop per sample;
* **per-sample path** (any controller with ``reset()``/``step()``, and
  nonlinear elements): a loop calling ``controller.step`` once per period; the
  linear part of the plant is advanced exactly, nonlinear element forces with
  fourth-order Lawson Runge-Kutta sub-steps (compiled in
  :mod:`workbench.physics.element_stepper` for the built-in elements and the
  semi-active damper: :mod:`workbench.simulation.nonlinear`).  Without elements or a damper, a
  controller whose step is a linear law (``linear_law()``, e.g. one that
  saturates), a linear law followed by the end-stop guard (``guarded_law()``,
  the default LQG and skyhook) or such a law held over several samples runs
  the same loop compiled (:func:`workbench.physics.stepper.simulator_loop`,
  tested equal to the Python loop to 1e-10); ``path="per_sample_python"``
  forces the Python loop (the reference).

Module layout (one concept per module; the public names are all importable
from here):

* :mod:`workbench.simulation.simulator` (this module): the :class:`Simulator` (contract
  checks, engine choice, the fast path and the per-sample loop, the result)
  and :func:`simulate`;
* :mod:`workbench.simulation.settings`: :class:`SimulationSettings`,
  :func:`output_unit` and the controller-grid rule :func:`controller_grid`;
* :mod:`workbench.simulation.plant`: reading the plant and mapping the
  controller's measurements;
* :mod:`workbench.simulation.nonlinear`: nonlinear elements, the Lawson-RK4
  sub-steps and switching-event location.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from workbench.simulation.interface import (LinearLaw, SampledController, check_command_fits, command_of,
                                            controller_name, fallback_count_of, law_saturates, linear_law_of)
from workbench.simulation.discretisation import HeldPlant, discretise_held, propagate
from workbench.errors import InputError
from workbench.simulation.elements import NonlinearElement
from workbench.simulation.multirate import compiled_law_of
from workbench.simulation.nonlinear import DAMPER_VELOCITY_OUTPUT, ElementIntegrator, element_outputs
from workbench.simulation.plant import measurement_map, read_plant
from workbench.simulation.result import Divergence, NonFiniteChannelError, SimulationResult
from workbench.simulation.settings import (DIVERGENCE_STATE, PATHS, SimulationSettings, controller_grid,
                                           output_unit)

__all__ = [
    "PATHS",
    "SimulationSettings",
    "ControllerOutputError",
    "Simulator",
    "check_command",
    "simulate",
    "controller_grid",
    "output_unit",
]

# Relative tolerance of a controller's own sample time against the controller
# rate: float noise of 1 / rate stays far below it, while a controller designed
# for another rate is off by far more (see also the tolerances on the floor
# signal's times in workbench.simulation.settings).
_RATE_MATCH_RTOL = 1e-9

# A module global, not an attribute lookup, in the per-sample loop.
_FLOAT64 = np.float64
# Leading channels of every result, in this order when present.
_LEADING = ("floor_acc", "seat_acc", "head_acc", "stroke", "force")
# Channels held to the force bound of the divergence check.
_FORCE_CHANNELS = ("force", "actuator_force", "element_force", "damper_force")
# The per-sample loops look at the state backstop once per this many samples
# (vectorised over the block): cheap, and far too few samples for an unstable
# loop to overflow in between.
_WATCH_BLOCK = 64


def _state_backstop(xs: np.ndarray, lo: int, hi: int) -> bool:
    """True when a state of samples lo..hi-1 is non-finite or beyond :data:`DIVERGENCE_STATE`."""
    block = xs[lo:hi]
    return not (np.all(np.isfinite(block)) and np.max(np.abs(block), initial=0.0) <= DIVERGENCE_STATE)


class ControllerOutputError(InputError):
    """A controller's ``step`` returned something other than a finite real scalar.

    The message names the controller, the step index and the time.
    """


def _controller_name(controller) -> str:
    return controller_name(controller)


def _refuse_controller(controller) -> None:
    """Raise the :class:`InputError` that names what a non-:class:`SampledController` lacks."""
    name = _controller_name(controller)
    for attr in ("reset", "step"):
        if not callable(getattr(controller, attr, None)):
            raise InputError(f"controller '{name}' has no {attr}() method")
    if not hasattr(controller, "measurement_names"):
        raise InputError(f"controller '{name}': measurement_names must be a sequence of names")
    raise InputError(f"controller '{name}' has no sample_time_s (None: any rate)")


class Simulator:
    """A plant, a controller and settings, discretised once for many runs.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous-time plant with inputs ``floor_acc`` and ``force``.
    controller : controllers.Controller
        Anything with ``reset()``, ``step(measurement) -> float``,
        ``measurement_names`` and ``sample_time_s``.
    settings : SimulationSettings, optional
        Rate, path, delay, sub-steps.  When omitted: the defaults, with the
        controller rate set to ``1 / controller.sample_time_s`` if the
        controller has a sample time.
    elements : sequence of NonlinearElement
        Extra forces on the seat frame (friction, end-stops, ...); any element
        selects the per-sample path.
    semi_active : SemiActiveDamper, optional
        The seat's controllable damper (:mod:`workbench.seat.semi_active`),
        driven by a semi-active controller (``command == "damper_coefficient"``):
        the plant is then the seat's linear part (its damper at ``c_min``) and
        the damper's extra force acts at its ``force`` input, which the
        actuator leaves at zero.  Selects the per-sample path.

    Raises
    ------
    InputError
        For a plant that breaks the contract, measurement or element outputs
        that the plant does not have, a controller whose sample time differs
        from the controller rate, ``path="fast"`` when it cannot be used, a
        semi-active controller without a damper, an active controller given
        one, or an actuator delay with a damper.
    """

    def __init__(self, plant, controller, settings: SimulationSettings | None = None, *,
                 elements: Sequence[NonlinearElement] = (), semi_active=None):
        if not isinstance(controller, SampledController):
            _refuse_controller(controller)
        ts = controller.sample_time_s
        if settings is None:
            # No settings: run the controller at the rate it was designed for
            # (1 kHz when it does not say).
            settings = SimulationSettings(controller_rate_hz=1.0 / float(ts)) if ts else SimulationSettings()
        self.settings = settings
        self.plant = read_plant(plant)
        self.controller = controller
        self.elements = tuple(elements)
        self.controller_name = _controller_name(controller)
        s, p = self.settings, self.plant
        self.output_units = {name: output_unit(name, s.output_units) for name in p.output_labels}

        for attr, method in (("reset", controller.reset), ("step", controller.step)):
            if not callable(method):
                raise InputError(f"controller '{self.controller_name}' has no {attr}() method")
        names = controller.measurement_names
        if names is None or isinstance(names, str):
            raise InputError(f"controller '{self.controller_name}': measurement_names must be a sequence of names")
        if ts is not None and abs(float(ts) * s.controller_rate_hz - 1.0) > _RATE_MATCH_RTOL:
            raise InputError(
                f"controller '{self.controller_name}' has sample_time_s = {float(ts):g} s but the controller rate is "
                f"{s.controller_rate_hz:g} Hz (period {s.period_s:g} s); "
                f"use SimulationSettings(controller_rate_hz={1.0 / float(ts):g})"
            )
        self._meas_c, self._meas_dw, self._meas_du, self._meas_is_state = measurement_map(
            p, tuple(names), self.controller_name)
        law = linear_law_of(controller)
        if law is not None and law.n_measurements != self._meas_c.shape[0]:
            raise InputError(f"controller '{self.controller_name}' expects {law.n_measurements} measurements "
                             f"but measurement_names {tuple(names)} give {self._meas_c.shape[0]}")

        self.semi_active = semi_active
        self.command = command_of(controller)
        check_command(controller, semi_active)
        if semi_active is not None and s.actuator_delay_s > 0:
            raise InputError(f"the semi-active damper has no actuator delay (it responds through its "
                             f"time_constant_s = {semi_active.time_constant_s:g} s); got actuator_delay_s = "
                             f"{s.actuator_delay_s:g} s")
        element_rows = element_outputs(p, self.elements)
        self.law: LinearLaw | None = law
        linear_ok = law is not None and not self.elements and semi_active is None
        if s.path == "fast" and not linear_ok:
            why = ("nonlinear elements need the per-sample path" if self.elements else
                   "a semi-active damper needs the per-sample path" if semi_active is not None else
                   f"controller '{self.controller_name}' offers no linear_law() (its step is not an exact linear law)")
            raise InputError(f"path='fast' is not possible: {why}")
        self.path = "fast" if (s.path == "fast" or (s.path == "auto" and linear_ok)) else "per_sample"
        # The per-sample path runs compiled for a (guarded, held) linear law.
        if s.path == "per_sample_python":
            compiled = (None, 1, None)
        else:  # (a linear law is its own: no second look at the controller)
            compiled = (law, 1, None) if law is not None else compiled_law_of(controller, self._meas_c.shape[0])
        self._compiled_law = compiled if compiled[0] is not None else None
        self.held: HeldPlant = discretise_held(p.a, p.b_floor, p.b_force, s.period_s, s.actuator_delay_s)
        self.has_delay = self.held.delay_periods > 0 or self.held.delay_fraction > 0
        self._nonlinear = (ElementIntegrator(p, self.elements, element_rows, self.held, s, damper=semi_active,
                                             python=s.path == "per_sample_python")
                           if self.elements or semi_active is not None else None)
        #: ``"compiled"`` when the per-sample path runs entirely compiled
        #: (:func:`workbench.physics.stepper.simulator_loop`, or with elements or a damper
        #: :func:`workbench.physics.element_stepper.element_loop`), ``"driven"`` when it steps the controller
        #: from Python and each period compiled (elements or a damper), ``"python"`` when all of it is Python
        #: (the reference, or a user-defined element).
        self.per_sample_engine = (self._nonlinear.engine(self._compiled_law) if self._nonlinear is not None
                                  else "python" if self._compiled_law is None else "compiled")

    # ------------------------------------------------------------ run
    def run(self, time_s, floor_acc_mps2, *, initial_state=None) -> SimulationResult:
        """Simulate one floor record.

        Parameters
        ----------
        time_s : array_like, shape (N,)
            Uniform sample times of the floor signal, s.
        floor_acc_mps2 : array_like, shape (N,)
            Floor vertical acceleration, m/s^2.
        initial_state : array_like, shape (nx,), optional
            Plant state at ``time_s[0]``; zero (at rest) by default.

        Returns
        -------
        SimulationResult
            Channels on the controller grid: ``floor_acc``, the plant outputs
            (sampled just after the force update), ``force`` (commanded),
            ``actuator_force`` (delivered, with a delay), ``element_force``
            (sum of nonlinear elements, when any) and, with a semi-active
            damper, ``damper_command`` and ``damper_coefficient`` (commanded
            and delivered, N*s/m) and ``damper_force`` (the damper's total
            force on the frame, ``c_min`` part included, N).

        Raises
        ------
        InputError
            For a bad floor signal or initial state.
        ControllerOutputError
            If the controller returns NaN, infinity or a non-scalar.
        NonFiniteChannelError
            If the simulation diverges.
        """
        s, p = self.settings, self.plant
        t, w, _ = controller_grid(time_s, floor_acc_mps2, s.controller_rate_hz)
        nx = p.a.shape[0]
        if initial_state is None:
            x0 = np.zeros(nx)
        else:
            x0 = np.asarray(initial_state, dtype=float).reshape(-1)
            if x0.shape != (nx,) or not np.all(np.isfinite(x0)):
                raise InputError(f"initial_state must be {nx} finite numbers (plant states: {', '.join(p.state_labels)})")
        path = self.path
        with np.errstate(over="ignore", invalid="ignore"):
            if self.path == "fast":
                chans, xs = self._run_fast(t, w, x0), None
                if law_saturates(self.law, chans["force"]):
                    # The law clips its command at its force limit (with anti-windup): no longer
                    # linear, so this record runs sample by sample, exactly as the law does.
                    chans, xs = self._run_per_sample(t, w, x0)
                    path = "per_sample (saturated)"
            elif self._nonlinear is not None:
                chans, xs = self._run_nonlinear(t, w, x0)
            else:
                chans, xs = self._run_per_sample(t, w, x0)
            divergence = self._divergence(t, chans, xs)
        if divergence is not None:
            n = divergence.sample
            t, w, chans = t[:n], w[:n], {k: v[:n] for k, v in chans.items()}
        return self._result(t, w, chans, divergence, path)

    def _divergence(self, t, chans: dict[str, np.ndarray], xs) -> Divergence | None:
        """The first sample beyond a divergence bound (stroke, forces, non-finite; state backstop), or None.

        The bounds are :attr:`SimulationSettings.divergence_stroke_m` and
        ``divergence_force_n``; any non-finite channel counts too, and a
        per-sample run that stopped on the state backstop (``xs`` shorter
        than the grid) counts at the sample where it stopped.
        """
        s = self.settings
        limits = [(name, s.divergence_force_n) for name in _FORCE_CHANNELS if name in chans]
        if "stroke" in chans:
            limits.insert(0, ("stroke", s.divergence_stroke_m))
        first: tuple[int, str, float, float] | None = None
        for name, bound in limits:
            bad = ~(np.abs(chans[name]) <= bound)  # nan and inf are beyond too
            if bad.any():
                k = int(np.argmax(bad))
                if first is None or k < first[0]:
                    first = (k, name, float(chans[name][k]), bound)
        for name, v in chans.items():
            bad = ~np.isfinite(v)
            if bad.any():
                k = int(np.argmax(bad))
                if first is None or k < first[0]:
                    first = (k, name, float(v[k]), float("inf"))
        if xs is not None and xs.shape[0] < t.size:  # stopped on the state backstop
            k = int(np.argmax(~(np.all(np.isfinite(xs), axis=1) & (np.max(np.abs(xs), axis=1) <= DIVERGENCE_STATE))))
            if first is None or k < first[0]:
                first = (k, "state", float(np.max(np.abs(xs[k]))), DIVERGENCE_STATE)
        if first is None:
            return None
        k, name, value, bound = first
        return Divergence(float(t[k]), k, name, value, bound)

    def _result(self, t, w, chans: dict[str, np.ndarray], divergence: Divergence | None = None,
                path: str | None = None) -> SimulationResult:
        channels = {"floor_acc": w, **chans}
        ordered = [n for n in _LEADING if n in channels] + [n for n in channels if n not in _LEADING]
        units = {"floor_acc": "m/s^2", "force": "N", "actuator_force": "N", "element_force": "N",
                 "damper_force": "N", "damper_command": "N*s/m", "damper_coefficient": "N*s/m",
                 **self.output_units}
        return SimulationResult(
            time_s=t,
            channels={n: channels[n] for n in ordered},
            channel_units={n: units[n] for n in ordered},
            controller_name=self.controller_name,
            plant_description=self.settings.plant_description or self.plant.description,
            sample_time_s=self.settings.period_s,
            path=path or self.path,
            divergence=divergence,
            fallback_count=fallback_count_of(self.controller),  # read after the run: its count for this run
        )

    def _plant_outputs(self, x, w, force_plus) -> dict[str, np.ndarray]:
        """Plant outputs on the grid from states, floor and total force at t_k^+."""
        p = self.plant
        y = x @ p.c.T + w[:, None] * p.d_floor[None, :] + force_plus[:, None] * p.d_force[None, :]
        return {name: y[:, i] for i, name in enumerate(p.output_labels)}

    def _buffer_size(self) -> int:
        held = self.held
        if self.has_delay or np.any(self._meas_du != 0):
            return held.delay_periods + 1
        return 0

    def closed_loop(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """Exact discrete closed loop of the fast path.

        Returns
        -------
        m, e : ndarray
            ``z[k+1] = m z[k] + e [w[k], w[k+1]]`` with
            ``z = [plant state, controller state, past commands u[k-1] .. u[k-n-1]]``.
        c_out, d_out : ndarray
            Channels ``[plant outputs, force, actuator_force] = c_out z + d_out [w[k], w[k+1]]``.
        n_controller_states : int
        """
        ctrl = self.law
        p, held = self.plant, self.held
        nx, nc, nb = p.a.shape[0], ctrl.n_states, self._buffer_size()
        n = held.delay_periods
        nz = nx + nc + nb
        ix, ic = slice(0, nx), slice(nx, nx + nc)
        cm, dmw, dmu = self._meas_c, self._meas_dw, self._meas_du
        # Measurement m = Mz z + Mw w[k]: force before t_k is the oldest buffered command.
        mz = np.zeros((cm.shape[0], nz))
        mz[:, ix] = cm
        if nb:
            mz[:, nx + nc + n] += dmu
        mw = dmw
        # Command u[k] = Ku z + Kw w[k].
        ku = ctrl.d[0] @ mz
        ku[ic] += ctrl.c[0]
        kw = float(ctrl.d[0] @ mw)

        def row_of(source: str):
            """(row over z, coefficient of w[k]) of the force acting early/late in the period."""
            r = np.zeros(nz)
            if source == "oldest":        # u[k-n-1]
                r[nx + nc + n] = 1.0
                return r, 0.0
            if n >= 1:                      # u[k-n]
                r[nx + nc + n - 1] = 1.0
                return r, 0.0
            return ku.copy(), kw            # u[k]

        early_r, early_w = row_of("oldest") if nb else (np.zeros(nz), 0.0)
        late_r, late_w = row_of("late")
        m = np.zeros((nz, nz))
        e = np.zeros((nz, 2))
        m[ix, ix] = held.phi
        m[ix] += np.outer(held.force_late, late_r)
        e[ix, 0] = held.floor_now + held.force_late * late_w
        e[ix, 1] = held.floor_next
        if held.delay_fraction > 0:
            m[ix] += np.outer(held.force_early, early_r)
            e[ix, 0] += held.force_early * early_w
        if nc:
            m[ic] = ctrl.b @ mz
            m[ic, ic] += ctrl.a
            e[ic, 0] = ctrl.b @ mw
        if nb:
            m[nx + nc] = ku
            e[nx + nc, 0] = kw
            for i in range(1, nb):
                m[nx + nc + i, nx + nc + i - 1] = 1.0
        # Channels at t_k^+: force acting just after the update.
        plus_r, plus_w = (early_r, early_w) if held.delay_fraction > 0 else (late_r, late_w)
        ny = len(p.output_labels)
        c_out = np.zeros((ny + 2, nz))
        d_out = np.zeros((ny + 2, 2))
        c_out[:ny, ix] = p.c
        c_out[:ny] += np.outer(p.d_force, plus_r)
        d_out[:ny, 0] = p.d_floor + p.d_force * plus_w
        c_out[ny], d_out[ny, 0] = ku, kw
        c_out[ny + 1], d_out[ny + 1, 0] = plus_r, plus_w
        return m, e, c_out, d_out, nc

    def _run_fast(self, t, w, x0) -> dict[str, np.ndarray]:
        ctrl = self.law
        m, e, c_out, d_out, nc = self.closed_loop()
        nz = m.shape[0]
        z0 = np.zeros(nz)
        z0[:x0.size] = x0
        z0[x0.size:x0.size + nc] = ctrl.initial_state
        # The w[k+1] term makes the recursion non-causal; in the shifted state
        # zeta = z - e1 w[k] it has one input only (halving the Toeplitz work):
        # zeta[k+1] = m zeta[k] + (m e1 + e0) w[k],  z[k] = zeta[k] + e1 w[k].
        e0, e1 = e[:, 0], e[:, 1]
        zeta0 = z0 - e1 * w[0]
        # Channels directly (c_out z), cheaper than the full closed-loop state.
        ch = propagate(m, (m @ e1 + e0)[:, None], w[:-1, None], zeta0, self.settings.block_length, c=c_out)
        ch += w[:, None] * (c_out @ e1 + d_out[:, 0])[None, :]  # d_out[:, 1] (w[k+1]) is zero
        ny = len(self.plant.output_labels)
        out = {name: ch[:, i] for i, name in enumerate(self.plant.output_labels)}
        out["force"] = ch[:, ny]
        if self.has_delay:
            out["actuator_force"] = ch[:, ny + 1]
        return out

    # ------------------------------------------------------------ per-sample
    def _check_output(self, u, k: int, t_k: float, meas: np.ndarray) -> float:
        """Coerce a controller output to float or raise naming controller, step and time."""
        where = f"at step {k} (t = {t_k:.6g} s)"
        if not np.all(np.isfinite(meas)):
            raise NonFiniteChannelError(f"simulation diverged: the measurement for controller "
                                        f"'{self.controller_name}' is not finite {where}")
        if np.ndim(u) != 0:
            raise ControllerOutputError(f"controller '{self.controller_name}' returned a non-scalar of shape "
                                        f"{np.shape(u)} {where}; step() must return one force in N")
        if isinstance(u, (complex, np.complexfloating)) or not isinstance(u, (int, float, np.number, np.ndarray)):
            raise ControllerOutputError(f"controller '{self.controller_name}' returned {u!r} (type "
                                        f"{type(u).__name__}) {where}; step() must return a real number (N)")
        try:
            value = float(u)
        except (TypeError, ValueError):
            raise ControllerOutputError(f"controller '{self.controller_name}' returned {u!r} {where}; "
                                        f"step() must return a real number (N)") from None
        if not math.isfinite(value):
            raise ControllerOutputError(f"controller '{self.controller_name}' returned {value} {where}; "
                                        f"step() must return a finite force in N")
        return value

    def _run_per_sample(self, t, w, x0) -> dict[str, np.ndarray]:
        if self._compiled_law is not None:
            return self._run_compiled(t, w, x0)
        held = self.held
        ctrl = self.controller
        K = t.size - 1
        n, frac = held.delay_periods, held.delay_fraction
        # Commands with n + 1 leading zeros: u[k] is at upad[k + n + 1], so
        # u[k-n-1] = upad[k] and u[k-n] = upad[k + 1].
        upad = np.zeros(K + n + 2)
        xs = np.empty((K + 1, x0.size))
        # Floor forcing of every period, vectorised ahead of the loop.
        floor_term = w[:-1, None] * held.floor_now[None, :] + w[1:, None] * held.floor_next[None, :]
        meas_floor = w[:, None] * self._meas_dw[None, :]
        cm, dmu = self._meas_c, self._meas_du
        use_dmu = bool(np.any(dmu != 0))
        is_state = self._meas_is_state
        phi, late, early = held.phi, held.force_late, held.force_early
        has_early = frac > 0
        step = ctrl.step
        ctrl.reset()
        x = x0.copy()
        for k in range(K + 1):
            if is_state:
                meas = x.copy()
            else:
                meas = cm @ x + meas_floor[k]
                if use_dmu:
                    meas = meas + dmu * upad[k]
            u = step(meas)
            tu = type(u)
            # Fast accept of finite floats (u - u is nan for nan and inf).
            if not ((tu is float or tu is _FLOAT64) and u - u == 0.0):
                u = self._check_output(u, k, t[k], meas)
            upad[k + n + 1] = u
            xs[k] = x
            if k % _WATCH_BLOCK == _WATCH_BLOCK - 1 and _state_backstop(xs, k + 1 - _WATCH_BLOCK, k + 1):
                return self._stopped(xs, w, upad, k + 1)
            if k < K:
                x = phi @ x + floor_term[k] + late * upad[k + 1]
                if has_early:
                    x = x + early * upad[k]
        return self._sampled_channels(xs, w, upad), xs

    def _run_compiled(self, t, w, x0):
        """:meth:`_run_per_sample` for a (guarded, held) linear law: the same loop, compiled.

        The controller is reset and left so (its law ran compiled, not its ``step``); a guard's
        ``active_steps`` is set to the run's count, as the stepped guard counts them.
        """
        from workbench.physics.stepper import (STATUS_DIVERGED, STATUS_NONFINITE, guard_arguments, law_arguments,
                                               simulator_loop)

        law, every, guard = self._compiled_law
        held = self.held
        self.controller.reset()
        xs, upad, meas, n_run, status, guard_active = simulator_loop(
            np.ascontiguousarray(held.phi, dtype=float), np.ascontiguousarray(held.floor_now, dtype=float),
            np.ascontiguousarray(held.floor_next, dtype=float), np.ascontiguousarray(held.force_late, dtype=float),
            np.ascontiguousarray(held.force_early, dtype=float), int(held.delay_periods), bool(held.delay_fraction > 0),
            np.ascontiguousarray(self._meas_c, dtype=float), np.ascontiguousarray(self._meas_dw, dtype=float),
            np.ascontiguousarray(self._meas_du, dtype=float), bool(self._meas_is_state),
            np.ascontiguousarray(w, dtype=float), np.ascontiguousarray(x0, dtype=float),
            *law_arguments(law, self._meas_c.shape[0]), *guard_arguments(guard), int(every),
            float(DIVERGENCE_STATE), _WATCH_BLOCK)
        if guard is not None:
            guard.active_steps = int(guard_active)
        if status == STATUS_NONFINITE:  # raises what the Python loop raises for it, naming the sample
            self._check_output(float(upad[n_run + held.delay_periods + 1]), n_run, t[n_run], meas)
        if status == STATUS_DIVERGED:
            return self._stopped(xs, w, upad, n_run)
        return self._sampled_channels(xs, w, upad), xs

    def _stopped(self, xs, w, upad, n_run: int, element_force=None, damper=None):
        """Channels of the samples a per-sample run made before the state backstop stopped it."""
        held = self.held
        keep = xs[:n_run]
        up = upad[:n_run + held.delay_periods + 1]
        gs = None if element_force is None else element_force[:n_run]
        rec = None if damper is None else damper.head(n_run)
        return self._sampled_channels(keep, w[:n_run], up, gs, rec), keep

    def _run_nonlinear(self, t, w, x0) -> dict[str, np.ndarray]:
        meas = (self._meas_c, self._meas_dw, self._meas_du, self._meas_is_state)
        xs, gs, upad, damper = self._nonlinear.run(t, w, x0, self.controller, meas, self._check_output,
                                                   stop=lambda xs_, k: k % _WATCH_BLOCK == _WATCH_BLOCK - 1
                                                   and _state_backstop(xs_, k + 1 - _WATCH_BLOCK, k + 1),
                                                   law=self._compiled_law,
                                                   backstop=(DIVERGENCE_STATE, _WATCH_BLOCK))
        gs = gs if self.elements else None
        if xs.shape[0] < t.size:
            return self._stopped(xs, w, upad, xs.shape[0], gs, damper)
        return self._sampled_channels(xs, w, upad, gs, damper), xs

    def _sampled_channels(self, xs, w, upad, element_force=None, damper=None) -> dict[str, np.ndarray]:
        """Channels of a per-sample run from the states, the padded commands, the element force and the damper.

        ``upad`` holds the commands with ``n + 1`` leading zeros (``u[k]`` at
        ``upad[k + n + 1]``); the force acting at ``t_k^+`` is ``u[k-n-1]``
        with a fractional delay, else ``u[k-n]``.  ``damper`` is the
        :class:`~workbench.simulation.nonlinear.DamperRecord` of a semi-active run.
        """
        held = self.held
        K = xs.shape[0] - 1
        n = held.delay_periods
        force_plus = upad[:K + 1] if held.delay_fraction > 0 else upad[1:K + 2]
        total = force_plus if element_force is None else force_plus + element_force
        if damper is not None:
            total = total + damper.extra_force
        out = self._plant_outputs(xs, w, total)
        out["force"] = upad[n + 1:]
        if self.has_delay:
            out["actuator_force"] = force_plus.copy()
        if element_force is not None:
            out["element_force"] = element_force
        if damper is not None:
            v = out[DAMPER_VELOCITY_OUTPUT]
            out["damper_command"] = damper.command
            out["damper_coefficient"] = damper.coefficient
            # Total damper force: the c_min part the linear plant holds plus the extra part, as the law gives it.
            out["damper_force"] = np.asarray(self.semi_active.force_n(damper.coefficient, v), dtype=float)
        return out


def check_command(controller, semi_active) -> None:
    """Refuse a controller whose command the seat cannot take (:func:`~workbench.simulation.interface.check_command_fits`).

    Parameters
    ----------
    controller : object
        Anything the simulator accepts (its ``command``: :func:`command_of`).
    semi_active : SemiActiveDamper or None
        The seat's controllable damper, if it has one.
    """
    check_command_fits(_controller_name(controller), command_of(controller), semi_active is not None)


def simulate(plant, controller, time_s, floor_acc_mps2, settings: SimulationSettings | None = None, *,
             elements: Sequence[NonlinearElement] = (), initial_state=None, semi_active=None) -> SimulationResult:
    """Simulate a plant under a sampled controller for one floor record.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous-time plant with inputs ``floor_acc`` (m/s^2) and ``force`` (N).
    controller : controllers.Controller
        E.g. :class:`controllers.StateFeedback`, :class:`controllers.ZeroForce`
        or any object with ``reset()``/``step()``.
    time_s, floor_acc_mps2 : array_like, shape (N,)
        Uniformly sampled floor acceleration.
    settings : SimulationSettings, optional
    elements : sequence of NonlinearElement
        Nonlinear forces on the seat frame.
    initial_state : array_like, optional
        Plant state at the first sample (zero by default).
    semi_active : SemiActiveDamper, optional
        A controllable damper for a semi-active controller (see :class:`Simulator`).

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> res = simulate(plant, StateFeedback(k), t, a_floor)      # doctest: +SKIP
    >>> res.to_csv("run.csv")                                    # doctest: +SKIP
    """
    sim = Simulator(plant, controller, settings, elements=elements, semi_active=semi_active)
    return sim.run(time_s, floor_acc_mps2, initial_state=initial_state)
