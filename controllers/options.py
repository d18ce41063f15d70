"""Design options shared by the model-based families (lqr, lqg, the MPCs).

A leaf module: the families import their common options from here, so that
each can declare its option names (:func:`controllers.base.declare_options`)
when it is imported, without importing another family.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from workbench.errors import InputError
from workbench.validation import finite_number, positive_number
from workbench.seat.actuator import DelayedActuator, IdealActuator

from .base import OptionSpec
from .design_model import CostWeights, design_model

__all__ = [
    "COMMON_OPTION_NAMES",
    "COMMON_OPTION_SPECS",
    "NOISE_OPTION_SPECS",
    "ACTIVE_DEFAULTS",
    "DEFAULTS",
    "DEFAULT_NOISE",
    "IDEAL_MODEL_OPTIONS",
    "NOISE_OPTION_NAMES",
    "CommonOptions",
    "pop_common_options",
    "pop_noise_options",
]

#: Noise standard deviations of those sensors (m/s^2, m/s^2, m).
DEFAULT_NOISE = {"floor_acc": 0.02, "seat_acc": 0.1, "stroke": 1e-4}


#: Defaults of the common options (see :class:`CommonOptions`).
DEFAULTS = {"stroke_weight": 0.3, "force_weight": 10.0, "emphasis_weight": 100.0,
            "broadband_psd_m2ps4_per_hz": 0.01, "floor_drift_mps2": 0.05, "floor_drift_time_s": 10.0,
            "force_disturbance_n": 20.0, "force_disturbance_time_s": 3.0,
            "sensor_bias_mps2": 0.05, "sensor_bias_time_s": 1000.0,
            "stroke_lowpass_hz": 0.3, "stroke_lf_weight": 3.0,
            "force_highpass_hz": 10.0, "force_hf_weight": 0.0,
            "design_lag_hz": 0.0, "design_delay_s": 0.0, "seat_weight": 0.0, "floor_lead_s": 0.0}
#: The defaults before the realism issue: the best design on the ideal linear model (SEAT 0.04 on EM1
#: at 500 Hz) but a conditionally stable loop that a saturating actuator, end-stops or friction drive
#: into a limit cycle (benchmarks/realism_acceptance.py).  For comparisons and the front.
IDEAL_MODEL_OPTIONS = {"force_weight": 0.01, "emphasis_weight": 1000.0, "floor_drift_mps2": 0.002,
                       "floor_drift_time_s": 100.0, "force_disturbance_n": 0.0, "sensor_bias_mps2": 0.0,
                       "stroke_lf_weight": 0.0, "force_hf_weight": 0.0, "seat_weight": 0.0, "floor_lead_s": 0.0}
#: The force-commanding families' own defaults (lqg and the MPCs; the semi-active families and the
#: full-information lqr keep DEFAULTS').  ``seat_weight = 100`` prices the Wk-weighted seat-frame
#: acceleration beside the head's: with the head alone in the cost the LQG gives up the seat above
#: the body's resonance, where the head no longer sees it (floor-to-seat |T| 0.19 at 8 Hz, 0.45 at
#: 20 Hz, 3.4 at 100 Hz against the passive seat's 0.15, 0.13, 0.02), which a shock's broadband
#: content then finds: on the notes' 10 cm bump at 8 m/s (10 s) the seat VDV was 2.16 against
#: passive's 1.37 (ideal truth) and 2.68 against 1.62 (realistic).  With 100: 0.375 and 1.175;
#: realistic EM1 SEAT 0.303 -> 0.229 (20 s), and on the robustness map (15 s) every cell stable
#: with no stop contact, worst SEAT 0.623 -> 0.485 (docs/controllers.md, "Shocks").
#: ``floor_lead_s = 0.003``: the filter reads the floor 3 ms ahead, a lead on the floor's path alone (the loop
#: broken at the force keeps its 13.5 ms delay margin).  On the realistic truth's unmodelled 20 Hz, 5 ms actuator
#: the isolating force on a shock comes late; with the lead the shocks study's 10 cm bump goes 0.719 -> 0.681 x
#: passive's VDV and the default study's realistic EM1 SEAT 0.243 -> 0.239, with no case of the shock benchmarks
#: or the sixty-pulse grid crossing passive's VDV or peak either way; the ideal EM1 SEAT 0.130 -> 0.131.  5 ms
#: does more (0.660) but puts two grid pulses' peaks above passive's (docs/controllers.md, "Shocks", twenty-third
#: pass).  Those figures are the lead's alone.
#: ``force_hf_weight = 5`` (on the 10 Hz high-passed force): less loop gain above 10 Hz, where the realistic truth's
#: loop rang at about 14 Hz through its actuator's lag after a pothole; with it two road rides' peaks go below
#: passive's (1.068 -> 0.990, 1.071 -> 0.967) and one grid pulse's, none the other way, and the EM1 SEAT moves
#: 0.131 / 0.239 -> 0.132 / 0.241 (ideal / realistic; the same pass).
ACTIVE_DEFAULTS = {"seat_weight": 100.0, "floor_lead_s": 0.003, "force_hf_weight": 5.0}
#: Options of DEFAULTS that must be > 0 (the others >= 0; force_weight is checked by CostWeights).
_POSITIVE = ("floor_drift_time_s", "force_disturbance_time_s", "sensor_bias_time_s")
#: Names of the common options (:func:`pop_common_options`).
COMMON_OPTION_NAMES = (*DEFAULTS, "stroke_rms_target_m")
#: Names of the sensor-noise options (:func:`pop_noise_options`).
NOISE_OPTION_NAMES = ("floor_noise_mps2", "seat_noise_mps2", "stroke_noise_m")
_W, _LW = OptionSpec("float", 0.0, 1.0e4), OptionSpec("float", 1.0e-4, 1.0e4, "log")
#: Type and search range of every common option (:func:`controllers.base.declare_options`' ``specs``): the
#: weights over eight decades around their defaults (force_weight > 0), the model's levels from 0 to well
#: above what a seat sees, correlation times over their physical decades, the corners inside 0-100 Hz.
COMMON_OPTION_SPECS = {
    "stroke_weight": _LW, "force_weight": _LW, "emphasis_weight": _W, "seat_weight": _W,
    "stroke_lf_weight": _W, "force_hf_weight": _W,
    "broadband_psd_m2ps4_per_hz": OptionSpec("float", 0.0, 1.0), "floor_drift_mps2": OptionSpec("float", 0.0, 1.0),
    "floor_drift_time_s": OptionSpec("float", 0.1, 1.0e3, "log"),
    "force_disturbance_n": OptionSpec("float", 0.0, 500.0),
    "force_disturbance_time_s": OptionSpec("float", 0.01, 100.0, "log"),
    "sensor_bias_mps2": OptionSpec("float", 0.0, 1.0), "sensor_bias_time_s": OptionSpec("float", 1.0, 1.0e5, "log"),
    "stroke_lowpass_hz": OptionSpec("float", 0.0, 10.0), "force_highpass_hz": OptionSpec("float", 0.0, 100.0),
    "design_lag_hz": OptionSpec("float", 0.0, 1.0e3), "design_delay_s": OptionSpec("float", 0.0, 0.1),
    "floor_lead_s": OptionSpec("float", 0.0, 0.05),
    "stroke_rms_target_m": OptionSpec("float", 1.0e-4, 0.3, "log"),
}
#: Type and search range of the sensor-noise options (standard deviations, > 0).
NOISE_OPTION_SPECS = {"floor_noise_mps2": OptionSpec("float", 1.0e-4, 10.0, "log"),
                      "seat_noise_mps2": OptionSpec("float", 1.0e-4, 10.0, "log"),
                      "stroke_noise_m": OptionSpec("float", 1.0e-7, 1.0e-2, "log")}


@dataclass(frozen=True)
class CommonOptions:
    """Options shared by lqr, lqg and the MPCs."""

    stroke_weight: float = DEFAULTS["stroke_weight"]
    """Price of (stroke / (stroke_limit/3))^2 against head_aw^2 in (m/s^2)^2."""
    force_weight: float = DEFAULTS["force_weight"]
    """Price of (force / (force_limit/3))^2 against head_aw^2 in (m/s^2)^2."""
    stroke_rms_target_m: float | None = None
    """When set, ``stroke_weight`` is tuned so the predicted stroke r.m.s. equals it."""
    emphasis_weight: float = DEFAULTS["emphasis_weight"]
    """Price of the 4-6 Hz band-passed head acceleration squared (0: pure Wk head aw, the front's cost)."""
    broadband_psd_m2ps4_per_hz: float = DEFAULTS["broadband_psd_m2ps4_per_hz"]
    """Level of the broadband floor component added to the class in the design model (0: the class alone)."""
    floor_drift_mps2: float = DEFAULTS["floor_drift_mps2"]
    """Standard deviation of the floor accelerometer's bias in the observer model, m/s^2 (0: no bias state,
    and the controller then follows the floor's displacement below the shaping filter's high-pass)."""
    floor_drift_time_s: float = DEFAULTS["floor_drift_time_s"]
    """Correlation time of that bias (first-order Gauss-Markov), s."""
    force_disturbance_n: float = DEFAULTS["force_disturbance_n"]
    """Standard deviation of the force disturbance on the plant's force input in the design model, N
    (friction and other unmodelled forces are estimated and rejected; 0: none)."""
    force_disturbance_time_s: float = DEFAULTS["force_disturbance_time_s"]
    """Its correlation time (first-order Gauss-Markov), s."""
    sensor_bias_mps2: float = DEFAULTS["sensor_bias_mps2"]
    """Standard deviation of a bias state on each accelerometer (floor and seat), m/s^2 (0: none)."""
    sensor_bias_time_s: float = DEFAULTS["sensor_bias_time_s"]
    """Their correlation time, s."""
    stroke_lowpass_hz: float = DEFAULTS["stroke_lowpass_hz"]
    """Corner of the low-passed stroke the cost can price (``stroke_lf_weight``), Hz."""
    stroke_lf_weight: float = DEFAULTS["stroke_lf_weight"]
    """Price of (low-passed stroke / (stroke_limit/3))^2: low-frequency stroke regulation."""
    force_highpass_hz: float = DEFAULTS["force_highpass_hz"]
    """Corner of the high-passed force the cost can price (``force_hf_weight``), Hz."""
    force_hf_weight: float = DEFAULTS["force_hf_weight"]
    """Price of (high-passed force / (force_limit/3))^2: less loop gain above the corner (delay margin)."""
    design_lag_hz: float = DEFAULTS["design_lag_hz"]
    """When > 0 and the context's actuator is ideal, design on a first-order lag of this bandwidth
    (and ``design_delay_s``) instead: a nominal actuator that buys delay margin (0: the context's)."""
    design_delay_s: float = DEFAULTS["design_delay_s"]
    """Delay of that nominal actuator, s (3rd-order Padé in the design model)."""
    floor_lead_s: float = DEFAULTS["floor_lead_s"]
    """The design model's floor accelerometer reads the floor through a first-order lag of this time
    constant, s, so the filter estimates the floor that much ahead of its reading: a lead on the law's floor
    path alone, for an actuator's unmodelled lag (:func:`controllers.design_model.design_model`; 0: none;
    lqg and the MPCs default to :data:`ACTIVE_DEFAULTS`').  Only where the design's actuator is ideal
    (:meth:`floor_lead_for`)."""
    seat_weight: float = DEFAULTS["seat_weight"]
    """Price of the Wk (Wd) weighted seat-frame acceleration squared against head_aw^2: the SEAT
    value's numerator (0: head only; lqg and the MPCs default to :data:`ACTIVE_DEFAULTS`' 100)."""

    @property
    def weights(self) -> CostWeights:
        """The cost weights."""
        return CostWeights(self.stroke_weight, self.force_weight, self.emphasis_weight,
                           self.stroke_lf_weight if self.stroke_lowpass_hz > 0 else 0.0,
                           self.force_hf_weight if self.force_highpass_hz > 0 else 0.0, self.seat_weight)

    def floor_lead_for(self, context) -> float:
        """``floor_lead_s`` where the design's actuator is ideal, else 0: the lead stands in for an actuator lag
        the design does not model, and one designed on a lagging actuator (``design_on``, ``design_lag_hz``)
        has it already."""
        return self.floor_lead_s if isinstance(self.design_context(context).actuator, IdealActuator) else 0.0

    def design_context(self, context):
        """The context the model is built on: the given one, or its nominal lagging actuator."""
        if self.design_lag_hz > 0 and isinstance(context.actuator, IdealActuator):
            return dataclasses.replace(context, actuator=DelayedActuator(bandwidth_hz=self.design_lag_hz,
                                                                         delay_s=self.design_delay_s))
        return context

    def model(self, context, **kwargs):
        """The design model these options ask for (broadband component, emphasis, disturbance, bias states)."""
        return design_model(self.design_context(context),
                            broadband_psd_m2ps4_per_hz=self.broadband_psd_m2ps4_per_hz,
                            emphasis=self.emphasis_weight > 0, floor_drift_mps2=self.floor_drift_mps2,
                            floor_drift_time_s=self.floor_drift_time_s,
                            force_disturbance_n=self.force_disturbance_n,
                            force_disturbance_time_s=self.force_disturbance_time_s,
                            sensor_bias_mps2=self.sensor_bias_mps2, sensor_bias_time_s=self.sensor_bias_time_s,
                            stroke_lowpass_hz=self.stroke_lowpass_hz if self.stroke_lf_weight > 0 else 0.0,
                            force_highpass_hz=self.force_highpass_hz if self.force_hf_weight > 0 else 0.0,
                            floor_lead_s=self.floor_lead_for(context),
                            **({"monitor": ("seat_acc",)} if self.seat_weight > 0 else {}), **kwargs)


def pop_common_options(opts: dict, owner: str, defaults: dict | None = None) -> CommonOptions:
    """Take the common options out of ``opts`` (validated).

    ``defaults`` overrides entries of :data:`DEFAULTS` (the ``lqr`` family
    passes :data:`IDEAL_MODEL_OPTIONS`).

    Raises
    ------
    InputError
        For a weight that is not a finite non-negative number (force: positive),
        or a non-positive stroke target.
    """
    base = {**DEFAULTS, **(defaults or {})}
    values = {name: opts.pop(name, default) for name, default in base.items()}
    target = opts.pop("stroke_rms_target_m", None)
    who = f"controller '{owner}'"
    for name, v in values.items():
        if name in ("stroke_weight", "force_weight", "emphasis_weight"):  # signs checked by CostWeights below
            values[name] = finite_number(who, name, v, kind="option")
        else:
            values[name] = positive_number(who, name, v, allow_zero=name not in _POSITIVE, kind="option")
    try:
        CostWeights(values["stroke_weight"], values["force_weight"], values["emphasis_weight"],
                    values["stroke_lf_weight"], values["force_hf_weight"], values["seat_weight"])
    except InputError as exc:
        raise InputError(f"controller '{owner}': {exc}") from None
    if target is not None:  # None: stroke_weight as given
        target = positive_number(who, "stroke_rms_target_m", target, "m", kind="option")
    return CommonOptions(stroke_rms_target_m=target, **values)


def pop_noise_options(opts: dict, owner: str, context=None, defaults: dict | None = None) -> dict:
    """Take ``floor_noise_mps2``, ``seat_noise_mps2``, ``stroke_noise_m`` out of ``opts``.

    Parameters
    ----------
    opts : dict
    owner : str
    context : DesignContext, optional
        Its ``sensor_noise`` (the noise of a truth designed on, ``design_on``)
        raises a default level it exceeds: the defaults carry margins for model
        error, so a truth's quieter sensors never make the filter trust them more.
        An option given explicitly wins over both.
    defaults : dict, optional
        A family's own default levels (sensor name -> std) in place of :data:`DEFAULT_NOISE`'s.

    Returns
    -------
    dict
        Sensor name -> noise standard deviation (:data:`DEFAULT_NOISE` where not given).

    Raises
    ------
    InputError
        For a level that is not a positive number.
    """
    noise = {**DEFAULT_NOISE, **(defaults or {})}
    for name, std in getattr(context, "sensor_noise", ()) or ():
        if name in noise:
            noise[name] = max(noise[name], float(std))
    for key, name in (("floor_noise_mps2", "floor_acc"), ("seat_noise_mps2", "seat_acc"),
                      ("stroke_noise_m", "stroke")):
        if key in opts:
            noise[name] = positive_number(f"controller '{owner}'", key, opts.pop(key), kind="option")
    return noise
