"""Nonlinear elements in the simulator: Lawson-RK4 sub-steps and switching events.

With :class:`workbench.simulation.elements.NonlinearElement` forces on the seat
frame the per-sample path cannot advance the plant with one matrix per period.
:class:`ElementIntegrator` integrates each controller period with
fourth-order Lawson (integrating-factor) Runge-Kutta sub-steps on the
augmented state ``z = [x, w, w_slope, u_act]``: the linear plant, the
triangle-held floor and the held (possibly delayed) actuator force are part of
the exact linear flow ``expm(A_aug h)``, so only the element force is
approximated.  A fractional actuator delay splits the period into two
segments (old force, new force), each with its own sub-step length.  Where an
element reports a kink or jump through ``switching_values``, the crossing is
located (Illinois method) and the sub-step is split there, which keeps fourth
order at end-stop contact.

:class:`workbench.simulation.simulator.Simulator` checks the elements with
:func:`element_outputs`, builds one :class:`ElementIntegrator` and delegates
its nonlinear runs to :meth:`ElementIntegrator.run`; it keeps the controller
contract and assembles the result channels itself.

A semi-active seat's controllable damper
(:class:`workbench.seat.semi_active.SemiActiveDamper`) is integrated here too:
the controller's output is then the commanded coefficient, not a force; the
delivered coefficient follows it with its exact first-order lag inside each
period (every Runge-Kutta stage sees ``c(t) = delivered(c_k, cmd_k, t - t_k)``),
and the damper's force beyond the linear seat's ``c_min`` damper
(:meth:`~workbench.seat.semi_active.SemiActiveDamper.extra_force_n`, reading
``stroke_vel``) acts at the force input beside the elements' forces; the
actuator force is zero.

Engines.  With the built-in elements only (:class:`~workbench.simulation.elements.CoulombFriction`,
:class:`~workbench.simulation.elements.EndStop`, :class:`~workbench.simulation.elements.CubicStiffness`,
exactly these classes) and a damper or not, the integration runs compiled in
:mod:`workbench.physics.element_stepper` (the one stepper's scheme, the laws of
:mod:`workbench.physics.laws`): a controller whose step is a linear law, a guarded one or one held over
samples (:func:`workbench.simulation.multirate.compiled_law_of`, given as ``law``) runs there entirely
(engine ``"compiled"``), any other controller is stepped from this module's loop, each period advanced
compiled (``"driven"``).  The fallback: a user-defined element (any other ``NonlinearElement``
subclass, whose ``force_n`` and ``switching_values`` are Python) keeps the Python path of this module
(``"python"``), the same scheme in NumPy; ``python=True`` forces it (the reference,
``SimulationSettings(path="per_sample_python")``).
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np
import scipy.linalg

from workbench.simulation.discretisation import HeldPlant
from workbench.errors import InputError
from workbench.physics.laws import FRICTION_LAWS, SCALAR
from workbench.simulation.elements import CoulombFriction, CubicStiffness, EndStop, NonlinearElement
from workbench.simulation.plant import PlantMatrices
from workbench.simulation.settings import SimulationSettings

__all__ = [
    "DAMPER_VELOCITY_OUTPUT",
    "ENGINES",
    "DamperRecord",
    "ElementIntegrator",
    "check_force_free_output",
    "element_outputs",
]

#: The plant output a semi-active damper reads: the stroke velocity, m/s.
DAMPER_VELOCITY_OUTPUT = "stroke_vel"

# A module global, not an attribute lookup, in the per-sample loop.
_FLOAT64 = np.float64
#: :meth:`ElementIntegrator.engine` values: the whole loop compiled, the controller stepped from Python with
#: each period compiled, everything in Python (the reference and the fallback for a user-defined element).
ENGINES = ("compiled", "driven", "python")
# The elements the compiled stepper codes (exactly these classes: a subclass may change the law).
_CODED = (CoulombFriction, EndStop, CubicStiffness)


def element_outputs(plant: PlantMatrices, elements: Sequence[NonlinearElement]) -> tuple[str, ...]:
    """Union of outputs the elements read; each must be free of force feedthrough.

    Parameters
    ----------
    plant : PlantMatrices
    elements : sequence of NonlinearElement

    Returns
    -------
    tuple of str
        The plant outputs the elements read, in first-use order.

    Raises
    ------
    InputError
        For an object that is not a :class:`NonlinearElement`, an output the
        plant does not have, or an output with direct force feedthrough.
    """
    needed: list[str] = []
    for el in elements:
        if not isinstance(el, NonlinearElement):
            raise InputError(f"element {el!r} is not a NonlinearElement")
        for name in el.output_names:
            check_force_free_output(plant, name, f"element {el.name}")
            if name not in needed:
                needed.append(name)
    return tuple(needed)


def check_force_free_output(plant: PlantMatrices, name: str, reader: str) -> None:
    """Refuse an output a force law reads when the plant lacks it or it has force feedthrough.

    Parameters
    ----------
    plant : PlantMatrices
    name : str
        The output label.
    reader : str
        Who reads it, for the message (``"element EndStop"``, ``"the semi-active damper"``).

    Raises
    ------
    InputError
    """
    p = plant
    if name not in p.output_labels:
        raise InputError(f"{reader} reads '{name}', which is not a plant output "
                         f"(outputs: {', '.join(p.output_labels)})")
    i = p.output_labels.index(name)
    scale = max(1.0, float(np.max(np.abs(p.d_force))))
    if abs(p.d_force[i]) > 1e-12 * scale:
        raise InputError(f"{reader} reads '{name}', which depends directly on the force input "
                         f"(an algebraic loop); use an output without force feedthrough")


class DamperRecord:
    """A semi-active damper's samples on the controller grid (what :meth:`ElementIntegrator.run` recorded).

    Attributes
    ----------
    command : ndarray
        Coefficient the controller commanded at each instant, N*s/m (as returned, before clipping).
    coefficient : ndarray
        Delivered coefficient at each instant, N*s/m (in ``[c_min, c_max]``).
    extra_force : ndarray
        Damper force beyond the linear seat's ``c_min`` damper, N (what acted at the force input).
    """

    __slots__ = ("command", "coefficient", "extra_force")

    def __init__(self, command: np.ndarray, coefficient: np.ndarray, extra_force: np.ndarray):
        self.command, self.coefficient, self.extra_force = command, coefficient, extra_force

    def head(self, n: int) -> "DamperRecord":
        """The first ``n`` samples."""
        return DamperRecord(self.command[:n], self.coefficient[:n], self.extra_force[:n])


class ElementIntegrator:
    """Lawson-RK4 integration of a plant with nonlinear elements, one controller period at a time.

    Parameters
    ----------
    plant : PlantMatrices
        The linear part.
    elements : sequence of NonlinearElement
        Their forces add to the actuator force (at least one, or a damper).
    rows : tuple of str
        The outputs the elements read (:func:`element_outputs`).
    held : HeldPlant
        The discretised plant (for the delay split of the period).
    settings : SimulationSettings
        Controller period and ``rk4_substeps``.
    damper : SemiActiveDamper, optional
        A controllable damper driven by the controller's commanded coefficient
        (the actuator force is then zero); it reads :data:`DAMPER_VELOCITY_OUTPUT`.
    python : bool
        Run the Python path even where the compiled stepper could (the reference).

    Attributes
    ----------
    compiled : bool
        The integration runs in :mod:`workbench.physics.element_stepper` (built-in elements only, and
        not ``python``).
    """

    def __init__(self, plant: PlantMatrices, elements: Sequence[NonlinearElement], rows: tuple[str, ...],
                 held: HeldPlant, settings: SimulationSettings, damper=None, *, python: bool = False):
        self.elements = tuple(elements)
        self.damper = damper
        if damper is not None:
            check_force_free_output(plant, DAMPER_VELOCITY_OUTPUT, "the semi-active damper")
            if DAMPER_VELOCITY_OUTPUT not in rows:
                rows = tuple(rows) + (DAMPER_VELOCITY_OUTPUT,)
            self._vel_row = rows.index(DAMPER_VELOCITY_OUTPUT)
        if not self.elements and damper is None:
            raise InputError("element integrator: needs a nonlinear element or a semi-active damper")
        self._element_rows = rows
        self._held = held
        self._period_s = settings.period_s
        self._has_switching = any(type(el).switching_values is not NonlinearElement.switching_values
                                  for el in self.elements)
        # The damper's coefficient over the current period: c(tau) = cmd + (c0 - cmd) exp(-tau / time_constant).
        self._c0 = self._cmd = 0.0
        self._lawson_matrices(plant, settings, held)
        self.compiled = not python and all(type(el) in _CODED for el in self.elements)
        if self.compiled:
            self._coded = self._coded_model()

    def engine(self, law=None) -> str:
        """The engine :meth:`run` takes for a controller with this compiled law (one of :data:`ENGINES`).

        Parameters
        ----------
        law : tuple or None
            :func:`workbench.simulation.multirate.compiled_law_of`'s ``(law, every, guard)``.

        Returns
        -------
        str
        """
        if not self.compiled:
            return "python"
        return "compiled" if law is not None and law[0] is not None else "driven"

    def _coded_model(self) -> tuple:
        """The elements, the damper and the sub-step matrices as :mod:`workbench.physics.element_stepper` takes
        them, and the number of switching values."""
        from workbench.physics import element_stepper as es

        rows = self._element_rows
        n = len(self.elements)
        kind, law = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        el_rows, par = np.zeros((n, 2), dtype=np.int64), np.zeros((n, 5))
        n_switch = 0
        for i, el in enumerate(self.elements):
            if type(el) is CoulombFriction:
                kind[i], law[i] = es.ELEMENT_FRICTION, FRICTION_LAWS.index(el.law)
                el_rows[i, 1] = rows.index(el.velocity_output)
                par[i, :2] = el.friction_force_n, el.smoothing_velocity_mps
            elif type(el) is EndStop:
                kind[i] = es.ELEMENT_END_STOP
                el_rows[i, 0] = rows.index(el.stroke_output)
                if el.damping_n_s_per_m > 0:
                    el_rows[i, 1] = rows.index(el.velocity_output)
                par[i] = (el.stroke_limit_m, el.stiffness_n_per_m, el.exponent, el.damping_n_s_per_m,
                          el.damping_depth_m)
                n_switch += len(el.switching_values({el.stroke_output: 0.0}))
            else:
                kind[i] = es.ELEMENT_CUBIC
                el_rows[i, 0] = rows.index(el.stroke_output)
                par[i, 0] = el.cubic_stiffness_n_per_m3
        segs = self._segments
        d = self.damper
        dpar = (np.zeros(4) if d is None else
                np.array([d.c_min_ns_per_m, d.c_max_ns_per_m, d.law_yield_force_n, d.time_constant_s]))
        model = (np.ascontiguousarray(self._ce),
                 np.ascontiguousarray(np.stack([m["stack"] for _, m in segs])),
                 np.ascontiguousarray(np.stack([np.vstack([m["eb"], m["hb"], m["b"]]) for _, m in segs])),
                 np.ascontiguousarray(np.stack([np.vstack([m["ce_hb"], m["ce_b"]]) for _, m in segs])),
                 np.array([m["h"] for _, m in segs]), np.array([c for c, _ in segs], dtype=np.int64),
                 np.ascontiguousarray(self._a_aug), np.ascontiguousarray(self._b_hat),
                 kind, law, el_rows, par, dpar, -1 if d is None else int(self._vel_row))
        return model, n_switch

    # ------------------------------------------------------------ set-up
    def _lawson_matrices(self, plant: PlantMatrices, settings: SimulationSettings, held: HeldPlant) -> None:
        """Augmented linear part and the sub-step matrices for each segment length."""
        p, s = plant, settings
        nx = p.a.shape[0]
        # z = [x, w, w_slope, u_act]: w' = w_slope; slope and force constant,
        # so the floor hold and the held force are part of the exact linear flow.
        a_aug = np.zeros((nx + 3, nx + 3))
        a_aug[:nx, :nx] = p.a
        a_aug[:nx, nx] = p.b_floor
        a_aug[nx, nx + 1] = 1.0
        a_aug[:nx, nx + 2] = p.b_force
        b_hat = np.zeros(nx + 3)
        b_hat[:nx] = p.b_force
        idx = [p.output_labels.index(n) for n in self._element_rows]
        ce = np.zeros((len(idx), nx + 3))
        ce[:, :nx] = p.c[idx]
        ce[:, nx] = p.d_floor[idx]
        self._a_aug, self._b_hat, self._ce = a_aug, b_hat, ce
        T, frac, n = s.period_s, held.delay_fraction, s.rk4_substeps
        if frac > 0:
            lengths = [frac * T, (1.0 - frac) * T]
            counts = [max(1, math.ceil(n * frac - 1e-9)), max(1, math.ceil(n * (1.0 - frac) - 1e-9))]
        else:
            lengths, counts = [T], [n]
        self._segments = [(count, self._substep_matrices(tau / count)) for tau, count in zip(lengths, counts)]
        self._nz = nx + 3

    def _substep_matrices(self, h: float) -> dict:
        """Matrices of one Lawson-RK4 sub-step of length ``h``."""
        a_aug, b_hat, ce = self._a_aug, self._b_hat, self._ce
        e_full = scipy.linalg.expm(a_aug * h)
        e_half = scipy.linalg.expm(a_aug * (h / 2))
        return dict(
            h=h,
            # One product gives E z, Ce z, Ce H z and Ce E z.
            stack=np.vstack([e_full, ce, ce @ e_half, ce @ e_full]),
            eb=e_full @ b_hat, hb=e_half @ b_hat, b=b_hat,
            ce_hb=ce @ (e_half @ b_hat), ce_b=ce @ b_hat,
        )

    # ------------------------------------------------------------ run
    def run(self, t: np.ndarray, w: np.ndarray, x0: np.ndarray, controller,
            measurement: tuple[np.ndarray, np.ndarray, np.ndarray, bool],
            check_output: Callable[[object, int, float, np.ndarray], float],
            stop: Callable[[np.ndarray, int], bool] | None = None, *, law=None,
            backstop: tuple[float, int] | None = None,
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, DamperRecord | None]:
        """Run the controller and the plant with elements over the controller grid.

        Parameters
        ----------
        t, w : ndarray, shape (K + 1,)
            Controller instants and the floor acceleration there.
        x0 : ndarray, shape (nx,)
            Plant state at ``t[0]``.
        controller : controllers.Controller
            Reset here, then stepped once per instant.  With a damper its
            output is the commanded coefficient (N*s/m), else the force (N).
        measurement : tuple
            ``(c, d_floor, d_force, is_state)`` from
            :func:`workbench.simulation.plant.measurement_map`.
        check_output : callable
            ``check_output(u, k, t_k, meas) -> float``: coerces a controller
            output that is not a finite float, or raises.
        stop : callable, optional
            ``stop(xs, k) -> bool`` after instant ``k``: True ends the run
            there (a diverging state); the arrays returned then hold the
            instants ``0..k`` only.
        law : tuple, optional
            :func:`workbench.simulation.multirate.compiled_law_of`'s ``(law, every, guard)`` for the
            controller: with a law (and the compiled stepper), the whole loop runs compiled, the
            controller reset and not stepped (a guard's ``active_steps`` set to the run's count).
        backstop : (float, int), optional
            ``stop`` as the compiled loop takes it: a state bound and the instants per look (the
            loop stops after the block in which a state exceeded the bound or was not finite).
            Without it, a given ``stop`` keeps the controller stepped from Python.

        Returns
        -------
        xs : ndarray, shape (K + 1, nx)
            Plant state at each instant (fewer rows when ``stop`` ended the run).
        gs : ndarray, shape (K + 1,)
            Total element force at each instant (the damper's not included).
        upad : ndarray, shape (K + n + 2,)
            Actuator commands with ``n + 1`` leading zeros (``u[k]`` at
            ``upad[k + n + 1]``); all zero with a damper.
        damper : DamperRecord or None
            The damper's command, delivered coefficient and extra force at
            each instant (``None`` without a damper).
        """
        engine = self.engine(law)
        if engine == "compiled" and (backstop is not None or stop is None):
            return self._run_loop(t, w, x0, controller, measurement, check_output, law, backstop)
        if engine != "python":
            return self._run_driven(t, w, x0, controller, measurement, check_output, stop)
        return self._run_python(t, w, x0, controller, measurement, check_output, stop)

    def _records(self, rec, n_run: int):
        """:meth:`run`'s return value from the compiled records, their first ``n_run`` instants."""
        xs, gs, upad, d_cmd, d_coef, d_extra = rec
        damper = None if self.damper is None else DamperRecord(d_cmd, d_coef, d_extra).head(n_run)
        if n_run == xs.shape[0]:
            return xs, gs, upad, damper
        return xs[:n_run], gs[:n_run], upad[:n_run + self._held.delay_periods + 1], damper

    def _compiled_parts(self, w, measurement):
        """What both compiled paths pass the stepper: the coded model and its switch count, the delay
        (whole periods, a fractional part or not), the period, the measurement map, the floor and the
        damper's coefficient at rest."""
        held = self._held
        cm, dmw, dmu, is_state = measurement
        meas_map = (np.ascontiguousarray(cm, dtype=float), np.ascontiguousarray(dmw, dtype=float),
                    np.ascontiguousarray(dmu, dtype=float), bool(is_state), bool(np.any(dmu != 0)))
        c_rest = 0.0 if self.damper is None else float(self.damper.c_min_ns_per_m)
        model, n_switch = self._coded
        return (model, n_switch, int(held.delay_periods), bool(held.delay_fraction > 0), float(self._period_s),
                meas_map, np.ascontiguousarray(w, dtype=float), c_rest)

    def _run_driven(self, t, w, x0, controller, measurement, check_output, stop):
        """:meth:`run` with the controller stepped here and each period advanced compiled."""
        from workbench.physics.element_stepper import driven_sample, driven_start

        model, n_switch, n, has_early, T, meas_map, w, c_rest = self._compiled_parts(w, measurement)
        K = t.size - 1
        controller.reset()
        rec, z, dstate, meas_buf = driven_start(model, meas_map, w, np.ascontiguousarray(x0, dtype=float), n,
                                                c_rest, meas_map[1].size)
        xs = rec[0]
        step = controller.step
        for k in range(K + 1):
            meas = meas_buf.copy()
            u = step(meas)
            tu = type(u)
            if not ((tu is float or tu is _FLOAT64) and u - u == 0.0):
                u = check_output(u, k, t[k], meas)
            driven_sample(k, float(u), model, meas_map, w, z, rec, dstate, meas_buf, n, has_early, T, n_switch)
            if stop is not None and stop(xs, k):
                return self._records(rec, k + 1)
        return self._records(rec, K + 1)

    def _run_loop(self, t, w, x0, controller, measurement, check_output, law, backstop):
        """:meth:`run` for a (guarded, held) linear law: the whole loop compiled."""
        from workbench.physics.element_stepper import element_loop
        from workbench.physics.stepper import guard_arguments, law_arguments

        model, n_switch, n, has_early, T, meas_map, w, c_rest = self._compiled_parts(w, measurement)
        lin, every, guard = law
        bound, block = (math.inf, 1 << 62) if backstop is None else (float(backstop[0]), int(backstop[1]))
        controller.reset()
        rec, meas, n_run, status, guard_active = element_loop(
            model, meas_map, w, np.ascontiguousarray(x0, dtype=float), n, has_early, T, n_switch, c_rest,
            *law_arguments(lin, meas_map[1].size), *guard_arguments(guard), int(every), bound, block)
        if guard is not None:
            guard.active_steps = int(guard_active)
        if status == 1:  # raises what the Python loop raises for it, naming the instant
            u = rec[3][n_run] if self.damper is not None else rec[2][n_run + n + 1]
            check_output(float(u), n_run, t[n_run], meas)
        return self._records(rec, n_run)

    def _run_python(self, t, w, x0, controller, measurement, check_output, stop):
        """:meth:`run` in Python: the reference, and the path of a user-defined element."""
        held = self._held
        segs, ce, nz = self._segments, self._ce, self._nz
        nx = x0.size
        K = t.size - 1
        T = self._period_s
        n, frac = held.delay_periods, held.delay_fraction
        upad = np.zeros(K + n + 2)
        xs = np.empty((K + 1, nx))
        gs = np.empty(K + 1)
        damper = self.damper
        if damper is not None:
            d_cmd, d_coef, d_extra = np.empty(K + 1), np.empty(K + 1), np.empty(K + 1)
            c_k = damper.c_min_ns_per_m  # at rest the damper is at its fail-safe coefficient
            lag_decay = SCALAR.lag_decay(T, damper.time_constant_s)
            c_lo, c_hi = damper.c_min_ns_per_m, damper.c_max_ns_per_m
            iv = self._vel_row
        cm, dmw, dmu, is_state = measurement
        meas_floor = w[:, None] * dmw[None, :]
        use_dmu = bool(np.any(dmu != 0))
        has_early = frac > 0
        g_of = self._element_force
        step = controller.step
        controller.reset()
        z = np.zeros(nz)
        z[:nx] = x0
        for k in range(K + 1):
            x = z[:nx]
            xs[k] = x
            y_k = ce[:, :nx] @ x + ce[:, nx] * w[k]
            if damper is not None:
                extra_k = float(damper.extra_force_n(c_k, float(y_k[iv])))
                d_coef[k], d_extra[k] = c_k, extra_k
                g_k = g_of(y_k, 0.0, with_damper=False) if self.elements else 0.0
            else:
                g_k = g_of(y_k, 0.0)
            gs[k] = g_k
            if is_state:
                meas = x.copy()
            else:
                meas = cm @ x + meas_floor[k]
                if use_dmu:
                    meas = meas + dmu * (upad[k] + g_k + (d_extra[k] if damper is not None else 0.0))
            u = step(meas)
            tu = type(u)
            if not ((tu is float or tu is _FLOAT64) and u - u == 0.0):
                u = check_output(u, k, t[k], meas)
            if damper is None:
                upad[k + n + 1] = u
            else:
                d_cmd[k] = u
                cmd = float(SCALAR.clip(u, c_lo, c_hi))
                self._c0, self._cmd = c_k, cmd
            if stop is not None and stop(xs, k):
                rec = None if damper is None else DamperRecord(d_cmd, d_coef, d_extra).head(k + 1)
                return xs[:k + 1], gs[:k + 1], upad[:k + n + 2], rec
            if k == K:
                break
            z = np.empty(nz)
            z[:nx] = x
            z[nx] = w[k]
            z[nx + 1] = (w[k + 1] - w[k]) / T
            forces = (upad[k], upad[k + 1]) if has_early else (upad[k + 1],)
            switching = self._has_switching
            sw = self._switch_values(z) if switching else None
            tau = 0.0  # time since t_k: the damper's lag is a function of it
            for (count, mats), f_act in zip(segs, forces):
                z[nx + 2] = f_act
                for _ in range(count):
                    z_new = self._lawson_step(z, mats, tau)
                    if switching:
                        sw_new = self._switch_values(z_new)
                        if any(a * b < 0 for a, b in zip(sw, sw_new)):
                            z_new = self._split_at_switch(z, sw, sw_new, mats["h"], tau)
                            sw_new = self._switch_values(z_new)
                        sw = sw_new
                    z = z_new
                    tau += mats["h"]
            if damper is not None:
                # The exact first-order response over the period (a convex combination: stays in range).
                c_k = SCALAR.lag_toward(cmd, c_k, lag_decay)
        rec = None if damper is None else DamperRecord(d_cmd, d_coef, d_extra)
        return xs, gs, upad, rec

    def _element_force(self, y: np.ndarray, tau: float, with_damper: bool = True) -> float:
        """Elements' force (and the damper's extra force ``tau`` after the period's start), N."""
        # Python floats: the laws' scalar branches avoid numpy scalar overhead.
        yl = y.tolist()
        outputs = dict(zip(self._element_rows, yl))
        total = 0.0
        try:
            for el in self.elements:
                total += el.force_n(outputs)
        except OverflowError:
            # Python float ** overflows with an exception, not inf: a diverging
            # state; let the NaN reach the result check, which names the channel.
            return math.nan
        if with_damper and self.damper is not None:
            d = self.damper
            c = SCALAR.lag_toward(self._cmd, self._c0, SCALAR.lag_decay(tau, d.time_constant_s))
            total += d.extra_force_n(c, yl[self._vel_row])
        return float(total)

    def _lawson_step(self, z: np.ndarray, mats: dict, tau: float = 0.0) -> np.ndarray:
        """One fourth-order Lawson (integrating-factor) Runge-Kutta sub-step from ``tau`` into the period.

        With ``E = expm(A h)``, ``H = expm(A h / 2)`` and the element force
        ``g`` entering along ``b``: exact for the linear part (``g = 0`` gives
        ``E z``), classical RK4 weights on the transformed nonlinear term.  The
        stages see the time-varying damper coefficient at ``tau``, ``tau + h/2``
        and ``tau + h``.
        """
        g_of = self._element_force
        h = mats["h"]
        nz = z.size
        ne = mats["ce_b"].size
        half = 0.5 * h
        s = mats["stack"] @ z
        ceh_z = s[nz + ne:nz + 2 * ne]
        g1 = g_of(s[nz:nz + ne], tau)
        g2 = g_of(ceh_z + half * g1 * mats["ce_hb"], tau + half)
        g3 = g_of(ceh_z + half * g2 * mats["ce_b"], tau + half)
        g4 = g_of(s[nz + 2 * ne:] + h * g3 * mats["ce_hb"], tau + h)
        return s[:nz] + (h / 6.0) * (g1 * mats["eb"] + 2.0 * (g2 + g3) * mats["hb"] + g4 * mats["b"])

    def _switch_values(self, z: np.ndarray) -> list[float]:
        outputs = dict(zip(self._element_rows, (self._ce @ z).tolist()))
        vals: list[float] = []
        for el in self.elements:
            vals.extend(el.switching_values(outputs))
        return vals

    def _split_at_switch(self, z0: np.ndarray, s0: list[float], s1: list[float], h: float,
                         tau: float = 0.0) -> np.ndarray:
        """Redo a sub-step that crosses a kink or jump of an element force.

        The crossing time is found by the Illinois (modified regula falsi)
        method on the switching value of sub-steps of length ``theta h``; the
        sub-step is then split there, so neither part straddles the kink.  The
        remainder is not checked again (a second event within the same
        sub-step, ~0.1 ms, is not resolved).
        """
        s0, s1 = np.asarray(s0, dtype=float), np.asarray(s1, dtype=float)
        crossing = (s0 * s1 < 0)
        # Earliest crossing by linear estimate.
        est = np.where(crossing, s0 / np.where(crossing, s0 - s1, 1.0), np.inf)
        i = int(np.argmin(est))
        lo, f_lo, hi, f_hi = 0.0, s0[i], 1.0, s1[i]
        z_hi = None
        side = 0
        # Shrink the bracket to 1e-10 of the sub-step; continue from its far
        # end, so the remainder starts on the new side of a jump (a damped
        # stop) and its first RK stage sees the right law.
        # The iteration's arithmetic is the compiled stepper's, in plain Python (one source).
        from workbench.physics.element_stepper import illinois_point, illinois_update

        for _ in range(100):
            if hi - lo <= 1e-10:
                break
            theta = illinois_point(lo, f_lo, hi, f_hi)
            z_theta = self._lawson_step(z0, self._substep_matrices(theta * h), tau)
            lo, f_lo, hi, f_hi, side, moved_hi = illinois_update(lo, f_lo, hi, f_hi, side, theta,
                                                                 self._switch_values(z_theta)[i])
            if moved_hi:
                z_hi = z_theta
        if z_hi is None:  # crossing within 1e-10 of the sub-step end
            return self._lawson_step(z0, self._substep_matrices(h), tau)
        return self._lawson_step(z_hi, self._substep_matrices((1.0 - hi) * h), tau + hi * h)

