"""One validator for the numbers users give: parameters, rates, durations, time vectors.

Every physical quantity the workbench accepts from a user (a mass, a
stiffness, a sample rate, a duration) goes through :func:`positive_number`
(or :func:`finite_number`, :func:`integer`, :func:`number_in_interval` for a
signed value, a count, a fraction), so all of them fail the same way: an :class:`~workbench.errors.InputError`
whose one line names the owner, the field, what is wrong and the value.
Also here, because several stages need them and may import only the shared
top level: the frequency-vector check, the one uniform-time check (ISO
evaluation of a CSV and the simulator's floor signal) and the validated
base of the parameter dataclasses (human sets and seat parameters), and
:class:`Table`, the one table validator of every input-file loader (unknown
keys, types, finite and positive numbers; one unknown-key message,
:func:`unknown_key_error`).
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any, ClassVar, Iterable, Mapping

import numpy as np

from workbench.errors import InputError

__all__ = [
    "Table",
    "check_frequency_vector",
    "TIME_STEP_TOLERANCE",
    "finite_number",
    "integer",
    "number_in_interval",
    "positive_number",
    "uniform_sample_rate_hz",
    "unknown_key_error",
]


def _subject(name: str, kind: str) -> str:
    """How a message names the value: ``'stroke_m'``, or ``option 'horizon'`` with a kind."""
    return f"{kind} '{name}'" if kind else f"'{name}'"


def _requirement(word: str, kind: str) -> str:
    """``positive``, or with a kind the factories' noun form ``a positive number``."""
    return f"a {word} number" if kind else word


def _number_problem(value, *, signed: bool = True, allow_zero: bool = False) -> str | None:
    """What is wrong with ``value`` as a number: ``"type"``, ``"finite"``, ``"positive"``,
    ``"non-negative"``, or ``None`` for a good one (the one check every validator here words).

    ``bool`` and strings are not numbers; numpy scalars are.  ``signed`` accepts any sign;
    otherwise the value must be positive (or zero, with ``allow_zero``).
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        return "type"
    value = float(value)
    if not math.isfinite(value):
        return "finite"
    if not signed and (value < 0.0 or (value == 0.0 and not allow_zero)):
        return "non-negative" if allow_zero else "positive"
    return None


def finite_number(owner: str, name: str, value, unit: str = "", *, kind: str = "") -> float:
    """``value`` as a float if it is a finite real number (any sign).

    Parameters
    ----------
    owner : str
        What the value belongs to (a class, a file and section, a function).
    name : str
        The field's name.
    value : object
        The value to check; ``bool`` and strings are refused, numpy scalars accepted.
    unit : str
        Unit shown in the message.
    kind : str
        What the field is (``"option"`` of a controller factory, ``"parameter"``),
        put before its name; the requirement is then worded as a noun, as the
        factories' messages are (``option 'x' must be a finite number``).

    Returns
    -------
    float

    Raises
    ------
    InputError
        ``"<owner>: [<kind> ]'<name>' must be a number | finite, got <value>"``.
    """
    problem = _number_problem(value)
    if problem == "type":
        raise InputError(f"{owner}: {_subject(name, kind)} must be a number, got {value!r}")
    value = float(value)
    if problem == "finite":
        raise InputError(f"{owner}: {_subject(name, kind)} must be {_requirement('finite', kind)}, "
                         f"got {value} {unit}".rstrip())
    return value


def positive_number(owner: str, name: str, value, unit: str = "", *, allow_zero: bool = False,
                    allow_inf: bool = False, kind: str = "") -> float:
    """``value`` as a float if it is a finite positive (or, optionally, zero) real number.

    Parameters
    ----------
    owner, name, value, unit
        As for :func:`finite_number`.
    allow_zero : bool
        Accept 0 (for quantities such as a delay or a damping that may vanish).
    allow_inf : bool
        Accept ``+inf`` (a limit that may be absent, such as a force limit).
    kind : str
        As for :func:`finite_number` (``option 'x' must be a positive number``).

    Returns
    -------
    float

    Raises
    ------
    InputError
        ``"<owner>: [<kind> ]'<name>' must be a number | finite | positive | non-negative, got <value> <unit>"``.
    """
    if allow_inf and isinstance(value, (float, np.floating)) and value == math.inf:
        return math.inf
    value = finite_number(owner, name, value, unit, kind=kind)
    word = _number_problem(value, signed=False, allow_zero=allow_zero)
    if word is not None:
        raise InputError(f"{owner}: {_subject(name, kind)} must be {_requirement(word, kind)}, "
                         f"got {value:g} {unit}".rstrip())
    return value


def integer(owner: str, name: str, value, *, minimum: int | None = None, maximum: int | None = None,
            kind: str = "") -> int:
    """``value`` as an int if it is an integer (``int`` or a numpy integer, not ``bool``) within bounds.

    Parameters
    ----------
    owner, name : str
        As for :func:`positive_number`.
    value : object
        A float with an integral value (``25.0``) is refused: a count is written as one.
    minimum, maximum : int, optional
        Inclusive bounds.
    kind : str
        What the field is, put before its name in the message (``"option"``).

    Returns
    -------
    int

    Raises
    ------
    InputError
        ``"<owner>: [<kind> ]'<name>' must be <an integer | a positive integer | an integer >= m>[ <= M], got
        <value>"``: one requirement, whatever failed.
    """
    want = "an integer" if minimum is None else "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
    if maximum is not None:
        want += f" <= {maximum}"
    ok = not isinstance(value, bool) and isinstance(value, (int, np.integer))
    if not ok or (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise InputError(f"{owner}: {_subject(name, kind)} must be {want}, got {value!r}")
    return int(value)


def number_in_interval(owner: str, name: str, value, low: float, high: float, *, closed_low: bool = False,
                       closed_high: bool = True, kind: str = "") -> float:
    """``value`` as a float if it is a finite real number in an interval (``(0, 1]`` by default bounds).

    Parameters
    ----------
    owner, name : str
        As for :func:`positive_number`.
    value : object
    low, high : float
        The interval's ends.
    closed_low, closed_high : bool
        Whether each end belongs to it (default: open below, closed above, ``(low, high]``).
    kind : str
        What the field is, put before its name in the message (``"option"``).

    Returns
    -------
    float

    Raises
    ------
    InputError
        ``"<owner>: [<kind> ]'<name>' must be in (low, high], got <value>"`` (or must be a number / finite).
    """
    value = finite_number(owner, name, value, kind=kind)
    above = value >= low if closed_low else value > low
    below = value <= high if closed_high else value < high
    if not (above and below):
        span = f"{'[' if closed_low else '('}{low:g}, {high:g}{']' if closed_high else ')'}"
        raise InputError(f"{owner}: {_subject(name, kind)} must be in {span}, got {value:g}")
    return value


def check_frequency_vector(frequency_hz, owner: str) -> np.ndarray:
    """``frequency_hz`` as a 1-D float array of finite, positive frequencies.

    Parameters
    ----------
    frequency_hz : array_like
        Frequencies, Hz.
    owner : str
        Who asks, for the error message.

    Returns
    -------
    ndarray

    Raises
    ------
    InputError
        If the array is not 1-D and non-empty, or a value is not finite and
        positive.
    """
    f = np.asarray(frequency_hz, dtype=float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise InputError(f"{owner}: frequency_hz must be a 1-D array of finite positive frequencies")
    return f


#: Largest timing error accepted in a "uniform" time vector, as a fraction of
#: the mean step, both step to step and against the uniform grid
#: ``t0 + k * dt``.  The evaluation and the simulator place sample ``k`` at
#: ``t0 + k * dt``; an error of 1 % of a step shifts the phase of an 80 Hz
#: component sampled at 1 kHz by 2π·80·1e-5 s = 0.29° and changes no r.m.s.
#: value measurably, while a dropped or doubled sample (a whole step) is
#: refused.  It accepts times written with microsecond resolution at rates up
#: to 10 kHz (rounding moves a step by at most 1 µs), which a tolerance near
#: float precision (the simulator's former 1e-6) refused for ordinary files.
TIME_STEP_TOLERANCE = 0.01


def uniform_sample_rate_hz(time_s, where: str, *, row_name: str = "sample", first_row: int = 0) -> float:
    """Sample rate of a strictly increasing, uniformly sampled time vector.

    The one uniform-time check of the workbench (ISO evaluation of a CSV, the
    simulator's floor signal).

    Parameters
    ----------
    time_s : array_like
        Sample times, s.
    where : str
        Prefix for error messages (a file and column, or "floor signal").
    row_name : str
        What a sample is called in messages ("sample", "data row").
    first_row : int
        Number given to the first sample in messages (0 for an array index,
        1 for a 1-based data row).

    Returns
    -------
    float
        ``(n - 1) / (t[-1] - t[0])``, Hz.

    Raises
    ------
    InputError
        Fewer than two samples, a time that is not finite, a step that is not
        positive, or a step or a time off the uniform grid by more than
        :data:`TIME_STEP_TOLERANCE` of the mean step.  The message names the
        sample (``row_name`` and its number counted from ``first_row``).
    """
    t = np.asarray(time_s, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise InputError(f"{where}: need a 1-D time vector of at least two samples, got shape {t.shape}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{where}: time of {row_name} {i + first_row} is {t[i]} (not finite)")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{where}: time is not increasing at {row_name} {i + 1 + first_row} "
                         f"({t[i]:.9g} s then {t[i + 1]:.9g} s)")
    dt = (t[-1] - t[0]) / (t.size - 1)
    # Name the worst step: with one bad step every other one is off the mean a little.
    dev = np.abs(steps - dt)
    i = int(np.argmax(dev))
    if dev[i] > TIME_STEP_TOLERANCE * dt:
        raise InputError(f"{where}: non-uniform time step at {row_name} {i + 1 + first_row} "
                         f"({steps[i]:.9g} s against a mean step of {dt:.9g} s)")
    drift = np.abs(t - (t[0] + dt * np.arange(t.size)))
    i = int(np.argmax(drift))
    if drift[i] > TIME_STEP_TOLERANCE * dt:
        raise InputError(f"{where}: time of {row_name} {i + first_row} drifts {drift[i]:.3g} s off the uniform grid "
                         f"of step {dt:.9g} s")
    return 1.0 / dt


class ValidatedParameters:
    """Base of the frozen parameter dataclasses: every field a finite positive number.

    Serves the seated-human parameter sets (:mod:`workbench.human.parameters`)
    and the seat, cushion and backrest parameters (:mod:`workbench.seat.suspension`):
    one validation, one ``as_dict``/``replace``/``from_mapping``.  A subclass
    sets :attr:`UNITS` (field -> SI unit, shown in error messages).
    """

    UNITS: ClassVar[Mapping[str, str]] = {}

    def __post_init__(self):
        owner = type(self).__name__
        for f in fields(self):
            object.__setattr__(self, f.name, positive_number(owner, f.name, getattr(self, f.name),
                                                             self.UNITS.get(f.name, "")))

    def as_dict(self) -> dict[str, float]:
        """Field name -> value (SI), in the dataclass field order."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def replace(self, **changes):
        """A copy with some values changed (validated again)."""
        return type(self)(**{**self.as_dict(), **changes})

    @classmethod
    def from_mapping(cls, values: Mapping[str, float], *, source: str | None = None):
        """Build from a field -> value mapping; unknown or missing keys are errors.

        Parameters
        ----------
        values : mapping
            Field -> value in SI units.
        source : str, optional
            Name used in error messages (a file name and section).

        Returns
        -------
        ValidatedParameters
            An instance of ``cls``.

        Raises
        ------
        InputError
            Naming the source and the first unknown, missing or invalid key.
        """
        owner = source or cls.__name__
        expected = [f.name for f in fields(cls)]
        Table(values, owner, keys=expected)
        missing = [k for k in expected if k not in values]
        if missing:
            raise InputError(f"{owner}: missing key '{missing[0]}'")
        checked = {k: positive_number(owner, k, values[k], cls.UNITS.get(k, "")) for k in expected}
        return cls(**checked)


# ---------------------------------------------------------------------------
# checked access to the tables of input files (TOML tables, JSON objects)
# ---------------------------------------------------------------------------

def unknown_key_error(owner: str, key: str, expected: Iterable[str]) -> InputError:
    """The one unknown-key error of every loader.

    Parameters
    ----------
    owner : str
        Where the table is, as the message starts: ``"study.toml: [seat]"``, or
        ``"run.json:"`` for a top-level object.
    key : str
        The key no loader knows.
    expected : iterable of str
        The keys the table takes (``none`` is printed when it takes none).

    Returns
    -------
    InputError
        ``"<owner> unknown key '<key>' (expected: a, b, c)"``, to be raised.
    """
    known = ", ".join(expected) or "none"
    return InputError(f"{owner} unknown key '{key}' (expected: {known})")


class Table:
    """A table of an input file whose keys are taken one by one; a key nobody takes is an error.

    Every loader (study files, rig descriptions and logs, virtual rigs, truths,
    parameter files, the semi-active damper's table) reads its tables through
    this class, so an unknown key, a value of the wrong type and a number that
    is not finite or not positive fail the same way: an
    :class:`~workbench.errors.InputError` whose one line names the file, the
    table and the key.

    Parameters
    ----------
    values : mapping
        The table (a parsed TOML table or JSON object).
    path : str or path-like
        The file, or a prefix that already names file and place
        (``"s.toml: [[truths]] #1"``).
    where : str, optional
        The table's name in the file (``"seat"``, ``"inputs #2"``), shown in
        brackets after the path.
    keys : iterable of str, optional
        The keys the table takes: an unknown key is refused at once (before any
        value is read) and :meth:`finish` lists these.

    Raises
    ------
    InputError
        ``values`` is not a mapping (``"<path>: '<where>' must be a table"``),
        or with ``keys``, an unknown key (:func:`unknown_key_error`).

    Notes
    -----
    Messages: ``"<owner> '<key>' <what is wrong>"``, with :attr:`owner` =
    ``"<path>: [<where>]"`` (``"<path>:"`` without ``where``).  A loader may
    set :attr:`owner` once the table's own name is known (``"s.toml: truth
    'rough':"``), so that later messages name it.
    """

    def __init__(self, values: Any, path, where: str | None = None, *, keys: Iterable[str] | None = None):
        self.path, self.where = path, where
        self.owner = f"{path}: [{where}]" if where else f"{path}:"
        if not isinstance(values, Mapping):
            raise InputError(f"{path}: '{where}' must be a table" if where else f"{path} must be a table")
        self.raw = dict(values)
        self.taken: set[str] = set()
        self.keys = tuple(keys) if keys is not None else None
        if self.keys is not None:
            self.check_keys(self.keys)

    def error(self, key: str, what: str) -> InputError:
        """``InputError("<owner> '<key>' <what>")``, to be raised by the caller."""
        return InputError(f"{self.owner} '{key}' {what}")

    def has(self, key: str) -> bool:
        """Whether the table gives ``key``."""
        return key in self.raw

    def check_keys(self, expected: Iterable[str]) -> None:
        """Raise :func:`unknown_key_error` for the first key not in ``expected``."""
        expected = tuple(expected)
        for key in self.raw:
            if key not in expected:
                raise unknown_key_error(self.owner, key, expected)

    def pop(self, key: str, default: Any = None) -> Any:
        """The raw value of ``key`` (``default`` when absent), marked as taken; the caller checks it."""
        self.taken.add(key)
        return self.raw.get(key, default)

    def _take(self, key: str, required: bool) -> tuple[bool, Any]:
        self.taken.add(key)
        if key not in self.raw:
            if required:
                raise self.error(key, "is missing")
            return False, None
        return True, self.raw[key]

    def pop_str(self, key: str, default: str | None = None, *, required: bool = False,
                choices: Iterable[str] | None = None) -> str | None:
        """A non-empty string (one of ``choices``, if given); ``default`` when absent.

        Raises
        ------
        InputError
            ``'<key>' is missing`` (``required``), ``must be a non-empty string``,
            ``must be one of a, b``.
        """
        given, value = self._take(key, required)
        if not given:
            return default
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, f"must be a non-empty string, got {value!r}")
        if choices is not None and value not in tuple(choices):
            raise self.error(key, f"must be one of {', '.join(choices)}, got {value!r}")
        return value

    def pop_number(self, key: str, default: float | None = None, *, required: bool = False,
                   positive: bool = True, allow_zero: bool = False) -> float | None:
        """A finite real number as a float, positive unless ``positive=False``; ``default`` when absent.

        Parameters
        ----------
        key : str
        default : float, optional
        required : bool
            Refuse an absent key.
        positive : bool
            Refuse a negative value and zero (unless ``allow_zero``); ``False``: any sign.
        allow_zero : bool
            With ``positive``, accept 0.

        Raises
        ------
        InputError
            ``must be a finite number`` (a string, a bool, NaN, inf), ``must be
            positive`` / ``must be non-negative``, ``is missing``.
        """
        given, value = self._take(key, required)
        if not given:
            return default
        problem = _number_problem(value, signed=not positive, allow_zero=allow_zero)
        if problem in ("type", "finite"):
            raise self.error(key, f"must be a finite number, got {value!r}")
        if problem is not None:
            raise self.error(key, f"must be {problem}, got {value!r}")
        return float(value)

    def pop_int(self, key: str, default: int | None = None, *, required: bool = False, minimum: int = 0) -> int | None:
        """An integer (not a bool, not ``2.0``) of at least ``minimum``; ``default`` when absent.

        Raises
        ------
        InputError
            ``must be an integer >= <minimum>``, ``is missing``.
        """
        given, value = self._take(key, required)
        if not given:
            return default
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
            raise self.error(key, f"must be an integer >= {minimum}, got {value!r}")
        return int(value)

    def pop_bool(self, key: str, default: bool) -> bool:
        """``true`` or ``false``; ``default`` when absent.

        Raises
        ------
        InputError
            ``must be true or false``.
        """
        given, value = self._take(key, False)
        if not given:
            return default
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {value!r}")
        return value

    def pop_table(self, key: str) -> dict:
        """A sub-table as a dict (``{}`` when absent).

        Raises
        ------
        InputError
            ``must be a table``.
        """
        self.taken.add(key)
        value = self.raw.get(key, {})
        if not isinstance(value, Mapping):
            raise self.error(key, f"must be a table, got {value!r}")
        return dict(value)

    def pop_tables(self, key: str) -> list:
        """An array of tables (``[]`` when absent).

        Raises
        ------
        InputError
            ``"<path>: '<key>' must be an array of tables ([[<key>]])"``.
        """
        self.taken.add(key)
        value = self.raw.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, Mapping) for v in value):
            raise InputError(f"{self.path}: '{key}' must be an array of tables ([[{key}]])")
        return value

    def finish(self, expected: Iterable[str] | None = None) -> None:
        """Raise :func:`unknown_key_error` for the first key nobody took.

        Parameters
        ----------
        expected : iterable of str, optional
            The keys listed in the message; default: the table's ``keys``, else
            the keys taken, sorted.
        """
        extra = [k for k in self.raw if k not in self.taken]
        if extra:
            if expected is None:
                expected = self.keys if self.keys is not None else sorted(self.taken)
            raise unknown_key_error(self.owner, extra[0], expected)
