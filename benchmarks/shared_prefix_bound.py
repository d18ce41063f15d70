"""Can one causal law be below passive on a bump and on the pulse its first lobe could have been?

Usage::

    python3 benchmarks/shared_prefix_bound.py [--study benchmarks/shock_variety.toml] [--inputs bump10slow,hole10]
        [--truths ideal] [--duration 4] [--window 2] [--iterations 6] [--max-iter 300] [--rounds 8]
        [--workers 1] [--json PATH]

For each bump or pothole input of the study (kinds ``bump``, ``pothole``) it builds a companion
record: the same floor up to the end of the first lobe of floor acceleration (its first sign change
after the acceleration has reached a tenth of its largest value), then a still floor.  The
companion is a pulse (a floor velocity step, as the ``shock`` kind), and up to that sample a law
cannot tell the two apart.  It then prints, on each truth:

- passive's seat VDV on both records and every controller's ratio to it (the study's controllers,
  run on both records as ``csv`` inputs);
- the from-onset bound on each record alone (the ends of the weight sweep);
- :func:`workbench.rig.causal_bound.minimax_shared_prefix_bound`: the least worst ratio to passive
  over the pair that one law with the same force on the shared prefix can reach
  (``bound``: no causal law's worst ratio is below it; ``reached``: a pair of sequences that reach it).

A ``bound`` above 1 would show that no causal law (exact sensors, at rest on a still floor) is at
or below passive's seat VDV on both records: issue 23's first number out of reach on that family.
On the ideal truth the problem is convex and the bound is the least worst ratio; on a truth with
friction it is a local optimum (docs/controllers.md, "Bounds on shocks").
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from workbench.errors import exit_status
from workbench.iso.evaluation import evaluate_acceleration
from workbench.rig.causal_bound import first_lobe_end, minimax_shared_prefix_bound
from workbench.simulation.settings import controller_grid
from workbench.study.inputs import study_records
from workbench.study.occupants import resolve_occupants
from workbench.study.runner import run_study
from workbench.study.schema import InputSpec, load_study
from workbench.study.setup import study_setup
from workbench.study.truths import SUBSTEPS, truth_parts

PAIR_KINDS = ("bump", "pothole")


def _write_csv(path: Path, time_s, acc):
    rows = "\n".join(f"{float(t)!r},{float(x)!r}" for t, x in zip(time_s, acc))
    path.write_text("time_s,floor_acc_mps2\n" + rows + "\n", encoding="utf-8")


def main(argv=None) -> int:
    return exit_status(_main, argv)


def _main(argv) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", default=str(Path(__file__).with_name("shock_variety.toml")))
    ap.add_argument("--inputs", default="", help="bump or pothole inputs (default: every one)")
    ap.add_argument("--truths", default="ideal", help="the study's truths (default: ideal, where the bound is exact)")
    ap.add_argument("--duration", type=float, default=4.0, help="record length, s")
    ap.add_argument("--window", type=float, default=2.0, help="optimise up to the onset + this, s")
    ap.add_argument("--iterations", type=int, default=6,
                    help="weight updates (solves) per pair; 0: the controllers only, no bound")
    ap.add_argument("--max-iter", type=int, default=300, help="L-BFGS-B iterations per augmented-Lagrangian round")
    ap.add_argument("--rounds", type=int, default=8, help="augmented-Lagrangian rounds at most")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    spec = load_study(args.study)
    truth_names = [n.strip() for n in args.truths.split(",") if n.strip()]
    by_truth = {t.name: t for t in spec.truths}
    bad = [n for n in truth_names if n not in by_truth]
    if bad:
        print(f"error: {args.study}: the study has no truth '{bad[0]}'", file=sys.stderr)
        return 2
    spec = dataclasses.replace(spec, duration_s=args.duration, front_points=0, ablation=False,
                               truths=tuple(by_truth[n] for n in truth_names))
    records = study_records(spec)
    by_name = {i.name: i for i in spec.inputs}
    wanted = [n.strip() for n in args.inputs.split(",") if n.strip()] or \
        [i.name for i in spec.inputs if i.kind in PAIR_KINDS]
    for n in wanted:
        if n not in by_name or by_name[n].kind not in PAIR_KINDS:
            print(f"error: {args.study}: no bump or pothole input '{n}'", file=sys.stderr)
            return 2
    out = {}
    with tempfile.TemporaryDirectory(prefix="prefix-bound-") as tmp:
        inputs, pairs = [], {}
        for n in wanted:
            rec = records[n]
            onset = float(by_name[n].values.get("start_s", 1.0))
            k_on = int(np.searchsorted(rec.time_s, onset - 1e-12))
            end = first_lobe_end(rec.acc_mps2, k_on)
            push = np.array(rec.acc_mps2, dtype=float)
            push[end:] = 0.0
            for label, acc in ((n, rec.acc_mps2), (f"{n}-pulse", push)):
                path = Path(tmp) / f"{label}.csv"
                _write_csv(path, rec.time_s, acc)
                inputs.append(InputSpec(name=label, kind="csv", values={"path": str(path), "column": "floor_acc_mps2"},
                                        design_class=by_name[n].design_class, level=1.0, duration_s=None))
            pairs[n] = (onset, rec.time_s[end] - onset)
        pair_spec = dataclasses.replace(spec, inputs=tuple(inputs))
        run = run_study(pair_spec, workers=args.workers, progress=False)
        setup = study_setup(pair_spec)
        weighting, axis = setup.weighting()
        fs = setup.controller_rate_hz
        occupant = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
        pair_records = study_records(pair_spec)
        print(f"{args.study}, {args.duration:g} s; forces at {fs:g} Hz within {setup.force_limit_n:g} N, stroke "
              f"within {1e3 * setup.stroke_limit_m:g} mm, optimised to the onset + {args.window:g} s", flush=True)
        # Every case's seat VDV, once: (truth, input, controller) -> m/s^1.75.
        vdv = {(c.case.truth.name, c.case.input.name, c.case.controller.name):
               evaluate_acceleration(c.result.channels["seat_acc"], fs, weighting, axis).vdv_mps175
               for c in run.cases if c.case.occupant.nominal}
        ctrls = sorted({k[2] for k in vdv} - {"passive"})
        for n, (onset, lobe_s) in pairs.items():
            grids = [controller_grid(pair_records[x].time_s, pair_records[x].acc_mps2, fs)[1] for x in (n, f"{n}-pulse")]
            n_win = min(grids[0].size, int(math.ceil((onset + args.window) * fs)))
            for tname in truth_names:
                passive = [vdv[(tname, x, "passive")] for x in (n, f"{n}-pulse")]
                ratios = {c: [vdv[(tname, x, c)] / p for x, p in zip((n, f"{n}-pulse"), passive)] for c in ctrls}
                text = "; ".join(f"{c} {r[0]:.3f} / {r[1]:.3f}" for c, r in ratios.items())
                head = (f"{n} / {tname}: first lobe {1e3 * lobe_s:.0f} ms\n"
                        f"  passive seat VDV {passive[0]:.3f} (bump) / {passive[1]:.3f} (pulse) m/s^1.75; "
                        f"ratio to passive, bump / pulse: {text}")
                row = {"onset_s": onset, "lobe_s": lobe_s, "passive_vdv_mps175": passive, "controllers_ratio": ratios}
                out.setdefault(n, {})[tname] = row
                if args.iterations <= 0:
                    print(head, flush=True)
                    continue
                _, model, nonlinear = truth_parts(setup, occupant, by_truth[tname], grids[0])
                lines = []
                best, reached, hist = minimax_shared_prefix_bound(
                    model, nonlinear, [g[:n_win] for g in grids], fs, fs, float(setup.force_limit_n),
                    float(setup.stroke_limit_m), onset, iterations=args.iterations, substeps=SUBSTEPS,
                    max_iter=args.max_iter, rounds=args.rounds, weighting=weighting, log=lines.append)
                alone = [min(h.ratio[i] for h in hist) for i in range(2)]
                certified = max((h.worst_ratio_certified for h in hist if h.certified_ratio4 is not None),
                                default=None)
                row.update({"divergence_s": best.divergence_s, "bound_worst_ratio": best.worst_ratio_lower,
                            "certified_worst_ratio": certified,
                            "reached_worst_ratio": reached, "bound_weights": best.weights.tolist(),
                            "bound_ratios": best.ratio.tolist(), "bound_stroke_max_m": best.stroke_max_m.tolist(),
                            "iterates": [{"weights": h.weights.tolist(), "ratios": h.ratio.tolist(),
                                          "bound": h.worst_ratio_lower, "certified": h.worst_ratio_certified,
                                          "seconds": h.seconds} for h in hist]})
                print(f"{head}\n  records differ from {best.divergence_s - onset:.3f} s after the onset; smallest "
                      f"ratio seen per record {alone[0]:.3f} / {alone[1]:.3f}; one causal law's worst ratio "
                      f">= {best.worst_ratio_lower:.3f} (w = {np.array2string(best.weights, precision=3)})"
                      + ("" if certified is None else f", certified >= {certified:.3f}")
                      + f", reached {reached:.3f}", flush=True)
                for line in lines:
                    print("    " + line)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
