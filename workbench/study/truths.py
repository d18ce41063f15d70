"""Truths: the seat as it really is, beside the design model a study's controllers are designed on.

A study's cases are controller x input x occupant x truth.  A truth is the
design model (``ideal``) or the design model with the effects of the virtual
rig (:mod:`workbench.rig.effects`, spelt as ``workbench rig simulate
--effect``), sensor errors and an actuator that saturates.  Every non-ideal
truth runs on the one truth simulator, :func:`workbench.rig.truth.run_truth`,
that the virtual rig and the diagnosis use too; the ideal one runs on the
simulator's exact fast path, as every study did before truths existed.

Study-file form (``docs/studies.md``)::

    [[truths]]
    name = "realistic"
    preset = "realistic"      # "ideal" | "realistic"; the keys below override the preset's
    effects = ["suspension-friction:force_n=80"]   # replaces the preset's friction, keeps its other effects
    without = ["end-stop"]                          # drops one of the preset's effects by name
    sensors = { acc_noise_mps2 = 0.02, acc_bias_mps2 = 0.02, stroke_noise_m = 1e-4, stroke_bias_m = 0.0 }
    force_limit_n = 1000.0
    # diagnosis = "rig/diagnosis.json"   # instead of effects: the best candidate of a diagnosis

The composition rule (one rule, everywhere a truth is resolved or run):

* **effects are merged by name.**  A truth's effects are the preset's, in the
  preset's order; an entry of ``effects`` (or the effect a ``diagnosis``
  names) replaces the preset's effect of the same name in place, an entry
  the preset does not have is appended, and ``without`` drops a preset effect
  by name (naming an effect the preset does not have is an error).  So
  ``preset = "realistic"`` with ``effects = ["suspension-friction:force_n=80"]``
  is 80 N of friction with the preset's actuator lag and end-stops;
  ``without = ["suspension-friction", "actuator-lag"]`` beside it would leave
  the end-stops alone.
* **a truth's actuator-lag is the real actuator.**  On a truth that has an
  ``actuator-lag`` effect, that effect is the seat's actuator: it replaces the
  study's ``[seat] actuator`` (it is not added in series).  A truth without one
  runs the study's actuator.  A ``design_on`` such a truth designs on the same
  actuator (:func:`design_actuator`).
* a truth's resolved parts (what runs: the merged effects, and the seat's
  actuator where the truth has no lag) are what metrics.json ``truths`` and the
  report's truth table show (:meth:`TruthSpec.to_json`).
* designing on a truth (``design_on``) takes its linear part: the actuator lag,
  the occupant's mass and softening, the sensor noise.  A truth with none of
  those effects (only friction, end-stops, cushion hardening, a backrest)
  gives the nominal design: :func:`design_on_warnings` says so.

The ``realistic`` preset, with where its values come from (see
``docs/studies.md`` for the sources):

* ``suspension-friction:force_n=40`` (tanh, 5 mm/s smoothing): scissor-
  linkage seats are modelled with Coulomb friction of tens of newtons (Stein
  et al. 2008, Int. J. Ind. Ergon. 38:396); 40 N is the middle of the 20-100 N
  range used in seat-suspension models (no measured table was at hand: an
  assumption, stated);
* ``actuator-lag:bandwidth_hz=20,delay_s=0.005``: servo-hydraulic drives have
  first-order time constants of 5-33 ms (Lin & Kanellakopoulos 1997, IEEE
  Control Syst. Mag.; a high-response servo valve's full stroke is 6.5 ms),
  20 Hz is 8 ms; 5 ms covers a digital loop's sample, computation and the
  drive's current loop;
* ``end-stop:travel_m=0.05`` at the default 5e4 N/m (at 5 mm penetration):
  the stops sit at the seat's +-50 mm travel (no published stiffness of a seat's
  rubber buffer was found: an assumption, stated);
* sensors: accelerometer noise 0.02 m/s^2 (a ~100 ug/sqrt(Hz) MEMS part over
  250 Hz is 0.015 m/s^2: NXP MMA8451Q data sheet), accelerometer bias 0.02
  m/s^2 (an offset zeroed at start-up that then drifts 1.7e-3 m/s^2 per degC
  over ~10 degC: ADXL350 data sheet), stroke noise 0.1 mm (between a
  magnetostrictive sensor's 2.5 um and a pivot encoder's ~0.3 mm), stroke bias 0;
* the force saturates at the study's ``[seat] force_limit_n``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from workbench.errors import InputError
from workbench.fileio import read_text
from workbench.rig.description import build_rig
from workbench.rig.effects import EFFECTS, Effect, parse_effect
from workbench.rig.truth import Sensors, occupant_for_run, run_truth, truth_model
from workbench.seat.actuator import DelayedActuator, FirstOrderActuator, IdealActuator
from workbench.simulation.interface import controller_name
from workbench.simulation.result import SimulationResult
from workbench.simulation.settings import controller_grid
from workbench.validation import Table

__all__ = [
    "PRESETS",
    "DESIGN_EFFECTS",
    "PRESET_STOP_TRAVEL_M",
    "SENSOR_KEYS",
    "TruthSpec",
    "ablation_truths",
    "actuator_effect_text",
    "design_actuator",
    "design_occupant",
    "design_on_warnings",
    "effect_text",
    "endstop_travel_m",
    "parse_truths",
    "resolve_effects",
    "simulate_on_truth",
    "truth_parts",
]

#: The keys of a truth's ``sensors`` table (the fields of :class:`workbench.rig.truth.Sensors` a study sets).
SENSOR_KEYS = ("acc_noise_mps2", "acc_bias_mps2", "stroke_noise_m", "stroke_bias_m")

#: The travel of the realistic preset's end-stop as written, m (the default seat's stroke limit).
PRESET_STOP_TRAVEL_M = 0.05
#: Preset name -> (effects, sensors, force limit: ``"seat"`` for the study's own, None for none).  The realistic
#: preset's end-stop sits at the study's ``[seat] stroke_limit_m`` (:data:`PRESET_STOP_TRAVEL_M` is its text's, the
#: default seat's; :func:`parse_truths` moves it).
PRESETS: dict[str, tuple[tuple[str, ...], dict, str | None]] = {
    "ideal": ((), {k: 0.0 for k in SENSOR_KEYS}, None),
    "realistic": (("suspension-friction:force_n=40", "actuator-lag:bandwidth_hz=20,delay_s=0.005",
                   f"end-stop:travel_m={PRESET_STOP_TRAVEL_M!r}"),
                  {"acc_noise_mps2": 0.02, "acc_bias_mps2": 0.02, "stroke_noise_m": 1e-4, "stroke_bias_m": 0.0},
                  "seat"),
}
_KEYS = ("name", "preset", "effects", "without", "sensors", "force_limit_n", "diagnosis")
#: Effects a design on a truth takes (its linear part as :func:`design_actuator` and
#: :func:`design_occupant` build it); a truth with none of them designs as the design model.
DESIGN_EFFECTS = ("actuator-lag", "occupant-mass", "occupant-softening")
#: Sub-steps per sample for the nonlinear effects (the virtual rig's default).
SUBSTEPS = 4


@dataclass(frozen=True)
class TruthSpec:
    """One truth of a study."""

    name: str
    """Label used in the cases and the report (unique)."""
    effects: tuple[Effect, ...] = ()
    """The effects the design model does not have."""
    effect_texts: tuple[str, ...] = ()
    """The effects as written (``NAME:param=value,...``), for metrics.json."""
    sensors: Sensors = field(default_factory=Sensors)
    """What the controller reads: the true signals plus these errors."""
    force_limit_n: float | None = None
    """The delivered force saturates here, N; ``None``: it never does."""
    source: str = "preset"
    """``"preset"``, ``"file"`` (keys of the study file) or ``"diagnosis"``."""
    preset: str = "ideal"
    """The preset it starts from."""
    diagnosis: str | None = None
    """The diagnosis file it came from, if any."""
    ablation_of: str | None = None
    """For a truth the ablation made: the truth whose one part it keeps."""
    without: tuple[str, ...] = ()
    """The preset's effects the study file dropped (``without``), by name."""

    @property
    def is_ideal(self) -> bool:
        """True for the design model itself (exact fast path)."""
        return not self.effects and self.sensors.exact and self.force_limit_n is None

    @property
    def actuator_lag(self) -> Effect | None:
        """The truth's ``actuator-lag`` effect (its real actuator, in place of the seat's), or None."""
        return next((e for e in self.effects if e.name == "actuator-lag"), None)

    def resolved_effect_texts(self, seat_actuator=None) -> tuple[str, ...]:
        """What runs: the truth's effects, and the seat's actuator where the truth has no actuator-lag.

        Parameters
        ----------
        seat_actuator : workbench.seat.actuator.Actuator, optional
            The study's ``[seat] actuator``; an ideal one (or None) adds nothing.
        """
        seat = None if self.actuator_lag is not None else actuator_effect_text(seat_actuator)
        return tuple(self.effect_texts) + ((seat,) if seat is not None else ())

    def to_json(self, seat_actuator=None) -> dict:
        """The entry of metrics.json's ``truths``: the resolved effects (:meth:`resolved_effect_texts`).

        ``actuator`` (present when an actuator lags) says whose it is: ``"truth"``
        (the truth's actuator-lag, in place of the seat's) or ``"seat"`` (the
        study's ``[seat] actuator``, listed as the actuator-lag it is).
        """
        s = self.sensors
        effects = self.resolved_effect_texts(seat_actuator)
        out = {"effects": list(effects), "sensors": {k: getattr(s, k) for k in SENSOR_KEYS},
               "force_limit_n": self.force_limit_n, "source": self.source, "preset": self.preset}
        if self.actuator_lag is not None:
            out["actuator"] = "truth"
        elif len(effects) > len(self.effect_texts):
            out["actuator"] = "seat"
        if self.without:
            out["without"] = list(self.without)
        if self.diagnosis is not None:
            out["diagnosis"] = self.diagnosis
        if self.ablation_of is not None:
            out["ablation_of"] = self.ablation_of
        return out


def actuator_effect_text(actuator) -> str | None:
    """A seat actuator as the ``actuator-lag`` effect it is (None for an ideal actuator or None).

    A first-order actuator is ``actuator-lag:bandwidth_hz=B,delay_s=0``; a
    delayed one ``actuator-lag:bandwidth_hz=B,delay_s=D``.
    """
    bandwidth = getattr(actuator, "bandwidth_hz", None)
    if actuator is None or bandwidth is None:
        return None
    return f"actuator-lag:bandwidth_hz={float(bandwidth):g},delay_s={float(getattr(actuator, 'delay_s', 0.0)):g}"


def effect_text(effect: Effect) -> str:
    """``NAME:law=LAW,param=value,...`` of an effect (what ``parse_effect`` reads back)."""
    params = ",".join(f"{k}={v:g}" for k, v in effect.parameters.items())
    return f"{effect.name}:law={effect.law},{params}"


def _effects(where: str, raw) -> tuple[tuple[Effect, ...], tuple[str, ...]]:
    if not isinstance(raw, list) or not all(isinstance(t, str) for t in raw):
        raise InputError(f"{where} 'effects' must be a list of strings like \"suspension-friction:force_n=40\"")
    effects = []
    for text in raw:
        try:
            effects.append(parse_effect(text))
        except InputError as exc:
            raise InputError(f"{where} effects: {exc}") from None
    names = [e.name for e in effects]
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise InputError(f"{where} effects: '{dup[0]}' given twice")
    return tuple(effects), tuple(raw)


def _sensors(where: str, raw, base: dict) -> Sensors:
    table = Table(raw, f"{where} sensors", keys=SENSOR_KEYS)
    values = dict(base)
    for key in table.raw:
        noise = key.endswith("noise_mps2") or key.endswith("noise_m")  # a noise level: >= 0
        values[key] = table.pop_number(key, positive=noise, allow_zero=True)
    return Sensors(**values)


def _from_diagnosis(where: str, folder: Path, raw) -> tuple[Effect, str]:
    """The best candidate of a ``workbench diagnose --json`` file, as an effect."""
    if not isinstance(raw, str) or not raw:
        raise InputError(f"{where} 'diagnosis' must be the path of a 'workbench diagnose --json' file")
    path = Path(raw) if Path(raw).is_absolute() else folder / raw
    try:
        doc = json.loads(read_text(path))
    except json.JSONDecodeError as exc:
        raise InputError(f"{where} diagnosis {path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(doc, dict) or not {"verdict", "effects", "runs_used"} <= set(doc) \
            or not isinstance(doc["effects"], list):
        raise InputError(f"{where} diagnosis {path}: not a 'workbench diagnose --json' output "
                         f"(needs 'verdict', 'effects' and 'runs_used')")
    verdict = doc["verdict"]
    if verdict in ("none", "unexplained"):
        raise InputError(f"{where} diagnosis {path}: the verdict is '{verdict}': it names no effect to put "
                         f"in a truth")
    best = next((e for e in doc["effects"] if isinstance(e, dict) and e.get("name") == verdict), None)
    if verdict not in EFFECTS or best is None or not isinstance(best.get("parameters"), dict):
        raise InputError(f"{where} diagnosis {path}: verdict {verdict!r} has no fitted candidate in 'effects'")
    params = best["parameters"]
    defaults, laws = EFFECTS[verdict]
    law = params.get("law", "") if params.get("law", "") in laws else ""
    values = {k: float(v) for k, v in params.items() if k in defaults and isinstance(v, (int, float))}
    try:
        return Effect(verdict, values, law), str(path)
    except InputError as exc:
        raise InputError(f"{where} diagnosis {path}: {exc}") from None


def resolve_effects(preset: tuple[tuple[Effect, str], ...], given: tuple[tuple[Effect, str], ...],
                    without: tuple[str, ...] = ()) -> tuple[tuple[Effect, str], ...]:
    """A truth's effects: the preset's, overridden by name, less ``without``, plus the new ones.

    Parameters
    ----------
    preset : sequence of (Effect, text)
        The preset's effects in its order.
    given : sequence of (Effect, text)
        The study file's ``effects`` (or a diagnosis's effect); names unique.
    without : sequence of str
        Names of preset effects to drop (each must be one; checked by the caller).

    Returns
    -------
    tuple of (Effect, text)
        Each preset effect in place (the given one of the same name instead, if
        any) unless ``without`` names it, then the given effects the preset
        does not have, in their order.
    """
    by_name = {e.name: (e, t) for e, t in given}
    names = {e.name for e, _ in preset}
    kept = [by_name.get(e.name, (e, t)) for e, t in preset if e.name not in without]
    return tuple(kept) + tuple((e, t) for e, t in given if e.name not in names)


def _without(where: str, raw, preset: str, preset_names: tuple[str, ...], given_names: set) -> tuple[str, ...]:
    if not isinstance(raw, list) or not all(isinstance(t, str) for t in raw):
        raise InputError(f"{where} 'without' must be a list of effect names like \"end-stop\"")
    for name in raw:
        if name not in preset_names:
            has = f"its effects: {', '.join(preset_names)}" if preset_names else "it has none"
            raise InputError(f"{where} 'without' names {name!r}, which is no effect of preset {preset!r} ({has})")
        if raw.count(name) > 1:
            raise InputError(f"{where} 'without' names {name!r} twice")
        if name in given_names:
            raise InputError(f"{where} 'without' drops {name!r}, which 'effects' (or 'diagnosis') sets: "
                             f"give one of the two")
    return tuple(raw)


def _preset_texts(texts, seat_stroke_limit_m: float | None) -> tuple[str, ...]:
    """A preset's effect texts with its end-stop at the seat's stroke limit (as written when that is not given)."""
    if seat_stroke_limit_m is None:
        return tuple(texts)
    stop = f"end-stop:travel_m={PRESET_STOP_TRAVEL_M!r}"
    return tuple(f"end-stop:travel_m={float(seat_stroke_limit_m)!r}" if t == stop else t for t in texts)


def parse_truths(path: Path, raw: list, axis: str, seat_force_limit_n: float,
                 seat_stroke_limit_m: float | None = None) -> tuple[TruthSpec, ...]:
    """The ``[[truths]]`` of a study file (one ``ideal`` truth when there are none).

    A truth's effects are its preset's merged with its ``effects`` (or its
    diagnosis's effect) by name, less ``without`` (:func:`resolve_effects`).
    A preset's end-stop sits at ``seat_stroke_limit_m`` (the study's ``[seat]
    stroke_limit_m``) when it is given: a seat with 75 mm of travel has its stops
    there, not at the default seat's 50 mm, where its controllers' end-stop guard
    (planned on the seat's stroke limit) would not expect them.

    Raises
    ------
    InputError
        An unknown key, preset, effect, law, sensor key or parameter, a
        negative noise level, a ``without`` naming no effect of the preset, a
        diagnosis file that is not a diagnosis or names no effect, two truths
        with one name, a non-ideal truth on the fore-and-aft axis.
    """
    if not raw:
        return (TruthSpec("ideal"),)
    folder = Path(path).resolve().parent
    out = []
    for i, item in enumerate(raw):
        table = Table(item, f"{path}: [[truths]] #{i + 1}", keys=_KEYS)
        name = table.pop_str("name", required=True)
        where = table.owner = f"{path}: truth '{name}':"
        preset = item.get("preset", "ideal")
        if preset not in PRESETS:
            raise InputError(f"{where} unknown preset {preset!r} (expected: {', '.join(PRESETS)})")
        texts0, sensors0, limit0 = PRESETS[preset]
        texts0 = _preset_texts(texts0, seat_stroke_limit_m)
        base = tuple(zip(*_effects(where, list(texts0))))
        source = "preset"
        if "diagnosis" in item and "effects" in item:
            raise InputError(f"{where} give 'effects' or 'diagnosis', not both")
        diagnosis = None
        given: tuple = ()
        if "diagnosis" in item:
            eff, diagnosis = _from_diagnosis(where, folder, item["diagnosis"])
            given = ((eff, effect_text(eff)),)
            source = "diagnosis"
        elif "effects" in item:
            given = tuple(zip(*_effects(where, item["effects"])))
            source = "file"
        without = ()
        if "without" in item:
            without = _without(where, item["without"], preset, tuple(e.name for e, _ in base),
                               {e.name for e, _ in given})
            source = "file" if source == "preset" else source
        resolved = resolve_effects(base, given, without)
        effects, texts = tuple(e for e, _ in resolved), tuple(t for _, t in resolved)
        sensors = _sensors(where, item.get("sensors", {}), sensors0)
        if "sensors" in item and source == "preset":
            source = "file"
        limit = seat_force_limit_n if limit0 == "seat" else None
        if "force_limit_n" in item:
            limit = table.pop_number("force_limit_n")
            source = "file" if source == "preset" else source
        truth = TruthSpec(name=name, effects=effects, effect_texts=texts, sensors=sensors,
                          force_limit_n=limit, source=source, preset=preset, diagnosis=diagnosis,
                          without=without)
        if axis != "vertical" and not truth.is_ideal:
            raise InputError(f"{where} a truth with effects, sensor errors or a force limit needs the "
                             f"vertical axis (the truth simulator's seat is vertical)")
        out.append(truth)
    names = [t.name for t in out]
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise InputError(f"{path}: truth name '{dup[0]}' is used twice")
    return tuple(out)


def design_on_warnings(spec) -> tuple[str, ...]:
    """One line per controller designed on a truth whose linear part is the design model's.

    Such a truth has only effects a design does not take (friction, end-stops,
    cushion hardening, a backrest: not :data:`DESIGN_EFFECTS`), so the
    controller designed on it is the nominal design (its sensor noise aside,
    which a family takes only where it exceeds its own defaults).

    Parameters
    ----------
    spec : workbench.study.schema.StudySpec

    Returns
    -------
    tuple of str
        ``"FILE: controller 'C': design_on = 'T': ..."``, for stderr and metrics.json ``warnings``.
    """
    truths = {t.name: t for t in spec.truths}
    out = []
    for c in spec.controllers:
        t = truths.get(c.design_on) if c.design_on is not None else None
        if t is None or any(e.name in DESIGN_EFFECTS for e in t.effects):
            continue
        has = ", ".join(e.name for e in t.effects) or "no effect"
        noise = ("" if t.sensors.exact
                 else " (its sensor noise aside, taken only where it exceeds the family's defaults)")
        out.append(f"{spec.path}: controller '{c.name}': design_on = '{t.name}': that truth's linear part is the "
                   f"design model ({has}; a design takes only {', '.join(DESIGN_EFFECTS)}), so this design equals "
                   f"the nominal design{noise}")
    return tuple(out)


def ablation_truths(truths) -> list[TruthSpec]:
    """The "where the promise goes" truths: each part of every non-ideal truth alone.

    Each effect alone, the sensor errors alone and the force limit alone,
    named ``"TRUTH: PART only"``; an ``ideal`` truth is added when the study
    has none (the waterfall starts there).
    """
    out = []
    if not any(t.is_ideal for t in truths):
        out.append(TruthSpec("ideal", source="preset", ablation_of="(waterfall start)"))
    for t in truths:
        if t.is_ideal:
            continue
        parts = [(e.name, dict(effects=(e,), effect_texts=(txt,))) for e, txt in zip(t.effects, t.effect_texts)]
        if not t.sensors.exact:
            parts.append(("sensors", dict(sensors=t.sensors)))
        if t.force_limit_n is not None:
            parts.append(("force-limit", dict(force_limit_n=t.force_limit_n)))
        if len(parts) < 2:
            continue  # one part alone is the truth itself
        for label, fields in parts:
            out.append(replace(TruthSpec(f"{t.name}: {label} only"), source=t.source, preset=t.preset,
                               ablation_of=t.name, **fields))
    return out


def _rig(setup, occupant, name: str, semi_active=None, actuator=None):
    """The study's seat, actuator and occupant as a rig description (the truth simulator's input).

    With ``semi_active`` the rig's seat carries the damper (its linear part has ``c_min``); ``actuator``
    replaces the study's.
    """
    s = setup.seat
    rig = build_rig(name=name, axis="vertical", human=occupant.parameters, human_source=occupant.name,
                    seat_values={"ms": s.ms, "ks": s.ks, "cs": s.cs, "stroke_limit_m": s.stroke_limit_m},
                    cushion_values=None, actuator_model="ideal", actuator_values={},
                    controller_rate_hz=setup.controller_rate_hz, source="<study>", where="<study>",
                    semi_active=semi_active)
    # the study's actuator object itself, no round trip
    return replace(rig, actuator=setup.actuator if actuator is None else actuator)


def truth_parts(setup, occupant, truth: TruthSpec, floor_acc_mps2, semi_active=None):
    """What a study case runs on a truth: its rig, its linear part for this record, its nonlinear effects.

    Parameters
    ----------
    setup : workbench.study.setup.StudySetup
    occupant : workbench.study.occupants.Occupant
    truth : TruthSpec
    floor_acc_mps2 : ndarray
        The record at the controller rate (its r.m.s. sets the occupant's softening).
    semi_active : SemiActiveDamper, optional
        The seat's controllable damper (the linear part then has ``c_min``).

    Returns
    -------
    (RigDescription, RunModel, list of Effect)
        The inputs of :func:`workbench.rig.truth.run_truth`.

    Notes
    -----
    A truth's ``actuator-lag`` is its real actuator: the rig then has an ideal
    actuator and the lag (and delay) alone act on the command, in place of the
    study's ``[seat] actuator``, not in series with it.
    """
    actuator = IdealActuator() if truth.actuator_lag is not None else None
    rig = _rig(setup, occupant, truth.name, semi_active, actuator)
    level = float(np.sqrt(np.mean(np.asarray(floor_acc_mps2, dtype=float) ** 2)))
    return rig, truth_model(rig, truth.effects, level), [e for e in truth.effects if e.is_nonlinear]


def simulate_on_truth(setup, occupant, controller, time_s, floor_acc_mps2, truth: TruthSpec,
                      seed: int, semi_active=None) -> SimulationResult:
    """Run a controller on a non-ideal truth; the result has the true signals and what the controller saw.

    Channels: ``floor_acc``, ``seat_acc``, ``head_acc``, ``stroke``,
    ``stroke_vel`` (true), ``force`` (delivered), ``force_cmd`` (commanded) and
    ``floor_acc_meas``, ``seat_acc_meas``, ``stroke_meas`` (as the controller
    read them); with ``semi_active`` (a semi-active controller on the seat's
    controllable damper: the truth's effects and sensors act, the actuator's
    force limit does not) also ``damper_coefficient`` (delivered, N*s/m) and
    ``damper_force`` (N).  A run past the divergence bounds ends there
    (``result.divergence``).

    Raises
    ------
    InputError
        An occupant the truth simulator cannot take (Wan & Schimmels), a
        controller that reads what a seat cannot measure.
    """
    if occupant.model != "gan":
        raise InputError(f"truth '{truth.name}': the truth simulator needs a Gan, Hillis & Darling occupant, "
                         f"'{occupant.name}' is {occupant.model}")
    fs = setup.controller_rate_hz
    t, w, _ = controller_grid(time_s, floor_acc_mps2, fs)
    rig, model, nonlinear = truth_parts(setup, occupant, truth, w, semi_active)
    rng = np.random.default_rng([seed, 2631])
    offsets = truth.sensors.offsets(w.size, rng)
    limit = math.inf if truth.force_limit_n is None else truth.force_limit_n
    with np.errstate(over="ignore", invalid="ignore"):
        run = run_truth(model, rig, nonlinear, controller, w, fs, SUBSTEPS, offsets, limit, semi_active=semi_active)
    n = run.samples
    channels = {"floor_acc": w[:n], "seat_acc": run.seat_acc, "head_acc": run.head_acc, "stroke": run.stroke,
                "stroke_vel": run.stroke_vel, "force": run.force, "force_cmd": run.force_cmd,
                "floor_acc_meas": run.measured["floor_acc"], "seat_acc_meas": run.measured["seat_acc"],
                "stroke_meas": run.measured["stroke"]}
    units = {"floor_acc": "m/s^2", "seat_acc": "m/s^2", "head_acc": "m/s^2", "stroke": "m", "stroke_vel": "m/s",
             "force": "N", "force_cmd": "N", "floor_acc_meas": "m/s^2", "seat_acc_meas": "m/s^2",
             "stroke_meas": "m"}
    if run.damper_coefficient is not None:
        channels.update(damper_coefficient=run.damper_coefficient, damper_force=run.damper_force)
        units.update(damper_coefficient="N*s/m", damper_force="N")
    parts = ", ".join(truth.resolved_effect_texts(setup.actuator)) or "no effect"
    return SimulationResult(t[:n], channels, units, controller_name=controller_name(controller, default=""),
                            plant_description=f"truth '{truth.name}': {parts}",
                            sample_time_s=1.0 / fs, path="truth", divergence=run.divergence)


def endstop_travel_m(truth: TruthSpec, stroke_limit_m: float) -> float:
    """Where the truth's stops are: its end-stop travel, else the seat's stroke limit."""
    for e in truth.effects:
        if e.name == "end-stop":
            return float(e.parameters["travel_m"])
    return float(stroke_limit_m)


def design_actuator(setup, truth: TruthSpec):
    """The actuator of a truth's linear part: the truth's actuator-lag if it has one, else the study's.

    The truth's lag replaces the study's ``[seat] actuator`` (the composition
    rule of this module): a ``lag`` law is a first-order actuator at its
    bandwidth with its delay; a ``delay-only`` law a pure delay, modelled as a
    lag at 50 times the controller rate (far above the loop's band).
    """
    lag = truth.actuator_lag
    if lag is None:
        return setup.actuator
    delay = float(lag.parameters["delay_s"])
    bw = 50.0 * setup.controller_rate_hz if lag.law == "delay-only" else float(lag.parameters["bandwidth_hz"])
    if delay > 0:
        return DelayedActuator(bandwidth_hz=bw, delay_s=delay)
    return FirstOrderActuator(bandwidth_hz=bw)


def design_occupant(setup, occupant, truth: TruthSpec, level_rms_mps2: float):
    """The occupant of a truth's linear part (its occupant-mass and softening effects applied)."""
    if not any(e.name in ("occupant-mass", "occupant-softening") for e in truth.effects):
        return occupant
    rig = _rig(setup, occupant, truth.name)
    return replace(occupant, parameters=occupant_for_run(rig, truth.effects, level_rms_mps2))
