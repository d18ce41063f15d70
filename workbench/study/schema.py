"""The study file: a TOML description of one design study, and its loader.

A study names the occupants, the seat (or a rig description), the inputs, the
controllers with their design settings, the simulation length and the seed.
Every table and key is checked: an unknown key or a value of the wrong type is
an :class:`~workbench.errors.InputError` naming the file and the key.  The
format, with every key, is in ``docs/studies.md``; the shipped studies are in
``studies/``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from workbench import plugins
from workbench.defaults import CONTROLLER_RATE_HZ
from workbench.errors import InputError
from workbench.fileio import read_text
from workbench.iso.evaluation import RUNNING_RMS_WINDOW_S
from workbench.iso.spine import ShockExposure, check_shock_exposure
from workbench.iso.weighting import minimum_sample_rate_hz
from workbench.plausibility import study_warnings
from workbench.rig.description import load_rig
from workbench.seat.semi_active import SemiActiveDamper
from workbench.simulation.interface import COMMAND_DAMPER, COMMAND_FORCE, check_command_fits
from workbench.study.inputs import FADED_KINDS
from workbench.study.occupants import OCCUPANT_NAMES, SEXES
from workbench.study.setup import axis_weighting
from workbench.study.truths import TruthSpec, design_on_warnings, parse_truths
from workbench.validation import Table

__all__ = [
    "INPUT_KINDS",
    "ControllerSpec",
    "InputSpec",
    "MonteCarloSpec",
    "OccupantSpec",
    "SeatSpec",
    "StudySpec",
    "check_controllers",
    "check_study_rates",
    "load_study",
    "parse_study",
    "whole_multiple",
]

#: Input kinds and the keys each takes (besides ``name``, ``kind``, ``design_class``, ``level``).
INPUT_KINDS: dict[str, tuple[str, ...]] = {
    "iso7096": ("class",),
    "iso8608": ("road", "speed_mps"),
    "sine": ("frequency_hz", "amplitude_mps2"),
    "shock": ("peak_mps2", "pulse_s", "start_s"),
    "bump": ("height_m", "length_m", "speed_mps", "start_s"),
    "pothole": ("depth_m", "length_m", "speed_mps", "start_s"),
    "csv": ("path", "column"),
    "shocks": ("background", "speed_mps", "rate_per_min", "peak_mps2", "peak_spread", "pulse_s", "polarity"),
}
_INPUT_COMMON = ("name", "kind", "design_class", "level", "duration_s")
_INPUT_REQUIRED = {"iso7096": ("class",), "iso8608": ("road", "speed_mps"),
                   "sine": ("frequency_hz", "amplitude_mps2"), "shock": ("peak_mps2", "pulse_s"),
                   "bump": (), "pothole": (), "csv": ("path",),
                   "shocks": ("background", "rate_per_min", "peak_mps2", "pulse_s")}
_STRING_INPUT_KEYS = ("class", "road", "path", "column", "design_class", "name", "kind", "background", "polarity")

_ACTUATOR_MODELS = ("ideal", "first_order", "delayed")


@dataclass(frozen=True)
class OccupantSpec:
    """One occupant of the study."""

    name: str
    """Label used in the cases and the report."""
    parameters: str = "default"
    """``"default"`` (the project's fit), ``"paper"`` (Table 3), ``"wan_schimmels"``
    (the 4-DOF comparison model), ``"iso10326-light"`` / ``"iso10326-heavy"`` (the ISO 10326-1
    test persons) or a parameter file (relative to the study file)."""
    design_on: str | None = None
    """Name of the occupant the controllers are designed on; ``None``: this one."""
    mass_kg: float | None = None
    """The person's body mass, kg: ``parameters`` scaled to it by the one rule of
    :mod:`workbench.study.occupants`; ``None``: the set as it is."""
    sex: str = "male"
    """``"male"`` or ``"female"``."""


@dataclass(frozen=True)
class MonteCarloSpec:
    """An occupant population drawn around one occupant (see :mod:`workbench.study.occupants`)."""

    base: str
    """Name of the occupant the population is drawn around (and designed on)."""
    count: int = 200
    """Number of occupants drawn."""
    mass_range_kg: tuple[float, float] = (50.0, 100.0)
    """Total body mass, drawn uniformly in this range, kg."""
    scatter: float = 0.1
    """Log-normal standard deviation of the factor on every stiffness and damping (0: none)."""
    seed: int = 0
    """Seed of the draws."""


@dataclass(frozen=True)
class SeatSpec:
    """The seat, actuator and limits, or a rig description that names them."""

    rig: str | None = None
    """A rig description (``data/rigs``); its seat, actuator and controller rate are used."""
    seat: dict = field(default_factory=dict)
    """Seat parameters (``ms``, ``ks``, ``cs``, ``stroke_limit_m``); missing ones take the defaults."""
    actuator: dict = field(default_factory=lambda: {"model": "ideal"})
    """Actuator: ``model`` (ideal, first_order, delayed) and its ``bandwidth_hz``, ``delay_s``, ``pade_order``."""
    force_limit_n: float = 1000.0
    """Actuator force limit, N."""
    stroke_limit_m: float | None = None
    """Stroke limit, m; ``None`` takes the seat's own."""
    semi_active: SemiActiveDamper | None = None
    """The seat's controllable damper (``[seat] semi_active``): semi-active families run on it, in
    place of the fixed damper ``cs``; passive and active families keep ``cs`` and the actuator."""


@dataclass(frozen=True)
class InputSpec:
    """One floor input."""

    name: str
    """Label used in the cases and the report."""
    kind: str
    """One of :data:`INPUT_KINDS`."""
    values: dict
    """The kind's own keys (e.g. ``class`` for ``iso7096``)."""
    design_class: str
    """ISO 7096 class the controllers are designed for on this input (its own class for ``iso7096``)."""
    level: float = 1.0
    """Scale on the input's acceleration (and on the design class's PSD)."""
    duration_s: float | None = None
    """Length of this input's record, s; ``None`` takes the study's."""


@dataclass(frozen=True)
class ControllerSpec:
    """One controller of the study: a registered family and its design options."""

    name: str
    """Label used in the cases and the report (unique)."""
    family: str
    """Entry-point name of the controller family (``passive``, ``lqr``, ...)."""
    options: dict = field(default_factory=dict)
    """Design options passed to the family's factory."""
    design_on: str | None = None
    """A truth whose linear part (actuator lag and delay, occupant) the controller is designed on;
    ``None``: the design model."""
    controller_rate_hz: float | None = None
    """The rate this controller runs at, a whole fraction of the study's (its command is held in
    between, as a drive holds it); ``None``: the study's rate."""


@dataclass(frozen=True)
class StudySpec:
    """A whole study file, validated."""

    name: str
    """The study's name; a report folder belongs to one study."""
    path: str
    """The study file."""
    text: str
    """The study file's text (recorded in the report)."""
    sha256: str
    """SHA-256 of the study file's bytes."""
    title: str = ""
    """One-line title for the report."""
    description: str = ""
    """What the study shows."""
    axis: str = "vertical"
    """``"vertical"`` (Wk, z) or ``"fore-aft"`` (Wd, x)."""
    duration_s: float = 60.0
    """Simulation length, s."""
    seed: int = 1
    """Seed of every random input."""
    controller_rate_hz: float = CONTROLLER_RATE_HZ
    """Controller and simulation rate, Hz (a rig's own rate wins)."""
    floor_rate_hz: float = 250.0
    """Sample rate of the generated floor signals, Hz (the controller rate must be a multiple)."""
    daily_exposure_h: float = 8.0
    """Daily exposure duration for A(8) and the daily VDV, h."""
    shock_exposure: ShockExposure = field(default_factory=ShockExposure)
    """The exposure history of ISO 2631-5 Annex C (start age, years, days per year) for R."""
    fade_in_s: float = 1.0
    """Raised-cosine fade-in of random and sine inputs, s (0: none): a record that starts
    at a non-zero acceleration would otherwise kick the seat at rest."""
    front_points: int = 12
    """Points of the limit-of-linear-control front per input (0: no front)."""
    occupants: tuple[OccupantSpec, ...] = (OccupantSpec("fitted"),)
    """The occupants."""
    monte_carlo: MonteCarloSpec | None = None
    """An occupant population, or ``None``."""
    seat: SeatSpec = field(default_factory=SeatSpec)
    """Seat, actuator and limits."""
    inputs: tuple[InputSpec, ...] = ()
    """The floor inputs."""
    controllers: tuple[ControllerSpec, ...] = ()
    """The controllers (after expanding sweeps)."""
    truths: tuple[TruthSpec, ...] = (TruthSpec("ideal"),)
    """The truths every case runs on (:mod:`workbench.study.truths`)."""
    ablation: bool = False
    """Also run each part of every non-ideal truth alone (the "where the promise goes" waterfall)."""
    report_timeseries: str = "main"
    """``[report] timeseries``: which cases' time series the report writes as CSV: ``"all"``,
    ``"main"`` (every case except the ablation's and a Monte Carlo population's) or ``"none"``."""
    report_shock_bounds: str | None = None
    """``[report] shock_bounds``: a bounds document (``workbench study bounds``,
    :mod:`workbench.study.bounds`), relative to the study file's folder; the report shows each
    controller's seat VDV on a shock input against its bounds.  None: no bounds."""
    warnings: tuple[str, ...] = ()
    """Warnings about the study (each one line naming the file and key): the plausibility checks of
    :func:`workbench.plausibility.study_warnings`, then :attr:`design_warnings`; any other check of
    the loader may append its own.
    ``workbench study run`` prints them, ``metrics.json`` records them, ``--strict`` refuses them."""
    tune: Any = None
    """``[tune]`` (:class:`workbench.study.tune_spec.TuneSpec`, ``workbench study tune``), or ``None``."""

    @property
    def folder(self) -> Path:
        """Folder of the study file (relative paths in it start here)."""
        return Path(self.path).resolve().parent

    @property
    def shock_bounds_path(self) -> Path | None:
        """``[report] shock_bounds`` resolved against :attr:`folder`, or None."""
        if self.report_shock_bounds is None:
            return None
        path = Path(self.report_shock_bounds).expanduser()
        return path if path.is_absolute() else self.folder / path

    @property
    def design_warnings(self) -> tuple[str, ...]:
        """Controllers designed on a truth that gives the nominal design.

        One line each, for stderr and metrics.json ``warnings``
        (:func:`workbench.study.truths.design_on_warnings`).
        """
        return design_on_warnings(self)


def _occupants(path: Path, raw: list) -> tuple[OccupantSpec, ...]:
    out = []
    for i, item in enumerate(raw):
        t = Table(item, path, f"occupants #{i + 1}")
        name = t.pop_str("name", required=True)
        parameters = t.pop_str("parameters", "default")
        if parameters not in OCCUPANT_NAMES and not parameters.lower().endswith(".toml") \
                and not (path.resolve().parent / parameters).is_file():
            raise t.error("parameters", f"names no occupant and no parameter file: {parameters!r} "
                                        f"(expected one of {', '.join(OCCUPANT_NAMES)} or a .toml file)")
        sex = t.pop_str("sex", "male")
        if sex not in SEXES:
            raise t.error("sex", f"must be one of {', '.join(SEXES)}, got {sex!r}")
        spec = OccupantSpec(name=name, parameters=parameters, design_on=t.pop_str("design_on"),
                            mass_kg=t.pop_number("mass_kg"), sex=sex)
        t.finish(("name", "parameters", "design_on", "mass_kg", "sex"))
        out.append(spec)
    return tuple(out) or (OccupantSpec("fitted"),)


def _monte_carlo(path: Path, raw: dict | None, occupants) -> MonteCarloSpec | None:
    if raw is None:
        return None
    t = Table(raw, path, "monte_carlo")
    base = t.pop_str("base", occupants[0].name)
    count = t.pop_int("count", 200, minimum=1)
    rng = t.pop("mass_range_kg", [50.0, 100.0])
    if (not isinstance(rng, list) or len(rng) != 2 or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                                        for v in rng) or not 0 < rng[0] <= rng[1]):
        raise InputError(f"{path}: [monte_carlo] 'mass_range_kg' must be [low, high] with 0 < low <= high, "
                         f"got {rng!r}")
    spec = MonteCarloSpec(base=base, count=count, mass_range_kg=(float(rng[0]), float(rng[1])),
                          scatter=t.pop_number("scatter", 0.1, allow_zero=True), seed=t.pop_int("seed", 0))
    t.finish(("base", "count", "mass_range_kg", "scatter", "seed"))
    if base not in {o.name for o in occupants}:
        raise InputError(f"{path}: [monte_carlo] 'base' names no occupant: {base!r}")
    from workbench.study.occupants import monte_carlo_names
    draws = monte_carlo_names(base, count)
    taken = [o.name for o in occupants if o.name in set(draws)]
    if taken:  # two occupants of one name: the draw was judged against the other's passive seat
        raise InputError(f"{path}: [monte_carlo] its draws are named {draws[0]} to {draws[-1]}, and occupant "
                         f"{taken[0]!r} has one of those names: rename the occupant")
    return spec


def _seat(path: Path, raw: dict | None) -> SeatSpec:
    t = Table(raw or {}, path, "seat")
    rig = t.pop_str("rig")
    force = t.pop_number("force_limit_n", 1000.0)
    stroke = t.pop_number("stroke_limit_m")
    seat_values = {}
    for key in ("ms", "ks", "cs"):
        if t.has(key):
            seat_values[key] = t.pop_number(key)
    if stroke is not None:
        seat_values["stroke_limit_m"] = stroke
    actuator = t.pop_table("actuator") or {"model": "ideal"}
    model = actuator.get("model", "ideal")
    if model not in _ACTUATOR_MODELS:
        raise InputError(f"{path}: [seat.actuator] 'model' must be one of {', '.join(_ACTUATOR_MODELS)}, "
                         f"got {model!r}")
    a = Table(actuator, path, "seat.actuator")
    a.pop_str("model")
    allowed = {"ideal": (), "first_order": ("bandwidth_hz",), "delayed": ("bandwidth_hz", "delay_s", "pade_order")}
    for key in allowed[model]:
        if key == "pade_order":
            a.pop_int(key, 3, minimum=1)
        else:
            a.pop_number(key, allow_zero=key == "delay_s")
    a.finish(("model",) + allowed[model])
    semi_active = None
    if t.has("semi_active"):
        semi_active = SemiActiveDamper.from_table(t.pop("semi_active"), f"{path}: [seat] semi_active")
    t.finish(("rig", "force_limit_n", "stroke_limit_m", "ms", "ks", "cs", "actuator", "semi_active"))
    if rig is not None and seat_values.keys() - {"stroke_limit_m"}:
        raise InputError(f"{path}: [seat] give either 'rig' or the seat parameters, not both")
    if rig is not None and "actuator" in (raw or {}):
        raise InputError(f"{path}: [seat] give either 'rig' or an actuator, not both (the rig names its actuator)")
    return SeatSpec(rig=rig, seat=seat_values, actuator=dict(actuator), force_limit_n=force, stroke_limit_m=stroke,
                    semi_active=semi_active)


def _inputs(path: Path, raw: list, floor_rate_hz: float | None = None) -> tuple[InputSpec, ...]:
    out = []
    for i, item in enumerate(raw):
        where = f"inputs #{i + 1}"
        t = Table(item, path, where)
        kind = t.pop_str("kind", required=True)
        if kind not in INPUT_KINDS:
            raise InputError(f"{path}: [{where}] 'kind' must be one of {', '.join(INPUT_KINDS)}, got {kind!r}")
        values = {}
        for key in INPUT_KINDS[kind]:
            if key in _STRING_INPUT_KEYS:
                v = t.pop_str(key, required=key in _INPUT_REQUIRED[kind])
            else:
                v = t.pop_number(key, required=key in _INPUT_REQUIRED[kind],
                             positive=not (key == "peak_mps2" and kind == "shock"), allow_zero=key == "start_s")
            if v is not None:
                values[key] = v
        if kind == "shocks":
            _shock_ride_values(path, where, values, floor_rate_hz)
        if kind == "shock":
            _pulse_samples(path, where, values["pulse_s"], floor_rate_hz)
        if kind == "iso7096":
            values["class"] = values["class"].strip().upper()
        default_name = values.get("class") if kind == "iso7096" else f"{kind}-{i + 1}"
        name = t.pop_str("name", default_name)
        design = t.pop_str("design_class", values.get("class", "EM1") if kind == "iso7096" else "EM1")
        spec = InputSpec(name=name, kind=kind, values=values, design_class=design.strip().upper(),
                         level=t.pop_number("level", 1.0), duration_s=t.pop_number("duration_s"))
        t.finish(_INPUT_COMMON + INPUT_KINDS[kind])
        out.append(spec)
    return tuple(out)


def _pulse_samples(path: Path, where: str, pulse_s: float, floor_rate_hz: float | None) -> None:
    """Refuse a half-sine pulse shorter than ``MIN_PULSE_SAMPLES`` floor samples (a ``shocks`` ride's or a
    ``shock``'s): sampled, it is a few values or none (a ``shock`` of 4 ms at 250 Hz fell between the samples and
    left a floor of 4e-12 m/s^2 that the cases were judged on)."""
    from workbench.iso.excitation import MIN_PULSE_SAMPLES

    if floor_rate_hz is not None and pulse_s * floor_rate_hz < MIN_PULSE_SAMPLES:
        raise InputError(f"{path}: [{where}] 'pulse_s' = {pulse_s:g} s is shorter than {MIN_PULSE_SAMPLES} "
                         f"samples of the study's floor_rate_hz = {floor_rate_hz:g} Hz")


def _shock_ride_values(path: Path, where: str, values: dict, floor_rate_hz: float | None) -> None:
    """Check a ``shocks`` input's background, polarity, rate and pulse (the numbers are positive already)."""
    from workbench.iso.excitation import ISO7096_CLASSES, ISO8608_CLASSES_M3, RECOVERY_PULSES, SHOCK_POLARITIES

    bg = values["background"].strip()
    road = bg.upper() in ISO8608_CLASSES_M3
    if bg.lower() == "none":
        values["background"] = "none"
    elif bg.upper() in ISO7096_CLASSES or road:
        values["background"] = bg.upper()
    else:
        raise InputError(f"{path}: [{where}] 'background' must be an ISO 7096 class (EM1..EM9), an ISO 8608 road "
                         f"class (A..H, with speed_mps) or \"none\", got {bg!r}")
    if road and "speed_mps" not in values:
        raise InputError(f"{path}: [{where}] 'speed_mps' is missing (the ISO 8608 road background {bg!r} needs it)")
    if not road and "speed_mps" in values:
        raise InputError(f"{path}: [{where}] 'speed_mps' is only for an ISO 8608 road background, not {bg!r}")
    polarity = values.setdefault("polarity", "both")
    if polarity not in SHOCK_POLARITIES:
        raise InputError(f"{path}: [{where}] 'polarity' must be one of {', '.join(SHOCK_POLARITIES)}, "
                         f"got {polarity!r}")
    values.setdefault("peak_spread", 0.3)
    _pulse_samples(path, where, values["pulse_s"], floor_rate_hz)
    span = values["pulse_s"] * (1.0 + RECOVERY_PULSES)
    if 60.0 / values["rate_per_min"] <= span:
        raise InputError(f"{path}: [{where}] 'rate_per_min' = {values['rate_per_min']:g} leaves no time between "
                         f"shocks: its mean gap {60.0 / values['rate_per_min']:g} s is not longer than a shock with "
                         f"its recovery ({span:g} s = {1 + RECOVERY_PULSES:g} x pulse_s)")


def whole_multiple(rate_hz: float, of_hz: float) -> bool:
    """``rate_hz`` is ``n x of_hz`` for a whole ``n >= 1`` (to 1e-9 relative)."""
    ratio = rate_hz / of_hz
    return round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-9 * ratio


def check_record_duration(where: str, duration_s: float, floor_rate_hz: float) -> None:
    """Refuse a record too short for ISO 2631-1's MTVV (InputError: ``where`` names the file and key).

    A generated record of ``duration_s`` at ``floor_rate_hz`` spans ``duration_s - 1 / floor_rate_hz`` (its
    first sample is at 0), and its metrics need the 1 s running r.m.s. window
    (:data:`workbench.iso.evaluation.RUNNING_RMS_WINDOW_S`) within it.  Before this check, a 0.5 s study ran
    and called every case, passive's included, "unstable: simulation diverged" (its MTVV not finite).

    Parameters
    ----------
    where : str
        The file and key, for the message (``"study.toml: [study] 'duration_s'"``).
    duration_s, floor_rate_hz : float
        The record's duration (s) and the rate it is generated at (Hz).

    Raises
    ------
    InputError
    """
    need = RUNNING_RMS_WINDOW_S + 1.0 / floor_rate_hz
    if duration_s < need * (1.0 - 1e-12):
        raise InputError(f"{where} = {duration_s:g} s is too short: the record must hold ISO 2631-1's "
                         f"{RUNNING_RMS_WINDOW_S:g} s running r.m.s. window (MTVV) after its first sample, "
                         f"so at least {need:g} s at floor_rate_hz = {floor_rate_hz:g} Hz")


def check_study_rates(path, controller_rate_hz: float, floor_rate_hz: float, axis: str, input_kinds) -> None:
    """Refuse a study rate its records cannot be judged or simulated at (InputError naming the file and key).

    The study's ``controller_rate_hz`` is also the rate its records are simulated and sampled at (a
    controller runs slower with its own ``[[controllers]] controller_rate_hz``), so it must be at least the
    ISO 2631-1 weighting's lowest rate (Wk and Wd: 200 Hz, twice their 100 Hz band limit); below it every
    case's metrics would fail.  A generated floor record (every kind but ``csv``, which keeps its file's
    rate) is sampled at ``floor_rate_hz`` and held over whole simulation steps, so the study's rate must
    be a whole multiple of it; otherwise every case would fail at run time.

    Parameters
    ----------
    path : path-like
        The study file, for the message.
    controller_rate_hz, floor_rate_hz : float
        ``[study] controller_rate_hz`` and ``[study] floor_rate_hz``, Hz.
    axis : str
        ``"vertical"`` (Wk) or ``"fore-aft"`` (Wd).
    input_kinds : iterable of str
        The kinds of the study's inputs.

    Raises
    ------
    InputError
    """
    weighting, _ = axis_weighting(axis)
    need = minimum_sample_rate_hz(weighting)
    if controller_rate_hz < need:
        raise InputError(f"{path}: [study] 'controller_rate_hz' = {controller_rate_hz:g} Hz is below {need:g} Hz: "
                         f"the records are simulated at the study's rate and ISO 2631-1's {weighting} needs at least "
                         f"{need:g} Hz (a slower controller: its [[controllers]] 'controller_rate_hz')")
    if any(kind != "csv" for kind in input_kinds) and not whole_multiple(controller_rate_hz, floor_rate_hz):
        raise InputError(f"{path}: [study] 'controller_rate_hz' = {controller_rate_hz:g} Hz is not a whole multiple "
                         f"of 'floor_rate_hz' = {floor_rate_hz:g} Hz: the generated floor records are sampled at "
                         f"floor_rate_hz and held over whole simulation steps")


def _controllers(path: Path, raw: list) -> tuple[ControllerSpec, ...]:
    out = []
    for i, item in enumerate(raw):
        where = f"controllers #{i + 1}"
        t = Table(item, path, where)
        family = t.pop_str("family", t.raw.get("name") if isinstance(t.raw.get("name"), str) else None)
        if family is None:
            raise InputError(f"{path}: [{where}] 'family' is missing")
        name = t.pop_str("name", family)
        options = t.pop_table("options")
        design_on = t.pop_str("design_on")
        rate = t.pop_number("controller_rate_hz")
        sweep = t.pop_table("sweep")
        t.finish(("name", "family", "options", "sweep", "design_on", "controller_rate_hz"))
        if not sweep:
            out.append(ControllerSpec(name, family, options, design_on, rate))
            continue
        if len(sweep) != 1:
            raise InputError(f"{path}: [{where}.sweep] sweeps one option, got {', '.join(sweep)}")
        (key, values), = sweep.items()
        if not isinstance(values, list) or not values:
            raise InputError(f"{path}: [{where}.sweep] '{key}' must be a non-empty array of values")
        for v in values:
            out.append(ControllerSpec(f"{name}[{key}={v:g}]" if isinstance(v, (int, float)) else f"{name}[{key}={v}]",
                                      family, {**options, key: v}, design_on, rate))
    names = [c.name for c in out]
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise InputError(f"{path}: controller name '{dup[0]}' is used twice")
    return tuple(out)


_TOP_KEYS = ("study", "occupants", "monte_carlo", "seat", "inputs", "controllers", "truths", "report", "tune")
#: ``[report] timeseries`` values.
REPORT_TIMESERIES = ("all", "main", "none")


def _report(path: Path, raw: dict) -> tuple[str, str | None]:
    """``[report]``: the ``timeseries`` choice (``"main"`` when absent) and the ``shock_bounds`` file."""
    table = Table(raw, path, "report")
    value = table.pop("timeseries", "main")
    bounds = table.pop("shock_bounds")
    table.finish(("timeseries", "shock_bounds"))
    if value not in REPORT_TIMESERIES:
        raise InputError(f"{path}: [report] 'timeseries' must be one of {', '.join(map(repr, REPORT_TIMESERIES))}, "
                         f"got {value!r}")
    if bounds is not None and not (isinstance(bounds, str) and bounds.strip()):
        raise InputError(f"{path}: [report] shock_bounds must be the path of a bounds file "
                         f"('workbench study bounds'), got {bounds!r}")
    return value, bounds


_STUDY_KEYS = ("name", "title", "description", "axis", "duration_s", "seed", "controller_rate_hz",
               "floor_rate_hz", "daily_exposure_h", "fade_in_s", "front_points", "ablation", "shock_exposure")


def parse_study(text: str, path: str | os.PathLike = "<study>", read_shock_bounds: bool = True) -> StudySpec:
    """Validate the TOML text of a study file.

    Parameters
    ----------
    text : str
        The file's text.
    path : path-like
        Where it came from (for messages, and relative paths in it).
    read_shock_bounds : bool, optional
        Read ``[report] shock_bounds``'s file now (refusing a missing or bad one, and adding its warnings);
        ``False`` for ``workbench study bounds``, which writes that file (a study naming a file not written
        yet was refused by the command that writes it).

    Returns
    -------
    StudySpec

    Raises
    ------
    InputError
        Bad TOML, an unknown table or key, a value of the wrong type, a
        missing required key, a reference to an occupant that does not exist.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    top = Table(doc, path, "top level")
    study = Table(top.pop_table("study"), path, "study")
    name = study.pop_str("name", path.stem)
    axis = study.pop_str("axis", "vertical")
    if axis not in ("vertical", "fore-aft"):
        raise InputError(f"{path}: [study] 'axis' must be 'vertical' or 'fore-aft', got {axis!r}")
    common = dict(
        title=study.pop_str("title", "") or "", description=study.pop_str("description", "") or "", axis=axis,
        duration_s=study.pop_number("duration_s", 60.0), seed=study.pop_int("seed", 1),
        controller_rate_hz=study.pop_number("controller_rate_hz", 500.0),
        floor_rate_hz=study.pop_number("floor_rate_hz", 250.0),
        daily_exposure_h=study.pop_number("daily_exposure_h", 8.0),
        fade_in_s=study.pop_number("fade_in_s", 1.0, allow_zero=True),
        front_points=study.pop_int("front_points", 12),
    )
    ablation = study.pop_bool("ablation", False)
    exposure = Table(study.pop_table("shock_exposure"), path, "study.shock_exposure")
    shock_exposure = ShockExposure(start_age_y=exposure.pop_number("start_age_y", 20.0, allow_zero=True),
                                   years=exposure.pop_int("years", 40, minimum=1),
                                   days_per_year=exposure.pop_number("days_per_year", 240.0))
    if shock_exposure.days_per_year > 366.0:
        raise InputError(f"{path}: [study.shock_exposure] 'days_per_year' must be at most 366, "
                         f"got {shock_exposure.days_per_year:g}")
    exposure.finish(("start_age_y", "years", "days_per_year"))
    study.finish(_STUDY_KEYS)
    occupants = _occupants(path, top.pop_tables("occupants"))
    for sex in sorted({getattr(o, "sex", "male") for o in occupants}):
        # ISO 2631-5 C.4: the ultimate strength must stay above the static stress over the history.
        check_shock_exposure(shock_exposure, sex, f"{path}: [study] shock_exposure")
    names = [o.name for o in occupants]
    for o in occupants:
        if names.count(o.name) > 1:
            raise InputError(f"{path}: occupant name '{o.name}' is used twice")
        if o.design_on is not None and o.design_on not in names:
            raise InputError(f"{path}: occupant '{o.name}': 'design_on' names no occupant: {o.design_on!r}")
    mc = _monte_carlo(path, top.pop("monte_carlo"), occupants)
    seat = _seat(path, top.pop("seat"))
    inputs = _inputs(path, top.pop_tables("inputs"), common["floor_rate_hz"])
    controllers = _controllers(path, top.pop_tables("controllers"))
    truths = parse_truths(path, top.pop_tables("truths"), axis, seat.force_limit_n, seat.stroke_limit_m)
    if ablation:  # its truths join the study's: a name of theirs on one of the study's made two truths of one name
        from workbench.study.truths import ablation_truths
        own = {t.name for t in truths}
        for t in ablation_truths(truths):
            if t.name in own:
                what = ("the waterfall's start" if t.ablation_of == "(waterfall start)"
                        else f"a part of {t.ablation_of!r}")
                raise InputError(f"{path}: [study] ablation adds a truth named {t.name!r} ({what}), and a "
                                 f"[[truths]] entry that is not it has that name: rename the entry")
    report_timeseries, report_shock_bounds = _report(path, top.pop_table("report"))
    from workbench.study.tune_spec import parse_tune  # [tune]: workbench study tune (docs/tuning.md)
    tune = parse_tune(path, top.pop_table("tune") if top.has("tune") else None, controllers, seat,
                      [i.name for i in inputs], [t.name for t in truths] or ["ideal"])
    check_record_duration(f"{path}: [study] 'duration_s'", common["duration_s"], common["floor_rate_hz"])
    for i, inp in enumerate(inputs):
        if inp.duration_s is not None:
            check_record_duration(f"{path}: [inputs #{i + 1}] '{inp.name}': 'duration_s'", inp.duration_s,
                                  common["floor_rate_hz"])
        length = inp.duration_s or common["duration_s"]
        faded = inp.kind in FADED_KINDS and not (inp.kind == "shocks" and inp.values["background"].lower() == "none")
        if faded and common["fade_in_s"] >= length:
            raise InputError(f"{path}: [study] 'fade_in_s' = {common['fade_in_s']:g} s is not shorter than the "
                             f"record of input '{inp.name}' ({length:g} s): a {inp.kind} record is faded in over "
                             f"fade_in_s, and all of it would be the fade")
    study_rate = common["controller_rate_hz"]
    check_study_rates(path, study_rate, common["floor_rate_hz"], axis, [i.kind for i in inputs])
    for c in controllers:
        if c.controller_rate_hz is not None:
            if not whole_multiple(study_rate, c.controller_rate_hz):
                raise InputError(f"{path}: controller '{c.name}': 'controller_rate_hz' = {c.controller_rate_hz:g} Hz "
                                 f"is not a whole fraction of the study's {study_rate:g} Hz")
    truth_names = [t.name for t in truths]
    for c in controllers:
        if c.design_on is not None and c.design_on not in truth_names:
            raise InputError(f"{path}: controller '{c.name}': 'design_on' names no truth: {c.design_on!r} "
                             f"(truths: {', '.join(truth_names)})")
    top.finish(_TOP_KEYS)
    if not inputs:
        raise InputError(f"{path}: no [[inputs]]")
    if not controllers:
        raise InputError(f"{path}: no [[controllers]]")
    input_names = [i.name for i in inputs]
    dup = [n for n in input_names if input_names.count(n) > 1]
    if dup:
        raise InputError(f"{path}: input name '{dup[0]}' is used twice")
    spec = StudySpec(name=name, path=str(path), text=text, sha256=hashlib.sha256(text.encode()).hexdigest(),
                     occupants=occupants, monte_carlo=mc, seat=seat, inputs=inputs, controllers=controllers,
                     truths=truths, ablation=ablation, report_timeseries=report_timeseries,
                     report_shock_bounds=report_shock_bounds, shock_exposure=shock_exposure, tune=tune, **common)
    bound_warnings = ()
    if report_shock_bounds is not None and read_shock_bounds:   # refused now, not after the cases ran; its warnings too
        from workbench.study.bounds import load_shock_bounds, shock_bounds_warnings
        stored = load_shock_bounds(spec.shock_bounds_path, f"{path}: [report] shock_bounds")
        bound_warnings = tuple(shock_bounds_warnings(spec, stored))
    # One list of warnings: the plausibility checks, the design_on check of the truths, the shock bounds file's.
    return dataclasses.replace(spec, warnings=spec.warnings + study_warnings(spec, _study_rig(spec))
                               + spec.design_warnings + bound_warnings)


def load_study(path: str | os.PathLike, read_shock_bounds: bool = True) -> StudySpec:
    """Read and validate a study file.

    Parameters
    ----------
    path : path-like
        A TOML study file.
    read_shock_bounds : bool, optional
        :func:`parse_study`'s.

    Returns
    -------
    StudySpec

    Raises
    ------
    InputError
        A missing or unreadable file, anything :func:`parse_study` refuses,
        or a controller family or option that no installed factory knows
        (:func:`check_controllers`).
    """
    spec = parse_study(read_text(path), path, read_shock_bounds)
    check_controllers(spec)
    return spec


def check_controllers(spec: StudySpec) -> None:
    """Check every controller's family and options against the installed factories.

    Done when a study is loaded, so a misspelt option is one error before any
    case runs, not a failed design after the others have run.

    Raises
    ------
    InputError
        Naming the file, the controller, its family and the option, with the
        options the family knows.
    """
    has_damper = spec.seat.semi_active is not None or _rig_semi_active(spec) is not None
    for c in spec.controllers:
        owner = f"{spec.path}: controller '{c.name}'"
        plugins.check_controller_options(c.family, c.options, owner)
        if controller_command(c.family) == COMMAND_DAMPER:
            # A semi-active family needs the damper; active and passive families run the fixed damper.
            check_command_fits(c.family, COMMAND_DAMPER, has_damper, owner)
            if spec.axis != "vertical":
                raise InputError(f"{owner}: a semi-active seat is modelled on the vertical axis only")


def controller_command(family: str) -> str:
    """A family's command kind: its factory's ``command`` attribute, ``"force"`` when it has none."""
    return getattr(plugins.controller_factory(family), "command", COMMAND_FORCE)


def _study_rig(spec: StudySpec):
    """The rig description the study's ``[seat] rig`` names, or ``None`` (none, or a missing file)."""
    if spec.seat.rig is None:
        return None
    rig_path = Path(spec.seat.rig)
    rig_path = rig_path if rig_path.is_absolute() else spec.folder / rig_path
    return load_rig(rig_path) if rig_path.is_file() else None  # study_setup names a missing file


def _rig_semi_active(spec: StudySpec):
    """The damper of the study's rig description, if it names one with ``[seat] semi_active``."""
    if spec.seat.rig is None:
        return None
    rig_path = Path(spec.seat.rig)
    rig_path = rig_path if rig_path.is_absolute() else spec.folder / rig_path
    if not rig_path.is_file():
        return None  # study_setup names the missing file
    return load_rig(rig_path).semi_active
