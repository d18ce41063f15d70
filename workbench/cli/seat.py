"""``workbench seat``: the passive-seat baseline and the reference Bode plots.

``workbench seat design --em EM6`` chooses ``ks, cs`` to minimise the
Wk-weighted seat acceleration on an ISO 7096 class under an r.m.s. stroke
budget (:func:`workbench.seat.passive_design.design_passive_seat_for_class`);
``workbench seat bode --out FILE.png`` draws the rigid and passive seats'
frequency responses (:func:`workbench.seat.response.plot_bode`).
"""

from __future__ import annotations

import argparse

__all__ = ["add_parser", "run_design", "run_bode"]


def add_parser(subparsers) -> None:
    """Register ``seat design`` and ``seat bode``."""
    p = subparsers.add_parser("seat", help="passive-seat baseline and reference Bode plots",
                              description="The passive-seat baseline and the reference Bode plots.")
    sub = p.add_subparsers(dest="seat_command", required=True)

    d = sub.add_parser("design", help="optimal passive seat (ks, cs) on an ISO 7096 class",
                       description="Minimise the Wk-weighted seat acceleration on an ISO 7096 input class "
                                   "subject to an r.m.s. stroke budget.")
    d.add_argument("--em", default="EM6", help="ISO 7096 input spectral class EM1..EM9 (default EM6)")
    d.add_argument("--human", default="default", metavar="paper|default|FILE", help="human parameter set")
    d.add_argument("--stroke-budget-m", type=float, default=None,
                   help="r.m.s. stroke budget, m (default: the seat's stroke limit / 3)")
    d.add_argument("--json", metavar="PATH|-", help="write the result as JSON to PATH, or '-' for stdout")
    d.set_defaults(run=run_design)

    b = sub.add_parser("bode", help="Bode plots of the rigid and the passive seat",
                       description="Draw the floor-to-seat and floor-to-head frequency responses of the rigid "
                                   "and the passive seat with a seated human.")
    b.add_argument("--human", default="default", metavar="paper|default|FILE", help="human parameter set")
    b.add_argument("--axis", choices=["vertical", "fore-aft"], default="vertical",
                   help="seat and human axis (default: vertical)")
    b.add_argument("--out", required=True, metavar="FILE",
                   help="where to write the figure; the suffix chooses the format (.png, .pdf, .svg, .jpg ...)")
    b.set_defaults(run=run_bode)


def run_design(args: argparse.Namespace) -> int:
    """Design the passive seat, print it, optionally write JSON."""
    from workbench.cli.output import emit
    from workbench.seat.passive_design import design_passive_seat_for_class

    r = design_passive_seat_for_class(args.em, human=args.human, stroke_budget_m=args.stroke_budget_m)
    payload = {
        "em_class": args.em, "human": args.human, "ks_n_per_m": r.ks, "cs_ns_per_m": r.cs,
        "natural_frequency_hz": r.natural_frequency_hz, "damping_ratio": r.damping_ratio,
        "aw_mps2": r.aw_mps2, "aw_floor_mps2": r.aw_floor_mps2, "seat_ratio": r.seat_ratio,
        "stroke_rms_m": r.stroke_rms_m, "stroke_budget_m": r.stroke_budget_m,
        "constraint_active": r.constraint_active, "at_bounds": list(r.at_bounds),
    }
    text = "\n".join([
        f"ISO 7096 {args.em}, human '{args.human}', weighting {r.weighting} on {r.output}",
        f"ks = {r.ks:.1f} N/m, cs = {r.cs:.1f} N*s/m  (f_n = {r.natural_frequency_hz:.3f} Hz, "
        f"zeta = {r.damping_ratio:.3f})",
        f"aw seat = {r.aw_mps2:.4f} m/s^2, aw floor = {r.aw_floor_mps2:.4f} m/s^2, SEAT = {r.seat_ratio:.4f}",
        f"stroke r.m.s. = {1e3 * r.stroke_rms_m:.3f} mm of budget {1e3 * r.stroke_budget_m:.3f} mm "
        f"(constraint {'active' if r.constraint_active else 'inactive'}); at bounds: "
        f"{', '.join(r.at_bounds) or 'none'}",
    ])
    emit(payload, text, args.json)
    return 0


def run_bode(args: argparse.Namespace) -> int:
    """Compute the rigid and passive responses, then plot them to ``--out``."""
    import numpy as np

    from workbench.cli.figures import figure_format, stage_figure
    from workbench.fileio import OutputSet
    from workbench.seat.response import plot_bode, reference_responses

    figure_format(args.out)  # refuse a suffix matplotlib cannot write before any work
    axis = "vertical" if args.axis == "vertical" else "fore_aft"
    f = np.geomspace(0.3, 30.0, 400)
    responses = reference_responses(f, args.human, axis=axis)
    fig, _ = plot_bode(responses, ("floor_to_seat", "floor_to_head"),
                       title=f"{args.axis}: rigid and passive seat, human '{args.human}'")
    with OutputSet() as out:
        stage_figure(out, args.out, fig)
    print(f"wrote {args.out}")
    return 0
