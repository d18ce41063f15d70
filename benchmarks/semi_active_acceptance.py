"""Semi-active seats against issue 17's "Numbers it must reach", with pass/fail.

Usage::

    python3 benchmarks/semi_active_acceptance.py [--study studies/passive_semi_active.toml]
        [--duration S] [--inputs EM1,EM3] [--truths realistic] [--controllers semi-mpc,passive]
        [--option CONTROLLER:KEY=VALUE ...] [--workers N] [--json PATH]
    python3 benchmarks/semi_active_acceptance.py --report DIR

The first form runs the study's cases itself, exactly as ``workbench study
run`` does (:func:`workbench.study.runner.run_study` on the loaded study, with
the inputs, truths and controllers narrowed and the duration changed as asked;
``--option`` adds a design option to one controller, for tuning), and takes
the figures from :func:`workbench.report.metrics.case_metrics` and the
channels the per-case CSV holds.  ``--report`` reads a finished study report
instead (its ``metrics.json`` and the per-case CSVs).  A record's seed depends
on its input's place in the study, so ``--inputs EM3`` alone runs EM3 on
another record than the full study's (the figures differ by record, not by
controller: compare runs with the same ``--inputs``).

Table: SEAT, head aw (Wk, m/s^2), stroke r.m.s. (m) and actuator power (mean,
W) per controller x input x truth.  Checks, per input on the target truth
(``realistic``):

* dissipation: in every semi-active case no sample with ``damper_force x
  stroke_vel > 1e-6 W`` and every delivered coefficient in ``[c_min, c_max]``;
* comfort: the best semi-active SEAT <= 0.70 and <= 0.85 x the passive seat's
  (the controller named ``passive``: the best passive damping of the study),
  with its stroke r.m.s. <= 1.1 x the passive seat's;
* ``semi-mpc``'s head aw <= 0.9 x ``semi-clipped-lqg``'s.

The solve-time target (median <= 1 ms, p99 <= 5 ms) is the ``semi-mpc`` row
of ``benchmarks/bench_mpc.py``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from workbench.fileio import read_text
from workbench.report.metrics import case_metrics
from workbench.study.runner import run_study
from workbench.study.schema import load_study

#: Largest power a dissipative damper may deliver in a sample, W (the issue's tolerance).
POWER_TOLERANCE_W = 1e-6
#: Tolerance on the coefficient range, N*s/m (the CSV's printed precision).
COEFFICIENT_TOLERANCE = 1e-6
TARGET_TRUTH = "realistic"
SEAT_MAX = 0.70
SEAT_GAIN = 0.15
STROKE_RATIO_MAX = 1.1
AW_RATIO_MAX = 0.9


def _narrow(spec, args):
    """The study with the asked inputs, truths, controllers, duration and extra options."""
    def pick(items, names):
        if not names:
            return items
        wanted = [n.strip() for n in names.split(",")]
        kept = tuple(i for i in items if i.name in wanted)
        missing = set(wanted) - {i.name for i in kept}
        if missing:
            sys.exit(f"error: not in the study: {', '.join(sorted(missing))}")
        return kept
    controllers = list(pick(spec.controllers, args.controllers))
    for text in args.option:
        who, _, kv = text.partition(":")
        key, _, value = kv.partition("=")
        value = json.loads(value) if value[:1] in "0123456789-[{tf" else value
        controllers = [dataclasses.replace(c, options={**c.options, key: value}) if c.name == who else c
                       for c in controllers]
    return dataclasses.replace(spec, duration_s=args.duration or spec.duration_s, front_points=0,
                               inputs=pick(spec.inputs, args.inputs), truths=pick(spec.truths, args.truths),
                               controllers=tuple(controllers))


def dissipation(channels: dict, c_min: float, c_max: float) -> dict:
    """Largest delivered power and the coefficient's range of one semi-active case's channels."""
    power = np.asarray(channels["damper_force"]) * np.asarray(channels["stroke_vel"])
    coef = np.asarray(channels["damper_coefficient"])
    return {"power_max_w": float(np.max(power)),
            "delivering_samples": int(np.count_nonzero(power > POWER_TOLERANCE_W)),
            "coefficient_min": float(np.min(coef)), "coefficient_max": float(np.max(coef)),
            "out_of_range_samples": int(np.count_nonzero((coef < c_min - COEFFICIENT_TOLERANCE)
                                                         | (coef > c_max + COEFFICIENT_TOLERANCE)))}


def rows_from_study(spec, workers: int) -> tuple[list[dict], tuple[float, float]]:
    """Run the (narrowed) study; one row per case with its metrics and, when semi-active, its dissipation."""
    run = run_study(spec, workers=workers, progress=False)
    damper = run.setup.semi_active
    rows = []
    for cr in run.cases:
        m = case_metrics(cr, run.setup, run.frequency_hz, spec.daily_exposure_h, "")
        if m.get("status") == "ok" and m["seat_kind"] == "semi-active":
            m["dissipation"] = dissipation(cr.result.channels, damper.c_min_ns_per_m, damper.c_max_ns_per_m)
        m["run_s"] = cr.run_s
        rows.append(m)
    return rows, (damper.c_min_ns_per_m, damper.c_max_ns_per_m)


def rows_from_report(folder: Path, study: str) -> tuple[list[dict], tuple[float, float]]:
    """A finished report's cases (``metrics.json``), the semi-active ones checked from their CSVs.

    The damper's range is the study file's (``study``, the one the report was run from)."""
    doc = json.loads((folder / "metrics.json").read_text())
    damper = load_study(study).seat.semi_active
    c_range = (damper.c_min_ns_per_m, damper.c_max_ns_per_m)
    rows = []
    for m in doc["cases"]:
        if m.get("status") == "ok" and m["seat_kind"] == "semi-active":
            # the report's time series are gzip-compressed (.csv.gz): read_text reads either
            text = read_text(folder / m["timeseries"])
            cols = {k: [] for k in ("damper_force_n", "stroke_vel_mps", "damper_coefficient_ns_per_m")}
            for rec in csv.DictReader(line for line in text.splitlines() if not line.startswith("#")):
                for k in cols:
                    cols[k].append(float(rec[k]))
            m["dissipation"] = dissipation({"damper_force": cols["damper_force_n"],
                                            "stroke_vel": cols["stroke_vel_mps"],
                                            "damper_coefficient": cols["damper_coefficient_ns_per_m"]}, *c_range)
        rows.append(m)
    return rows, c_range


def table(rows: list[dict]) -> str:
    """The measured table, Markdown."""
    lines = ["| controller | input | truth | SEAT | head aw m/s^2 | stroke rms mm | power mean W |",
             "|---|---|---|---:|---:|---:|---:|"]
    for m in rows:
        if m.get("status") != "ok":
            lines.append(f"| {m['controller']} | {m['input']} | {m['truth']} | {m.get('status')} | | | |")
            continue
        lines.append(f"| {m['controller']} | {m['input']} | {m['truth']} | {m['seat_value']:.3f} | "
                     f"{m['head']['aw_mps2']:.3f} | {1e3 * m['stroke_rms_m']:.2f} | {m['power_mean_w']:.1f} |")
    return "\n".join(lines)


def checks(rows: list[dict], truth: str = TARGET_TRUTH) -> list[dict]:
    """The issue's checks on ``truth``, one per input and target."""
    out = []
    for inp in dict.fromkeys(m["input"] for m in rows if m["truth"] == truth):
        here = {m["controller"]: m for m in rows if m["truth"] == truth and m["input"] == inp}
        semi = {k: m for k, m in here.items() if m["seat_kind"] == "semi-active"}
        bad = [k for k, m in semi.items() if m.get("status") != "ok"]
        diss = [m["dissipation"] for m in semi.values() if "dissipation" in m]
        ok = not bad and all(d["delivering_samples"] == 0 and d["out_of_range_samples"] == 0 for d in diss)
        pmax = max((d["power_max_w"] for d in diss), default=float("nan"))
        out.append({"input": inp, "check": "dissipation", "pass": ok,
                    "detail": f"{len(diss)} cases; largest F*v {pmax:.3g} W; delivering samples "
                              f"{sum(d['delivering_samples'] for d in diss)}; coefficient "
                              f"{min((d['coefficient_min'] for d in diss), default=float('nan')):.2f}.."
                              f"{max((d['coefficient_max'] for d in diss), default=float('nan')):.2f}"
                              + (f"; not ok: {', '.join(bad)}" if bad else "")})
        passive = here.get("passive")
        okd = {k: m for k, m in semi.items() if m.get("status") == "ok"}
        if passive is not None and passive.get("status") == "ok" and okd:
            best = min(okd, key=lambda k: okd[k]["seat_value"])
            b, p = okd[best], passive
            gain = 1.0 - b["seat_value"] / p["seat_value"]
            ratio = b["stroke_rms_m"] / p["stroke_rms_m"]
            out.append({"input": inp, "check": "comfort",
                        "pass": b["seat_value"] <= SEAT_MAX and gain >= SEAT_GAIN and ratio <= STROKE_RATIO_MAX,
                        "detail": f"best {best}: SEAT {b['seat_value']:.3f} (<= {SEAT_MAX}), {100 * gain:.1f} % "
                                  f"below passive {p['seat_value']:.3f} (>= {100 * SEAT_GAIN:.0f} %), stroke "
                                  f"{ratio:.3f} x passive's (<= {STROKE_RATIO_MAX})"})
        if "semi-mpc" in okd and "semi-clipped-lqg" in okd:
            r = okd["semi-mpc"]["head"]["aw_mps2"] / okd["semi-clipped-lqg"]["head"]["aw_mps2"]
            out.append({"input": inp, "check": "semi-mpc head aw", "pass": r <= AW_RATIO_MAX,
                        "detail": f"{okd['semi-mpc']['head']['aw_mps2']:.3f} / "
                                  f"{okd['semi-clipped-lqg']['head']['aw_mps2']:.3f} = {r:.3f} (<= {AW_RATIO_MAX})"})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--study", default=str(Path(__file__).resolve().parent.parent / "studies/passive_semi_active.toml"))
    ap.add_argument("--report", type=Path, help="read a finished study report instead of running")
    ap.add_argument("--duration", type=float)
    ap.add_argument("--inputs")
    ap.add_argument("--truths", default=TARGET_TRUTH, help="comma-separated (default: realistic); '' for all")
    ap.add_argument("--controllers")
    ap.add_argument("--option", action="append", default=[], help="CONTROLLER:KEY=VALUE (JSON value)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    if args.report is not None:
        rows, _ = rows_from_report(args.report, args.study)
        if args.truths:
            rows = [m for m in rows if m["truth"] in args.truths.split(",")]
    else:
        rows, _ = rows_from_study(_narrow(load_study(args.study), args), args.workers)
    print(table(rows))
    print()
    results = checks(rows)
    for c in results:
        print(f"{'PASS' if c['pass'] else 'FAIL'}  {c['input']:4s} {c['check']:18s} {c['detail']}")
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "checks": results}, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
