"""The from-onset peak bound on a study's shock inputs: is a peak above passive's the law's or physics?

Usage::

    python3 benchmarks/onset_peak_bound.py [--study benchmarks/shock_pulse_grid.toml] [--inputs p80a15 ...]
        [--window 1.0] [--workers 2] [--json PATH]

For each shock input (``shock``, ``bump``, ``pothole``: a still floor before the onset) and each linear truth of
the study (no nonlinear effects: the ideal one), it computes passive's seat peak (the seat block's
``seat.peak_mps2``: the FFT-Wk-weighted seat acceleration's largest magnitude, on the truth simulator) and
:func:`workbench.rig.onset_peak_bound.onset_peak_bound`: the least such peak of any force within the study's
force limit, at its controller rate, zero before the onset, that keeps the stroke within the study's limit,
with its weak-duality certificate (rows over ``--window`` s after the onset: a relaxation, still a bound).
A certificate at or above passive's peak says no causal law that keeps the travel is at or below passive's
peak on that input (issue 23's first number out of reach there); below it, a peak above passive's is the law's.
About 10-15 s per input and truth on the 2-core machine (a 4 s record at 500 Hz).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import functools
import json
import sys
import time
from pathlib import Path

import numpy as np

from workbench.errors import InputError, exit_status
from workbench.fileio import atomic_write_text
from workbench.rig.onset_peak_bound import onset_peak_bound, weighted_peak_mps2
from workbench.rig.truth import run_truth
from workbench.simulation.settings import controller_grid
from workbench.study.bounds import onsets_s
from workbench.study.inputs import study_records
from workbench.study.occupants import resolve_occupants
from workbench.study.schema import load_study
from workbench.study.setup import study_setup
from workbench.study.truths import SUBSTEPS, truth_parts


@functools.lru_cache(maxsize=4)
def _study(study: str):
    """``(spec, setup, nominal occupant, records)`` of a study, loaded once per process (the rows of one study
    share them; a worker process loads them for itself)."""
    spec = dataclasses.replace(load_study(study), front_points=0)
    occupant = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
    return spec, study_setup(spec), occupant, study_records(spec)


def bound_row(study: str, input_name: str, truth_name: str, window_s: float) -> dict:
    """Passive's peak and the bound on one input and truth of ``study``."""
    spec, setup, occupant, records = _study(study)
    inp = next(i for i in spec.inputs if i.name == input_name)
    truth = next(t for t in spec.truths if t.name == truth_name)
    record = records[input_name]
    fs = setup.controller_rate_hz
    _, w, _ = controller_grid(record.time_s, record.acc_mps2, fs)
    rig, model, nonlinear = truth_parts(setup, occupant, truth, w)
    weighting, _ = setup.weighting()
    passive = run_truth(model, rig, nonlinear, None, w, fs, SUBSTEPS)
    b = onset_peak_bound(model, nonlinear, w, fs, fs, float(setup.force_limit_n), float(setup.stroke_limit_m),
                         onsets_s=onsets_s(inp, record), weighting=weighting, window_s=window_s)
    peak = weighted_peak_mps2(passive.seat_acc, fs, weighting)
    return {"input": input_name, "truth": truth_name, "passive_peak_mps2": peak,
            "passive_stroke_max_m": float(np.max(np.abs(passive.stroke))), "bound_peak_mps2": b.peak_mps2,
            "certified_peak_mps2": b.certified_peak_mps2, "certified_over_passive": b.certified_peak_mps2 / peak,
            "out_of_reach": bool(b.certified_peak_mps2 >= peak), "seconds": b.seconds}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", default="benchmarks/shock_pulse_grid.toml")
    ap.add_argument("--inputs", nargs="*", help="shock inputs of the study (default: every one with a still floor "
                                                 "before its onset)")
    ap.add_argument("--window", type=float, default=1.0, help="rows over this long after the onset, s")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--json", type=Path, help="write the rows here")
    args = ap.parse_args(argv)
    spec, _, _, records = _study(args.study)
    names = args.inputs or [i.name for i in spec.inputs if onsets_s(i, records[i.name]) is not None]
    for n in names:
        if n not in records or onsets_s(next(i for i in spec.inputs if i.name == n), records[n]) is None:
            raise InputError(f"{args.study}: no shock input '{n}' with a still floor before its onset")
    truths = [t.name for t in spec.truths if not any(e.is_nonlinear for e in t.effects)]
    if not truths:
        raise InputError(f"{args.study}: no linear truth (the bound is a linear program: the ideal truth)")
    if not (args.window > 0) or args.workers < 1:
        raise InputError("--window must be positive and --workers at least 1")
    if args.json is not None and not args.json.parent.is_dir():   # before minutes of solving, not after
        raise InputError(f"--json {args.json}: no such folder {args.json.parent}")
    jobs = [(args.study, n, t, args.window) for n in names for t in truths]
    t0 = time.perf_counter()
    if args.workers > 1:
        with cf.ProcessPoolExecutor(args.workers) as pool:
            rows = list(pool.map(bound_row, *zip(*jobs)))
    else:
        rows = [bound_row(*j) for j in jobs]
    print(f"{args.study}: from-onset peak bound (FFT Wk, rows {args.window:g} s after the onset), "
          f"{len(rows)} cases in {time.perf_counter() - t0:.0f} s")
    print(f"{'input':12s} {'truth':9s} {'passive peak':>12s} {'passive stroke':>14s} {'certified':>10s} "
          f"{'/ passive':>9s}")
    for r in rows:
        print(f"{r['input']:12s} {r['truth']:9s} {r['passive_peak_mps2']:12.3f} "
              f"{1e3 * r['passive_stroke_max_m']:11.1f} mm {r['certified_peak_mps2']:10.3f} "
              f"{r['certified_over_passive']:9.3f}" + ("  OUT OF REACH" if r["out_of_reach"] else ""))
    ratios = [r["certified_over_passive"] for r in rows]
    print(f"certified / passive: {min(ratios):.3f}-{max(ratios):.3f}; out of reach on "
          f"{sum(r['out_of_reach'] for r in rows)} of {len(rows)}")
    if args.json:
        atomic_write_text(args.json, json.dumps({"study": args.study, "window_s": args.window, "rows": rows},
                                                indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(exit_status(main))
