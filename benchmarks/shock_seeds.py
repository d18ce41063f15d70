"""Issue 23's shock numbers on several seeds of a shock study, not only the one it ships with.

Usage::

    python3 benchmarks/shock_seeds.py [--study studies/shocks.toml] [--seeds 1 2 3 4 5 6]
                                      [--workers 2] [--json PATH]

A study's ``seed`` draws its random records (a ``shocks`` ride's arrivals, peaks and
background) and the realistic truth's sensor noise; a deterministic input (a bump, a
pothole, a pulse) differs between seeds only by that noise.  Issue 23 asks for its numbers
on shock studies it does not show, so one seed can flatter a controller tuned on it.  For
each seed this runs the study as ``workbench study run`` does (no report written) and
prints, per shock input and truth, each active controller's seat VDV, peak and Dz over
passive's, its end-stop contact samples (past the stroke limit, on a truth without stops)
against passive's, and a mark where it breaks one of the issue's numbers:

* ``VDV>P`` / ``PK>P``: seat VDV / peak above passive's ("no default active controller has a
  seat VDV or peak above passive's");
* ``STOPS``: more end-stop contact samples than passive (realistic truth) or any past the
  limit (the stroke kept within the limit);
* ``WTP``: the case's own ``worse_than_passive`` flag.

Each row (``--json``) also carries the case's largest stroke, ``stroke_max_mm``.

Then, per input and truth, the best active controller's VDV and Dz ratios over the seeds
(min / median / max) against 0.70 and 0.80, and the count of breaches per controller.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path

ACTIVE = ("skyhook", "lqg", "mpc")
SHOCK_KINDS = ("shocks", "bump", "pothole", "shock")


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else (0.0 if a == 0 else float("inf"))


def seed_rows(spec, seed: int, workers: int) -> list[dict]:
    """One row per (shock input, truth, controller) of ``spec`` run with ``seed``."""
    from workbench.report import report_metrics
    from workbench.study import run_study

    run = run_study(dataclasses.replace(spec, seed=seed), workers=workers, progress=False)
    cases = report_metrics(run)["cases"]
    shock_inputs = {i.name for i in spec.inputs if i.kind in SHOCK_KINDS}
    by = {(c["input"], c["truth"], c["controller"]): c for c in cases if c["input"] in shock_inputs}
    rows = []
    for (inp, truth, ctl), c in sorted(by.items()):
        p = by.get((inp, truth, "passive"))
        if ctl == "passive" or p is None:
            continue
        s, ps = c["seat"], p["seat"]
        row = {"seed": seed, "input": inp, "truth": truth, "controller": ctl, "status": c["status"],
               "vdv_ratio": _ratio(s["vdv_mps175"], ps["vdv_mps175"]),
               "peak_ratio": _ratio(s["peak_mps2"], ps["peak_mps2"]),
               "dz_ratio": _ratio(s["dz_mps2"], ps["dz_mps2"]),
               "stops": int(c["endstop_contact_samples"]), "passive_stops": int(p["endstop_contact_samples"]),
               "stroke_max_mm": 1e3 * float(c["stroke_max_m"]),
               "worse_than_passive": bool(c["worse_than_passive"])}
        marks = []
        if row["vdv_ratio"] > 1.0:
            marks.append("VDV>P")
        if row["peak_ratio"] > 1.0:
            marks.append("PK>P")
        if row["stops"] > (row["passive_stops"] if truth != "ideal" else 0):
            marks.append("STOPS")
        if row["worse_than_passive"]:
            marks.append("WTP")
        row["marks"] = marks
        rows.append(row)
    return rows


def best_active(rows: list[dict]) -> dict:
    """``{(input, truth): [(seed, VDV ratio, Dz ratio), ...]}``: per seed, the best active controller's (skyhook,
    LQG, MPC) seat VDV and Dz over passive's, each the least over the controllers."""
    out: dict = {}
    for inp, truth in sorted({(r["input"], r["truth"]) for r in rows}):
        for seed in sorted({r["seed"] for r in rows}):
            mine = [r for r in rows if r["seed"] == seed and (r["input"], r["truth"]) == (inp, truth)
                    and r["controller"] in ACTIVE]
            if mine:
                out.setdefault((inp, truth), []).append((seed, min(r["vdv_ratio"] for r in mine),
                                                         min(r["dz_ratio"] for r in mine)))
    return out


def summarise(rows: list[dict]) -> list[str]:
    """The printed tables: per seed, then the best active controller over the seeds and the breach counts."""
    out = []
    for seed in sorted({r["seed"] for r in rows}):
        out.append(f"seed {seed}: seat VDV / peak / Dz over passive's, end-stop samples (controller / passive)")
        for r in (r for r in rows if r["seed"] == seed):
            out.append(f"  {r['input']:12s} {r['truth']:10s} {r['controller']:9s} {r['vdv_ratio']:6.3f} "
                       f"{r['peak_ratio']:6.3f} {r['dz_ratio']:6.3f}  {r['stops']:4d} / {r['passive_stops']:<4d} "
                       f"{' '.join(r['marks'])}")
    out.append("")
    out.append("best active controller (skyhook, LQG, MPC) per seed: VDV ratio (target <= 0.70), Dz ratio (<= 0.80);"
               " min / median / max over the seeds")
    for (inp, truth), per_seed in best_active(rows).items():
        best_v, best_d = [v for _, v, _ in per_seed], [d for _, _, d in per_seed]
        if best_v:
            out.append(f"  {inp:12s} {truth:10s} VDV {min(best_v):.3f} / {statistics.median(best_v):.3f} / "
                       f"{max(best_v):.3f}   Dz {min(best_d):.3f} / {statistics.median(best_d):.3f} / {max(best_d):.3f}")
    out.append("")
    out.append("breaches per controller over every seed, input and truth (cases: VDV>P, PK>P, STOPS)")
    for ctl in sorted({r["controller"] for r in rows}):
        mine = [r for r in rows if r["controller"] == ctl]
        counts = {m: sum(m in r["marks"] for r in mine) for m in ("VDV>P", "PK>P", "STOPS")}
        out.append(f"  {ctl:9s} {len(mine):3d} cases: " + ", ".join(f"{m} {n}" for m, n in counts.items()))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default="studies/shocks.toml", help="a study file with shock inputs")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6], help="study seeds")
    parser.add_argument("--workers", type=int, default=2, help="local worker processes per run")
    parser.add_argument("--json", type=Path, help="write every row here")
    args = parser.parse_args(argv)

    from workbench.errors import InputError
    from workbench.study import load_study

    try:
        spec = load_study(args.study)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rows = []
    for seed in args.seeds:
        t0 = time.perf_counter()
        rows += seed_rows(spec, seed, args.workers)
        print(f"seed {seed}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    print("\n".join(summarise(rows)))
    if args.json:
        args.json.write_text(json.dumps({"study": str(args.study), "seeds": args.seeds, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
