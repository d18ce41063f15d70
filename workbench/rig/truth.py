"""The truth simulator: the seat as it really is, with its effects, sensors and saturation.

One implementation serves every place that simulates a real seat: the virtual
rig (:mod:`workbench.rig.virtual`, which writes rig logs), the studies' truths
(:mod:`workbench.study.truths`) and the diagnosis's nonlinear replay
(:mod:`workbench.rig.distortion`).  Its parts:

* :func:`truth_model`: the linear part of the truth, a
  :class:`~workbench.rig.model.RunModel` with the linear effects in it
  (actuator lag and delay, occupant mass and softening, a backrest);
* :class:`Sensors`: what a controller reads, the true signals plus white
  noise and a constant bias per sensor;
* :func:`run_truth`: the per-sample loop. The controller is stepped at its
  own rate on the measured signals; its command is clipped to the actuator's
  force limit (the actuator saturates) and delayed by the actuator; the
  nonlinear effects (friction, end-stops, cushion hardening,
  :mod:`workbench.rig.effects`) act every one of ``M`` sub-steps on top of
  the exact discretisation of the linear part; a run past the simulator's
  divergence bounds is stopped there.  A linear controller (or none) runs
  the whole loop compiled (:mod:`workbench.physics.stepper`); another
  controller on the actuator is stepped from Python, the rest of each sample
  compiled; a semi-active law on the damper, or a duck-typed effect, runs
  the Python loop.  All three are one scheme and agree to rounding.

Conventions are the simulator's: the floor is a triangle hold between samples,
the command a zero-order hold, measurements are taken just before the force
update and recorded outputs just after it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from workbench.errors import InputError
from workbench.human.parameters import VerticalParameters
from workbench.rig.description import RigDescription
from workbench.physics.laws import CUSHION_LAWS, FRICTION_LAWS, SCALAR, delay_substeps, lag_decay, lag_toward, saturate
from workbench.rig.effects import Effect, softening_scale
from workbench.rig.model import INPUT_COLUMN, SIGNAL_ROW, RunModel
from workbench.simulation.multirate import HeldController, compiled_law_of
from workbench.simulation.result import Divergence
from workbench.simulation.settings import DIVERGENCE_FORCE_N, DIVERGENCE_STROKE_M
from workbench.simulation.simulator import check_command
from workbench.validation import finite_number, positive_number

__all__ = [
    "MEASURABLE",
    "SEAT_MEASUREMENTS",
    "Sensors",
    "TruthRun",
    "occupant_for_run",
    "run_truth",
    "substep_map",
    "truth_model",
    "unmeasured_reading",
]

#: What a controller on a truth may read.
MEASURABLE = ("floor_acc", "seat_acc", "head_acc", "stroke", "stroke_vel")
#: What a seat's own controller board can read: MEASURABLE without the head accelerometer a rig
#: puts on its occupant (a seat carries none); what the exports and the semi-active families may name.
SEAT_MEASUREMENTS = ("floor_acc", "seat_acc", "stroke", "stroke_vel")

# Channels a sensor offset is drawn for, in the order the draws are made (kept
# fixed so a seed gives the same record as before the sensors had biases).
_SENSOR_CHANNELS = ("floor_acc", "seat_acc", "head_acc", "stroke", "force", "stroke_vel")


def unmeasured_reading(measurement_names) -> str | None:
    """What the first of ``measurement_names`` outside :data:`SEAT_MEASUREMENTS` is, said for a message
    ("the plant state, which a seat cannot measure"), or ``None`` when a seat measures every one.  The one
    check the exports (``controllers.export.seat_json.check_seat_measurements``) and the virtual rig make.

    Parameters
    ----------
    measurement_names : iterable of str

    Returns
    -------
    str or None
    """
    bad = [m for m in measurement_names if m not in SEAT_MEASUREMENTS]
    if not bad:
        return None
    why = {"state": "the plant state, which a seat cannot measure",
           "head_acc": "'head_acc', the occupant's head acceleration: a seat has no head accelerometer"}
    return why.get(bad[0], f"'{bad[0]}', which a seat does not measure")


@dataclass(frozen=True)
class Sensors:
    """Sensor errors: white Gaussian noise (r.m.s. per sample) and a constant bias.

    The accelerometer bias enters the floor and the seat-frame accelerometers
    with opposite signs, the worst case for a law that integrates their
    difference; the stroke bias is an offset of the stroke sensor's zero.
    """

    acc_noise_mps2: float = 0.0
    """Noise of every accelerometer (floor, seat frame, head), m/s^2."""
    acc_bias_mps2: float = 0.0
    """Bias: + on the floor accelerometer, - on the seat-frame one, m/s^2 (the head's has none)."""
    stroke_noise_m: float = 0.0
    """Noise of the stroke sensor, m (a velocity sensor gets 50 times it, in m/s)."""
    stroke_bias_m: float = 0.0
    """Offset of the stroke sensor, m."""
    force_noise_n: float = 0.0
    """Noise of a force sensor (logged by the virtual rig, read by no controller), N."""

    def __post_init__(self):
        for name in ("acc_noise_mps2", "stroke_noise_m", "force_noise_n"):
            positive_number("sensors", name, getattr(self, name), allow_zero=True)
        for name in ("acc_bias_mps2", "stroke_bias_m"):
            finite_number("sensors", name, getattr(self, name))

    @property
    def exact(self) -> bool:
        """True when every sensor reads the true signal."""
        return not any((self.acc_noise_mps2, self.acc_bias_mps2, self.stroke_noise_m, self.stroke_bias_m))

    def offsets(self, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Per-sample error of every sensor: measured = true + offset.

        Parameters
        ----------
        n : int
            Samples.
        rng : numpy.random.Generator
            Drawn in the order of the channels floor_acc, seat_acc, head_acc,
            stroke, force, stroke_vel.

        Returns
        -------
        dict of str to ndarray
        """
        scale = {"floor_acc": self.acc_noise_mps2, "seat_acc": self.acc_noise_mps2,
                 "head_acc": self.acc_noise_mps2, "stroke": self.stroke_noise_m, "force": self.force_noise_n,
                 "stroke_vel": 50.0 * self.stroke_noise_m}
        bias = {"floor_acc": self.acc_bias_mps2, "seat_acc": -self.acc_bias_mps2, "stroke": self.stroke_bias_m}
        return {name: scale[name] * rng.standard_normal(n) + bias.get(name, 0.0) for name in _SENSOR_CHANNELS}


@dataclass
class TruthRun:
    """What :func:`run_truth` recorded: true signals, commands and measurements, per sample."""

    seat_acc: np.ndarray
    """True seat-frame acceleration (absolute), m/s^2."""
    head_acc: np.ndarray
    """True head acceleration (absolute), m/s^2."""
    stroke: np.ndarray
    """True stroke (frame minus floor), m."""
    stroke_vel: np.ndarray
    """True stroke velocity, m/s."""
    force: np.ndarray
    """Delivered actuator force (after saturation and the actuator), N."""
    force_cmd: np.ndarray
    """Commanded force, N."""
    measured: dict = field(default_factory=dict)
    """``floor_acc``, ``seat_acc``, ``stroke``: what a controller read (before the force update), SI."""
    divergence: Divergence | None = None
    """Where the run crossed a divergence bound (the arrays end just before it), or None."""
    damper_coefficient: np.ndarray | None = None
    """A semi-active seat's delivered damper coefficient, N*s/m (None without one)."""
    damper_force: np.ndarray | None = None
    """A semi-active seat's total damper force on the frame (the ``c_min`` part included), N."""
    damper_command: np.ndarray | None = None
    """The coefficient the semi-active controller commanded, N*s/m (None without one)."""

    @property
    def samples(self) -> int:
        """Samples recorded."""
        return self.force_cmd.size


def occupant_for_run(rig: RigDescription, effects, level_rms_mps2: float) -> VerticalParameters:
    """The occupant a truth simulates: masses scaled, stiffness and damping softened.

    Parameters
    ----------
    rig : RigDescription
    effects : sequence of Effect
    level_rms_mps2 : float
        The run's floor r.m.s., m/s^2 (the magnitude softening depends on).
    """
    h = rig.human.as_dict()
    for eff in effects:
        if eff.name == "occupant-mass":
            for k in ("m1", "m2", "m3", "m4", "m5"):
                h[k] *= eff.parameters["factor"]
        elif eff.name == "occupant-softening":
            s = float(softening_scale(eff.law, eff.parameters["exponent"], level_rms_mps2))
            for k in h:
                if k[0] in "kc":
                    h[k] *= s
    return VerticalParameters(**h)


def truth_model(rig: RigDescription, effects, level_rms_mps2: float) -> RunModel:
    """The linear part of a truth for one run (the linear effects applied to the rig's model)."""
    lag_hz, extra_delay, back = None, 0.0, (0.0, 0.0)
    for eff in effects:
        p = eff.parameters
        if eff.name == "actuator-lag":
            extra_delay = p["delay_s"]
            lag_hz = None if eff.law == "delay-only" else p["bandwidth_hz"]
        elif eff.name == "backrest-contact":
            back = (p["stiffness_n_per_m"], p["damping_ns_per_m"])
    return RunModel.from_rig(rig, human=occupant_for_run(rig, effects, level_rms_mps2),
                             extra_lag_hz=lag_hz, extra_delay_s=extra_delay, backrest=back)


def _diverged(k: int, fs: float, stroke_m: float, command_n: float, delivered_n: float) -> Divergence | None:
    """The divergence at sample ``k`` if a true value is beyond the simulator's bounds, else None."""
    for quantity, value, bound in (("stroke", stroke_m, DIVERGENCE_STROKE_M), ("force_cmd", command_n,
                                   DIVERGENCE_FORCE_N), ("force", delivered_n, DIVERGENCE_FORCE_N)):
        if not abs(value) <= bound:  # nan too
            return Divergence(k / fs, k, quantity, float(value), bound)
    return None


def _controller_every(ctrl, fs: float) -> int:
    """Samples between a controller's steps (it may run at a whole fraction of the rate)."""
    ts = None if ctrl is None else ctrl.sample_time_s
    if ts is None:
        return 1
    ratio = float(ts) * fs
    every = int(round(ratio))
    if every < 1 or abs(ratio - every) > 1e-6 * max(ratio, 1.0):
        raise InputError(f"truth simulator: controller sample time {float(ts):g} s is not a whole multiple of "
                         f"the sample time {1.0 / fs:g} s (rate {fs:g} Hz)")
    return every


def _coded_effects(nonlinear, damper=None, substep_s=0.0):
    """The nonlinear effects (and a semi-active damper) as the compiled stepper's arrays, or None if one
    is not a known law.

    Returns
    -------
    tuple or None
        ``(frame_kind, frame_law, frame_par, cush_law, cush_par)`` of
        :func:`workbench.physics.stepper.truth_loop`; ``None`` for an effect
        that is not an :class:`~workbench.rig.effects.Effect` of a known law (a
        duck-typed one runs through its own ``frame_force_n`` in the Python loop).
        ``frame_par`` has four columns; a damper's row (code
        :data:`~workbench.physics.stepper.FRAME_DAMPER`) is ``(c_min, c_max,
        yield_force_n, substep_s / time_constant_s)``.
    """
    kind, law, par, cush_law, cush_par = [], [], [], [], []
    for e in nonlinear:
        if not isinstance(e, Effect):
            return None
        p = e.parameters
        if e.name == "suspension-friction":
            kind.append(0)
            law.append(FRICTION_LAWS.index(e.law))
            par.append((p["force_n"], p["smoothing_mps"], 0.0, 0.0))
        elif e.name == "end-stop":
            kind.append(1)
            law.append(0)
            par.append((p["travel_m"], p["stiffness_n_per_m"], p["exponent"], 0.0))
        elif e.name == "cushion-hardening":
            cush_law.append(CUSHION_LAWS.index(e.law))
            cush_par.append((p["ratio"], p["exponent"]))
        else:
            return None
    if damper is not None:
        kind.append(2)
        law.append(0)
        par.append((damper.c_min_ns_per_m, damper.c_max_ns_per_m, damper.law_yield_force_n,
                    substep_s / damper.time_constant_s))
    return (np.array(kind, dtype=np.int64), np.array(law, dtype=np.int64),
            np.array(par, dtype=float).reshape(-1, 4), np.array(cush_law, dtype=np.int64),
            np.array(cush_par, dtype=float).reshape(-1, 2))


def substep_map(model: RunModel, fs: float, substeps: int):
    """The truth simulator's exact sub-step of the linear part: floor triangle hold, other inputs held.

    Over ``h = 1 / (fs substeps)``: ``x+ = phi x + g_in[name] u_name + g_slope (w_{j+1} - w_j)``
    for the floor ``w`` rising linearly across the sub-step and every other input held.

    Parameters
    ----------
    model : RunModel
    fs : float
        Sample rate, Hz.
    substeps : int
        Sub-steps per sample.

    Returns
    -------
    phi : ndarray
    g_in : dict of str to ndarray
        Zero-order-hold column of each input (:data:`workbench.rig.model.INPUT_COLUMN`).
    g_slope : ndarray
        Response to the floor's in-step rise.
    """
    h = 1.0 / (fs * max(1, int(substeps)))
    a, cols = model.a, model.b
    nx, nin = a.shape[0], cols.shape[1]
    block = np.zeros((nx + nin + 1, nx + nin + 1))
    block[:nx, :nx] = a
    block[:nx, nx:nx + nin] = cols
    block[nx + INPUT_COLUMN["floor_acc"], nx + nin] = 1.0 / h   # floor slope state (w[j+1]-w[j]) scaled
    ex = scipy.linalg.expm(block * h)
    g = ex[:nx, nx:nx + nin]
    return ex[:nx, :nx], {name: g[:, i] for name, i in INPUT_COLUMN.items()}, ex[:nx, nx + nin]


def lawson_block(model: RunModel, fs: float, substeps: int, phi: np.ndarray) -> np.ndarray:
    """The Lawson-RK4 columns of the compiled stepper's ``step_map`` (:func:`workbench.physics.stepper.lawson_columns`).

    With ``h = 1 / (fs substeps)``, ``H = expm(A h/2)`` and ``B_g`` the frame- and cushion-force input
    columns: the half sub-step map over ``[x, floor_now, floor_next, command]`` (the floor rising to its
    mid-sub-step value), then ``h/2 H B_g``, ``h/2 B_g``, ``h/6 phi B_g``, ``h/6 B_g``.

    Parameters
    ----------
    model : RunModel
    fs : float
        Sample rate, Hz.
    substeps : int
    phi : ndarray
        The full sub-step's ``expm(A h)`` (:func:`substep_map`).

    Returns
    -------
    ndarray, shape (nx, nx + 11)
    """
    M = max(1, int(substeps))
    h = 1.0 / (fs * M)
    half_phi, half_in, half_slope = substep_map(model, fs, 2 * M)
    b_g = model.b[:, [INPUT_COLUMN["frame_force"], INPUT_COLUMN["cushion_force"]]]
    half = np.column_stack([half_phi, half_in["floor_acc"] - 0.5 * half_slope, 0.5 * half_slope,
                            half_in["force_cmd"]])
    return np.hstack([half, 0.5 * h * (half_phi @ b_g), 0.5 * h * b_g, (h / 6.0) * (phi @ b_g), (h / 6.0) * b_g])


def run_truth(model: RunModel, rig: RigDescription, nonlinear, controller, w, fs: float, substeps: int = 4,
              offsets: dict | None = None, force_limit_n: float = math.inf, semi_active=None) -> TruthRun:
    """Run a controller on a truth, one sample at a time.

    Parameters
    ----------
    model : RunModel
        The truth's linear part (:func:`truth_model`).
    rig : RigDescription
        The rig it was built from (the cushion law scales with its ``k1``).
    nonlinear : sequence of Effect
        The nonlinear effects (``effect.is_nonlinear``).
    controller : object or None
        A simulator-compatible controller (``reset``, ``step``,
        ``measurement_names`` from :data:`MEASURABLE`, ``sample_time_s``), or
        ``None`` for a passive run.
    w : ndarray, shape (K,)
        True floor acceleration at the samples, m/s^2.
    fs : float
        Sample rate, Hz.
    substeps : int
        Sub-steps per sample for the nonlinear effects (1 when there are none and the actuator's
        delay is a whole number of samples); the delay is carried to the nearest sub-step.
    offsets : dict, optional
        :meth:`Sensors.offsets` for the samples (the controller reads true +
        offset); exact sensors when omitted.
    force_limit_n : float
        The actuator delivers the command clipped to +-this, N.
    semi_active : SemiActiveDamper, optional
        The seat's controllable damper (``model`` must then be the seat's
        linear part, its damper at ``c_min``: :meth:`RunModel.from_rig` of a
        rig with ``semi_active``).  The controller commands its coefficient;
        the delivered coefficient follows with the exact first-order lag, taken
        at every Runge-Kutta stage's time, and the damper's extra force acts on
        the frame with the nonlinear effects' forces.
        The actuator's command is zero and ``force_limit_n`` does not apply.
        A passive run (``controller=None``) keeps the damper at ``c_min``.

    Returns
    -------
    TruthRun

    Raises
    ------
    InputError
        A measurement the truth does not have, a controller sample time that
        is not a whole number of samples, a non-finite command, a semi-active
        controller without a damper or an active one with it.
    """
    ctrl = controller
    if ctrl is not None:
        check_command(ctrl, semi_active)
    names = () if ctrl is None else tuple(ctrl.measurement_names)
    bad = [m for m in names if m not in MEASURABLE]
    if bad:
        raise InputError(f"truth simulator: controller measurement '{bad[0]}' is not available "
                         f"(a seat measures {', '.join(MEASURABLE)})")
    # A controller may run slower than the truth is sampled: stepped every `every`
    # samples, its command held in between, as on a real rig (the studies' hold).
    every = _controller_every(ctrl, fs)
    if every > 1:
        ctrl = HeldController(ctrl, every, 1.0 / fs)
    damped = semi_active is not None and ctrl is not None
    # Sub-steps: M with a nonlinear effect or a damper, else 1; also M when the actuator's delay is not
    # a whole number of samples, so a linear truth carries the delay at the nonlinear path's resolution
    # h = 1 / (fs M) (one sub-step would round a 5 ms delay at 500 Hz to 4 ms).
    periods = model.delay_s * fs
    fractional_delay = abs(periods - round(periods)) > 1e-9 * max(1.0, periods)
    M = max(1, int(substeps)) if (nonlinear or damped or fractional_delay) else 1
    h = 1.0 / (fs * M)
    nx = model.a.shape[0]
    nin = model.b.shape[1]
    phi, g_in, g_slope = substep_map(model, fs, M)
    # One product per sub-step: x <- step_map @ z, z = [x, step_inputs] (the floor as its
    # value now and next, for the triangle hold; the backrest force is a state feedback, not an input).
    step_inputs = ("floor_now", "floor_next", "force_cmd", "frame_force", "cushion_force")
    step_cols = {"floor_now": g_in["floor_acc"] - g_slope, "floor_next": g_slope, "force_cmd": g_in["force_cmd"],
                 "frame_force": g_in["frame_force"], "cushion_force": g_in["cushion_force"]}
    step_map = np.column_stack([phi] + [step_cols[name] for name in step_inputs])
    c_nl = model.c[[SIGNAL_ROW["stroke"], SIGNAL_ROW["stroke_vel"], SIGNAL_ROW["cushion_compression"]]]
    c_nl_step = c_nl  # what the compiled stepper reads: with the Lawson block, also the stages' projections
    if nonlinear or damped:  # the Lawson-RK4 block the compiled stepper reads where a nonlinear force acts
        lw = lawson_block(model, fs, M, phi)
        step_map = np.hstack([step_map, lw])
        c_nl_step = np.hstack([c_nl, c_nl @ lw[:, :nx + 3], c_nl @ lw[:, nx + 3:nx + 7]])
    # Recorded rows: what a controller may read from the model (MEASURABLE but the floor, which
    # is the input), and the delivered force; one product gives them over [x, the model's inputs].
    readable = MEASURABLE[1:]
    rec = readable + ("delivered_force",)
    rows = [SIGNAL_ROW[s] for s in rec]
    out_map = np.hstack([model.c[rows], model.d[rows]])
    zi = {name: nx + i for name, i in INPUT_COLUMN.items()}
    # How the force acting now enters each readable row.
    d_force = model.d[[SIGNAL_ROW[s] for s in readable], INPUT_COLUMN["force_cmd"]]
    k1 = float(rig.human.k1)  # the cushion law scales with the nominal interface stiffness
    delay_sub = delay_substeps(model.delay_s, h)
    K = w.size
    zero = np.zeros(K)
    off = {m: (offsets or {}).get(m, zero) for m in MEASURABLE}
    # Controller measurement j is column `pick[j]` of MEASURABLE.
    pick = [MEASURABLE.index(m) for m in names]
    off_meas = np.column_stack([off[m] for m in MEASURABLE])
    wj = np.interp(np.arange(K * M + 1) / M, np.arange(K), w)  # triangle hold = linear interpolation
    # Positions in zo and the recorded rows, bound to locals once for the per-sample loop.
    o_floor, o_force, o_frame, o_cush = (zi[name] for name in ("floor_acc", "force_cmd", "frame_force",
                                                               "cushion_force"))
    r_stroke, r_force, r_vel = rec.index("stroke"), rec.index("delivered_force"), rec.index("stroke_vel")
    stroke_bound, force_bound = DIVERGENCE_STROKE_M, DIVERGENCE_FORCE_N
    stop = None
    coded = _coded_effects(nonlinear, semi_active if damped else None, h)
    law, law_every, guard = compiled_law_of(ctrl, len(names))
    if coded is not None and not damped and (ctrl is None or law is not None):
        # A linear controller (or none): the whole loop runs compiled (workbench.physics.stepper).
        from workbench.physics.stepper import STATUS_NONFINITE, guard_arguments, law_arguments, truth_loop

        law_mats = law_arguments(law, len(pick))  # passive (law None): no state, no measurement, command 0
        guard_args = guard_arguments(guard)
        if ctrl is not None:
            ctrl.reset()  # as the loop leaves it: reset, then stepped (here, by the compiled law)
        index = np.array([o_floor - nx, o_force - nx, o_frame - nx, o_cush - nx, r_stroke, r_force], dtype=np.int64)
        y, seen, u, K, status, guard_active = truth_loop(
            np.ascontiguousarray(step_map), np.ascontiguousarray(out_map), np.ascontiguousarray(d_force, dtype=float),
            np.ascontiguousarray(c_nl_step), wj, M, delay_sub, np.ascontiguousarray(off_meas, dtype=float),
            np.asarray(pick, dtype=np.int64), *law_mats, *guard_args, law_every, float(force_limit_n), *coded, k1,
            float(stroke_bound), float(force_bound), index)
        if guard is not None:
            guard.active_steps = int(guard_active)  # as the stepped guard counts them
        if status == STATUS_NONFINITE:
            raise InputError(f"truth simulator: controller returned {u[K]} at sample {K}")
        if K < w.size:
            stop = _diverged(K, fs, y[K, r_stroke], u[K], y[K, r_force])
    elif coded is not None:
        # A non-linear controller (an MPC, a replay, a semi-active law) stepped from Python; the rest compiled.
        from workbench.physics.stepper import STATUS_DIVERGED, driven_damper_step, driven_start, driven_step

        plant = (np.ascontiguousarray(step_map), np.ascontiguousarray(out_map),
                 np.ascontiguousarray(d_force, dtype=float), np.ascontiguousarray(c_nl_step), wj,
                 np.array([o_floor - nx, o_force - nx, o_frame - nx, o_cush - nx, r_stroke, r_force], dtype=np.int64))
        off_c = np.ascontiguousarray(off_meas, dtype=float)
        pick_c = np.asarray(pick, dtype=np.int64)
        c_rest = semi_active.c_min_ns_per_m if damped else 0.0  # at rest the damper is at its fail-safe coefficient
        y, seen, u, state, meas = driven_start(K, M, delay_sub, plant, coded, k1, off_c, pick_c, c_rest)
        ctrl.reset()
        step = ctrl.step
        limit, s_bound, f_bound = float(force_limit_n), float(stroke_bound), float(force_bound)
        if damped:  # a coefficient, not a force: the damper takes it (clipped), the actuator stays at zero
            sa_coef, sa_cmd = np.zeros(K), np.zeros(K)
            c_lo, c_hi = semi_active.c_min_ns_per_m, semi_active.c_max_ns_per_m
            damper_state = state[5]  # [.., .., delivered coefficient at the sample's start, its clipped command]
            for k in range(K):
                uk = step(meas.copy())
                if not math.isfinite(uk):
                    raise InputError(f"truth simulator: controller returned {uk} at sample {k}")
                sa_cmd[k], sa_coef[k] = uk, damper_state[2]
                if driven_damper_step(k, float(SCALAR.clip(float(uk), c_lo, c_hi)), M, delay_sub, s_bound, f_bound,
                                      plant, coded, k1, state, y, seen, u, off_c, pick_c, meas) == STATUS_DIVERGED:
                    stop = _diverged(k, fs, y[k, r_stroke], u[k], y[k, r_force])
                    K = k
                    break
            sa_force = np.asarray(semi_active.force_n(sa_coef, y[:, r_vel]), dtype=float)
        else:
            # A controller with a compiled step (the force MPCs' unconstrained shortcut) runs blocks of samples
            # with it, held between its instants: truth_block(k, every, *driven_step's arguments after uk) ->
            # (the sample it stopped at, status); it stops on an instant the controller must take from Python.
            inner = ctrl.inner if every > 1 else ctrl
            block = getattr(inner, "truth_block", None)
            driven = (M, delay_sub, limit, s_bound, f_bound, plant, coded, k1, state, y, seen, u, off_c, pick_c, meas)
            k, held = 0, 0.0
            while k < K:
                if block is not None:
                    k, status = block(k, every, *driven)
                    if status == STATUS_DIVERGED:
                        stop = _diverged(k, fs, y[k, r_stroke], u[k], y[k, r_force])
                        K = k
                        break
                    if k >= K:
                        break
                    if k % every == 0:  # an instant: the block stops only on one, unless it ran no sample
                        held = inner.step(meas.copy())
                    uk = held  # HeldController's hold; the block holds the force after it itself
                else:
                    uk = step(meas.copy())
                if not math.isfinite(uk):
                    raise InputError(f"truth simulator: controller returned {uk} at sample {k}")
                if driven_step(k, float(uk), *driven) == STATUS_DIVERGED:
                    stop = _diverged(k, fs, y[k, r_stroke], u[k], y[k, r_force])
                    K = k
                    break
                k += 1
    else:  # an effect with its own law (duck-typed): the same scheme, in NumPy
        u = np.zeros(K)
        ucmd_sub = np.zeros(K * M + delay_sub + 1)                  # delivered command acting in sub-step j
        y = np.zeros((K, len(rec)))
        seen = np.zeros((K, len(MEASURABLE)))                         # true values at the measurement instant
        if ctrl is None:
            step = lambda meas: 0.0  # noqa: E731 - a passive run through the loop
        else:
            ctrl.reset()
            step = ctrl.step
        frame_effects = [e for e in nonlinear if e.name != "cushion-hardening"]
        cushion_effects = [e for e in nonlinear if e.name == "cushion-hardening"]
        if damped:
            sa_coef, sa_force, sa_cmd = np.zeros(K), np.zeros(K), np.zeros(K)
            c_lo, c_hi = semi_active.c_min_ns_per_m, semi_active.c_max_ns_per_m
            c_k = c_lo  # at rest the damper is at its fail-safe coefficient
        coef = [0.0, 0.0]  # the damper's (coefficient at the sample's start, command) read by forces()

        def forces(xv, elapsed_substeps):
            """(frame, cushion) force at the state, ``elapsed_substeps`` into the sample (the damper's lag)."""
            s, v, dc = (c_nl @ xv).tolist()
            f_frame = 0.0
            for e in frame_effects:
                f_frame += e.frame_force_n(s, v)
            if damped:
                c_now = lag_toward(coef[1], coef[0], lag_decay(elapsed_substeps * h, semi_active.time_constant_s))
                f_frame += semi_active.extra_force_n(float(c_now), v)
            f_cush = 0.0
            for e in cushion_effects:
                f_cush += float(e.cushion_force_n(dc, k1))
            return np.array([f_frame, f_cush])

        e_in, half, lw = step_map[:, :nx + 3], step_map[:, nx + 5:2 * nx + 8], step_map[:, 2 * nx + 8:]
        hb_half, b_half, eb_sixth, b_sixth = lw[:, 0:2], lw[:, 2:4], lw[:, 4:6], lw[:, 6:8]
        zo = np.zeros(nx + nin)               # [x, the model's inputs (the force acting)]: what out_map reads
        x = np.zeros(nx)
        n_read = len(readable)
        m_floor = MEASURABLE.index("floor_acc")
        m_read = slice(MEASURABLE.index(readable[0]), MEASURABLE.index(readable[-1]) + 1)
        for k in range(K):
            j0 = k * M
            if damped:
                coef[0] = coef[1] = c_k
            g = forces(x, 0.0)
            acting_before = ucmd_sub[j0 - 1] if j0 >= 1 else 0.0
            zo[:nx] = x
            zo[o_floor], zo[o_force], zo[o_frame], zo[o_cush] = wj[j0], ucmd_sub[j0], g[0], g[1]
            # Outputs just after the update need the command of this sample; the
            # measurement just before it differs only by the force acting then.
            yk = out_map @ zo
            seen[k, m_floor] = wj[j0]
            seen[k, m_read] = yk[:n_read] + d_force * (acting_before - zo[o_force])
            uk = step((seen[k] + off_meas[k])[pick])
            if not math.isfinite(uk):
                raise InputError(f"truth simulator: controller returned {uk} at sample {k}")
            uk = float(uk)
            if damped:
                sa_cmd[k], sa_coef[k] = uk, c_k
                sa_force[k] = semi_active.force_n(c_k, float(yk[r_vel]))
                coef[1] = float(SCALAR.clip(uk, c_lo, c_hi))
                uk = 0.0
            u[k] = uk
            # The actuator saturates: it delivers the command clipped to its limit.
            ucmd_sub[j0 + delay_sub:j0 + delay_sub + M] = saturate(uk, force_limit_n)
            if delay_sub == 0:  # the new command acts from this sample on
                zo[o_force] = ucmd_sub[j0]
                yk = out_map @ zo
            y[k] = yk
            if not (abs(yk[r_stroke]) <= stroke_bound and abs(uk) <= force_bound and abs(yk[r_force]) <= force_bound):
                stop = _diverged(k, fs, yk[r_stroke], uk, yk[r_force])
                K = k
                break
            for j in range(j0, j0 + M):
                i = j - j0
                if i > 0:
                    g = forces(x, i)
                zin = np.concatenate([x, (wj[j], wj[j + 1], ucmd_sub[j])])
                ez, hz = e_in @ zin, half @ zin
                g2 = forces(hz + hb_half @ g, i + 0.5)
                g3 = forces(hz + b_half @ g2, i + 0.5)
                g4 = forces(ez + 2.0 * (hb_half @ g3), i + 1.0)
                x = ez + eb_sixth @ g + (2.0 / 3.0) * (hb_half @ (g2 + g3)) + b_sixth @ g4
            if damped:
                c_k = float(lag_toward(coef[1], c_k, lag_decay(M * h, semi_active.time_constant_s)))
    y, seen, u = y[:K], seen[:K], u[:K]
    measured = {m: seen[:, MEASURABLE.index(m)] + off[m][:K] for m in ("floor_acc", "seat_acc", "stroke")}
    true = {name: y[:, i] for i, name in enumerate(rec)}
    extra = {}
    if damped:
        extra = dict(damper_coefficient=sa_coef[:K], damper_force=sa_force[:K], damper_command=sa_cmd[:K])
    elif semi_active is not None:  # a passive run: the damper rests at c_min
        c_rest = np.full(K, semi_active.c_min_ns_per_m)
        extra = dict(damper_coefficient=c_rest,
                     damper_force=np.asarray(semi_active.force_n(c_rest, true["stroke_vel"])))
    return TruthRun(seat_acc=true["seat_acc"], head_acc=true["head_acc"], stroke=true["stroke"],
                    stroke_vel=true["stroke_vel"], force=true["delivered_force"], force_cmd=u, measured=measured,
                    divergence=stop, **extra)
