"""The result of a time-domain simulation: named channels with units.

A :class:`SimulationResult` is immutable: a time vector, an ordered mapping of
channel name to array, the unit of every channel and a little metadata.  On
CSV every column name carries its unit as a suffix (``head_acc_mps2``,
``stroke_m``, ``force_n``); metadata goes in ``# key: value`` comment lines at
the top, so :meth:`SimulationResult.from_csv` restores the same object.
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from workbench.errors import InputError
from workbench.fileio import atomic_write_text, read_numeric_csv, read_text

__all__ = [
    "UNIT_SUFFIXES",
    "Divergence",
    "NonFiniteChannelError",
    "SimulationResult",
    "csv_column_name",
    "split_csv_column_name",
]

#: Unit -> CSV column suffix.  Only these units can be stored (SI throughout).
UNIT_SUFFIXES: Mapping[str, str] = MappingProxyType({
    "s": "s",
    "m": "m",
    "m/s": "mps",
    "m/s^2": "mps2",
    "N": "n",
    "rad": "rad",
    "rad/s": "radps",
    "N*s/m": "ns_per_m",
})
_SUFFIX_UNITS = {v: k for k, v in UNIT_SUFFIXES.items()}

_CSV_MAGIC = "# workbench simulation result v1"
_META_KEYS = ("controller_name", "plant_description", "sample_time_s", "path", "fallback_count",
              "divergence")


class NonFiniteChannelError(InputError):
    """A channel holds NaN or infinity (e.g. a diverging closed loop).

    The message names the channel and the first time it is not finite.
    Subclasses :class:`~workbench.errors.InputError` because the cause is the
    model or controller the user supplied.
    """


@dataclass(frozen=True)
class Divergence:
    """Where a run crossed its divergence bound; the run was stopped there.

    The record it belongs to ends at the last sample inside the bound, so no
    value beyond the bound is ever stored or written.
    """

    time_s: float
    """Time of the first sample beyond the bound, s."""
    sample: int
    """Its index on the controller grid (the record holds ``sample`` samples)."""
    quantity: str
    """What crossed: a channel (``"stroke"``, ``"force"``, ...) or ``"state"`` (the backstop)."""
    value: float
    """Its value there (may be ``nan`` or ``inf``)."""
    bound: float
    """The bound it passed (in the quantity's SI unit)."""

    def describe(self) -> str:
        """One line: what crossed which bound, when."""
        return (f"diverged: |{self.quantity}| = {abs(self.value):.3g} passed the bound {self.bound:g} "
                f"at t = {self.time_s:.6g} s (sample {self.sample}); the run was stopped there")

    def to_dict(self) -> dict:
        """JSON-ready fields (a non-finite value as its string)."""
        value = self.value if np.isfinite(self.value) else str(self.value)
        return {"time_s": self.time_s, "sample": self.sample, "quantity": self.quantity, "value": value,
                "bound": self.bound}

    @classmethod
    def from_dict(cls, d: dict) -> "Divergence":
        """Inverse of :meth:`to_dict`."""
        return cls(float(d["time_s"]), int(d["sample"]), str(d["quantity"]), float(d["value"]), float(d["bound"]))


def csv_column_name(name: str, unit: str) -> str:
    """Return the CSV column name ``<name>_<suffix>`` for a channel.

    Parameters
    ----------
    name : str
        Channel name, e.g. ``"head_acc"``.
    unit : str
        One of :data:`UNIT_SUFFIXES`, e.g. ``"m/s^2"``.

    Returns
    -------
    str
        E.g. ``"head_acc_mps2"``.
    """
    try:
        return f"{name}_{UNIT_SUFFIXES[unit]}"
    except KeyError:
        raise InputError(f"channel '{name}': unit '{unit}' is not one of {', '.join(UNIT_SUFFIXES)}") from None


def split_csv_column_name(column: str) -> tuple[str, str]:
    """Split ``"stroke_vel_mps"`` into ``("stroke_vel", "m/s")``.

    Parameters
    ----------
    column : str
        A column name written by :meth:`SimulationResult.to_csv`.

    Returns
    -------
    tuple of str
        Channel name and unit.

    Raises
    ------
    InputError
        If the name has no known unit suffix.
    """
    # Longest suffix first: "ns_per_m" holds underscores and ends like "m".
    for suffix in sorted(_SUFFIX_UNITS, key=len, reverse=True):
        name = column[:-len(suffix) - 1]
        if column.endswith("_" + suffix) and name:
            return name, _SUFFIX_UNITS[suffix]
    raise InputError(f"column '{column}' has no unit suffix (expected one of: "
                     f"{', '.join('_' + s for s in _SUFFIX_UNITS)})")


def _frozen(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr, dtype=float, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Sampled channels of one simulation run.

    Parameters
    ----------
    time_s : ndarray, shape (n,)
        Sample instants, s (the controller grid).
    channels : mapping of str to ndarray
        Channel name (no unit suffix) -> array of shape ``(n,)``, in order.
    channel_units : mapping of str to str
        Unit of every channel, a key of :data:`UNIT_SUFFIXES`.
    controller_name : str
        Name of the controller that ran.
    plant_description : str
        One line describing the plant.
    sample_time_s : float
        Controller period, s.
    path : str
        Which engine path produced it (``"fast"`` or ``"per_sample"``), or
        ``""`` when unknown.
    fallback_count : int or None
        Steps of the run on which the controller fell back (an MPC whose
        solver failed applies its shifted previous plan), from the
        controller's ``fallback_count`` after the run
        (:func:`workbench.simulation.interface.fallback_count_of`); ``None``
        for a controller that keeps no such count (linear laws, passive).
    divergence : Divergence or None
        Set when the run crossed its divergence bound and was stopped: the
        channels then end just before it.

    Raises
    ------
    InputError
        If shapes or units are inconsistent, or ``fallback_count`` is not
        ``None`` or a non-negative integer.
    NonFiniteChannelError
        If a channel (or the time) holds NaN or infinity; a result with NaN
        channels is never returned silently.
    """

    time_s: np.ndarray
    channels: Mapping[str, np.ndarray]
    channel_units: Mapping[str, str]
    controller_name: str = ""
    plant_description: str = ""
    sample_time_s: float = float("nan")
    path: str = ""
    fallback_count: int | None = None
    divergence: Divergence | None = None

    @property
    def unstable(self) -> bool:
        """True when the run diverged and was stopped (:attr:`divergence`)."""
        return self.divergence is not None

    def __post_init__(self):
        time = _frozen(self.time_s)
        if time.ndim != 1 or (time.size < 1 and self.divergence is None):
            raise InputError(f"time_s must be a non-empty 1-D array, got shape {time.shape}")
        chans: dict[str, np.ndarray] = {}
        for name, values in self.channels.items():
            arr = _frozen(values)
            if arr.shape != time.shape:
                raise InputError(f"channel '{name}' has shape {arr.shape}, time_s has {time.shape}")
            chans[name] = arr
        units = dict(self.channel_units)
        for name in chans:
            if name not in units:
                raise InputError(f"channel '{name}' has no unit")
            csv_column_name(name, units[name])  # raises for an unknown unit
        extra = set(units) - set(chans)
        if extra:
            raise InputError(f"unit given for unknown channel '{sorted(extra)[0]}'")
        for key in ("controller_name", "plant_description", "path"):
            object.__setattr__(self, key, " ".join(str(getattr(self, key)).split()))
        object.__setattr__(self, "time_s", time)
        object.__setattr__(self, "channels", MappingProxyType(chans))
        object.__setattr__(self, "channel_units", MappingProxyType({n: units[n] for n in chans}))
        object.__setattr__(self, "sample_time_s", float(self.sample_time_s))
        count = self.fallback_count
        if count is not None:
            if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
                raise InputError(f"fallback_count must be None or a non-negative integer, got {count!r}")
            object.__setattr__(self, "fallback_count", int(count))
        self._check_finite()

    def _check_finite(self) -> None:
        """Raise naming the channel that goes non-finite first (earliest time)."""
        if not np.all(np.isfinite(self.time_s)):
            raise NonFiniteChannelError("time_s holds a non-finite value")
        first: tuple[int, str] | None = None
        for name, arr in self.channels.items():
            bad = ~np.isfinite(arr)
            if bad.any():
                idx = int(np.argmax(bad))
                if first is None or idx < first[0]:
                    first = (idx, name)
        if first is not None:
            idx, name = first
            raise NonFiniteChannelError(
                f"simulation result: channel '{name}' is not finite ({self.channels[name][idx]}) "
                f"from t = {self.time_s[idx]:.6g} s (sample {idx}); the simulation diverged"
            )

    # ------------------------------------------------------------------ access
    def channel(self, name: str) -> np.ndarray:
        """Return one channel by name, with or without its unit suffix.

        Parameters
        ----------
        name : str
            ``"head_acc"`` or ``"head_acc_mps2"``; ``"time_s"`` gives the time.

        Returns
        -------
        ndarray
            Read-only array.

        Raises
        ------
        KeyError
            If there is no such channel (the message lists the channels).
        """
        if name in ("time_s", "time"):
            return self.time_s
        if name in self.channels:
            return self.channels[name]
        for chan, unit in self.channel_units.items():
            if csv_column_name(chan, unit) == name:
                return self.channels[chan]
        raise KeyError(f"no channel '{name}'; channels are: {', '.join(self.channels)}")

    @property
    def column_names(self) -> tuple[str, ...]:
        """CSV column names, ``time_s`` first, each with its unit suffix."""
        return ("time_s",) + tuple(csv_column_name(n, u) for n, u in self.channel_units.items())

    def __len__(self) -> int:
        return self.time_s.size

    # --------------------------------------------------------------------- CSV
    def to_csv_text(self, digits: int = 17) -> str:
        """Return the CSV text written by :meth:`to_csv`.

        Parameters
        ----------
        digits : int
            Significant digits of every number (17, the default, round-trips
            every float64 exactly; a study report writes 9).
        """
        buf = io.StringIO()
        buf.write(_CSV_MAGIC + "\n")
        for key in _META_KEYS[:-1]:
            value = getattr(self, key)
            buf.write(f"# {key}: {'' if value is None else value}\n")
        if self.divergence is not None:
            buf.write(f"# divergence: {json.dumps(self.divergence.to_dict())}\n")
        buf.write(",".join(self.column_names) + "\n")
        table = np.column_stack([self.time_s, *self.channels.values()])
        # np.savetxt's text (one '%.Ng' per number), formatted in one operation instead of a row at a time.
        row = ",".join([f"%.{int(digits)}g"] * table.shape[1]) + "\n"
        buf.write((row * table.shape[0]) % tuple(table.ravel().tolist()))
        return buf.getvalue()

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the result as CSV, atomically.

        Parameters
        ----------
        path : path-like
            Destination file (its folder is created).

        Returns
        -------
        pathlib.Path
            The path written.
        """
        return atomic_write_text(path, self.to_csv_text())

    @classmethod
    def from_csv(cls, path: str | os.PathLike) -> "SimulationResult":
        """Read a file written by :meth:`to_csv`.

        Parameters
        ----------
        path : path-like
            The CSV file (``.csv.gz``: gzip-compressed, as a study report writes it).

        Returns
        -------
        SimulationResult

        Raises
        ------
        InputError
            If the file is missing, has no ``time_s`` column, a column without
            a unit suffix, or a bad cell (named by row and column).
        """
        path = Path(path)
        text = read_text(path)
        meta: dict[str, str] = {}
        header: list[str] | None = None
        for line in text.splitlines():
            stripped = line.strip()
            if not stripped:
                continue
            if stripped.startswith("#"):
                key, sep, value = stripped.lstrip("#").partition(":")
                if sep and key.strip() in _META_KEYS:
                    meta[key.strip()] = value.strip()
                continue
            header = [h.strip() for h in stripped.split(",")]
            break
        if header is None:
            raise InputError(f"{path}: no header row")
        if "time_s" not in header:
            raise InputError(f"{path}: missing column 'time_s' (header has: {', '.join(header)})")
        names_units = []
        for col in header:
            if col == "time_s":
                continue
            try:
                names_units.append((col, *split_csv_column_name(col)))
            except InputError as exc:
                raise InputError(f"{path}: {exc}") from None
        data = read_numeric_csv(path, header)
        try:
            dt = float(meta.get("sample_time_s", "nan"))
        except ValueError:
            raise InputError(f"{path}: sample_time_s '{meta['sample_time_s']}' is not a number") from None
        count_text = meta.get("fallback_count", "")
        try:
            count = int(count_text) if count_text else None
        except ValueError:
            raise InputError(f"{path}: fallback_count '{count_text}' is not an integer") from None
        return cls(
            time_s=data["time_s"],
            channels={name: data[col] for col, name, _ in names_units},
            channel_units={name: unit for _, name, unit in names_units},
            controller_name=meta.get("controller_name", ""),
            plant_description=meta.get("plant_description", ""),
            sample_time_s=dt,
            path=meta.get("path", ""),
            fallback_count=count,
            divergence=Divergence.from_dict(json.loads(meta["divergence"])) if "divergence" in meta else None,
        )
