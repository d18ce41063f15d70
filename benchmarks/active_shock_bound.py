"""How low can an active seat's VDV go on a shock?  The controllers against the clairvoyant and from-onset bounds.

Usage::

    python3 benchmarks/active_shock_bound.py [--study benchmarks/active_shock_bound.toml] [--inputs bigbump,pulse]
        [--truths ideal,realistic] [--duration 10] [--rate HZ] [--window S] [--max-iter 300]
        [--rounds 8] [--workers 1] [--json PATH]

It runs the study's controllers (default study: passive, skyhook, LQG and the OSQP MPC) on its
shock inputs (kinds ``shock``, ``bump``, ``pothole``, and a ``shocks`` ride with ``background =
"none"``, from its record's shock times) and truths, then finds with
:func:`workbench.rig.clairvoyant_active.active_bound`, on each record and truth, the force sequence
(held at ``--rate``, within the seat's ``force_limit_n``, the stroke within its ``stroke_limit_m``)
of least seat VDV: (a) knowing the whole record (clairvoyant), (b) zero force before the shock's
onset and free from it (from onset: the bound a causal controller without preview must respect,
see the module's docstring).

The bounds are :func:`workbench.study.bounds.shock_bounds`'s (what ``workbench study bounds``
writes for a study's report).  The optimisation runs on the whole record, or with ``--window`` on
its first ``last onset + window`` seconds (a shorter record's least cost is at most the whole
record's, so that optimum is still a lower bound, if a looser one).  Its forces are replayed
through the truth simulator (:func:`workbench.rig.truth.run_truth`); every bound printed is the
truth simulator's seat acceleration over the window with the ISO FFT weighting the study's
``seat.vdv_mps175`` uses, and ``window IIR`` is the optimiser's own value (causal IIR Wk).  The
JSON also has each case's ISO 2631-5 Dz, and the Dz at each bound's forces (those minimise VDV,
not Dz: it is no bound on Dz).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

from workbench.iso.evaluation import evaluate_acceleration
from workbench.iso.spine import evaluate_spine
from workbench.study.bounds import SINGLE_EVENT_KINDS, onsets_s, shock_bounds
from workbench.study.runner import run_study
from workbench.study.schema import load_study


def _vdv(x, fs, weighting, axis):
    return evaluate_acceleration(x, fs, weighting, axis).vdv_mps175


def _dz(x, fs):
    """ISO 2631-5 Dz of a seat record, m/s^2 (independent of the exposure history)."""
    return evaluate_spine(x, fs, exposure_duration_s=np.asarray(x).size / fs).dz_mps2


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", default=str(Path(__file__).with_suffix(".toml")))
    ap.add_argument("--inputs", default="", help="the study's inputs to bound (default: every shock input)")
    ap.add_argument("--truths", default="", help="the study's truths (default: all)")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=None,
                    help="the bound's force rate, Hz (default: the study's controller rate, the truth's sample rate: "
                         "a bound for every controller at that rate or slower)")
    ap.add_argument("--window", type=float, default=math.inf,
                    help="optimise over the record up to the last onset + this, s (default: the whole record)")
    ap.add_argument("--max-iter", type=int, default=300, help="L-BFGS-B iterations per augmented-Lagrangian round")
    ap.add_argument("--rounds", type=int, default=8, help="augmented-Lagrangian rounds at most")
    ap.add_argument("--workers", type=int, default=1, help="workers for the study's cases")
    ap.add_argument("--json", default=None, help="write the figures here")
    args = ap.parse_args(argv)
    spec = load_study(args.study)
    truth_names = [n.strip() for n in args.truths.split(",") if n.strip()] or [t.name for t in spec.truths]
    missing = [n for n in truth_names if n not in {t.name for t in spec.truths}]
    if missing:
        raise SystemExit(f"error: {args.study}: the study has no truth '{missing[0]}'")
    # All the study's inputs stay: a record's seed depends on its input's place in the study.
    spec = dataclasses.replace(spec, duration_s=args.duration, front_points=0, ablation=False,
                               truths=tuple(t for t in spec.truths if t.name in truth_names))
    wanted = [n.strip() for n in args.inputs.split(",") if n.strip()] or \
        [i.name for i in spec.inputs if i.kind in SINGLE_EVENT_KINDS + ("shocks",)]
    by_name = {i.name: i for i in spec.inputs}
    bad = [n for n in wanted if n not in by_name]
    if bad:
        raise SystemExit(f"error: {args.study}: the study has no input '{bad[0]}'")
    run = run_study(spec, workers=args.workers, progress=False)
    setup = run.setup
    weighting, axis = setup.weighting()
    fs = setup.controller_rate_hz
    print(f"{args.study}, {args.duration:g} s, seed {spec.seed}; bound forces at "
          f"{fs if args.rate is None else args.rate:g} Hz within {setup.force_limit_n:g} N, stroke within "
          f"{1e3 * setup.stroke_limit_m:g} mm, optimised over "
          f"{'the whole record' if math.isinf(args.window) else f'the last onset + {args.window:g} s'}")
    skipped = [n for n in wanted if onsets_s(by_name[n], run.records[n]) is None]
    for name in skipped:
        print(f"{name}: kind '{by_name[name].kind}' has no still floor before its shocks (or no shock "
              f"times): the from-onset bound does not apply, skipped", file=sys.stderr)
    # The bounds as the study report shows them (workbench study bounds), then the controllers beside them.
    doc = shock_bounds(spec, inputs=[n for n in wanted if n not in skipped], truths=truth_names, rate_hz=args.rate,
                       window_s=args.window, max_iter=args.max_iter, rounds=args.rounds)
    out = {}
    for name, per_truth in doc["bounds"].items():
        for tname, entry in per_truth.items():
            cases = {c.case.controller.name: c for c in run.cases
                     if c.case.input.name == name and c.case.truth.name == tname and c.case.occupant.nominal}
            ctrl = {n: _vdv(c.result.channels["seat_acc"], fs, weighting, axis) for n, c in cases.items()}
            strokes = {n: float(np.max(np.abs(c.result.channels["stroke"]))) for n, c in cases.items()}
            dz = {n: _dz(c.result.channels["seat_acc"], fs) for n, c in cases.items()}
            row = {**entry, "passive_vdv_study_mps175": ctrl.get("passive"), "controllers": ctrl,
                   "controllers_stroke_max_m": strokes, "controllers_dz_mps2": dz,
                   "from_onset_to_passive": entry["from_onset_vdv_mps175"] / entry["passive_vdv_mps175"]}
            out.setdefault(name, {})[tname] = row
            text = ", ".join(f"{n} {v:.3f} ({1e3 * strokes[n]:.0f} mm)" for n, v in ctrl.items())
            print(f"{name} / {tname}: seat VDV (m/s^1.75, stroke max) {text}; passive replayed "
                  f"{entry['passive_vdv_mps175']:.3f}\n"
                  f"  bound (a) clairvoyant {entry['clairvoyant_vdv_mps175']:.3g} (window IIR "
                  f"{entry['clairvoyant_window_iir_vdv_mps175']:.3g}, stroke {1e3 * entry['clairvoyant_stroke_max_m']:.1f} mm, "
                  f"{entry['clairvoyant_seconds']:.0f} s)\n"
                  f"  bound (b) from onset {entry['from_onset_vdv_mps175']:.3g} (window IIR "
                  f"{entry['from_onset_window_iir_vdv_mps175']:.3g}, stroke {1e3 * entry['from_onset_stroke_max_m']:.1f} mm, "
                  f"{entry['from_onset_seconds']:.0f} s); (b) / passive {row['from_onset_to_passive']:.3g}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
