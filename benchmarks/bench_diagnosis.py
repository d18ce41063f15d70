"""The check on withheld effects: virtual cases with random effects, diagnosed without the label.

    python benchmarks/bench_diagnosis.py [--cases N] [--seed S] [--duration S] [--json PATH]

Every case is five runs at 1 kHz on the example seat (three passive at
growing levels, two with a skyhook-like controller) with sensor noise; its
effect (about one case in eight has none), the law it is generated with
(about half of the effects with an alternative law: other friction
smoothing, other stop or cushion exponent, other softening dependence on
level, a delay without the lag), its parameters (log-uniform over realistic
ranges, their lower ends where the nominal gap is about 2-3x the noise
floor: found by a scan on the example occupant, whose heavily damped
seat-buttock interface, c1 = 1e4 N s/m, hides the cushion's stiffness until it
changes several-fold) and the levels are drawn from one seeded generator.  The diagnosis sees only the logs.

Prints the confusion matrix, top-1 accuracy (nulls included), the median
held-out shrink on correct cases, the null false-alarm rate, the median
relative parameter error on correct cases (on the parameters that mean the
same under the generating law, listed per effect in ``_comparable``), the
share of alternative laws and of subtle cases (nominal gap 2-3x the noise
floor), and the time of a diagnosis against the time of one pass of the
nominal model over the same runs (the peer, same process).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections import Counter
from dataclasses import replace

import numpy as np

from controllers import LinearController
from workbench.fileio import atomic_write_text
from workbench.rig.candidates import prepare_run
from workbench.rig.description import build_rig
from workbench.rig.diagnosis import diagnose
from workbench.rig.effects import EFFECTS, Effect, softening_scale
from workbench.rig.virtual import Noise, RunSpec, VirtualRigConfig, as_run_logs, simulate_case, simulate_run

NAMES = list(EFFECTS)


def skyhook_like(rate_hz=1000.0, c_sky=900.0):
    T = 1.0 / rate_hz
    return LinearController([[math.exp(-2 * math.pi * 0.2 * T)]], [[T]], [[-c_sky]], [[0.0]], ("seat_acc",), T,
                            name="skyhook-like")


def rig():
    return build_rig(name="bench", axis="vertical", human="default", human_source="default",
                     seat_values={"ms": 20.0, "ks": 6662.0, "cs": 424.1, "stroke_limit_m": 0.08},
                     cushion_values=None, actuator_model="ideal", actuator_values={}, controller_rate_hz=1000.0,
                     source="<bench>", where="<bench>")


def _logu(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def draw_case(rng):
    """(effect or None, levels, excitation) for one case."""
    base = rng.uniform(0.25, 0.45)
    levels = [base, 2 * base, 3 * base, rng.uniform(0.3, 0.7), rng.uniform(0.7, 1.2)]
    exc = str(rng.choice(["EM1", "EM3"]))
    if rng.uniform() < 1 / 8:
        return None, levels, exc
    name = NAMES[int(rng.integers(len(NAMES)))]
    alt = rng.uniform() < 0.5
    if name == "actuator-lag":
        eff = Effect(name, {"bandwidth_hz": _logu(rng, 3, 30), "delay_s": _logu(rng, 0.002, 0.02)},
                     "delay-only" if alt else "lag")
    elif name == "suspension-friction":
        eff = Effect(name, {"force_n": _logu(rng, 3, 60), "smoothing_mps": _logu(rng, 0.002, 0.01)},
                     str(rng.choice(["arctan", "sat"])) if alt else "tanh")
    elif name == "end-stop":
        # travel_m: a fraction of the nominal peak stroke of the case's strongest run (set in main)
        eff = Effect(name, {"travel_m": rng.uniform(0.45, 0.8), "stiffness_n_per_m": _logu(rng, 1e4, 1e5),
                            "exponent": float(rng.choice([1.5, 2.0])) if alt else 1.0})
    elif name == "occupant-softening":
        eff = Effect(name, {"exponent": _logu(rng, 0.2, 0.45)}, str(rng.choice(["log", "linear"])) if alt else "power")
    elif name == "occupant-mass":
        f = _logu(rng, 1.06, 1.3)
        eff = Effect(name, {"factor": f if rng.uniform() < 0.5 else 1 / f})
    elif name == "cushion-hardening":
        law, e = ("symmetric", 3.0)
        if alt:
            law, e = [("symmetric", 2.0), ("symmetric", 4.0), ("compression", 3.0)][int(rng.integers(3))]
        eff = Effect(name, {"ratio": _logu(rng, 4.0, 20.0), "exponent": e}, law)
    else:
        eff = Effect(name, {"stiffness_n_per_m": _logu(rng, 10000, 40000), "damping_ns_per_m": _logu(rng, 200, 1000)})
    return eff, levels, exc


def is_alternative(eff) -> bool:
    if eff is None:
        return False
    return (eff.law != EFFECTS[eff.name][1][0] or eff.parameters.get("exponent", None) not in (None, 1.0, 3.0)
            and eff.name in ("end-stop", "cushion-hardening"))


def _rel(fit, true):
    return abs(fit - true) / abs(true)


def _comparable(eff, fitted, levels_rms):
    """Relative errors of the fitted parameters that mean the same under the generating law."""
    p = eff.parameters
    if eff.name == "actuator-lag":
        tau = p["delay_s"] + (0.0 if eff.law == "delay-only" else 1 / (2 * math.pi * p["bandwidth_hz"]))
        tau_fit = fitted["delay_s"] + 1 / (2 * math.pi * fitted["bandwidth_hz"])
        errs = [_rel(tau_fit, tau)]
        if eff.law == "lag":
            errs.append(_rel(fitted["bandwidth_hz"], p["bandwidth_hz"]))
        return errs
    if eff.name == "suspension-friction":
        return [_rel(fitted["force_n"], p["force_n"])]
    if eff.name == "end-stop":
        errs = [_rel(fitted["travel_m"], p["travel_m"])]
        if p["exponent"] == 1.0:
            errs.append(_rel(fitted["stiffness_n_per_m"], p["stiffness_n_per_m"]))
        return errs
    if eff.name == "occupant-softening":
        lo, hi = min(levels_rms), max(levels_rms)
        true = softening_scale(eff.law, p["exponent"], hi) / softening_scale(eff.law, p["exponent"], lo)
        fit = (hi / lo) ** (-fitted["exponent"])
        return [_rel(1 - fit, 1 - true)]
    if eff.name == "occupant-mass":
        return [_rel(fitted["factor"] - 1, p["factor"] - 1)]
    if eff.name == "cushion-hardening":
        return [] if eff.law == "compression" else [_rel(fitted["ratio"], p["ratio"])]
    return [_rel(fitted["stiffness_n_per_m"], p["stiffness_n_per_m"]),
            _rel(fitted["damping_ns_per_m"], p["damping_ns_per_m"])]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=48)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=20.0, help="run length, s")
    ap.add_argument("--json", default=None, metavar="PATH")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    nominal = rig()
    rows = []
    t_diag, t_peer = [], []
    for i in range(args.cases):
        eff, levels, exc = draw_case(rng)
        runs = tuple([RunSpec(f"p{j}", exc, levels[j], None, seed=j) for j in range(3)]
                     + [RunSpec(f"a{j}", exc, levels[j], skyhook_like(), "skyhook-like", seed=j) for j in (3, 4)])
        if eff is not None and eff.name == "end-stop":
            strongest = max(runs, key=lambda r: r.level)
            quiet = simulate_run(nominal, (), replace(strongest, controller=None), args.duration,
                                 noise=Noise(0.0, 0.0, 0.0), seed=1000 * args.seed + i)
            peak = float(np.max(np.abs(quiet["stroke_m"])))
            eff = Effect(eff.name, {**eff.parameters, "travel_m": eff.parameters["travel_m"] * peak}, eff.law)
        config = VirtualRigConfig(rig=nominal, effects=(eff,) if eff else (), runs=runs,
                                  duration_s=args.duration, seed=1000 * args.seed + i)
        logs = as_run_logs(config, simulate_case(config))
        t0 = time.perf_counter()
        [prepare_run(r) for r in logs]
        t_peer.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        result = diagnose(logs)
        t_diag.append(time.perf_counter() - t0)
        label = eff.name if eff else "none"
        row = {"case": i, "label": label, "law": eff.law if eff else "", "alternative": is_alternative(eff),
               "parameters": eff.parameters if eff else {}, "verdict": result.verdict,
               "gap_ratio": result.gap_ratio, "power_ratio": result.power_ratio, "route": result.route,
               "where": result.where}
        if result.effects:
            row["fitted"] = result.effects[0].parameters
            row["shrink"] = result.effects[0].shrink
        if eff and result.verdict == label:
            levels_rms = [float(np.sqrt(np.mean(r.floor_acc_mps2 ** 2))) for r in logs]
            errs = _comparable(eff, result.effects[0].parameters, levels_rms)
            row["param_error"] = float(np.mean(errs)) if errs else None
        rows.append(row)
        print(f"case {i:2d}: {label:20s} {row['law']:12s} -> {result.verdict:20s} gap {result.gap_ratio:8.2f}x "
              f"shrink {row.get('shrink', float('nan')):6.3f} err {row.get('param_error') or float('nan'):6.3f} "
              f"({t_diag[-1]:.1f} s)", flush=True)

    classes = ["none"] + NAMES
    verdicts = classes + ["unexplained"]
    confusion = Counter((r["label"], r["verdict"]) for r in rows)
    print("\nconfusion matrix (rows: generated, columns: verdict)")
    short = {n: n[:9] for n in verdicts}
    print(" " * 20 + "".join(f"{short[v]:>10s}" for v in verdicts))
    for c in classes:
        print(f"{c:20s}" + "".join(f"{confusion[(c, v)]:10d}" for v in verdicts))
    correct = [r for r in rows if r["label"] == r["verdict"]]
    nulls = [r for r in rows if r["label"] == "none"]
    effect_correct = [r for r in correct if r["label"] != "none"]
    shrinks = [r["shrink"] for r in effect_correct]
    errs = [r["param_error"] for r in effect_correct if r.get("param_error") is not None]
    alt = [r for r in rows if r["alternative"]]
    effect_rows = [r for r in rows if r["label"] != "none"]
    subtle = [r for r in effect_rows if 2.0 <= r["gap_ratio"] <= 3.0]
    summary = {
        "cases": len(rows), "seed": args.seed, "duration_s": args.duration,
        "top1_accuracy": len(correct) / len(rows),
        "median_heldout_shrink_correct": float(np.median(shrinks)) if shrinks else None,
        "null_cases": len(nulls),
        "null_false_alarm_rate": (sum(r["verdict"] != "none" for r in nulls) / len(nulls)) if nulls else None,
        "median_relative_parameter_error_correct": float(np.median(errs)) if errs else None,
        "alternative_law_fraction": len(alt) / len(rows),
        "alternative_law_accuracy": (sum(r["label"] == r["verdict"] for r in alt) / len(alt)) if alt else None,
        "subtle_cases_gap_2_to_3x": len(subtle),
        "effect_cases_gap_below_3x": sum(r["gap_ratio"] < 3.0 for r in effect_rows),
        "diagnosis_time_median_s": float(np.median(t_diag)), "diagnosis_time_max_s": float(np.max(t_diag)),
        "nominal_pass_time_median_s": float(np.median(t_peer)),
        "diagnosis_over_nominal_pass": float(np.median(np.array(t_diag) / np.array(t_peer))),
    }
    print("\n" + "\n".join(f"{k}: {v:.3f}" if isinstance(v, float) else f"{k}: {v}" for k, v in summary.items()))
    if args.json:
        atomic_write_text(args.json, json.dumps({"summary": summary, "cases": rows}, indent=2, default=str) + "\n")


if __name__ == "__main__":
    main()
