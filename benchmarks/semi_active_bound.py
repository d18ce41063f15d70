"""How low can a semi-active seat's head aw go on a truth?  The clairvoyant commands, for comparison.

Usage::

    python3 benchmarks/semi_active_bound.py [--study studies/passive_semi_active.toml] [--inputs EM1,EM3]
        [--truth realistic] [--duration 10] [--rate 125] [--max-iter 500]
        [--starts semi-mpc,semi-clipped-lqg,passive] [--workers 1]

It runs the study's ``semi-mpc`` and ``semi-clipped-lqg`` cases on one input and truth (the study's
seed, occupant and seat; the duration as asked), then finds with
:func:`workbench.rig.clairvoyant.clairvoyant_commands` the damper commands, held at ``--rate``, that
minimise the weighted head acceleration over that very record on the truth itself: what a
controller that knew the floor's whole future could do.  L-BFGS-B starts from each named run's
delivered coefficients (and ``passive``: the study's fixed ``cs``); when the starts end at the same
cost the optimum is likely the global one.  The best commands are replayed through the truth
simulator (:func:`workbench.rig.truth.run_truth`) and every head aw printed is the truth
simulator's, with the ISO FFT weighting the study's metrics use.

No causal controller beats the clairvoyant one on its record (up to the optimiser's local optimum),
so its ratio to ``semi-clipped-lqg`` is the floor of issue 17's ``semi-mpc`` head-aw ratio.
"""

from __future__ import annotations

import argparse
import dataclasses

from workbench.iso.evaluation import evaluate_acceleration
from workbench.rig.clairvoyant import ReplayDamper, clairvoyant_commands
from workbench.rig.truth import run_truth
from workbench.simulation.settings import controller_grid
from workbench.study.runner import run_study
from workbench.study.schema import load_study
from workbench.study.truths import SUBSTEPS, truth_parts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", default="studies/passive_semi_active.toml")
    ap.add_argument("--inputs", default="EM1,EM3", help="the study's inputs to solve for (its records are kept)")
    ap.add_argument("--truth", default="realistic")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=125.0, help="the clairvoyant controller's command rate, Hz")
    ap.add_argument("--max-iter", type=int, default=500, help="L-BFGS-B iterations per start")
    ap.add_argument("--starts", default="semi-mpc,semi-clipped-lqg,passive",
                    help="where L-BFGS-B starts: the named runs' delivered coefficients, 'passive' the fixed cs")
    ap.add_argument("--workers", type=int, default=1, help="workers for the study's cases")
    args = ap.parse_args(argv)
    spec = load_study(args.study)
    names = ("semi-mpc", "semi-clipped-lqg")
    # All the study's inputs stay: a record's seed depends on its input's place in the study.
    spec = dataclasses.replace(spec, duration_s=args.duration, front_points=0,
                               truths=tuple(t for t in spec.truths if t.name == args.truth),
                               controllers=tuple(c for c in spec.controllers if c.name in names))
    if not spec.truths:
        raise SystemExit(f"error: the study has no truth '{args.truth}'")
    wanted_inputs = [n.strip() for n in args.inputs.split(",") if n.strip()]
    run = run_study(spec, workers=args.workers, progress=False)
    setup, truth = run.setup, spec.truths[0]
    weighting, axis = setup.weighting()
    fs = setup.controller_rate_hz
    damper = setup.semi_active
    every = int(round(fs / args.rate))
    for name in wanted_inputs:
        cases = {c.case.controller.name: c for c in run.cases if c.case.input.name == name and c.case.occupant.nominal}
        aw = {n: evaluate_acceleration(c.result.channels["head_acc"], fs, weighting, axis).aw_mps2
              for n, c in cases.items()}
        occupant = next(iter(cases.values())).case.occupant
        record = run.records[name]
        _, w, _ = controller_grid(record.time_s, record.acc_mps2, fs)
        starts = [(n, [setup.seat.cs]) if n == "passive" else
                  (n, cases[n].result.channels["damper_coefficient"][every - 1::every])
                  for n in (s.strip() for s in args.starts.split(",")) if n]
        rig, model, nonlinear = truth_parts(setup, occupant, truth, w, damper)
        found = clairvoyant_commands(model, nonlinear, damper, w, fs, args.rate, starts, SUBSTEPS, args.max_iter,
                                     weighting)
        replay = run_truth(model, rig, nonlinear, ReplayDamper(found.commands_ns_per_m, 1.0 / args.rate), w, fs,
                           SUBSTEPS, semi_active=damper)
        best = evaluate_acceleration(replay.head_acc, fs, weighting, axis).aw_mps2
        mpc, clipped = aw["semi-mpc"], aw["semi-clipped-lqg"]
        print(f"{name}, truth '{args.truth}', {args.duration:g} s, seed {spec.seed}, commands at {args.rate:g} Hz")
        for label, f0, f1, nit, msg in found.starts:
            print(f"  from {label}: weighted head r.m.s. (IIR) {f0:.4f} -> {f1:.4f} m/s^2, {nit} iterations ({msg})")
        print(f"  {found.seconds:.0f} s of L-BFGS-B")
        print(f"  head aw ({weighting}, m/s^2, truth simulator): semi-clipped-lqg {clipped:.4f}, semi-mpc {mpc:.4f} "
              f"({mpc / clipped:.3f} x), clairvoyant {best:.4f} ({best / clipped:.3f} x)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
