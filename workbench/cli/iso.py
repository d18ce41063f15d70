"""``workbench iso evaluate``: ISO 2631-1 evaluation of a measured acceleration CSV.

The CSV has a header row, a time column (``time_s`` by default, uniform and
strictly increasing) and one or more acceleration columns in m/s².  Prints a
table, or JSON with ``--json -``; ``--json PATH`` writes the JSON atomically.
A(8) and the daily VDV use an 8 h daily exposure unless ``--exposure-hours``
gives another.
With ``--floor-column`` the SEAT value (ISO 10326-1) of the seat column over
the floor column is added.  On the z axis ISO 2631-5:2018 is added too: Dz, Dzd
(td the daily exposure, tm the record), Sd, R and the injury probability for
``--sex`` and the exposure history ``--start-age-y``, ``--years``,
``--days-per-year`` (defaults 20 y, 40 years, 240 days).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from workbench.errors import InputError

__all__ = ["add_parser", "format_table", "run", "run_evaluate"]

#: Daily exposure assumed for A(8) and the daily VDV unless --exposure-hours says otherwise:
#: A(8) is defined on an 8 h working day; the record's own length is not an exposure.
DEFAULT_EXPOSURE_HOURS = 8.0

DEFAULT_WEIGHTING = {"x": "Wd", "y": "Wd", "z": "Wk"}

#: ``--sex`` choices and the exposure-history defaults: :data:`workbench.iso.spine.SEXES` and
#: :data:`workbench.iso.spine.DEFAULT_SHOCK_EXPOSURE`, kept here so that ``workbench iso --help``
#: imports no ISO module (nor numpy, SciPy ...); a test holds them equal.
SEX_CHOICES = ("male", "female")
DEFAULT_START_AGE_Y, DEFAULT_YEARS, DEFAULT_DAYS_PER_YEAR = 20.0, 40, 240.0


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``iso`` subcommand and its ``evaluate`` action."""
    parser = subparsers.add_parser(
        "iso", help="ISO 2631-1 evaluation of acceleration signals",
        description="ISO 2631-1 evaluation of acceleration signals.")
    actions = parser.add_subparsers(dest="iso_command", required=True)
    ev = actions.add_parser(
        "evaluate", help="weighted r.m.s., VDV, MTVV, crest factor, comfort, SEAT from a CSV",
        description="ISO 2631-1 evaluation of a measured acceleration CSV: weighted r.m.s., VDV, MTVV, "
                    "crest factor, comfort, A(8) and daily VDV, and with --floor-column the SEAT value. "
                    "The CSV has a header row, a uniform time column and acceleration columns in m/s².")
    ev.add_argument("file", help="CSV with a header row")
    ev.add_argument("--column", required=True, help="acceleration column (m/s²), seat pan")
    ev.add_argument("--time-column", default="time_s", help="time column in s (default: time_s)")
    ev.add_argument("--weighting", default=None,
                    help="Wk, Wd, Wf, Wc, We, Wj, Wb, Wm (default: Wk for z, Wd for x and y)")
    ev.add_argument("--axis", choices=("x", "y", "z"), default="z",
                    help="axis, selects the health factor 1.4/1.4/1 (default: z)")
    ev.add_argument("--floor-column", default=None, help="floor acceleration column: adds SEAT")
    ev.add_argument("--exposure-hours", type=float, default=None, metavar="H",
                    help=f"daily exposure duration in hours for A(8) and the daily VDV "
                         f"(default: {DEFAULT_EXPOSURE_HOURS:g} h)")
    ev.add_argument("--sex", choices=SEX_CHOICES, default="male",
                    help="occupant's sex for ISO 2631-5 (mz, strength by age, Weibull; default: male)")
    ev.add_argument("--start-age-y", type=float, default=DEFAULT_START_AGE_Y, metavar="Y",
                    help=f"ISO 2631-5 exposure history: age at its start, years "
                         f"(default: {DEFAULT_START_AGE_Y:g})")
    ev.add_argument("--years", type=int, default=DEFAULT_YEARS, metavar="N",
                    help=f"ISO 2631-5 exposure history: years of exposure (default: {DEFAULT_YEARS})")
    ev.add_argument("--days-per-year", type=float, default=DEFAULT_DAYS_PER_YEAR, metavar="D",
                    help=f"ISO 2631-5 exposure history: days of exposure per year "
                         f"(default: {DEFAULT_DAYS_PER_YEAR:g})")
    ev.add_argument("--json", dest="json_path", default=None, metavar="PATH|-",
                    help="write the result as JSON to PATH, or to stdout with '-'")
    ev.set_defaults(run=run)
    return parser


def _clean(value):
    """JSON-safe value: NaN/inf become null, numpy scalars become Python."""
    import numpy as np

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
    from workbench.fileio import read_numeric_csv
    from workbench.iso.evaluation import evaluate_acceleration, seat_effective_amplitude_transmissibility
    from workbench.iso.spine import ShockExposure, check_shock_exposure, evaluate_spine
    from workbench.iso.weighting import get_weighting
    from workbench.validation import positive_number, uniform_sample_rate_hz

    path = Path(args.file)
    weighting = get_weighting(args.weighting or DEFAULT_WEIGHTING[args.axis]).name
    required = [args.time_column, args.column]
    if args.floor_column:
        required.append(args.floor_column)
    data = read_numeric_csv(path, required=list(dict.fromkeys(required)))
    fs = uniform_sample_rate_hz(data[args.time_column], f"{path}: column '{args.time_column}'",
                                row_name="data row", first_row=1)
    if args.exposure_hours is None:
        exposure_hours, exposure_from = DEFAULT_EXPOSURE_HOURS, "default"
    else:
        exposure_hours = positive_number("--exposure-hours", "exposure", args.exposure_hours, "h")
        exposure_from = "--exposure-hours"
    exposure_s = 3600.0 * exposure_hours
    history = ShockExposure(start_age_y=args.start_age_y, years=args.years, days_per_year=args.days_per_year)
    spine = None
    if args.axis == "z":  # ISO 2631-5:2018 is vertical only; the history is checked before any read
        spine_owner = "--start-age-y/--years/--days-per-year"
        check_shock_exposure(history, args.sex, spine_owner)
    try:
        ev = evaluate_acceleration(data[args.column], fs, weighting, args.axis,
                                   exposure_duration_s=exposure_s)
        if args.axis == "z":
            spine = evaluate_spine(data[args.column], fs, exposure_duration_s=exposure_s, sex=args.sex,
                                   exposure=history, owner=spine_owner)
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
        "exposure_from": exposure_from,
        "a8_mps2": ev.a8_mps2,
        "a8_status": ev.a8_status,
        "vdv_exposure_mps175": ev.vdv_exposure_mps175,
        "vdv_status": ev.vdv_status,
    }
    if spine is not None:
        result.update({
            "sex": spine.sex,
            "shock_exposure": spine.exposure.to_dict(),
            "dz_mps2": spine.dz_mps2,
            "dzd_mps2": spine.dzd_mps2,
            "sd_mpa": spine.sd_mpa,
            "r_factor": spine.r_factor,
            "injury_probability": spine.injury_probability,
            "spine_peak_count": spine.peak_count,
        })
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
    from workbench.iso.evaluation import MTVV_RATIO_THRESHOLD, VDV_RATIO_THRESHOLD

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
        f"(exposure {_fmt(r['exposure_duration_s'] / 3600.0, '.4g')} h, {r['exposure_from']}; k = "
        f"{_fmt(r['health_aw_mps2'] / r['aw_mps2'] if r['aw_mps2'] else None, '.2g')})",
        f"  daily VDV          {_fmt(r['vdv_exposure_mps175'])} m/s^1.75  {r['vdv_status']}",
    ]
    if "dz_mps2" not in r:  # said, not left out silently (--sex and the history are accepted on any axis)
        lines.append(f"  ISO 2631-5         n/a  (vertical axis z only; axis {r.get('axis', '?')})")
    if "dz_mps2" in r:
        e = r["shock_exposure"]
        lines += [
            f"  ISO 2631-5 Dz      {_fmt(r['dz_mps2'])} m/s²  ({r['spine_peak_count']} positive peaks of Az)",
            f"  ISO 2631-5 Dzd     {_fmt(r['dzd_mps2'])} m/s²  (td {_fmt(r['exposure_duration_s'] / 3600.0)} h)",
            f"  ISO 2631-5 Sd      {_fmt(r['sd_mpa'])} MPa  ({r['sex']})",
            f"  ISO 2631-5 R       {_fmt(r['r_factor'])}  (from age {e['start_age_y']:g}, {e['years']} years "
            f"of {e['days_per_year']:g} days)",
            f"  injury probability {_fmt(100.0 * r['injury_probability'], '.3g')} %",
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
    from workbench.cli.output import emit

    result = run_evaluate(args)
    emit(result, format_table(result), args.json_path)
    return 0
