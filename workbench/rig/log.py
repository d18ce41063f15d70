"""The rig-log format: one run is ``NAME.csv`` + ``NAME.json``; a case is a folder of runs.

This is the contract with real test rigs (issue 11), implemented as stated:

``NAME.csv``
    Header row, uniform sampling, SI units, columns ``time_s, floor_acc_mps2,
    force_cmd_n, seat_acc_mps2, head_acc_mps2, stroke_m`` and optionally
    ``force_n`` (measured actuator force).  ``force_cmd_n`` is all zeros in a
    passive run.  Accelerations are absolute, vertical, positive up;
    ``stroke_m`` is seat frame minus floor.
``NAME.json``
    ``{"format": "seat-rig-log", "version": 1, "axis": "vertical",
    "sample_rate_hz": 1000, "occupant": {"model": "gan-vertical-5dof",
    "parameters": {...all 17 symbols, SI...}}, "seat": {"frame_mass_kg",
    "stiffness_n_per_m", "damping_ns_per_m", "stroke_limit_m"}, "actuator":
    {"model": "ideal"}, "excitation": {...}, "controller": {...}}``.
    ``occupant.parameters`` may instead be ``"preset": "paper"`` or
    ``"preset": "default"``; ``actuator`` may be ``{"model": "first_order",
    "bandwidth_hz": ...}`` or ``{"model": "delayed", "bandwidth_hz": ...,
    "delay_s": ...}``.  ``excitation`` and ``controller`` are informative.
    The workbench also writes, and checks when present, ``n_samples`` (the
    CSV's number of data rows); a rig may leave it out.  A run that diverged
    (the virtual rig stops it at its divergence bound) has ``"status":
    "unstable"`` and ``"divergence": {"time_s", "sample", "quantity",
    "value", "bound"}``; readers refuse it as a result (a case reader skips it,
    saying why).  ``"status": "ok"`` may be given and is the default.

The sidecar's rig goes through :func:`workbench.rig.description.build_rig`,
the same code path as a TOML rig description, so both build the same nominal
plant.
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from workbench.errors import InputError
from workbench.fileio import OutputSet, read_numeric_csv, read_text
from workbench.human.parameters import P_V, VerticalParameters
from workbench.naming import file_stem
from workbench.rig.description import RigDescription, build_rig
from workbench.validation import Table

__all__ = [
    "FORMAT",
    "VERSION",
    "CSV_COLUMNS",
    "OCCUPANT_MODELS",
    "RunLog",
    "read_run",
    "rig_from_sidecar",
    "write_run",
    "read_case",
    "sidecar",
]

#: Value of the sidecar's ``format`` field.
FORMAT = "seat-rig-log"
#: Sidecar format version this module reads and writes.
VERSION = 1
#: Required CSV columns, in the order the workbench writes them.
CSV_COLUMNS = ("time_s", "floor_acc_mps2", "force_cmd_n", "seat_acc_mps2", "head_acc_mps2", "stroke_m")
#: Occupant models a sidecar may name.
OCCUPANT_MODELS = ("gan-vertical-5dof",)
_PRESETS = ("paper", "default")
_SEAT_KEYS = {"frame_mass_kg": "ms", "stiffness_n_per_m": "ks", "damping_ns_per_m": "cs",
              "stroke_limit_m": "stroke_limit_m"}
_TOP_KEYS = {"format", "version", "axis", "sample_rate_hz", "occupant", "seat", "actuator", "excitation",
             "controller", "n_samples", "status", "divergence"}
# Relative tolerance on the sampling: float noise of times printed with ~10
# significant digits stays far below it; a dropped sample is a whole step.
_RATE_RTOL = 1e-6


@dataclass(frozen=True)
class RunLog:
    """One recorded run: the signals of its CSV and the rig of its sidecar."""

    name: str
    """Run name (the file stem)."""
    csv_path: str
    """The CSV file."""
    json_path: str
    """The JSON sidecar."""
    sample_rate_hz: float
    """Sampling rate, Hz."""
    time_s: np.ndarray
    """Sample times, s."""
    floor_acc_mps2: np.ndarray
    """Floor acceleration (absolute, up), m/s^2."""
    force_cmd_n: np.ndarray
    """Actuator force command, N (zeros when passive)."""
    seat_acc_mps2: np.ndarray
    """Seat frame acceleration (absolute, up), m/s^2."""
    head_acc_mps2: np.ndarray
    """Head acceleration (absolute, up), m/s^2."""
    stroke_m: np.ndarray
    """Seat frame minus floor, m."""
    rig: RigDescription
    """The nominal rig the sidecar describes."""
    sidecar: dict
    """The sidecar as read (for the informative fields and the rig identity)."""
    force_n: np.ndarray | None = None
    """Measured actuator force, N (optional column)."""
    meta: dict = field(default_factory=dict)
    """Extra information a writer attaches (not read back)."""

    @property
    def passive(self) -> bool:
        """True when the force command is zero throughout."""
        return not np.any(self.force_cmd_n)

    @property
    def rig_identity(self) -> str:
        """Canonical JSON of what must agree between runs of one case (axis, occupant, seat, actuator)."""
        keys = ("axis", "occupant", "seat", "actuator")
        return json.dumps({k: self.sidecar.get(k) for k in keys}, sort_keys=True)

    def outputs(self) -> np.ndarray:
        """Measured ``seat_acc, head_acc, stroke`` as an array of shape (N, 3)."""
        return np.column_stack([self.seat_acc_mps2, self.head_acc_mps2, self.stroke_m])


def _occupant(doc: dict, path) -> tuple[object, str]:
    occ = Table(doc.get("occupant"), path, "occupant")
    model = occ.pop("model")
    if model not in OCCUPANT_MODELS:
        raise InputError(f"{path}: occupant.model must be one of {', '.join(OCCUPANT_MODELS)}, got {model!r}")
    occ.check_keys(("model", "parameters", "preset"))
    occ = occ.raw
    if ("parameters" in occ) == ("preset" in occ):
        raise InputError(f"{path}: occupant needs exactly one of 'parameters' or 'preset'")
    if "preset" in occ:
        preset = occ["preset"]
        if preset not in _PRESETS:
            raise InputError(f"{path}: occupant.preset must be one of {', '.join(_PRESETS)}, got {preset!r}")
        return preset, preset
    params = occ["parameters"]
    if not isinstance(params, dict):
        raise InputError(f"{path}: occupant.parameters must be an object of the 17 symbols")
    params = Table(params, path, "occupant.parameters", keys=P_V)
    missing = [k for k in P_V if not params.has(k)]
    if missing:
        raise InputError(f"{path}: occupant.parameters: missing symbol '{missing[0]}'")
    values = {k: params.pop_number(k) for k in P_V}
    return VerticalParameters(**values), f"{path}: occupant.parameters"


def rig_from_sidecar(doc: dict, path) -> RigDescription:
    """The nominal rig a sidecar describes (through :func:`build_rig`).

    Parameters
    ----------
    doc : dict
        The parsed sidecar.
    path : path-like
        The sidecar file (for messages).

    Raises
    ------
    InputError
        A wrong format or version, an unknown field, axis, occupant model or
        preset, a missing or bad number.
    """
    if doc.get("format") != FORMAT:
        raise InputError(f"{path}: 'format' must be '{FORMAT}', got {doc.get('format')!r}")
    if doc.get("version") != VERSION:
        raise InputError(f"{path}: 'version' must be {VERSION}, got {doc.get('version')!r}")
    top = Table(doc, path, keys=sorted(_TOP_KEYS))
    if doc.get("axis") != "vertical":
        raise InputError(f"{path}: 'axis' must be 'vertical' (the only axis of rig-log version 1), "
                         f"got {doc.get('axis')!r}")
    human, source = _occupant(doc, path)
    seat = Table(doc.get("seat"), path, "seat", keys=_SEAT_KEYS)
    seat_values = {_SEAT_KEYS[k]: seat.pop_number(k) for k in seat.raw}
    act = Table(doc.get("actuator"), path, "actuator")
    model = act.pop("model")
    act_values = {k: (act.pop_number(k, allow_zero=k == "delay_s") if k != "pade_order" else act.pop(k))
                  for k in act.raw if k != "model"}
    rate = top.pop_number("sample_rate_hz", required=True)
    return build_rig(name=Path(path).stem, axis="vertical", human=human, human_source=source,
                     seat_values=seat_values, cushion_values=None, actuator_model=model,
                     actuator_values=act_values, controller_rate_hz=rate, source=str(path), where=str(path))


def read_run(json_path: str | os.PathLike) -> RunLog:
    """Read one run (its sidecar and the CSV beside it) and check that they agree.

    Parameters
    ----------
    json_path : path-like
        ``NAME.json``; the CSV is ``NAME.csv`` in the same folder.

    Returns
    -------
    RunLog

    Raises
    ------
    InputError
        Naming the file: bad JSON or sidecar (see :func:`rig_from_sidecar`), a
        missing CSV or column, a non-numeric or non-finite cell (NaN), time not
        increasing or not uniform, a sample rate or length that disagrees with
        the sidecar.
    """
    json_path = Path(json_path)
    csv_path = json_path.with_suffix(".csv")
    try:
        doc = json.loads(read_text(json_path))
    except json.JSONDecodeError as exc:
        raise InputError(f"{json_path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(doc, dict):
        raise InputError(f"{json_path}: must hold a JSON object")
    rig = rig_from_sidecar(doc, json_path)
    status = doc.get("status", "ok")
    if status == "unstable":
        div = doc.get("divergence") if isinstance(doc.get("divergence"), dict) else {}
        raise InputError(f"{json_path}: the run is marked unstable (it diverged at t = {div.get('time_s', '?')} s, "
                         f"|{div.get('quantity', '?')}| past {div.get('bound', '?')}): it holds no result to read")
    if status != "ok":
        raise InputError(f"{json_path}: 'status' must be 'ok' or 'unstable', got {status!r}")
    if not csv_path.exists():
        raise InputError(f"{csv_path}: file not found (the CSV of {json_path.name})")
    cols = read_numeric_csv(csv_path, CSV_COLUMNS, optional=("force_n",))
    t = cols["time_s"]
    if t.size < 16:
        raise InputError(f"{csv_path}: {t.size} data rows; a run needs at least 16")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise InputError(f"{csv_path}: time_s is not increasing at data row {i + 2} "
                         f"({t[i]:.9g} s then {t[i + 1]:.9g} s)")
    dt = (t[-1] - t[0]) / (t.size - 1)
    dev = np.abs(steps - dt)
    if np.any(dev > 1e-3 * dt):
        i = int(np.argmax(dev))
        raise InputError(f"{csv_path}: time_s is not uniformly sampled (step at data row {i + 2} is "
                         f"{steps[i]:.9g} s, mean {dt:.9g} s)")
    rate = rig.controller_rate_hz
    if abs(dt * rate - 1.0) > _RATE_RTOL:
        raise InputError(f"{csv_path}: sampled at {1.0 / dt:.9g} Hz but {json_path.name} says "
                         f"sample_rate_hz = {rate:g}")
    if "n_samples" in doc:
        n = doc["n_samples"]
        if isinstance(n, bool) or not isinstance(n, int) or n != t.size:
            raise InputError(f"{csv_path}: {t.size} data rows but {json_path.name} says n_samples = {n!r}")
    return RunLog(name=json_path.stem, csv_path=str(csv_path), json_path=str(json_path), sample_rate_hz=rate,
                  time_s=t, floor_acc_mps2=cols["floor_acc_mps2"], force_cmd_n=cols["force_cmd_n"],
                  seat_acc_mps2=cols["seat_acc_mps2"], head_acc_mps2=cols["head_acc_mps2"],
                  stroke_m=cols["stroke_m"], rig=rig, sidecar=doc, force_n=cols.get("force_n"))


def sidecar(rig: RigDescription, *, excitation: dict | None = None, controller: dict | None = None,
            n_samples: int | None = None) -> dict:
    """The sidecar of a run on ``rig`` (the inverse of :func:`rig_from_sidecar`).

    Parameters
    ----------
    rig : RigDescription
        A vertical rig with a suspended seat and no cushion.
    excitation, controller : dict, optional
        Informative fields.
    n_samples : int, optional
        Number of CSV data rows.

    Returns
    -------
    dict
    """
    if rig.axis != "vertical" or rig.cushion is not None or isinstance(rig.seat, str):
        raise InputError(f"{rig.source}: rig logs (version {VERSION}) describe a vertical suspended seat "
                         f"without cushion")
    act = rig.actuator
    if type(act).__name__ == "IdealActuator":
        actuator = {"model": "ideal"}
    elif type(act).__name__ == "FirstOrderActuator":
        actuator = {"model": "first_order", "bandwidth_hz": act.bandwidth_hz}
    else:
        actuator = {"model": "delayed", "bandwidth_hz": act.bandwidth_hz, "delay_s": act.delay_s,
                    "pade_order": act.pade_order}
    seat = rig.seat
    doc = {"format": FORMAT, "version": VERSION, "axis": "vertical", "sample_rate_hz": rig.controller_rate_hz,
           "occupant": {"model": OCCUPANT_MODELS[0], "parameters": rig.human.as_dict()},
           "seat": {"frame_mass_kg": seat.ms, "stiffness_n_per_m": seat.ks, "damping_ns_per_m": seat.cs,
                    "stroke_limit_m": seat.stroke_limit_m},
           "actuator": actuator,
           "excitation": dict(excitation or {}), "controller": dict(controller or {})}
    if n_samples is not None:
        doc["n_samples"] = int(n_samples)
    return doc


def write_run(out: OutputSet, directory: str | os.PathLike, name: str, columns: dict[str, np.ndarray],
              doc: dict) -> None:
    """Stage one run (``name.csv`` and ``name.json``) in an output set.

    Parameters
    ----------
    out : OutputSet
        Where the two files are staged (committed with the rest or not at all).
    directory : path-like
        The case folder.
    name : str
        Run name: any single file name (dots, spaces, accents, a leading digit); it is
        read back as the file stem.
    columns : dict of str to ndarray
        :data:`CSV_COLUMNS` and optionally ``force_n``.
    doc : dict
        The sidecar (see :func:`sidecar`).

    Raises
    ------
    InputError
        A name no file can carry (see :func:`workbench.naming.file_stem`).
    """
    directory = Path(directory)
    file_stem(f"{directory}: run", "name", name)
    names = list(CSV_COLUMNS) + (["force_n"] if "force_n" in columns else [])
    data = np.column_stack([np.asarray(columns[c], dtype=float) for c in names])
    buf = io.StringIO()
    buf.write(",".join(names) + "\n")
    # 10 significant digits: far below sensor noise, and times stay uniform to 1e-9.
    np.savetxt(buf, data, delimiter=",", fmt="%.10g")
    out.write_text(directory / f"{name}.csv", buf.getvalue())
    out.write_text(directory / f"{name}.json", json.dumps(doc, indent=2) + "\n")


def read_case(directory: str | os.PathLike) -> tuple[list[RunLog], list[str]]:
    """Read every run of a case folder.

    A run that cannot be read is reported and skipped, never dropped silently.

    Parameters
    ----------
    directory : path-like

    Returns
    -------
    runs : list of RunLog
        The good runs, in file-name order.
    skipped : list of str
        One line per bad run: the error naming its file.

    Raises
    ------
    InputError
        The folder does not exist or holds no readable run, or its runs were
        recorded on different rigs (occupant, seat or actuator differ).
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(f"{directory}: not a case folder (no such directory)")
    sidecars = sorted(directory.glob("*.json"))
    orphans = sorted(p for p in directory.glob("*.csv") if not p.with_suffix(".json").exists())
    skipped = [f"{p}: CSV without its JSON sidecar {p.with_suffix('.json').name}" for p in orphans]
    runs: list[RunLog] = []
    for path in sidecars:
        try:
            runs.append(read_run(path))
        except InputError as exc:
            skipped.append(str(exc))
    if not runs:
        why = f" ({len(skipped)} unreadable: {skipped[0]})" if skipped else ""
        raise InputError(f"{directory}: no runs (NAME.csv + NAME.json) in the case folder{why}")
    first = runs[0]
    for run in runs[1:]:
        if run.rig_identity != first.rig_identity:
            raise InputError(f"{run.json_path}: recorded on a different rig from {Path(first.json_path).name} "
                             f"(occupant, seat or actuator differ); one case is one rig")
    return runs, skipped
