"""The ``[tune]`` table of a study: what ``workbench study tune`` tunes, against what, and how.

::

    [tune]
    controller = "lqg"            # a [[controllers]] label, or a label of family "passive" (the seat's ks, cs)
    aggregate = "worst"           # "worst" | "mean" over the study's inputs x occupants x truths
    objective = "seat_value"      # a metric of a case in metrics.json (a dotted path: seat.vdv_mps175)
    constraints = ["endstop_contact_samples <= 0", "status == 'ok'"]
    budget = 200                  # evaluations
    method = "tpe"                # "tpe" | "cmaes" | "de"
    seed = 1
    [tune.parameters]
    stroke_weight = { low = 1e-2, high = 1e3, scale = "log" }

:func:`parse_tune` validates it when the study is loaded
(:func:`workbench.study.schema.parse_study`): every bad value is one
:class:`~workbench.errors.InputError` naming the file and the key.  The
options a family can tune, their types and ranges come from its factory's
``option_specs`` (:func:`controllers.base.declare_options`); a ``bool`` or
``str`` option is refused, an ``int`` one is tuned as an integer.  A
constraint is ``METRIC OP LITERAL [on INPUT, ...]`` (ops ``<= < >= > == !=``; a number, a
quoted string or ``true``/``false``), read by a small parser, never
evaluated as Python.  The tuner itself is :mod:`workbench.tune`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from workbench import plugins
from workbench.errors import InputError
from workbench.plausibility import RANGES

__all__ = [
    "AGGREGATES",
    "CONSTRAINT_OPS",
    "METRIC_PATHS",
    "PASSIVE_METRICS",
    "PASSIVE_PARAMETERS",
    "TUNE_METHODS",
    "Constraint",
    "ParameterSpec",
    "TuneSpec",
    "metric_value",
    "parse_constraint",
    "parse_tune",
    "scope_applies",
    "split_scope",
]

#: ``[tune] method`` values: Optuna's TPE, Optuna's CMA-ES (the ``cmaes`` package), SciPy's differential evolution.
TUNE_METHODS = ("tpe", "cmaes", "de")
#: ``[tune] aggregate`` values: the objective's largest value over the cases, or its mean.
AGGREGATES = ("worst", "mean")
#: Constraint operators, longest first (the parser tries them in this order).
CONSTRAINT_OPS = ("<=", ">=", "==", "!=", "<", ">")

_EVALUATION = ("aw_mps2", "vdv_mps175", "mtvv_mps2", "crest_factor", "peak_mps2", "a8_mps2", "vdv_exposure_mps175")
_SPINE = ("dz_mps2", "dzd_mps2", "sd_mpa", "r_factor", "injury_probability")
#: Metrics of a case of metrics.json (``docs/studies.md``) a tune may name, with their kind: ``"number"``,
#: ``"string"`` or ``"bool"``.  tests/test_tune.py checks every one against a real case's entry.
METRIC_PATHS: dict[str, str] = {
    **{k: "number" for k in ("seat_value", "seat_value_vdv", "stroke_rms_m", "stroke_max_m", "force_rms_n",
                             "force_max_n", "force_cmd_rms_n", "power_mean_w", "power_peak_w",
                             "head_transmissibility_4_6hz_max", "head_transmissibility_4_6hz_db_below_passive",
                             "seat_vdv_ratio_to_passive", "seat_dz_ratio_to_passive", "seat_peak_ratio_to_passive",
                             "fallback_count", "endstop_contact_samples",
                             "closed_loop_spectral_radius", "limit_violations.stroke_samples",
                             "limit_violations.force_samples")},
    **{f"{where}.{k}": "number" for where in ("seat", "head", "floor") for k in _EVALUATION},
    **{f"seat.{k}": "number" for k in _SPINE},
    "status": "string",
    "worse_than_passive": "bool",
}
#: Metrics measured against the passive seat on the same case: a trial naming one also runs the passive seat.
PASSIVE_METRICS = ("worse_than_passive", "head_transmissibility_4_6hz_db_below_passive",
                   "seat_vdv_ratio_to_passive", "seat_dz_ratio_to_passive", "seat_peak_ratio_to_passive")
#: A passive label's tuned parameters: the seat's stiffness and damping, within their plausible ranges.
PASSIVE_PARAMETERS = {"ks": RANGES["seat_stiffness"], "cs": RANGES["seat_damping"]}

_TUNE_KEYS = ("controller", "aggregate", "objective", "constraints", "budget", "method", "seed", "parameters")
_PARAMETER_KEYS = ("low", "high", "scale")
_PATH_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*")
_SCOPE_RE = re.compile(r"(?P<literal>'[^']*'|\"[^\"]*\"|\S+)(?:\s+on\s+(?P<names>.*))?\Z", re.S)
_NUMBER_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


@dataclass(frozen=True)
class Constraint:
    """One constraint ``metric op value``, evaluated on every case of a trial."""

    text: str
    """As written in the study."""
    metric: str
    """A key of :data:`METRIC_PATHS`."""
    op: str
    """One of :data:`CONSTRAINT_OPS`."""
    value: float | str | bool
    """The literal."""
    inputs: tuple[str, ...] = ()
    """The ``[[inputs]]`` names it applies to (``... on EM1, EM3``); empty: every input."""
    truths: tuple[str, ...] = ()
    """The ``[[truths]]`` names it applies to (``... on pulse, realistic``); empty: every truth."""

    def applies(self, entry: dict) -> bool:
        """Whether the constraint is asked of a case (see :func:`scope_applies`)."""
        return scope_applies(entry, self.inputs, self.truths)

    def violation(self, entry: dict) -> float:
        """How far a case's metrics.json entry breaks the constraint: 0 when it holds.

        A number: the distance to the bound (at least 1e-12 when broken, so a strict bound met with
        equality counts); a string or boolean, or a metric the case does not have: 1.  A case on an
        input the constraint does not name (:meth:`applies`): 0.
        """
        if not self.applies(entry):
            return 0.0
        x = metric_value(entry, self.metric)
        if x is None or (isinstance(x, float) and not math.isfinite(x)):
            return 1.0
        if not isinstance(self.value, (int, float)) or isinstance(self.value, bool):
            holds = (x == self.value) if self.op == "==" else (x != self.value)
            return 0.0 if holds else 1.0
        x, c = float(x), float(self.value)
        holds = {"<=": x <= c, "<": x < c, ">=": x >= c, ">": x > c, "==": x == c, "!=": x != c}[self.op]
        return 0.0 if holds else max(abs(x - c), 1e-12)


@dataclass(frozen=True)
class ParameterSpec:
    """One tuned parameter and its search range."""

    name: str
    """The option (or ``ks`` / ``cs`` of a passive seat)."""
    low: float
    high: float
    scale: str = "linear"
    """``"linear"`` or ``"log"``."""
    type: str = "float"
    """``"float"`` or ``"int"``."""


@dataclass(frozen=True)
class TuneSpec:
    """A validated ``[tune]`` table."""

    controller: str
    """The tuned ``[[controllers]]`` label."""
    family: str
    """Its family (``passive``: the seat's ``ks``, ``cs`` are tuned)."""
    parameters: tuple[ParameterSpec, ...]
    objective: str = "seat_value"
    aggregate: str = "worst"
    constraints: tuple[Constraint, ...] = ()
    budget: int = 200
    method: str = "tpe"
    seed: int = 1
    objective_inputs: tuple[str, ...] = ()
    """``objective = "METRIC on NAME, ..."``: the inputs the objective aggregates over (empty: every one)."""
    objective_truths: tuple[str, ...] = ()
    """... and the truths (empty: every one)."""

    def objective_applies(self, entry: dict) -> bool:
        """Whether a case counts in the objective (:func:`scope_applies`)."""
        return scope_applies(entry, self.objective_inputs, self.objective_truths)

    @property
    def needs_passive(self) -> bool:
        """Whether a trial must also run the passive seat (a constraint or objective of :data:`PASSIVE_METRICS`)."""
        return self.family != "passive" and (self.objective in PASSIVE_METRICS
                                             or any(c.metric in PASSIVE_METRICS for c in self.constraints))

    def to_dict(self) -> dict:
        """The table as JSON (``tune.json``'s ``tune``)."""
        return {"controller": self.controller, "family": self.family, "objective": self.objective,
                "objective_on": [*self.objective_inputs, *self.objective_truths],
                "aggregate": self.aggregate, "constraints": [c.text for c in self.constraints],
                "budget": self.budget, "method": self.method, "seed": self.seed,
                "parameters": {p.name: {"low": p.low, "high": p.high, "scale": p.scale, "type": p.type}
                               for p in self.parameters}}


def scope_applies(entry: dict, inputs=(), truths=()) -> bool:
    """Whether a case is in an ``on`` list's scope: its input among ``inputs`` and its truth among ``truths``.

    An empty tuple names every input (truth).  A case of the study's own design model has the truth
    ``"ideal"`` when the study declares no ``[[truths]]``.
    """
    return (not inputs or entry.get("input") in inputs) and (not truths or entry.get("truth") in truths)


def split_scope(text: str, where: str, inputs=None, truths=None):
    """Split ``NAME, NAME`` (what follows ``on``) into input and truth names.

    Parameters
    ----------
    text : str
        The names, comma-separated.
    where : str
        For the message.
    inputs, truths : sequence of str, optional
        The study's ``[[inputs]]`` and ``[[truths]]`` names (``None``: every name counts as an input, unchecked).

    Returns
    -------
    (tuple of str, tuple of str)
        The input names and the truth names (a name that is both counts as an input).

    Raises
    ------
    InputError
        An empty name, or one that is no input or truth of the study.
    """
    names = tuple(n.strip() for n in text.split(","))
    if not all(names):
        raise InputError(f"{where} does not parse: {text!r} (after 'on': input or truth names separated by commas)")
    if inputs is None:
        return names, ()
    truths = tuple(truths or ())
    unknown = [n for n in names if n not in inputs and n not in truths]
    if unknown:
        raise InputError(f"{where}: 'on' names no [[inputs]] or [[truths]] of the study: {unknown[0]!r} "
                         f"(inputs: {', '.join(inputs) or 'none'}; truths: {', '.join(truths) or 'none'})")
    return tuple(n for n in names if n in inputs), tuple(n for n in names if n not in inputs)


def metric_value(entry: dict, path: str):
    """The value at a dotted ``path`` of a case's metrics.json entry, or ``None`` when it has none."""
    value = entry
    for part in path.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def parse_constraint(text, where: str, inputs=None, truths=None) -> Constraint:
    """Parse ``METRIC OP LITERAL`` or ``METRIC OP LITERAL on INPUT, INPUT`` (no Python is evaluated).

    Parameters
    ----------
    text : str
    where : str
        ``"FILE: [tune] 'constraints' #N"``, for the message.
    inputs, truths : sequence of str, optional
        The study's ``[[inputs]]`` and ``[[truths]]`` names: an ``on`` list must name only these
        (:func:`split_scope`; ``None``: not checked, every name an input).

    Raises
    ------
    InputError
        Not a string, no operator, an unknown metric, a literal that is no finite number, quoted
        string or ``true``/``false``, or one of the wrong kind for the metric; an empty ``on`` list or
        one naming no input of the study.
    """
    if not isinstance(text, str):
        raise InputError(f"{where} must be a string 'METRIC OP VALUE', got {text!r}")
    s = text.strip()
    m = _PATH_RE.match(s)
    rest = s[m.end():].lstrip() if m else ""
    op = next((o for o in CONSTRAINT_OPS if rest.startswith(o)), None)
    if m is None or op is None:
        raise InputError(f"{where} does not parse: {text!r} (expected 'METRIC OP VALUE', OP one of "
                         f"{' '.join(CONSTRAINT_OPS)})")
    metric, literal = m.group(0), rest[len(op):].strip()
    scope = ((), ())
    on = _SCOPE_RE.match(literal)
    if on is not None and on.group("names") is not None:
        literal = on.group("literal")
        scope = split_scope(on.group("names"), f"{where} ({text!r})", inputs, truths)
    kind = METRIC_PATHS.get(metric)
    if kind is None:
        raise InputError(f"{where}: unknown metric {metric!r} in {text!r} (known: {', '.join(METRIC_PATHS)})")
    if len(literal) >= 2 and literal[0] == literal[-1] and literal[0] in "'\"" and literal[0] not in literal[1:-1]:
        value, got = literal[1:-1], "string"
    elif literal in ("true", "false"):
        value, got = literal == "true", "bool"
    elif _NUMBER_RE.fullmatch(literal) and math.isfinite(float(literal)):
        value, got = float(literal), "number"
    else:
        raise InputError(f"{where} does not parse: {text!r} (the value must be a number, a quoted string or "
                         f"true/false, got {literal!r})")
    if got != kind:
        raise InputError(f"{where}: {metric!r} is a {kind}, compared with a {got} in {text!r}")
    if kind != "number" and op not in ("==", "!="):
        raise InputError(f"{where}: a {kind} metric takes == or !=, not {op!r}, in {text!r}")
    return Constraint(text=text, metric=metric, op=op, value=value, inputs=scope[0], truths=scope[1])


def _number(where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def _parameter(path: Path, name: str, raw, declared, family: str) -> ParameterSpec:
    """One ``[tune.parameters]`` entry, checked against the family's declared type and range."""
    where = f"{path}: [tune.parameters] '{name}'"
    if not isinstance(raw, dict):
        raise InputError(f"{where} must be a table {{ low = ..., high = ..., scale = ... }}, got {raw!r}")
    extra = [k for k in raw if k not in _PARAMETER_KEYS]
    if extra:
        raise InputError(f"{where}: unknown key '{extra[0]}' (expected: {', '.join(_PARAMETER_KEYS)})")
    kind = getattr(declared, "type", "float")
    if kind not in ("float", "int"):
        raise InputError(f"{where}: option of '{family}' is a {kind}, not a number: it cannot be tuned")
    low = _number(f"{where} 'low'", raw.get("low", declared.low))
    high = _number(f"{where} 'high'", raw.get("high", declared.high))
    scale = raw.get("scale", getattr(declared, "scale", "linear"))
    if scale not in ("linear", "log"):
        raise InputError(f"{where} 'scale' must be 'linear' or 'log', got {scale!r}")
    if kind == "int" and (low != int(low) or high != int(high)):
        raise InputError(f"{where}: an integer option needs integer 'low' and 'high', got {low:g}, {high:g}")
    if not low < high:
        raise InputError(f"{where}: 'low' must be below 'high', got low = {low:g} >= high = {high:g}")
    if scale == "log" and low <= 0:
        raise InputError(f"{where}: scale = 'log' needs 'low' > 0, got {low:g}")
    lo, hi = declared.low, declared.high
    if low < lo or high > hi:
        raise InputError(f"{where}: [{low:g}, {high:g}] leaves the range '{family}' declares for it, "
                         f"[{lo:g}, {hi:g}]")
    return ParameterSpec(name, low, high, scale, kind)


def parse_tune(path, raw: dict | None, controllers, seat, inputs=None, truths=None) -> TuneSpec | None:
    """Validate a study's ``[tune]`` table.

    Parameters
    ----------
    path : path-like
        The study file (for messages).
    raw : dict or None
        The table as TOML read it; ``None``: the study has none.
    controllers : sequence of ControllerSpec
        The study's controllers (the label must be one of them).
    seat : SeatSpec
        The study's seat (a passive tune needs its parameters, not a rig).
    inputs, truths : sequence of str, optional
        The study's ``[[inputs]]`` and ``[[truths]]`` names, which an ``on`` list must name.

    Returns
    -------
    TuneSpec or None

    Raises
    ------
    InputError
        One line naming the file and key: an unknown key, controller label, option or metric; a
        non-numeric option; ``low >= high``; ``scale = "log"`` with ``low <= 0``; a constraint that
        does not parse; a budget < 1; an unknown method or aggregate.
    """
    if raw is None:
        return None
    path = Path(path)
    if not isinstance(raw, dict):
        raise InputError(f"{path}: 'tune' must be a table ([tune])")
    extra = [k for k in raw if k not in _TUNE_KEYS]
    if extra:
        raise InputError(f"{path}: [tune] unknown key '{extra[0]}' (expected: {', '.join(_TUNE_KEYS)})")

    def string(key, default=None):
        value = raw.get(key, default)
        if not isinstance(value, str) or not value.strip():
            raise InputError(f"{path}: [tune] '{key}' {'is missing' if value is None else f'must be a non-empty string, got {value!r}'}")
        return value

    label = string("controller")
    by_name = {c.name: c for c in controllers}
    if label not in by_name:
        raise InputError(f"{path}: [tune] 'controller' names no [[controllers]] label: {label!r} "
                         f"(labels: {', '.join(by_name) or 'none'})")
    family = by_name[label].family
    aggregate = string("aggregate", "worst")
    if aggregate not in AGGREGATES:
        raise InputError(f"{path}: [tune] 'aggregate' must be one of {', '.join(AGGREGATES)}, got {aggregate!r}")
    objective = string("objective", "seat_value")
    objective_scope = ((), ())
    on = re.fullmatch(r"(\S+)\s+on(?:\s+(.*))?", objective.strip(), re.S)
    if on is not None:
        objective = on.group(1)
        objective_scope = split_scope(on.group(2) or "", f"{path}: [tune] 'objective'", inputs, truths)
    if METRIC_PATHS.get(objective) != "number":
        what = "is not a number" if objective in METRIC_PATHS else "is no metric of a case"
        numbers = ", ".join(k for k, v in METRIC_PATHS.items() if v == "number")
        raise InputError(f"{path}: [tune] 'objective' {objective!r} {what} (metrics: {numbers})")
    method = string("method", "tpe")
    if method not in TUNE_METHODS:
        raise InputError(f"{path}: [tune] 'method' must be one of {', '.join(TUNE_METHODS)}, got {method!r}")
    budget, seed = raw.get("budget", 200), raw.get("seed", 1)
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise InputError(f"{path}: [tune] 'budget' must be an integer >= 1, got {budget!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"{path}: [tune] 'seed' must be an integer >= 0, got {seed!r}")
    texts = raw.get("constraints", [])
    if not isinstance(texts, list):
        raise InputError(f"{path}: [tune] 'constraints' must be an array of strings, got {texts!r}")
    constraints = tuple(parse_constraint(t, f"{path}: [tune] 'constraints' #{i + 1}", inputs, truths)
                        for i, t in enumerate(texts))
    params_raw = raw.get("parameters", {})
    if not isinstance(params_raw, dict):
        raise InputError(f"{path}: [tune] 'parameters' must be a table ([tune.parameters])")
    if family == "passive":
        if seat.rig is not None:
            raise InputError(f"{path}: [tune] 'controller' {label!r} is passive: its tune varies [seat] ks and cs, "
                             f"which a rig description fixes")
        declared = {name: _Declared("float", r.low, r.high, "log") for name, r in PASSIVE_PARAMETERS.items()}
        params_raw = params_raw or {name: {} for name in declared}
    else:
        factory = plugins.controller_factory(family)
        declared = dict(getattr(factory, "option_specs", {}) or {})
        known = getattr(factory, "option_names", ())
    falls_back = family != "passive" and getattr(factory, "falls_back", False)
    if not falls_back:
        # null on every case of a family that cannot fall back: the tune scored every trial as failed (1e6)
        named = [("'objective'", objective)] + [(f"'constraints' #{i + 1}", c.metric)
                                                for i, c in enumerate(constraints)]
        for where, metric in named:
            if metric == "fallback_count":
                raise InputError(f"{path}: [tune] {where} names fallback_count, which {label!r} (family "
                                 f"'{family}') does not keep: only a family that can fall back (an MPC) counts "
                                 f"its fallbacks")
        if not params_raw:
            raise InputError(f"{path}: [tune] 'parameters' is missing: name the options of {label!r} to tune")
    parameters = []
    for name, entry in params_raw.items():
        if name not in declared:
            if family == "passive":
                raise InputError(f"{path}: [tune.parameters] '{name}': a passive seat's tune varies ks and cs only")
            if name in known:
                raise InputError(f"{path}: [tune.parameters] '{name}': '{family}' declares no type for this "
                                 f"option, so it cannot be tuned")
            raise InputError(f"{path}: [tune.parameters] '{name}' is no option of '{family}' "
                             f"(known: {', '.join(known) or 'none'})")
        parameters.append(_parameter(path, name, entry, declared[name], family))
    return TuneSpec(controller=label, family=family, parameters=tuple(parameters), objective=objective,
                    aggregate=aggregate, constraints=constraints, budget=budget, method=method, seed=seed,
                    objective_inputs=objective_scope[0], objective_truths=objective_scope[1])


@dataclass(frozen=True)
class _Declared:
    """A declared range in the shape of :class:`controllers.base.OptionSpec` (the passive seat's ks, cs)."""

    type: str
    low: float
    high: float
    scale: str
