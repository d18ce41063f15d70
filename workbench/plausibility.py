"""Plausibility of a study's physical values: one table of ranges, and the unit slip a value suggests.

A value outside its physical range is accepted (a study may explore an odd
seat on purpose) but warned about: the warning names the file, the key, the
value, the range and, where the value times a usual unit factor lands in the
range, the likely slip (``mm?`` for a stroke of 50 "m")::

    studies/x.toml: stroke_limit_m = 50: a seat's stroke is 0.02-0.3 m; mm?

:func:`study_warnings` checks a loaded study (``StudySpec``); the loader puts
the result in ``StudySpec.warnings``, ``workbench study run`` prints it on
stderr and ``metrics.json`` records it in ``warnings``; ``--strict`` makes any
warning an error.  Every range, with why it is what it is, is in
:data:`RANGES` (``docs/studies.md`` lists them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["RANGES", "Range", "check_value", "study_warnings"]


@dataclass(frozen=True)
class Range:
    """The physical range of one kind of value."""

    what: str
    """What the value is, as the warning says it ("a seat's stroke")."""
    low: float
    """Smallest plausible value, in ``unit``."""
    high: float
    """Largest plausible value, in ``unit``."""
    unit: str
    """The SI unit the study file takes."""
    why: str
    """One line: where the range comes from."""
    slips: tuple[tuple[str, float], ...] = ()
    """Units the value may have been written in by mistake, each with its factor to ``unit``."""

    def slip(self, value: float) -> str | None:
        """The first unit in which ``value`` would be plausible, or ``None``."""
        for name, factor in self.slips:
            if self.low <= value * factor <= self.high:
                return name
        return None


_MM, _CM, _K, _MS = ("mm", 1e-3), ("cm", 1e-2), 1e3, ("ms", 1e-3)

#: Kind of value -> its range.  The justifications use the seat and occupant the workbench models:
#: 60-160 kg of seat plus occupant's supported mass, a suspension at 0.8-3 Hz.
RANGES: dict[str, Range] = {
    "seat_mass": Range("a seat's suspended mass", 5.0, 60.0, "kg",
                       "cushion, frame and upper linkage of a suspension seat (the workbench's default seat: 20 kg)",
                       (("g", 1e-3), ("lb", 0.45359237))),
    "seat_stiffness": Range("a seat's suspension stiffness", 1.0e3, 1.0e5, "N/m",
                            "(2 pi f)^2 m for f = 0.8-3 Hz and m = 60-160 kg: about 1.5-57 kN/m",
                            (("kN/m", _K),)),
    "seat_damping": Range("a seat's suspension damping", 50.0, 1.0e4, "N*s/m",
                          "2 zeta sqrt(k m) for a damping ratio of 0.1-1 on those springs and masses: 60-6000 N*s/m",
                          (("kN*s/m", _K),)),
    "stroke": Range("a seat's stroke", 0.02, 0.3, "m",
                    "suspension seats travel some 20 mm to 300 mm from mid-stroke to the stop", (_MM, _CM)),
    "force_limit": Range("a seat actuator's force limit", 50.0, 5.0e3, "N",
                         "50 N barely moves 100 kg at 0.5 m/s^2; 5 kN throws 160 kg at 3 g",
                         (("kN", _K),)),
    "body_mass": Range("an occupant's body mass", 30.0, 200.0, "kg",
                       "a light adult to a heavy operator (ISO 10326-1's test persons: 52-55 kg and 98-103 kg)",
                       (("lb", 0.45359237), ("g", 1e-3))),
    "controller_rate": Range("a seat controller's rate", 50.0, 2.0e4, "Hz",
                             "at least 2.5 x the 20 Hz top of ISO 7096's band; no seat board runs 20 kHz",
                             (("kHz", _K),)),
    "floor_rate": Range("a floor record's sample rate", 40.0, 1.0e4, "Hz",
                        "its Nyquist frequency at or above the 20 Hz top of ISO 7096's band",
                        (("kHz", _K),)),
    "actuator_bandwidth": Range("an actuator's bandwidth", 1.0, 1.0e3, "Hz",
                                "below 1 Hz it cannot act in the 1-20 Hz band; above 1 kHz it is ideal here",
                                (("kHz", _K), ("rad/s", 1.0 / (2.0 * math.pi)))),
    "actuator_delay": Range("an actuator's dead time", 0.0, 0.1, "s",
                            "drive, bus and compute delays are milliseconds; 0.1 s is two periods at 20 Hz",
                            (_MS,)),
    "friction_force": Range("a seat suspension's friction force", 0.0, 500.0, "N",
                            "linkage and damper friction is 10-100 N; 500 N holds 50 kg at 1 g",
                            (("kN", _K),)),
    "friction_smoothing": Range("a friction law's smoothing velocity", 1.0e-5, 0.1, "m/s",
                                "a small fraction of the 0.05-0.5 m/s stroke velocities", (("mm/s", 1e-3),)),
    "endstop_travel": Range("an end-stop's travel", 0.005, 0.3, "m",
                            "the free stroke before the bump stop, as a seat's stroke", (_MM, _CM)),
    "endstop_stiffness": Range("an end-stop's stiffness", 1.0e3, 1.0e7, "N/m",
                               "a rubber bump stop: 5 N to 50 kN at 5 mm penetration", (("kN/m", _K),)),
    "endstop_exponent": Range("an end-stop law's exponent", 1.0, 4.0, "",
                              "1 (linear, the fitted law) to the cubic stiffening of a progressive stop"),
    "softening_exponent": Range("an occupant softening exponent", -0.5, 0.5, "",
                                "0.2 moves the 5 Hz resonance by about 20 % over 0.3-3 m/s^2"),
    "mass_factor": Range("an occupant-mass factor", 0.4, 2.5, "",
                         "30-190 kg of body mass around the fitted 75 kg set"),
    "cushion_ratio": Range("a cushion-hardening ratio", 0.0, 20.0, "",
                           "the secant stiffness at 1 mm up to 21 x the seat-buttock k1"),
    "cushion_exponent": Range("a cushion-hardening exponent", 1.0, 5.0, "",
                              "3 is the fitted law; a steeper law is a stop, not a cushion"),
    "backrest_stiffness": Range("a backrest's contact stiffness", 100.0, 1.0e5, "N/m",
                                "a foam backrest against the upper torso: softer than the seat-buttock k1 (14-120 kN/m)",
                                (("kN/m", _K),)),
    "backrest_damping": Range("a backrest's contact damping", 10.0, 5.0e3, "N*s/m",
                              "as the seat's damping, for the upper torso's 20 kg", (("kN*s/m", _K),)),
    "damper_coefficient": Range("a controllable damper's coefficient", 10.0, 2.0e4, "N*s/m",
                                "an MR or valve damper spans about 100-5000 N*s/m on a seat", (("kN*s/m", _K),)),
    "damper_time_constant": Range("a controllable damper's time constant", 5.0e-4, 0.2, "s",
                                  "MR and valve dampers answer in 1-50 ms", (_MS,)),
    "damper_yield_force": Range("a Bingham damper's yield force", 0.0, 2.0e3, "N",
                                "as a seat's force limit: beyond 2 kN the seat is locked", (("kN", _K),)),
    "shock_velocity_change": Range("a cab floor shock's velocity change 2 A T / pi", 0.0, 10.0, "m/s",
                                   "a boat's wave slam (10 g for 100 ms) is about 6 m/s, a road's pothole or kerb "
                                   "well under 1; beyond 10 m/s the floor outruns any seat's travel"),
}

#: Effect name -> parameter -> kind of value (a parameter not listed is not checked).
_EFFECT_KINDS: dict[str, dict[str, str]] = {
    "actuator-lag": {"bandwidth_hz": "actuator_bandwidth", "delay_s": "actuator_delay"},
    "suspension-friction": {"force_n": "friction_force", "smoothing_mps": "friction_smoothing"},
    "end-stop": {"travel_m": "endstop_travel", "stiffness_n_per_m": "endstop_stiffness",
                 "exponent": "endstop_exponent"},
    "occupant-softening": {"exponent": "softening_exponent"},
    "occupant-mass": {"factor": "mass_factor"},
    "cushion-hardening": {"ratio": "cushion_ratio", "exponent": "cushion_exponent"},
    "backrest-contact": {"stiffness_n_per_m": "backrest_stiffness", "damping_ns_per_m": "backrest_damping"},
}
_SEAT_KINDS = {"ms": "seat_mass", "ks": "seat_stiffness", "cs": "seat_damping", "stroke_limit_m": "stroke"}
_DAMPER_KINDS = {"c_min_ns_per_m": "damper_coefficient", "c_max_ns_per_m": "damper_coefficient",
                 "time_constant_s": "damper_time_constant", "yield_force_n": "damper_yield_force"}


def check_value(file: str, key: str, value: float, kind: str) -> str | None:
    """The warning for one value, or ``None`` when it is in its range.

    Parameters
    ----------
    file : str
        The file the value is in.
    key : str
        How the file spells it (``stroke_limit_m``, ``[seat.actuator] delay_s``, ...).
    value : float
    kind : str
        A key of :data:`RANGES`.

    Returns
    -------
    str or None
        ``"<file>: <key> = <value>: <what> is <low>-<high> <unit>[; <slip>?]"``.
    """
    r = RANGES[kind]
    if value is None or r.low <= value <= r.high:
        return None
    unit = f" {r.unit}" if r.unit else ""
    slip = r.slip(value)
    return f"{file}: {key} = {value:g}: {r.what} is {r.low:g}-{r.high:g}{unit}" + (f"; {slip}?" if slip else "")


def study_warnings(spec, rig=None) -> tuple[str, ...]:
    """Every plausibility warning of a study (study, occupants, seat, controllers, truths).

    Covers the seat (``ms``, ``ks``, ``cs``, ``stroke_limit_m``, ``force_limit_n``, its actuator and
    controllable damper, or the rig description it names), the occupants' ``mass_kg`` and the Monte
    Carlo ``mass_range_kg``, the study's and the controllers' rates, and every truth's effect
    parameters and force limit.

    Parameters
    ----------
    spec : workbench.study.schema.StudySpec
    rig : workbench.rig.description.RigDescription, optional
        The rig description ``[seat] rig`` names, loaded (the caller loads it: this base module
        does not import the rig stage); its ``source`` is the file named in its warnings.

    Returns
    -------
    tuple of str
    """
    f = spec.path
    out: list[str | None] = [check_value(f, "[study] controller_rate_hz", spec.controller_rate_hz, "controller_rate"),
                             check_value(f, "[study] floor_rate_hz", spec.floor_rate_hz, "floor_rate")]
    for o in spec.occupants:
        if o.mass_kg is not None:
            out.append(check_value(f, f"occupant '{o.name}' mass_kg", o.mass_kg, "body_mass"))
    if spec.monte_carlo is not None:
        lo, hi = spec.monte_carlo.mass_range_kg
        out += [check_value(f, "[monte_carlo] mass_range_kg[0]", lo, "body_mass"),
                check_value(f, "[monte_carlo] mass_range_kg[1]", hi, "body_mass")]
    seat = spec.seat
    for key, kind in _SEAT_KINDS.items():
        if key in seat.seat:
            out.append(check_value(f, key, seat.seat[key], kind))
    out.append(check_value(f, "force_limit_n", seat.force_limit_n, "force_limit"))
    for key, kind in (("bandwidth_hz", "actuator_bandwidth"), ("delay_s", "actuator_delay")):
        if isinstance(seat.actuator.get(key), (int, float)):
            out.append(check_value(f, f"[seat.actuator] {key}", float(seat.actuator[key]), kind))
    if seat.semi_active is not None:
        for key, kind in _DAMPER_KINDS.items():
            value = getattr(seat.semi_active, key, None)
            if value is not None and (key != "yield_force_n" or seat.semi_active.model != "viscous"):
                out.append(check_value(f, f"[seat] semi_active.{key}", float(value), kind))
    if rig is not None:
        out += _rig_warnings(rig)
    for c in spec.controllers:
        if c.controller_rate_hz is not None:
            out.append(check_value(f, f"controller '{c.name}' controller_rate_hz", c.controller_rate_hz,
                                   "controller_rate"))
    if spec.daily_exposure_h * 3600.0 < spec.duration_s:
        out.append(f"{f}: [study] daily_exposure_h = {spec.daily_exposure_h:g}: a day's exposure shorter than the "
                   f"{spec.duration_s:g} s record puts the daily VDV and Dzd below the record's own")
    for i, inp in enumerate(spec.inputs):
        if inp.kind in ("shock", "shocks"):  # a shocks ride: its median shock's
            dv = 2.0 * abs(float(inp.values["peak_mps2"])) * float(inp.values["pulse_s"]) / math.pi
            out.append(check_value(f, f"[inputs #{i + 1}] '{inp.name}' velocity change 2 |peak_mps2| pulse_s / pi",
                                   dv, "shock_velocity_change"))
    for t in spec.truths:
        for eff in t.effects:
            for key, kind in _EFFECT_KINDS.get(eff.name, {}).items():
                if key in eff.parameters:
                    out.append(check_value(f, f"truth '{t.name}' {eff.name}:{key}", float(eff.parameters[key]),
                                           kind))
        if t.force_limit_n is not None and t.force_limit_n != seat.force_limit_n:
            out.append(check_value(f, f"truth '{t.name}' force_limit_n", t.force_limit_n, "force_limit"))
    return tuple(w for w in out if w is not None)


def _rig_warnings(rig) -> list[str | None]:
    """The rig description's seat, actuator and rate (its file named in the warning)."""
    path = rig.source
    out = [check_value(path, key, float(getattr(rig.seat, key)), kind)
           for key, kind in _SEAT_KINDS.items() if getattr(rig.seat, key, None) is not None]
    out.append(check_value(path, "controller_rate_hz", float(rig.controller_rate_hz), "controller_rate"))
    for key, kind in (("bandwidth_hz", "actuator_bandwidth"), ("delay_s", "actuator_delay")):
        value = getattr(rig.actuator, key, None)
        if isinstance(value, (int, float)):
            out.append(check_value(path, f"[actuator] {key}", float(value), kind))
    return out
