"""``workbench control``: controller analyses on the command line.

``workbench control front --input EM1 [--axis vertical] --json -`` prints the
full-information LQR front (:func:`controllers.front.front`) as
``{"input", "axis", "points": [...]}``, points in order of growing stroke.
Registered under the ``seat_workbench.commands`` entry point group, so the
workbench finds it without importing the controllers.
"""

from __future__ import annotations

import json
import sys

from workbench.errors import InputError
from workbench.fileio import OutputSet
from workbench.seat.design_context import AXES, DesignContext

from .front import front

__all__ = [
    "add_parser",
    "run_front",
]


def add_parser(subparsers) -> None:
    """Register ``control front``."""
    p = subparsers.add_parser("control", help="controller analyses (the limit of linear control)")
    sub = p.add_subparsers(dest="control_command", required=True)
    f = sub.add_parser("front", help="full-information LQR front: Wk head aw vs stroke r.m.s. (exact covariances)",
                       description="The limit of linear control for an ISO 7096 input class: head aw, SEAT and "
                                   "force r.m.s. against stroke r.m.s. of the full-information LQR, from "
                                   "steady-state covariances.")
    f.add_argument("--input", default="EM1", help="ISO 7096 input class EM1..EM9 (default EM1)")
    f.add_argument("--axis", default="vertical", help=f"one of {', '.join(AXES)} (default vertical)")
    f.add_argument("--input-level", type=float, default=1.0, help="scale on the class acceleration (default 1)")
    f.add_argument("--human", default=None, metavar="paper|default|FILE", help="occupant parameter set")
    f.add_argument("--n-points", type=int, default=25, help="number of front points (default 25)")
    f.add_argument("--force-limit-n", type=float, default=1000.0, help="actuator force limit, N (default 1000)")
    f.add_argument("--json", metavar="PATH|-", help="write the front as JSON to PATH, or '-' for stdout")
    f.set_defaults(run=run_front)


def run_front(args) -> int:
    """Compute the front and write/print it.

    Returns
    -------
    int
        0 on success (bad input raises InputError: exit status 2).
    """
    if args.axis not in AXES:
        raise InputError(f"--axis: must be one of {', '.join(AXES)}, got {args.axis!r}")
    ctx = DesignContext(axis=args.axis, human=args.human, input_name=args.input, input_level=args.input_level,
                        force_limit_n=args.force_limit_n)
    points = front(ctx, n_points=args.n_points)
    doc = {"input": args.input, "axis": args.axis, "points": points}
    text = json.dumps(doc, indent=2) + "\n"
    if args.json and args.json != "-":
        with OutputSet() as out:
            out.write_text(args.json, text)
    if args.json == "-":
        sys.stdout.write(text)
    elif not args.json:
        print(f"front on {args.input} ({args.axis}): stroke rms (mm)  head aw (m/s^2)  SEAT  force rms (N)")
        for p in points:
            print(f"  {1e3 * p['stroke_rms_m']:8.2f}  {p['head_aw_mps2']:8.3f}  {p['seat_value']:6.3f}  "
                  f"{p['force_rms_n']:8.1f}")
    return 0
