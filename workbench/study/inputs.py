"""The study's floor inputs as sampled records.

Each :class:`~workbench.study.schema.InputSpec` becomes a floor acceleration
record through the generators of :mod:`workbench.iso.excitation` (ISO 7096
classes, ISO 8608 roads through the quarter-car, sines, half-sine shocks,
bumps, potholes and shock rides) or a recorded CSV (columns ``time_s`` and
``floor_acc_mps2``, or the column the study names).  Random inputs take the
seed ``study seed + input index``: every controller and occupant of a study
sees the same record of an input, and two inputs never share one.

The record carries its shocks (:attr:`FloorRecord.shocks`): every shock of a
``shocks`` ride (its onset and signed peak, times ``level``); for ``shock``
the pulse's start and signed peak; for ``bump`` and ``pothole`` the time the
tyre reaches it and the record's signed acceleration of largest magnitude.
Other kinds have none.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.errors import InputError
from workbench.fileio import read_numeric_csv
from workbench.iso.evaluation import RUNNING_RMS_WINDOW_S
from workbench.iso.excitation import (RECOVERY_PULSES, ShockEvent, bump_excitation, half_sine_shock,
                                      iso7096_excitation, iso8608_excitation, pothole_excitation,
                                      shock_ride_excitation, sine_excitation)
from workbench.simulation.settings import controller_grid

__all__ = [
    "FADED_KINDS",
    "FloorRecord",
    "STILL_FLOOR_MPS2",
    "check_record_moves",
    "fade_in",
    "floor_record",
    "shock_spans_s",
    "study_records",
]


@dataclass(frozen=True)
class FloorRecord:
    """A floor acceleration record for one input."""

    name: str
    """The input's label."""
    time_s: np.ndarray
    """Uniform sample times, s."""
    acc_mps2: np.ndarray
    """Floor acceleration, m/s^2."""
    description: str
    """What it is, with its parameters (and seed for random inputs)."""
    shocks: tuple[ShockEvent, ...] = ()
    """The record's shocks (module docstring); empty for kinds without shocks."""


#: Kinds whose records start at a non-zero acceleration and are faded in (a ``shocks`` ride: its background).
FADED_KINDS = ("iso7096", "iso8608", "sine", "shocks")


def fade_in(time_s, acc_mps2, fade_s: float) -> np.ndarray:
    """``acc`` times ``(1 - cos(pi t / T)) / 2`` for ``t < T`` (``t`` from the first sample), 1 after."""
    t = np.asarray(time_s) - time_s[0]
    if fade_s <= 0:
        return np.asarray(acc_mps2)
    ramp = np.where(t < fade_s, 0.5 * (1.0 - np.cos(np.pi * np.clip(t, 0.0, fade_s) / fade_s)), 1.0)
    return ramp * np.asarray(acc_mps2)


def floor_record(spec, index: int, *, duration_s: float, fs_hz: float, seed: int, folder: Path,
                 fade_in_s: float = 0.0) -> FloorRecord:
    """Generate (or read) the record of one input.

    Parameters
    ----------
    spec : InputSpec
    index : int
        Position of the input in the study (offsets the seed).
    duration_s : float
        The study's duration (the input's own ``duration_s`` wins).
    fs_hz : float
        Sample rate of generated records, Hz.
    seed : int
        The study's seed.
    folder : Path
        Where a relative CSV path starts.
    fade_in_s : float
        Fade-in of :data:`FADED_KINDS` records, s (:func:`fade_in`).

    Returns
    -------
    FloorRecord

    Raises
    ------
    InputError
        Bad generator arguments, or a missing or malformed CSV.
    """
    v = spec.values
    T = spec.duration_s or duration_s
    s = seed + index
    kind = spec.kind
    if kind == "csv":
        path = Path(v["path"])
        path = path if path.is_absolute() else folder / path
        column = v.get("column", "floor_acc_mps2")
        data = read_numeric_csv(path, ["time_s", column])
        return FloorRecord(spec.name, data["time_s"], spec.level * data[column],
                           f"recorded {path} column {column}, x{spec.level:g}")
    if kind == "iso7096":
        ex = iso7096_excitation(v["class"], T, fs_hz, seed=s)
    elif kind == "iso8608":
        ex = iso8608_excitation(v["road"], v["speed_mps"], T, fs_hz, seed=s)
    elif kind == "sine":
        ex = sine_excitation(v["frequency_hz"], v["amplitude_mps2"], T, fs_hz)
    elif kind == "shock":
        ex = half_sine_shock(v["peak_mps2"], v["pulse_s"], T, fs_hz, start_s=v.get("start_s", 1.0))
    elif kind in ("bump", "pothole"):
        size = {"bump": "height_m", "pothole": "depth_m"}[kind]
        make = bump_excitation if kind == "bump" else pothole_excitation
        kwargs = {k: v[k] for k in (size, "length_m", "speed_mps", "start_s") if k in v}
        ex = make(duration_s=T, fs_hz=fs_hz, **kwargs)
    elif kind == "shocks":
        ex = shock_ride_excitation(v["rate_per_min"], v["peak_mps2"], v.get("peak_spread", 0.3), v["pulse_s"], T,
                                   fs_hz, polarity=v.get("polarity", "both"), background=v["background"],
                                   speed_mps=v.get("speed_mps"), seed=s)
    else:  # pragma: no cover - the schema refuses other kinds
        raise InputError(f"input '{spec.name}': unknown kind {kind!r}")
    seeded = f", seed {s}" if kind in ("iso7096", "iso8608", "shocks") else ""
    level = f", x{spec.level:g}" if spec.level != 1.0 else ""
    acc = spec.level * np.asarray(ex.acc_mps2)
    faded = ""
    if kind in FADED_KINDS and fade_in_s > 0 and not (kind == "shocks" and v["background"].lower() == "none"):
        if kind == "shocks":  # the background alone: a shock inside the fade keeps its peak and recovery
            background = spec.level * np.asarray(ex.background_acc_mps2)
            acc = acc - background + fade_in(ex.time_s, background, fade_in_s)
        else:
            acc = fade_in(ex.time_s, acc, fade_in_s)
        faded = f", faded in over {fade_in_s:g} s"
    return FloorRecord(spec.name, np.asarray(ex.time_s), acc, ex.description + seeded + level + faded,
                       _shocks(kind, spec, ex, acc))


def _shocks(kind: str, spec, ex, acc: np.ndarray) -> tuple[ShockEvent, ...]:
    """The record's shocks (module docstring), in the record's units (``level`` applied)."""
    v = spec.values
    if kind == "shocks":
        return tuple(ShockEvent(e.time_s, spec.level * e.peak_mps2) for e in ex.shocks)
    if kind == "shock":
        return (ShockEvent(float(v.get("start_s", 1.0)), spec.level * float(v["peak_mps2"])),)
    if kind in ("bump", "pothole"):
        k = int(np.argmax(np.abs(acc)))
        return (ShockEvent(float(v.get("start_s", 1.0)), float(acc[k])),)
    return ()


def shock_spans_s(spec, record: FloorRecord) -> tuple[tuple[float, float], ...]:
    """Each shock's floor event in the record, ``(start, end)`` in s.

    A ``shocks`` ride's shock lasts its pulse and recovery (``pulse_s x (1 + RECOVERY_PULSES)``, the module
    docstring of :mod:`workbench.iso.excitation`).  A ``shock``, ``bump`` or ``pothole`` has a still floor around
    its event, so its span runs from its start to the last sample where the floor's acceleration is above 1 %
    of its largest (a bump's quarter-car ringing included).  Other kinds have none.

    Parameters
    ----------
    spec : InputSpec
    record : FloorRecord

    Returns
    -------
    tuple of (float, float)
    """
    if not record.shocks:
        return ()
    if spec.kind == "shocks":
        width = float(spec.values["pulse_s"]) * (1.0 + RECOVERY_PULSES)
        return tuple((e.time_s, e.time_s + width) for e in record.shocks)
    acc, t = np.abs(np.asarray(record.acc_mps2)), np.asarray(record.time_s)
    end = float(t[np.nonzero(acc > 0.01 * acc.max())[0][-1]]) if acc.max() > 0 else float(t[-1])
    return tuple((e.time_s, max(end, e.time_s)) for e in record.shocks)


def study_records(spec) -> dict:
    """Every input's record of a study, as its cases run on it.

    Parameters
    ----------
    spec : workbench.study.schema.StudySpec

    Returns
    -------
    dict
        ``input name -> FloorRecord`` (:func:`floor_record` at the study's duration, floor rate,
        seed, folder and fade-in; each record's seed follows its input's place in the study).
    """
    records = {}
    for i, inp in enumerate(spec.inputs):
        where = f"{spec.path}: [inputs #{i + 1}] '{inp.name}'"
        try:  # a generator's or the grid's message names its argument; the file and input go first
            record = floor_record(inp, i, duration_s=spec.duration_s, fs_hz=spec.floor_rate_hz, seed=spec.seed,
                                  folder=spec.folder, fade_in_s=spec.fade_in_s)
            if inp.kind == "csv":  # a generated record is on the floor rate by construction; a file's is not
                controller_grid(record.time_s, record.acc_mps2, spec.controller_rate_hz)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
        check_record_moves(where, inp, record)
        records[inp.name] = record
    return records


#: Below this largest floor acceleration a record is a still floor, m/s^2 (a micro-g is 1e-5: below any cab
#: accelerometer; round-off of a generator stays far below it).
STILL_FLOOR_MPS2 = 1.0e-6


def check_record_moves(where: str, spec, record: FloorRecord) -> None:
    """Refuse a record whose floor never moves, or a recorded one too short to judge (InputError).

    A still floor has no seat transmissibility (SEAT is the seat's weighted r.m.s. over the floor's) and
    nothing for a seat to be judged on; before this check a ``shocks`` input with ``background = "none"``
    whose record was too short for its first shock crashed the report (a division by the floor's zero aw).
    A ``csv`` record is checked for the 1 s running r.m.s. window here, as the study's ``duration_s`` is at
    load (:func:`workbench.study.schema.check_record_duration`).

    Parameters
    ----------
    where : str
        The file and input, for the message.
    spec : InputSpec
    record : FloorRecord

    Raises
    ------
    InputError
    """
    acc = np.asarray(record.acc_mps2)
    if not np.max(np.abs(acc), initial=0.0) > STILL_FLOOR_MPS2:
        if spec.kind == "shocks":
            hint = (f"no shock falls within the record and background = \"none\" (a shock needs its pulse and "
                    f"recovery inside it: raise duration_s or rate_per_min)")
        else:
            hint = f"its acceleration is below {STILL_FLOOR_MPS2:g} m/s^2 throughout"
        raise InputError(f"{where}: the floor never moves: {hint}")
    t = np.asarray(record.time_s)
    if spec.kind == "csv" and t.size >= 2 and t[-1] - t[0] < RUNNING_RMS_WINDOW_S:
        raise InputError(f"{where}: the record spans {t[-1] - t[0]:g} s, shorter than ISO 2631-1's "
                         f"{RUNNING_RMS_WINDOW_S:g} s running r.m.s. window (MTVV)")
