"""``workbench iso evaluate``: ISO 2631-1 evaluation of a measured acceleration CSV.

The CSV has a header row, a time column (``time_s`` by default, uniform and
strictly increasing) and one or more acceleration columns in m/s².  Prints a
table, or JSON with ``--json -``; ``--json PATH`` writes the JSON atomically.
With ``--floor-column`` the SEAT value (ISO 10326-1) of the seat column over
the floor column is added.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from workbench.errors import InputError
from workbench.fileio import atomic_write_text, read_numeric_csv
from workbench.iso.evaluation import (
    MTVV_RATIO_THRESHOLD,
    VDV_RATIO_THRESHOLD,
    evaluate_acceleration,
    seat_effective_amplitude_transmissibility,
)
from workbench.iso.weighting import get_weighting

__all__ = ["add_parser", "run", "run_evaluate", "uniform_sample_rate_hz"]

# Sample-time jitter tolerated, relative to the mean step: 1 % shifts the phase of an
# 80 Hz component by < 0.3°, far below anything the evaluation can see, and accepts
# times written with a few significant digits.
TIME_STEP_TOLERANCE = 0.01

DEFAULT_WEIGHTING = {"x": "Wd", "y": "Wd", "z": "Wk"}


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``iso`` subcommand and its ``evaluate`` action."""
    parser = subparsers.add_parser(
        "iso", help="ISO 2631-1 evaluation of acceleration signals",
        description="ISO 2631-1 evaluation of acceleration signals.")
    actions = parser.add_subparsers(dest="iso_command", required=True)
    ev = actions.add_parser(
        "evaluate", help="weighted r.m.s., VDV, MTVV, crest factor, comfort, SEAT from a CSV",
        description=__doc__.splitlines()[0])
    ev.add_argument("file", help="CSV with a header row")
    ev.add_argument("--column", required=True, help="acceleration column (m/s²), seat pan")
    ev.add_argument("--time-column", default="time_s", help="time column in s (default: time_s)")
    ev.add_argument("--weighting", default=None,
                    help="Wk, Wd, Wf, Wc, We, Wj, Wb, Wm (default: Wk for z, Wd for x and y)")
    ev.add_argument("--axis", choices=("x", "y", "z"), default="z",
                    help="axis, selects the health factor 1.4/1.4/1 (default: z)")
    ev.add_argument("--floor-column", default=None, help="floor acceleration column: adds SEAT")
    ev.add_argument("--exposure-hours", type=float, default=None,
                    help="daily exposure duration for A(8) and daily VDV (default: the record length)")
    ev.add_argument("--json", dest="json_path", default=None, metavar="PATH|-",
                    help="write JSON to PATH (atomically), or to stdout with '-'")
    ev.set_defaults(run=run)
    return parser


def uniform_sample_rate_hz(time_s: np.ndarray, where: str) -> float:
    """Sample rate of a strictly increasing, uniform time vector.

    Parameters
    ----------
    time_s : ndarray
        Sample times.
    where : str
        Prefix for error messages (file and column).

    Returns
    -------
    float
        ``(n - 1) / (t[-1] - t[0])``.

    Raises
    ------
    InputError
        Fewer than two samples, a step that is not positive, or a step off
        the mean by more than 1 %.  The message names the data row (1-based,
        header excluded).
    """
    if len(time_s) < 2:
        raise InputError(f"{where}: need at least two samples")
    dt = np.diff(time_s)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{where}: time is not increasing at data row {i + 2} "
                         f"({time_s[i]:g} s then {time_s[i + 1]:g} s)")
    mean_dt = (time_s[-1] - time_s[0]) / (len(time_s) - 1)
    off = np.flatnonzero(np.abs(dt - mean_dt) > TIME_STEP_TOLERANCE * mean_dt)
    if off.size:
        i = int(off[0])
        raise InputError(f"{where}: non-uniform time step at data row {i + 2} "
                         f"({dt[i]:g} s against a mean of {mean_dt:g} s)")
    return 1.0 / mean_dt


def _clean(value):
    """JSON-safe value: NaN/inf become null, numpy scalars become Python."""
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (np.bool_,)):
        return bool(value)
    return value


def run_evaluate(args) -> dict:
    """Do the evaluation and return the result dictionary (no output)."""
    path = Path(args.file)
    weighting = get_weighting(args.weighting or DEFAULT_WEIGHTING[args.axis]).name
    required = [args.time_column, args.column]
    if args.floor_column:
        required.append(args.floor_column)
    data = read_numeric_csv(path, required=list(dict.fromkeys(required)))
    fs = uniform_sample_rate_hz(data[args.time_column], f"{path}: column '{args.time_column}'")
    exposure_s = None
    if args.exposure_hours is not None:
        if not (math.isfinite(args.exposure_hours) and args.exposure_hours > 0):
            raise InputError(f"--exposure-hours: {args.exposure_hours!r} must be positive")
        exposure_s = 3600.0 * args.exposure_hours
    try:
        ev = evaluate_acceleration(data[args.column], fs, weighting, args.axis,
                                   exposure_duration_s=exposure_s)
        seat = None
        if args.floor_column:
            seat = seat_effective_amplitude_transmissibility(
                data[args.column], data[args.floor_column], fs, weighting, args.axis)
    except InputError as exc:
        # Library messages name the quantity; add the file and column.
        raise InputError(f"{path}: column '{args.column}': {exc}") from None
    result = {
        "file": str(path),
        "column": args.column,
        "weighting": ev.weighting,
        "axis": ev.axis,
        "fs_hz": ev.fs_hz,
        "duration_s": ev.duration_s,
        "aw_mps2": ev.aw_mps2,
        "vdv_mps175": ev.vdv_mps175,
        "mtvv_mps2": ev.mtvv_mps2,
        "crest_factor": ev.crest_factor,
        "mtvv_ratio": ev.mtvv_ratio,
        "vdv_ratio": ev.vdv_ratio,
        "additional_methods_needed": ev.additional_methods_needed,
        "comfort": ev.comfort,
        "comfort_labels": list(ev.comfort_labels),
        "health_aw_mps2": ev.health_aw_mps2,
        "exposure_duration_s": ev.exposure_duration_s,
        "a8_mps2": ev.a8_mps2,
        "a8_status": ev.a8_status,
        "vdv_exposure_mps175": ev.vdv_exposure_mps175,
        "vdv_status": ev.vdv_status,
    }
    if seat is not None:
        result.update({
            "floor_column": args.floor_column,
            "seat_rms": seat.seat_rms,
            "seat_vdv": seat.seat_vdv,
            "seat_rms_percent": seat.seat_rms_percent,
            "seat_vdv_percent": seat.seat_vdv_percent,
        })
    return {k: _clean(v) for k, v in result.items()}


def _fmt(value, spec: str = ".4g") -> str:
    return "n/a" if value is None else format(value, spec)


def format_table(r: dict) -> str:
    """Human-readable table of a result dictionary."""
    lines = [
        f"{r['file']}  column {r['column']}  weighting {r['weighting']}  axis {r['axis']}  "
        f"fs {_fmt(r['fs_hz'], '.6g')} Hz  duration {_fmt(r['duration_s'], '.6g')} s",
        f"  aw                 {_fmt(r['aw_mps2'])} m/s²",
        f"  VDV                {_fmt(r['vdv_mps175'])} m/s^1.75",
        f"  MTVV (1 s)         {_fmt(r['mtvv_mps2'])} m/s²",
        f"  crest factor       {_fmt(r['crest_factor'])}",
        f"  MTVV/aw            {_fmt(r['mtvv_ratio'])}  (threshold {MTVV_RATIO_THRESHOLD})",
        f"  VDV/(aw T^1/4)     {_fmt(r['vdv_ratio'])}  (threshold {VDV_RATIO_THRESHOLD})",
        f"  additional methods {'needed' if r['additional_methods_needed'] else 'not needed'}",
        f"  comfort            {r['comfort']}  (ranges: {', '.join(r['comfort_labels'])})",
        f"  A(8)               {_fmt(r['a8_mps2'])} m/s²  {r['a8_status']}  "
        f"(exposure {_fmt(r['exposure_duration_s'] / 3600.0, '.4g')} h, k = "
        f"{_fmt(r['health_aw_mps2'] / r['aw_mps2'] if r['aw_mps2'] else None, '.2g')})",
        f"  daily VDV          {_fmt(r['vdv_exposure_mps175'])} m/s^1.75  {r['vdv_status']}",
    ]
    if "seat_rms" in r:
        lines += [
            f"  SEAT (r.m.s.)      {_fmt(r['seat_rms'])}  ({_fmt(r['seat_rms_percent'], '.1f')} %)"
            f"  seat {r['column']} / floor {r['floor_column']}",
            f"  SEAT (VDV)         {_fmt(r['seat_vdv'])}  ({_fmt(r['seat_vdv_percent'], '.1f')} %)",
        ]
    return "\n".join(lines)


def run(args) -> int:
    """Entry point for ``workbench iso evaluate``; returns the exit status."""
    result = run_evaluate(args)
    if args.json_path == "-":
        sys.stdout.write(json.dumps(result, indent=2) + "\n")
        return 0
    if args.json_path:
        atomic_write_text(args.json_path, json.dumps(result, indent=2) + "\n")
    print(format_table(result))
    return 0
