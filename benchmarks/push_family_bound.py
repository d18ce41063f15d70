"""Can one causal law be at or below passive on every push of a family that begins alike?

Usage::

    python3 benchmarks/push_family_bound.py [--study benchmarks/shock_variety.toml] [--peak 10] [--rise 0.025]
        [--holds 0,0.025,0.05,0.075,0.1] [--cuts 0.01,0.02] [--kerb] [--truths ideal] [--duration 4] [--window 2]
        [--iterations 6] [--max-iter 300] [--rounds 8] [--json PATH]

A push rises over ``--rise`` s (a quarter sine) to ``--peak`` m/s^2, holds it for one of ``--holds`` s, and
falls as it rose; a hold of 0 is a half-sine pulse of twice the rise, the study's ``shock`` kind.  The
pushes are alike until the shortest one's fall starts, and each longer one is alike with the still longer
ones until its own fall starts: a causal law riding one of them cannot tell, at any time, whether the
floor will keep pushing.  ``--cuts`` adds records that rise as the pushes do and stop at once at those
times after the onset (the floor's acceleration back to zero in one sample: a push that ends early).
``--kerb`` adds the pulse followed at once by its negative (the floor's
velocity back to zero, a step up of the floor), alike with the pulse until the pulse ends.  The records
start at 1 s.

It prints, on each truth:

- passive's seat VDV and stroke on every record, and every controller's ratio to passive (the study's
  controllers, run on the records as ``csv`` inputs, as ``workbench study run`` runs them);
- each record's from-onset bound alone (the least ratio any force within the limits reaches on that record
  knowing its future from the onset), with its certificate on the ideal truth;
- :func:`workbench.rig.causal_bound.minimax_shared_prefix_bound` on the family, every record's force
  shared with the records alike up to each period's start (:func:`workbench.rig.causal_bound.sharing_index`):
  ``bound``, no causal law's worst ratio to passive over the family is below it (on the ideal truth a
  certified value too, whether or not the optimiser converged); ``reached``, forces that reach it.

A family bound above 1 where every record's own bound is below 1 shows that no causal law (exact sensors,
at rest on a still floor, within the force limit, keeping the stroke within the travel) is at or below
passive's seat VDV on every record: issue 23's first number out of reach on that family, for want of knowing
how the floor will go on, not of force or travel.  On the ideal truth the problem is convex and the bound is
the least worst ratio; on a truth with friction it is a local optimum (docs/controllers.md, "Pushes that begin
alike").  Bad input (a study or truth that does not exist, a peak, rise or window that is not positive, a
negative hold or a cut that is not positive, a time twice, a record longer than ``--duration``, a ``--json``
folder that does not exist) is one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from workbench.errors import InputError, exit_status
from workbench.fileio import atomic_write_text
from workbench.iso.evaluation import evaluate_acceleration
from workbench.rig.causal_bound import minimax_shared_prefix_bound, shared_prefix_bound
from workbench.simulation.settings import controller_grid
from workbench.study.inputs import study_records
from workbench.study.occupants import resolve_occupants
from workbench.study.runner import run_study
from workbench.study.schema import InputSpec, load_study
from workbench.study.setup import study_setup
from workbench.study.truths import SUBSTEPS, truth_parts

#: When the pushes start, s.
ONSET_S = 1.0


def _shared_prefix_script():
    """benchmarks/shared_prefix_bound.py as a module (its CSV writer)."""
    spec = importlib.util.spec_from_file_location("shared_prefix_bound",
                                                  Path(__file__).with_name("shared_prefix_bound.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def push_record(time_s, peak_mps2: float, rise_s: float, hold_s: float, onset_s: float = ONSET_S):
    """A push: a quarter sine up to ``peak_mps2`` over ``rise_s``, held ``hold_s``, a quarter sine down, m/s^2.

    Its velocity change is ``peak (4 rise / pi + hold)``; with ``hold_s = 0`` it is the half-sine pulse of
    ``2 rise_s`` (:func:`workbench.iso.excitation.half_sine_shock`'s shape).
    """
    t = np.asarray(time_s, dtype=float) - onset_s
    width = 2.0 * rise_s
    x = np.zeros_like(t)
    up = (t >= 0) & (t < rise_s)
    x[up] = peak_mps2 * np.sin(np.pi * t[up] / width)
    held = (t >= rise_s) & (t < rise_s + hold_s)
    x[held] = peak_mps2
    down = (t >= rise_s + hold_s) & (t <= width + hold_s)
    x[down] = peak_mps2 * np.sin(np.pi * (t[down] - hold_s) / width)
    return x


def kerb_record(time_s, peak_mps2: float, rise_s: float, onset_s: float = ONSET_S):
    """The pulse of :func:`push_record` (no hold) followed at once by its negative: the floor's velocity back
    to zero, its displacement a step up, m/s^2."""
    t = np.asarray(time_s, dtype=float)
    pulse = push_record(t, peak_mps2, rise_s, 0.0, onset_s)
    return pulse - push_record(t, peak_mps2, rise_s, 0.0, onset_s + 2.0 * rise_s)


def cut_record(time_s, peak_mps2: float, rise_s: float, cut_s: float, onset_s: float = ONSET_S):
    """The longest push's floor up to ``cut_s`` after the onset, then still: a push that stops at once, m/s^2."""
    t = np.asarray(time_s, dtype=float)
    x = push_record(t, peak_mps2, rise_s, max(cut_s, 0.0), onset_s)
    x[t - onset_s >= cut_s] = 0.0
    return x


def family(time_s, peak_mps2: float, rise_s: float, holds_s, kerb: bool = False, cuts_s=()) -> dict:
    """The records by name (``c<ms>`` per cut, ``h<ms>`` per hold, ``kerb``): the cuts first, then the holds in
    the order given, the kerb after the pulse."""
    out = {f"c{1e3 * c:g}": cut_record(time_s, peak_mps2, rise_s, c) for c in cuts_s}
    for h in holds_s:
        out[f"h{1e3 * h:g}"] = push_record(time_s, peak_mps2, rise_s, h)
        if kerb and h == 0:
            out["kerb"] = kerb_record(time_s, peak_mps2, rise_s)
    if kerb and "kerb" not in out:
        out["kerb"] = kerb_record(time_s, peak_mps2, rise_s)
    return out


def _times(option: str, text: str, positive: bool = False, empty: bool = False):
    try:
        times = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"{option}: {text!r} is not a comma-separated list of seconds") from None
    if not (times or empty) or any(not (math.isfinite(h) and (h > 0 if positive else h >= 0)) for h in times):
        raise InputError(f"{option}: {text!r}: each time must be a finite time {'>' if positive else '>='} 0 s")
    if len(set(times)) != len(times):
        raise InputError(f"{option}: {text!r} has a time twice (two records alike throughout)")
    return times


def main(argv=None) -> int:
    return exit_status(_main, argv)


def _main(argv) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", default=str(Path(__file__).with_name("shock_variety.toml")),
                    help="the seat, occupant, truths and controllers (its inputs are not used)")
    ap.add_argument("--peak", type=float, default=10.0, help="the pushes' floor acceleration, m/s^2")
    ap.add_argument("--rise", type=float, default=0.025, help="rise (and fall) time, s")
    ap.add_argument("--holds", default="0,0.025,0.05,0.075,0.1", help="hold times, s, comma-separated")
    ap.add_argument("--cuts", default="", help="add pushes that stop at once at these times after the onset, s")
    ap.add_argument("--kerb", action="store_true", help="add the pulse followed by its negative")
    ap.add_argument("--truths", default="ideal", help="the study's truths (default: ideal, where the bound is exact)")
    ap.add_argument("--duration", type=float, default=4.0, help="record length, s")
    ap.add_argument("--window", type=float, default=2.0, help="optimise up to the onset + this, s")
    ap.add_argument("--iterations", type=int, default=6, help="weight updates (solves); 0: the controllers only")
    ap.add_argument("--max-iter", type=int, default=300, help="L-BFGS-B iterations per augmented-Lagrangian round")
    ap.add_argument("--rounds", type=int, default=8, help="augmented-Lagrangian rounds at most")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    holds = _times("--holds", args.holds)
    cuts = _times("--cuts", args.cuts, positive=True, empty=True)
    for name, value in (("--peak", args.peak), ("--rise", args.rise), ("--window", args.window),
                        ("--duration", args.duration)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{name}: {value!r} must be positive")
    longest = max(ONSET_S + 2 * args.rise + max(holds) + (2 * args.rise if args.kerb else 0.0),
                  ONSET_S + max(cuts, default=0.0))
    if longest > args.duration:
        raise InputError(f"--duration: {args.duration:g} s is shorter than the longest record "
                         f"({longest:g} s from the start)")
    if args.json:
        folder = Path(args.json).resolve().parent
        if not folder.is_dir():
            raise InputError(f"--json: {args.json}: folder {folder} does not exist")
    spec = load_study(args.study)
    truth_names = [n.strip() for n in args.truths.split(",") if n.strip()]
    by_truth = {t.name: t for t in spec.truths}
    for n in truth_names:
        if n not in by_truth:
            raise InputError(f"{args.study}: the study has no truth '{n}'")
    spec = dataclasses.replace(spec, duration_s=args.duration, front_points=0, ablation=False,
                               truths=tuple(by_truth[n] for n in truth_names))
    fs = spec.controller_rate_hz
    time_s = np.arange(int(round(args.duration * fs))) / fs
    records_in = family(time_s, args.peak, args.rise, holds, args.kerb, cuts)
    names = list(records_in)
    write_csv = _shared_prefix_script()._write_csv
    out = {"peak_mps2": args.peak, "rise_s": args.rise, "holds_s": holds, "cuts_s": cuts, "kerb": args.kerb,
           "velocity_change_mps": {n: float(np.sum(a) / fs) for n, a in records_in.items()}, "truths": {}}
    with tempfile.TemporaryDirectory(prefix="push-family-") as tmp:
        inputs = []
        for name, acc in records_in.items():
            path = Path(tmp) / f"{name}.csv"
            write_csv(path, time_s, acc)
            inputs.append(InputSpec(name=name, kind="csv", values={"path": str(path), "column": "floor_acc_mps2"},
                                    design_class="EM1", level=1.0, duration_s=None))
        fam_spec = dataclasses.replace(spec, inputs=tuple(inputs))
        run = run_study(fam_spec, workers=1, progress=False)
        setup = study_setup(fam_spec)
        weighting, axis = setup.weighting()
        rate = setup.controller_rate_hz
        occupant = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
        recs = study_records(fam_spec)
        cases = [c for c in run.cases if c.case.occupant.nominal]
        vdv = {(c.case.truth.name, c.case.input.name, c.case.controller.name):
               evaluate_acceleration(c.result.channels["seat_acc"], rate, weighting, axis).vdv_mps175 for c in cases}
        stroke = {(c.case.truth.name, c.case.input.name, c.case.controller.name):
                  float(np.max(np.abs(c.result.channels["stroke"]))) for c in cases}
        ctrls = sorted({k[2] for k in vdv} - {"passive"})
        print(f"{args.study}: pushes of {args.peak:g} m/s^2, rise {1e3 * args.rise:g} ms, holds "
              f"{', '.join(f'{1e3 * h:g}' for h in holds)} ms{' and the kerb' if args.kerb else ''}"
              f"{', cut at ' + ', '.join(f'{1e3 * c:g}' for c in cuts) + ' ms' if cuts else ''}, "
              f"{args.duration:g} s; forces at {rate:g} Hz within {setup.force_limit_n:g} N, stroke within "
              f"{1e3 * setup.stroke_limit_m:g} mm, optimised to the onset + {args.window:g} s", flush=True)
        print("  velocity change, m/s: " + "  ".join(f"{n} {out['velocity_change_mps'][n]:.3f}" for n in names))
        for tname in truth_names:
            row = {"passive_vdv_mps175": {n: vdv[(tname, n, "passive")] for n in names},
                   "passive_stroke_max_m": {n: stroke[(tname, n, "passive")] for n in names},
                   "controllers_ratio": {c: {n: vdv[(tname, n, c)] / vdv[(tname, n, "passive")] for n in names}
                                         for c in ctrls}}
            out["truths"][tname] = row
            def line(values, fmt):
                return "  ".join(format(values[n], fmt) for n in names)

            print(f"{tname}: record    " + "  ".join(f"{n:>7s}" for n in names))
            print("  passive VDV " + line(row["passive_vdv_mps175"], "7.3f"))
            print("  passive mm  " + line({n: 1e3 * v for n, v in row["passive_stroke_max_m"].items()}, "7.1f"))
            for c in ctrls:
                print(f"  {c:11s} " + line(row["controllers_ratio"][c], "7.3f"))
            if args.iterations <= 0:
                continue
            grids = [controller_grid(recs[n].time_s, recs[n].acc_mps2, rate)[1] for n in names]
            n_win = min(grids[0].size, int(math.ceil((ONSET_S + args.window) * rate)))
            _, model, nonlinear = truth_parts(setup, occupant, by_truth[tname], grids[0])
            best, reached, hist = minimax_shared_prefix_bound(
                model, nonlinear, [g[:n_win] for g in grids], rate, rate, float(setup.force_limit_n),
                float(setup.stroke_limit_m), ONSET_S, iterations=args.iterations, substeps=SUBSTEPS,
                max_iter=args.max_iter, rounds=args.rounds, weighting=weighting,
                log=lambda line: print("    " + line, flush=True))
            certified = max((h.worst_ratio_certified for h in hist if h.certified_ratio4 is not None), default=None)
            row.update({"bound_worst_ratio": best.worst_ratio_lower, "certified_worst_ratio": certified,
                        "reached_worst_ratio": reached, "bound_weights": best.weights.tolist(),
                        "bound_ratios": dict(zip(names, best.ratio.tolist())),
                        "bound_stroke_max_m": dict(zip(names, best.stroke_max_m.tolist())),
                        "iterates": [{"weights": h.weights.tolist(), "ratios": h.ratio.tolist(),
                                      "bound": h.worst_ratio_lower, "certified": h.worst_ratio_certified,
                                      "seconds": h.seconds} for h in hist]})
            # each record alone: its from-onset bound (one record shares nothing), the yardstick that tells a
            # family bound above 1 set by causality from one set by a record no force could meet anyway
            alone = [shared_prefix_bound(model, nonlinear, [g[:n_win]], rate, rate, float(setup.force_limit_n),
                                         float(setup.stroke_limit_m), ONSET_S, substeps=SUBSTEPS,
                                         max_iter=args.max_iter, rounds=args.rounds, weighting=weighting)
                     for g in grids]
            row["alone_ratio"] = {n: float(a.ratio[0]) for n, a in zip(names, alone)}
            row["alone_certified_ratio"] = {n: a.worst_ratio_certified for n, a in zip(names, alone)}
            print("  each alone (from-onset bound, certified): "
                  + "  ".join(f"{n} {a.ratio[0]:.3f}" + ("" if a.worst_ratio_certified is None
                                                         else f" ({a.worst_ratio_certified:.3f})")
                              for n, a in zip(names, alone)), flush=True)
            print(f"  one causal law's worst ratio >= {best.worst_ratio_lower:.3f}"
                  + ("" if certified is None else f" (certified >= {certified:.3f})")
                  + f", reached {reached:.3f}; at the bound "
                  + "  ".join(f"{n} {r:.3f}" for n, r in zip(names, best.ratio)), flush=True)
    if args.json:
        atomic_write_text(args.json, json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
