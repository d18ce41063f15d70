"""The design model every model-based controller is designed from.

One continuous-time linear system, built from a
:class:`workbench.seat.design_context.DesignContext`::

    xi (white, one-sided PSD 1)  ->  shaping filter  ->  floor_acc w
    w, force u                   ->  coupled seat + occupant + actuator plant
    head_acc                     ->  ISO 2631-1 weighting (Wk vertical, Wd fore-aft) -> head_aw

State ``X = [filter, plant, weight, (monitor, ...), (emphasis), (drift),
(force_disturbance), (sensor_bias), (stroke_lowpass), (force_lowpass)]``, each a
named block (a ``control.StateSpace`` with named input and output signals)
joined by signal name (:func:`_assemble`); ``DesignModel.blocks`` maps each
name to its slice of ``X``.  The filters are synthesised in
:mod:`controllers.filters` as cascades of well-scaled second-order sections;
this module assembles them with the plant, the optional disturbance, bias and
cost-shaping states, and the cost.  The whole state is then
diagonally balanced (:func:`scipy.linalg.matrix_balance`) because the occupant
model's ``c1 ~ 1e4 N s/m`` already spreads ``A`` over five decades.  Riccati
and Lyapunov solves on this realisation agree with frequency-domain integrals
of the exact PSD and weighting (tests/test_controllers_design_model.py).

The cost is ``E[head_aw^2 + stroke_weight (stroke / s_ref)^2 + force_weight
(force / F_ref)^2]`` with ``s_ref = stroke_limit / 3`` and ``F_ref =
force_limit / 3``: a weight of 1 prices a stroke r.m.s. of a third of the limit
(a Gaussian stroke then stays inside the stops 99.7 % of the time) like
1 m/s^2 of weighted head acceleration r.m.s.

Noise convention: ``xi`` has intensity ``q = 1/2`` (two-sided PSD 1/2 per Hz),
so a filter ``H`` gives a one-sided output PSD ``|H(j 2 pi f)|^2``, and the
covariance solves ``A P + P A' + q B B' = 0``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg as sla

from workbench.errors import InputError
from workbench.validation import finite_number, positive_number

from .filters import cascade_sections, iso7096_shaping_filter, weighting_filter, with_broadband

__all__ = [
    "NOISE_INTENSITY",
    "CostWeights",
    "DesignModel",
    "DiscreteDesignModel",
    "design_model",
]

#: Intensity of the driving white noise: a one-sided PSD of 1 per Hz.
NOISE_INTENSITY = 0.5
#: Centre and quality factor of the 4-6 Hz emphasis band-pass on head acceleration.
EMPHASIS_CENTRE_HZ = 4.9
EMPHASIS_Q = 2.5


@dataclass(frozen=True)
class CostWeights:
    """Weights of the quadratic cost (see the module docstring for the normalisation)."""

    stroke_weight: float = 1.0
    """Price of (stroke / (stroke_limit/3))^2 against head_aw^2 in (m/s^2)^2 (>= 0)."""
    force_weight: float = 0.01
    """Price of (force / (force_limit/3))^2 against head_aw^2 in (m/s^2)^2 (> 0)."""
    emphasis_weight: float = 0.0
    """Price of the 4-6 Hz band-passed head acceleration squared against head_aw^2 (>= 0;
    needs a model built with ``emphasis=True``)."""
    stroke_lf_weight: float = 0.0
    """Price of (low-passed stroke / (stroke_limit/3))^2 (>= 0; needs a model built with
    ``stroke_lowpass_hz > 0``)."""
    force_hf_weight: float = 0.0
    """Price of (high-passed force / (force_limit/3))^2 (>= 0; needs a model built with
    ``force_highpass_hz > 0``)."""
    seat_weight: float = 0.0
    """Price of the weighted seat-frame acceleration squared, ``seat_aw^2``, against head_aw^2 (>= 0;
    needs a model built with ``monitor=("seat_acc",)``): the numerator of the SEAT value."""

    def __post_init__(self):
        for name in ("stroke_weight", "force_weight", "emphasis_weight", "stroke_lf_weight", "force_hf_weight",
                     "seat_weight"):
            v = finite_number("cost weights", name, getattr(self, name))
            if v < 0:
                raise InputError(f"cost weights: {name} = {v:g} is negative: the cost would not be "
                                 f"positive semidefinite")
        if self.force_weight <= 0:
            raise InputError("cost weights: force_weight must be > 0 (the force cost must be positive definite)")


@dataclass(frozen=True)
class DiscreteDesignModel:
    """The design model sampled at the controller rate (zero-order hold on the force).

    Attributes are exact: ``ad = expm(A T)``, ``bd`` the held-force integral,
    ``noise_cov`` the covariance of the sampled process noise (Van Loan) and
    ``cost_q, cost_n, cost_r`` the sampled integral cost with its cross term.
    """

    model: "DesignModel"
    """The continuous model."""
    period_s: float
    """Sample time T, s."""
    ad: np.ndarray
    """State transition over one period."""
    bd: np.ndarray
    """Force (N, held) to state, shape (n, 1)."""
    noise_cov: np.ndarray
    """Covariance of the process noise over one period."""
    cost_q: np.ndarray = field(repr=False)
    """State weight of the sampled cost."""
    cost_n: np.ndarray = field(repr=False)
    """Cross weight (state, force) of the sampled cost, shape (n, 1)."""
    cost_r: np.ndarray = field(repr=False)
    """Force weight of the sampled cost, shape (1, 1)."""


@dataclass(frozen=True)
class DesignModel:
    """Continuous augmented model ``X' = A X + B_u u + B_xi xi`` with named output rows.

    Build it with :func:`design_model`.  It is a python-control system
    (:attr:`system`); :attr:`a`, :attr:`b_force`, :attr:`b_noise` and
    :attr:`rows` are its matrices split by input and output name.  States are
    scaled (balanced, ``X = diag(scale) Xs``); the matrices act on the scaled
    state.
    """

    context: object
    """The :class:`~workbench.seat.design_context.DesignContext`."""
    system: control.StateSpace = field(repr=False)
    """The model on the scaled state: inputs the white noises (``xi_*``, each of intensity
    :data:`NOISE_INTENSITY`) then ``force`` (N); one output per row (head_aw, stroke, force, floor_acc,
    every plant output, the monitor, emphasis, disturbance, bias, low- and high-pass outputs); states
    labelled ``block_state``."""
    scale: np.ndarray = field(repr=False)
    """The balancing: unscaled state = ``scale * X``, shape (n,)."""
    blocks: dict = field(repr=False)
    """Block name ('filter', 'plant', 'weight', 'monitor', ...) -> slice of X."""
    weighting: str = "Wk"
    """The ISO 2631-1 weighting on head acceleration."""

    def __reduce__(self):
        # python-control 0.10's StateSpace does not pickle (a lambda in its __init__): carry its matrices
        # and labels, so a design still crosses to a worker process.
        sys = self.system
        parts = ((np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C), np.asarray(sys.D)),
                 (list(sys.input_labels), list(sys.output_labels), list(sys.state_labels), sys.name))
        return _rebuild_design_model, (self.context, parts, self.scale, self.blocks, self.weighting)

    @functools.cached_property
    def a(self) -> np.ndarray:
        """State matrix, shape (n, n)."""
        return np.asarray(self.system.A, float)

    @functools.cached_property
    def b_force(self) -> np.ndarray:
        """Force input (N) column, shape (n, 1)."""
        return np.asarray(self.system.B, float)[:, [self.system.input_labels.index("force")]]

    @functools.cached_property
    def b_noise(self) -> np.ndarray:
        """White-noise input columns, shape (n, n_noise), each of intensity :data:`NOISE_INTENSITY`."""
        force = self.system.input_labels.index("force")
        return np.delete(np.asarray(self.system.B, float), force, axis=1)

    @functools.cached_property
    def rows(self) -> dict:
        """Output name -> (c row (n,), force feedthrough d): the system's outputs by name."""
        c, d = np.asarray(self.system.C, float), np.asarray(self.system.D, float)
        force = self.system.input_labels.index("force")
        return {name: (c[i], float(d[i, force])) for i, name in enumerate(self.system.output_labels)}

    @functools.cached_property
    def plant_state_rows(self) -> np.ndarray:
        """Rows giving the (unscaled) plant state from X, shape (n_plant, n)."""
        return np.eye(self.n_states)[self.blocks["plant"]] * self.scale[None, :]

    @property
    def n_states(self) -> int:
        """Number of states of X."""
        return self.a.shape[0]

    @property
    def stroke_limit_m(self) -> float:
        """|stroke| <= this, m."""
        return float(self.context.stroke_limit_m)

    @property
    def force_limit_n(self) -> float:
        """|force| <= this, N."""
        return float(self.context.force_limit_n)

    def row(self, name: str) -> tuple[np.ndarray, float]:
        """(c, d) of an output ``c X + d u``.

        Raises
        ------
        InputError
            For an unknown name.
        """
        if name not in self.rows:
            raise InputError(f"design model: no output '{name}' (outputs: {', '.join(self.rows)})")
        return self.rows[name]

    def performance(self, weights: CostWeights) -> tuple[np.ndarray, np.ndarray]:
        """Performance output ``z = Cz X + Dz u`` whose ``E[z'z]`` is the cost.

        Returns
        -------
        cz : ndarray, shape (m, n)
            Rows head_aw, stroke, force, then (when their weight is > 0) the
            4-6 Hz emphasis, the low-passed stroke, the high-passed force, the seat aw.
        dz : ndarray, shape (m, 1)
        """
        s_ref = self.stroke_limit_m / 3.0
        f_ref = self.force_limit_n / 3.0
        rows = [(self.rows["head_aw"], 1.0),
                (self.rows["stroke"], math.sqrt(weights.stroke_weight) / s_ref),
                (self.rows["force"], math.sqrt(weights.force_weight) / f_ref)]
        if weights.emphasis_weight > 0:
            if "head_emphasis" not in self.rows:
                raise InputError("design model: emphasis_weight > 0 needs a model built with emphasis=True")
            rows.append((self.rows["head_emphasis"], math.sqrt(weights.emphasis_weight)))
        if weights.stroke_lf_weight > 0:
            if "stroke_lf" not in self.rows:
                raise InputError("design model: stroke_lf_weight > 0 needs a model built with stroke_lowpass_hz > 0")
            rows.append((self.rows["stroke_lf"], math.sqrt(weights.stroke_lf_weight) / s_ref))
        if weights.force_hf_weight > 0:
            if "force_hf" not in self.rows:
                raise InputError("design model: force_hf_weight > 0 needs a model built with force_highpass_hz > 0")
            rows.append((self.rows["force_hf"], math.sqrt(weights.force_hf_weight) / f_ref))
        if weights.seat_weight > 0:
            if "seat_aw" not in self.rows:
                raise InputError("design model: seat_weight > 0 needs a model built with monitor=('seat_acc',)")
            rows.append((self.rows["seat_aw"], math.sqrt(weights.seat_weight)))
        cz = np.vstack([r[0] * g for r, g in rows])
        dz = np.array([[r[1] * g] for r, g in rows])
        return cz, dz

    def continuous_cost(self, weights: CostWeights) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Q, N, R)`` of the continuous cost ``E[X'QX + 2X'Nu + u'Ru]``."""
        cz, dz = self.performance(weights)
        return cz.T @ cz, cz.T @ dz, dz.T @ dz

    def discretise(self, rate_hz: float, weights: CostWeights) -> DiscreteDesignModel:
        """Exact sampled model and cost at ``rate_hz`` (force held over each period).

        Parameters
        ----------
        rate_hz : float
            Controller rate, Hz.
        weights : CostWeights

        Returns
        -------
        DiscreteDesignModel
        """
        rate = positive_number("design model", "controller rate_hz", rate_hz)
        t = 1.0 / rate
        n = self.n_states
        if t * np.max(np.abs(np.linalg.eigvals(self.a))) < 1e-6 or rate > 1e5:
            raise InputError(f"design model: controller rate {rate:g} Hz is nonsense for this plant")
        # Force hold: expm of [[A, B], [0, 0]].
        m = np.zeros((n + 1, n + 1))
        m[:n, :n], m[:n, n:] = self.a, self.b_force
        e = sla.expm(m * t)
        ad, bd = e[:n, :n], e[:n, n:]
        # Process noise: the integral of e^(A s) q G G' e^(A' s) over the period.
        g = self.b_noise
        qd = _held_integral(self.a.T, NOISE_INTENSITY * (g @ g.T), t)
        # Sampled cost: integral of [X;u]' Qc [X;u] over the period with u held.
        cz, dz = self.performance(weights)
        czu = np.hstack([cz, dz])
        w = _held_integral(m, czu.T @ czu, t)
        return DiscreteDesignModel(self, t, ad, bd, qd, w[:n, :n], w[:n, n:], w[n:, n:])


#: Largest |eigenvalue| x period at which :func:`_held_integral` takes Van Loan's
#: exponential over the whole period: its off-diagonal block carries e^(-F' T),
#: which grows as e^(|lambda| T) for a fast stable mode (e^20 ~ 5e8, so about 1e-7
#: of the result's scale is lost to rounding at this bound).
VAN_LOAN_DIRECT_LIMIT = 20.0


def _held_integral(f: np.ndarray, q: np.ndarray, t: float) -> np.ndarray:
    """The integral of ``e^(F' s) q e^(F s)`` over ``0 <= s <= t`` (symmetric).

    Van Loan's method: ``expm([[-F', q], [0, F]] h)`` gives ``e^(F h)`` and
    ``e^(-F' h)`` times the integral over ``[0, h]``.  A mode much faster than
    the period (a delay-only actuator's lag at 50 x the controller rate, 2 pi x
    25 kHz at 500 Hz: |lambda| T ~ 300) overflows the growing block (e^300), so
    past :data:`VAN_LOAN_DIRECT_LIMIT` the period is split into ``2^k`` equal
    parts with ``|lambda| h <= 1`` and the integral doubled back up exactly:
    ``W(2h) = W(h) + e^(F' h) W(h) e^(F h)`` (scaling and squaring, as
    ``expm`` itself does).  Below the limit the answer is the direct one, bit
    for bit.
    """
    n = f.shape[0]
    speed = float(np.max(np.abs(np.linalg.eigvals(f)))) * t if n else 0.0
    k = 0 if speed <= VAN_LOAN_DIRECT_LIMIT else int(np.ceil(np.log2(speed)))
    h = t / 2.0 ** k
    vc = np.zeros((2 * n, 2 * n))
    vc[:n, :n] = -f.T
    vc[:n, n:] = q
    vc[n:, n:] = f
    ec = sla.expm(vc * h)
    e = ec[n:, n:]
    w = e.T @ ec[:n, n:]
    for _ in range(k):
        w = w + e.T @ w @ e
        e = e @ e
    return 0.5 * (w + w.T)


def _rebuild_design_model(context, parts, scale, blocks, weighting) -> DesignModel:
    """A :class:`DesignModel` from what its ``__reduce__`` carries (unpickling)."""
    (a, b, c, d), (inputs, outputs, states, name) = parts
    system = control.ss(a, b, c, d, inputs=inputs, outputs=outputs, states=states, name=name)
    return DesignModel(context=context, system=system, scale=scale, blocks=blocks, weighting=weighting)


def design_model(context, *, shaping: control.StateSpace | None = None, human=None,
                 monitor: tuple[str, ...] = (), broadband_psd_m2ps4_per_hz: float = 0.0,
                 emphasis: bool = False, floor_drift_mps2: float = 0.0,
                 floor_drift_time_s: float = 100.0, force_disturbance_n: float = 0.0,
                 force_disturbance_time_s: float = 0.1, sensor_bias_mps2: float = 0.0,
                 sensor_bias_time_s: float = 1000.0, stroke_lowpass_hz: float = 0.0,
                 force_highpass_hz: float = 0.0, floor_lead_s: float = 0.0) -> DesignModel:
    """Build the design model of a design context.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
        Axis, occupant, seat, actuator, input class and level, limits.
    shaping : control.StateSpace, optional
        Floor shaping filter (white noise of one-sided PSD 1 -> floor acc);
        default: the exact filter of the context's ISO 7096 class and level.
        Give :func:`controllers.filters.fit_shaping_filter` of a recorded floor signal here.
    human : optional
        Occupant that replaces the context's (for robustness studies).
    monitor : tuple of str
        Plant outputs to weight and carry as extra states for analysis only
        (``"seat_acc"`` gives ``seat_aw`` for the SEAT value).
    broadband_psd_m2ps4_per_hz : float
        When > 0, add :func:`controllers.filters.with_broadband`'s component of this level to the
        floor model (the controllers' default; the front uses the class alone).
    emphasis : bool
        Add the output ``head_emphasis``: head acceleration through a
        second-order band-pass centred on 4.9 Hz (Q = 2.5, so about 4-6 Hz),
        priced by ``CostWeights.emphasis_weight``.
    floor_drift_mps2 : float
        When > 0, add a slow floor-acceleration component ``b`` (first-order
        Gauss-Markov, stationary standard deviation ``floor_drift_mps2``,
        correlation time ``floor_drift_time_s``): the offset and drift a real
        floor accelerometer signal has.  It is part of ``floor_acc`` and acts
        on the plant, so the cost sees energy down to DC; without it the
        shaping filter's high-pass leaves the regulator free to cancel the
        seat spring (stroke following the floor's displacement) and the
        estimator free to double-integrate the floor signal.  Its level is far
        below any ISO 7096 class above 0.3 Hz (the PSD is
        ``4 sigma^2 tau / (1 + (2 pi f tau)^2)``).
    floor_drift_time_s : float
        Correlation time of that component, s (> 0).
    force_disturbance_n : float
        When > 0, add a force disturbance ``d`` on the plant's force input
        (first-order Gauss-Markov, standard deviation ``force_disturbance_n``,
        correlation time ``force_disturbance_time_s``): the command the plant
        feels is ``u + d``.  Friction, a spring preload and any unmodelled
        slow force are estimated as ``d`` (``seat_acc`` and ``stroke`` see it)
        and the regulator rejects them instead of integrating them into a
        stroke drift.  Output ``force_disturbance`` reads it.
    force_disturbance_time_s : float
        Its correlation time, s (> 0).
    sensor_bias_mps2 : float
        When > 0, add a bias state on each accelerometer measurement
        (``floor_acc`` and ``seat_acc``: Gauss-Markov, this standard deviation,
        correlation time ``sensor_bias_time_s``).  A bias enters the
        measurement rows only: the plant and the cost never feel it, so the
        filter can explain a constant offset without moving the seat.
        Outputs ``floor_acc_bias`` and ``seat_acc_bias`` read them; the
        ``floor_acc`` and ``seat_acc`` rows are the measurements (bias included).
    sensor_bias_time_s : float
        Their correlation time, s (> 0).
    stroke_lowpass_hz : float
        When > 0, add the output ``stroke_lf``: the stroke through a
        first-order low-pass of this corner (Hz), priced by
        ``CostWeights.stroke_lf_weight``: low-frequency stroke regulation
        (keeps the seat centred against slow forces) without stiffening the
        suspension in the band the occupant feels.
    force_highpass_hz : float
        When > 0, add the output ``force_hf``: the force command through a
        first-order high-pass of this corner (Hz), priced by
        ``CostWeights.force_hf_weight``: loop gain rolled off above the
        corner, so an unmodelled actuator lag and delay (and the gain drop of
        a saturating actuator) keep the loop stable.
    floor_lead_s : float
        When > 0, the model's floor accelerometer reads the floor through a
        first-order lag of this time constant (s): ``floor_acc`` the
        controller reads is ``floor_acc / (1 + tau s)`` of the floor the plant
        feels.  A filter designed on it inverts the lag, so it estimates the
        floor about ``tau`` ahead of the reading: a ``(1 + tau s)`` lead on the
        law's floor path alone, rolled off where the reading's noise takes
        over.  Why: an actuator's unmodelled lag and delay make the force that
        isolates the seat from a shock arrive late; the floor is exogenous (no
        force of the seat moves it), so a lead on its path leaves the loop
        broken at the force as it was (docs/controllers.md, "Shocks",
        twenty-third pass).

    Returns
    -------
    DesignModel
    """
    if shaping is None:
        shaping = iso7096_shaping_filter(context.input_name, context.input_level)
    if broadband_psd_m2ps4_per_hz:
        shaping = with_broadband(shaping, broadband_psd_m2ps4_per_hz)
    if human is not None:
        context = dataclasses.replace(context, human=human)
    plant = context.plant(pade=True)
    weighting = "Wk" if context.axis == "vertical" else "Wd"
    outs = list(plant.output_labels)
    for name in monitor:
        if name not in outs:
            raise InputError(f"design model: monitor output '{name}' is not a plant output")
    if np.any(np.asarray(shaping.D) != 0):
        raise InputError("design model: the shaping filter must be strictly proper (white noise has no finite r.m.s.)")
    floor_drift_mps2 = positive_number("design model", "floor_drift_mps2", floor_drift_mps2, "m/s^2",
                                       allow_zero=True)
    if floor_drift_mps2 > 0:
        tau_b = positive_number("design model", "floor_drift_time_s", floor_drift_time_s)
    force_disturbance_n, sensor_bias_mps2, stroke_lowpass_hz, force_highpass_hz = (
        positive_number("design model", key, value, unit, allow_zero=True)
        for key, value, unit in (("force_disturbance_n", force_disturbance_n, "N"),
                                 ("sensor_bias_mps2", sensor_bias_mps2, "m/s^2"),
                                 ("stroke_lowpass_hz", stroke_lowpass_hz, "Hz"),
                                 ("force_highpass_hz", force_highpass_hz, "Hz")))
    floor_lead_s = positive_number("design model", "floor_lead_s", floor_lead_s, "s", allow_zero=True)
    if force_disturbance_n > 0:
        tau_d = positive_number("design model", "force_disturbance_time_s", force_disturbance_time_s, "s")
    if sensor_bias_mps2 > 0:
        tau_s = positive_number("design model", "sensor_bias_time_s", sensor_bias_time_s, "s")

    # The blocks, each a named system; _assemble joins equal signal names.  Their order is
    # the order of the states of X.  Signals: the white noises xi_*, the force command "force", the
    # floor acceleration "floor_acc" the plant feels (the class's "floor_class" plus the slow "drift"),
    # the force the plant feels "plant_force" (the command plus "force_disturbance"), the plant's
    # outputs under their own names, and what is built on them.
    noise = [f"xi_floor[{k}]" for k in range(shaping.ninputs)]
    blocks = [_block("filter", shaping, noise, ["floor_class"])]
    floor_parts, force_parts = ["floor_class"], ["force"]
    blocks.append(_block("plant", plant, ["floor_acc", "plant_force"], outs))
    blocks.append(_block("weight", weighting_filter(weighting), ["head_acc"], ["head_aw"]))
    read = ["head_aw"]  # the filtered outputs, read as rows of the model
    for j, name in enumerate(monitor):
        read.append(name.replace("_acc", "") + "_aw")
        blocks.append(_block("monitor" if j == 0 else f"monitor{j}", weighting_filter(weighting), [name],
                             [read[-1]]))
    if emphasis:
        w0, qf = 2.0 * math.pi * EMPHASIS_CENTRE_HZ, EMPHASIS_Q
        band = cascade_sections([(np.array([w0 / qf, 0.0]), np.array([1.0, w0 / qf, w0 * w0]))])
        blocks.append(_block("emphasis", band, ["head_acc"], ["head_emphasis"]))
        read.append("head_emphasis")
    extra = []  # the other outputs the blocks add, read as rows
    if floor_drift_mps2 > 0:
        blocks.append(_gauss_markov("drift", ["drift"], floor_drift_mps2, tau_b))
        noise.append("xi_drift")
        floor_parts.append("drift")
    if force_disturbance_n > 0:
        blocks.append(_gauss_markov("force_disturbance", ["force_disturbance"], force_disturbance_n, tau_d))
        noise.append("xi_force_disturbance")
        force_parts.append("force_disturbance")
        extra.append("force_disturbance")
    measured = {}
    floor_read = "floor_acc"  # the floor signal the floor accelerometer reads (before its bias)
    if floor_lead_s > 0:
        # floor_read' = (floor_acc - floor_read) / tau: the reading lags the floor the plant feels
        blocks.append(_first_order("floor_sensor", 1.0 / floor_lead_s, "floor_acc", "floor_acc_read"))
        floor_read = measured["floor_acc"] = "floor_acc_read"
    if sensor_bias_mps2 > 0:
        # Measurement-only states: they enter the two accelerometer readings, never the plant, a filter
        # or the cost (which all take the true signals).
        biases = ["floor_acc_bias", "seat_acc_bias"]
        blocks.append(_gauss_markov("sensor_bias", biases, sensor_bias_mps2, tau_s))
        noise += ["xi_" + b for b in biases]
        extra += biases
        for name, reading in (("floor_acc", floor_read), ("seat_acc", "seat_acc")):
            measured[name] = name + "_measured"
            blocks.append(control.summing_junction([reading, name + "_bias"], name + "_measured"))
    if stroke_lowpass_hz > 0:
        # stroke_lf' = wl (stroke - stroke_lf)
        blocks.append(_first_order("stroke_lowpass", 2.0 * math.pi * stroke_lowpass_hz, "stroke", "stroke_lf"))
        extra.append("stroke_lf")
    if force_highpass_hz > 0:
        # x_h' = wh (u - x_h) is the force low-passed; force_hf = u - x_h.
        blocks.append(_first_order("force_lowpass", 2.0 * math.pi * force_highpass_hz, "force", "force_hf",
                                   high_pass=True))
        extra.append("force_hf")
    blocks.append(control.summing_junction(floor_parts, "floor_acc"))
    blocks.append(control.summing_junction(force_parts, "plant_force"))

    # The rows: the floor, every plant output and what the blocks add; a measurement reads its bias.
    signal_of = {name: measured.get(name, name) for name in [*read, "floor_acc", *outs, *extra]}
    signals = list(signal_of.values())
    model, slices = _assemble(blocks, noise + ["force"], signals)
    a, b, c, d = (np.asarray(m, float) for m in (model.A, model.B, model.C, model.D))
    n_noise = len(noise)
    if np.any(d[:, :n_noise] != 0):
        raise InputError("design model: an output reads the white noise directly")
    bx, bu = b[:, :n_noise], b[:, n_noise:]
    rows = {name: (c[signals.index(sig)], float(d[signals.index(sig), n_noise])) for name, sig in signal_of.items()}
    rows["force"] = (np.zeros(a.shape[0]), 1.0)
    # Diagonal balancing (a similarity X = D Xs) so rows and columns of A have
    # comparable norms; everything is expressed on the scaled state.
    _, (scale, _) = sla.matrix_balance(a, permute=False, separate=True)
    dinv = 1.0 / scale
    a_s = (a * dinv[:, None]) * scale[None, :]
    system = control.ss(a_s, np.hstack([bx, bu]) * dinv[:, None], np.array([c * scale for c, _ in rows.values()]),
                        np.array([[0.0] * n_noise + [d] for _, d in rows.values()]), inputs=noise + ["force"],
                        outputs=list(rows), states=list(model.state_labels), name="design_model")
    return DesignModel(context=context, system=system, scale=scale, blocks=slices, weighting=weighting)


def _block(name: str, sys, inputs: list[str], outputs: list[str]) -> control.StateSpace:
    """``sys`` (its realisation unchanged) as a block called ``name`` with named input and output signals."""
    return control.ss(*(np.asarray(m, float) for m in (sys.A, sys.B, sys.C, sys.D)), inputs=inputs,
                      outputs=outputs, name=name)


def _first_order(name: str, corner_rad_s: float, signal: str, output: str, *,
                 high_pass: bool = False) -> control.StateSpace:
    """One state ``x' = w (u - x)`` on ``signal``, read as ``output``: ``x`` (the low-pass) or ``u - x``
    (``high_pass``)."""
    w = corner_rad_s
    c, d = (-1.0, 1.0) if high_pass else (1.0, 0.0)
    return _block(name, control.ss([[-w]], [[w]], [[c]], [[d]]), [signal], [output])


def _gauss_markov(name: str, outputs: list[str], sigma: float, tau: float) -> control.StateSpace:
    """First-order Gauss-Markov states ``x' = -x / tau + g xi``, one per output, each read as that output.

    With the white noise of intensity :data:`NOISE_INTENSITY` the stationary variance is
    ``NOISE_INTENSITY g^2 tau / 2``, so ``g = sigma sqrt(2 / (q tau))`` gives the standard deviation ``sigma``.
    """
    k = len(outputs)
    g = sigma * math.sqrt(2.0 / (NOISE_INTENSITY * tau))
    return control.ss(-np.eye(k) / tau, g * np.eye(k), np.eye(k), np.zeros((k, k)),
                      inputs=["xi_" + o for o in outputs], outputs=outputs, name=name)


def _assemble(blocks: list[control.StateSpace], inputs: list[str],
              outputs: list[str]) -> tuple[control.StateSpace, dict]:
    """Join named blocks by signal name: each block input reads the external input or the one block output of its name.

    What ``control.interconnect(blocks, inplist=inputs, outlist=outputs)`` builds, in closed form rather
    than by its numerical linearisation (which takes 4x the time of the whole design model and doubles
    an LQG design: 0.23 -> 0.45 s).  The states are the blocks' in their order, labelled
    ``block_state``.  With the block-diagonal ``A, B, C, D`` of all blocks, ``u = L y + M w`` (``w`` the
    external inputs) and ``y = C x + D u``, so ``y = (I - D L)^-1 (C x + D M w)`` (no algebraic loop:
    ``D L`` is nilpotent).

    Raises
    ------
    InputError
        A signal no block produces and no input names, or one that two blocks produce.
    """
    source = {}
    for blk in blocks:
        for label in blk.output_labels:
            if label in source or label in inputs:
                raise InputError(f"design model: signal '{label}' has two sources")
            source[label] = len(source)
    a, b, c, d = (sla.block_diag(*(np.asarray(getattr(blk, k), float) for blk in blocks)) for k in "ABCD")
    reads = [label for blk in blocks for label in blk.input_labels]
    feed_y, feed_w = np.zeros((len(reads), len(source))), np.zeros((len(reads), len(inputs)))
    for j, label in enumerate(reads):
        if label in source:
            feed_y[j, source[label]] = 1.0
        elif label in inputs:
            feed_w[j, inputs.index(label)] = 1.0
        else:
            raise InputError(f"design model: signal '{label}' has no source")
    solve = np.linalg.inv(np.eye(len(source)) - d @ feed_y)
    cy, dy = solve @ c, solve @ d @ feed_w          # y = cy x + dy w
    a_all = a + b @ feed_y @ cy
    b_all = b @ feed_w + b @ feed_y @ dy
    pick = [source[label] for label in outputs]
    states = [f"{blk.name}_{label}" for blk in blocks for label in blk.state_labels]
    slices, start = {}, 0
    for blk in blocks:
        if blk.nstates:
            slices[blk.name] = slice(start, start + blk.nstates)
            start += blk.nstates
    return (control.ss(a_all, b_all, cy[pick], dy[pick], inputs=list(inputs), outputs=list(outputs), states=states),
            slices)
