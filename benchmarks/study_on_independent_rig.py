"""A study's truth cases re-run on benchmarks/independent_rig.py: which of two dumps is nearer an independent solve.

Usage::

    python3 benchmarks/study_on_independent_rig.py STUDY.toml BEFORE.json AFTER.json [--duration 2] [--substeps 8]

``BEFORE.json`` and ``AFTER.json`` are :mod:`compare_study_metrics` dumps of the study (same ``--duration``).
This script runs the study the same way (shortened, one worker) with
:func:`workbench.study.truths.run_truth` replaced, for every case whose truth the independent rig can
express, by :func:`benchmarks.independent_rig.simulate_runs` on the same rig, floor record and controller
(RK4 on an explicit M, C, K model with its own force laws, ``--substeps`` sub-steps per sample).  The
truth's sensor errors and force limit act through :class:`_OnTheTruthsSensors`: the controller reads the
true signals plus the very offsets run_truth would have added, and its command is clipped to the limit
(what run_truth's actuator delivers).  A truth the independent rig cannot express (a friction law other
than tanh, a stop exponent other than 1, a semi-active damper, ...) keeps the workbench's truth and is
left out.  For every case where BEFORE and AFTER
differ by more than 1e-6 (relative), it prints the three values of each metric and says which dump is
nearer the independent one; the summary counts them.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import compare_study_metrics as csm  # noqa: E402
import independent_rig as ir  # noqa: E402

import workbench.study.truths as truths  # noqa: E402
from workbench.rig.truth import TruthRun  # noqa: E402


def _independent_effects(nonlinear, model_effects):
    """The truth's effects as the independent rig's, or None where one has no independent law."""
    out = []
    for e in model_effects:
        p = e.parameters
        if e.name == "suspension-friction" and e.law == "tanh":
            out.append(ir.IndependentEffect(e.name, "tanh", {"force_n": p["force_n"], "smoothing_mps": p["smoothing_mps"]}))
        elif e.name == "end-stop" and p["exponent"] == 1.0 and not p.get("damping_n_s_per_m", 0.0):
            out.append(ir.IndependentEffect(e.name, "linear", {"travel_m": p["travel_m"],
                                                              "stiffness_n_per_m": p["stiffness_n_per_m"]}))
        elif e.name == "actuator-lag" and e.law == "lag":
            out.append(ir.IndependentEffect(e.name, "lag", {"bandwidth_hz": p["bandwidth_hz"], "delay_s": p["delay_s"]}))
        elif e.name == "cushion-hardening" and p["exponent"] == 3.0:
            out.append(ir.IndependentEffect(e.name, "cubic" if e.law == "symmetric" else "cubic-compression",
                                            {"ratio": p["ratio"]}))
        elif e.name == "occupant-mass":
            out.append(ir.IndependentEffect(e.name, "scale", {"factor": p["factor"]}))
        elif e.name == "backrest-contact":
            out.append(ir.IndependentEffect(e.name, "kelvin", dict(p)))
        else:
            return None
    return out


class _OnTheTruthsSensors:
    """A controller reading true signals plus the truth's sensor offsets, its command clipped to the force limit."""

    def __init__(self, inner, offsets, every, force_limit_n):
        self.inner, self.offsets, self.every, self.limit = inner, offsets, every, force_limit_n
        self.measurement_names = tuple(inner.measurement_names)
        self.sample_time_s = inner.sample_time_s

    def reset(self):
        self.k = 0
        self.inner.reset()

    def step(self, meas):
        off = np.array([self.offsets[m][self.k] for m in self.measurement_names]) if self.offsets else 0.0
        self.k += self.every
        u = float(self.inner.step(np.asarray(meas, dtype=float) + off))
        return min(max(u, -self.limit), self.limit) if math.isfinite(u) else u


def patch_truths(substeps: int):
    """Replace the study's run_truth by the independent rig where it can express the truth; returns the counts."""
    original = truths.run_truth
    used = {"independent": 0, "workbench": 0, "truths": set()}

    def run_truth(model, rig, nonlinear, controller, w, fs, sub=4, offsets=None, force_limit_n=math.inf,
                  semi_active=None):
        effects = getattr(run_truth, "effects", None)
        ind = None if effects is None else _independent_effects(nonlinear, effects)
        if ind is None or semi_active is not None:
            used["workbench"] += 1
            return original(model, rig, nonlinear, controller, w, fs, sub, offsets, force_limit_n, semi_active)
        used["independent"] += 1
        used["truths"].add(run_truth.truth_name)
        n = w.size
        if controller is not None:
            ts = controller.sample_time_s
            every = 1 if ts is None else max(1, int(round(float(ts) * fs)))
            controller = _OnTheTruthsSensors(controller, offsets, every, force_limit_n)
        saved = ir.iso7096_excitation
        ir.iso7096_excitation = lambda *a, **k: type("R", (), {"acc_mps2": np.asarray(w, dtype=float)})()
        try:
            rec = ir.simulate_runs(rig, ind, [ir.Run("r", "EM1", 1.0, controller, "c", seed=0)], n / fs,
                                   noise=ir.Noise(0.0, 0.0, 0.0), substeps=substeps)[0]
        finally:
            ir.iso7096_excitation = saved
        s = rec["stroke_m"]
        return TruthRun(seat_acc=rec["seat_acc_mps2"], head_acc=rec["head_acc_mps2"], stroke=s,
                        stroke_vel=np.gradient(s) * fs, force=rec["force_n"], force_cmd=rec["force_cmd_n"],
                        measured={"floor_acc": np.asarray(w, dtype=float), "seat_acc": rec["seat_acc_mps2"],
                                  "stroke": s})

    original_parts = truths.truth_parts

    def truth_parts(setup, occupant, truth, floor_acc_mps2, semi_active=None):
        run_truth.effects = truth.effects  # every effect, linear ones too (the independent rig builds its own)
        run_truth.truth_name = truth.name
        return original_parts(setup, occupant, truth, floor_acc_mps2, semi_active)

    truths.run_truth = run_truth
    truths.truth_parts = truth_parts
    return used


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("study")
    p.add_argument("before")
    p.add_argument("after")
    p.add_argument("--duration", type=float, default=2.0)
    p.add_argument("--substeps", type=int, default=8)
    args = p.parse_args(argv)
    before = json.loads(Path(args.before).read_text())
    after = json.loads(Path(args.after).read_text())
    used = patch_truths(args.substeps)
    ind = csm.dump(args.study, args.duration)
    print(f"truth runs: {used['independent']} on the independent rig, {used['workbench']} kept (not expressible); "
          f"independent truths: {', '.join(sorted(used['truths']))}")
    nearer = {"before": 0, "after": 0}
    for case in sorted(before):
        b, a, i = before[case], after[case], ind.get(case)
        moved = [k for k in csm.METRICS if csm._rel(b[k], a[k]) > 1e-6]
        if not moved or i is None or i["status"] != "ok" or b.get("truth") not in used["truths"]:
            continue  # unmoved, or its truth kept on the workbench (no independent figure)
        for k in moved:
            side = "after" if abs(i[k] - a[k]) < abs(i[k] - b[k]) else "before"
            nearer[side] += 1
            print(f"{case}: {k} before {b[k]:.6g} after {a[k]:.6g} independent {i[k]:.6g} -> nearer {side} "
                  f"(|ind-after|/ind {abs(i[k] - a[k]) / abs(i[k]):.2e}, |ind-before|/ind {abs(i[k] - b[k]) / abs(i[k]):.2e})")
    print(f"moved figures nearer the independent rig: after {nearer['after']}, before {nearer['before']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
