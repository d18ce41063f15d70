"""Replay a study case's guarded controller on its recorded measurements and print the guard's arithmetic.

Usage::

    workbench study run STUDY --out OUT
    python3 benchmarks/guard_replay.py STUDY OUT --input bump10slow --truth ideal --controller lqg \
        [--from 1.06] [--to 1.092]

The controller is designed as the study designs it (:func:`workbench.study.runner.design_controller`) and
stepped on the case's CSV measurements (``floor_acc_meas_mps2``, ``seat_acc_meas_mps2``, ``stroke_meas_m``).
Each step runs the guard's functions one by one (:mod:`workbench.physics.guard`, the arithmetic
:func:`~workbench.physics.guard.guard_step` composes) so that every intermediate can be printed: the law's own
force, with its stiffening, after the shock fade, the spring and damper's force (``passive``), ``a_req``, the
law's share of ``a_law``, the floor credit, the guarded target and the output.  The output is checked against
the case's recorded ``force_cmd_n`` (the largest difference is printed; on a truth with exact sensors it is
rounding).  Beside each sample: the cumulative fourth power of the Wk-weighted seat acceleration (the VDV^4
so far, causal IIR weighting), to see where a case's VDV comes from (docs/controllers.md, "Shocks",
twenty-second pass: the 10 cm bump at 4 m/s, where the crest carries over 60 % of it).

Bad input (a study, output, input, truth or controller that does not exist; a controller without the end-stop
guard) is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from workbench.errors import InputError, exit_status

#: The CSV column each measurement the observer-based controllers read is recorded in.
COLUMNS = {"floor_acc": "floor_acc_meas_mps2", "seat_acc": "seat_acc_meas_mps2", "stroke": "stroke_meas_m"}


def replay(spec, out: Path, input_name: str, truth: str, controller: str) -> dict:
    """Step ``controller``'s design on the recorded measurements of its case; every intermediate per sample.

    Returns
    -------
    dict
        Arrays per sample: ``time_s``, ``floor_acc_mps2``, ``law_n``, ``stiffened_n``, ``faded_n``,
        ``passive_n``, ``a_req_mps2``, ``a_law_mps2``, ``credit_mps2``, ``guarded_n``, ``out_n``,
        ``recorded_n``, ``vdv4``.
    """
    import pandas as pd

    import workbench.physics.guard as G
    from workbench.iso.weighting import apply_weighting
    from workbench.study.cases import Design
    from workbench.study.occupants import resolve_occupants
    from workbench.study.runner import design_controller
    from workbench.study.setup import study_setup

    metrics_path = out / "metrics.json"
    try:
        cases = json.loads(metrics_path.read_text(encoding="utf-8"))["cases"]
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"{metrics_path}: not a study's metrics.json ({exc})") from None
    case = next((c for c in cases if (c["input"], c["truth"], c["controller"]) == (input_name, truth, controller)
                 and c.get("nominal_occupant", True)), None)
    if case is None or not case.get("timeseries"):
        raise InputError(f"{metrics_path}: no case with a time series for input '{input_name}', truth '{truth}', "
                         f"controller '{controller}'")
    inp = next(i for i in spec.inputs if i.name == input_name)
    cs = next(c for c in spec.controllers if c.name == controller)
    setup = study_setup(spec)
    occ = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
    ctrl = design_controller(setup, Design((cs.name, occ.name, inp.name), cs, occ, inp))[0]
    g = getattr(ctrl, "guard", None)
    if g is None or not hasattr(ctrl, "_c_row"):
        raise InputError(f"{spec.path}: controller '{controller}' is not a linear law with the end-stop guard")
    d = pd.read_csv(out / case["timeseries"], comment="#")
    y = np.column_stack([d[COLUMNS[n]].to_numpy(float) for n in ctrl.measurement_names])
    par, alpha, T = g._arguments, g._alpha, g.params.sample_time_s
    si, fi = g.stroke_index, g.floor_index
    x, v, s_prev, c, e2 = ctrl.initial_state.copy(), 0.0, None, 0.0, 0.0
    keys = ("law_n", "stiffened_n", "faded_n", "passive_n", "a_req_mps2", "a_law_mps2", "credit_mps2",
            "guarded_n", "out_n")
    rows = {k: np.zeros(len(d)) for k in keys}
    for k in range(len(d)):
        u = float(ctrl._c_row @ x + ctrl._d_row @ y[k])
        cmd = min(max(u, -ctrl.force_limit_n), ctrl.force_limit_n)
        stiff = 0.0 if g.stiffening_rows is None else float(g.stiffening_rows[0] @ x + g.stiffening_rows[1] @ y[k])
        s, af = float(y[k][si]), float(y[k][fi]) if fi >= 0 else 0.0
        if s_prev is not None:
            v = G.stroke_velocity_mps(v, s, s_prev, alpha, T)
        e2 = G.stroke_mean_square_m2(e2, s, par, T)
        f1 = G.stiffened_force_n(cmd, stiff, e2, par, v)
        f2 = G.faded_force_n(f1, af, par)
        guarded = G.guarded_force_n(f2, s, v, par, af)
        out_n, c = G.engaged_force_n(f2, guarded, c, s, v, par, T)
        s_prev = s
        x = ctrl.a @ x + ctrl.b @ y[k] + ctrl.antiwindup * (out_n - u)
        sv, passive = np.sign(v), par[G._KS] * s + par[G._CS] * v
        d_stop = G.stop_distance_m(s, v, par)
        for key, val in zip(keys, (u, f1, f2, passive, v * v / (2 * d_stop),
                                   max(-sv * (f2 - passive) / par[G._MASS], 0.0),
                                   par[G._FLOOR] * max(sv * af, 0.0), guarded, out_n)):
            rows[key][k] = val
    t = d["time_s"].to_numpy(float)
    fs = 1.0 / (t[1] - t[0])
    weighting, _ = setup.weighting()
    aw = apply_weighting(d["seat_acc_mps2"].to_numpy(float), fs, weighting, method="iir")
    return {"time_s": t, "floor_acc_mps2": d["floor_acc_mps2"].to_numpy(float),
            "recorded_n": d["force_cmd_n"].to_numpy(float), "vdv4": np.cumsum(aw ** 4) / fs, **rows}


def main(argv=None) -> int:
    return exit_status(_main, argv)


def _main(argv) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", help="the study file the output was run from")
    ap.add_argument("out", type=Path, help="its 'workbench study run --out' folder")
    ap.add_argument("--input", required=True)
    ap.add_argument("--truth", required=True)
    ap.add_argument("--controller", required=True)
    ap.add_argument("--from", dest="t0", type=float, default=0.0, help="first time printed, s")
    ap.add_argument("--to", dest="t1", type=float, default=float("inf"), help="last time printed, s")
    args = ap.parse_args(argv)
    from workbench.study import load_study

    r = replay(load_study(args.study), args.out, args.input, args.truth, args.controller)
    print(f"largest |output - recorded force_cmd_n| {np.max(np.abs(r['out_n'] - r['recorded_n'])):.3g} N; "
          f"VDV^4 over the record {r['vdv4'][-1]:.4g}")
    print("   t s  a_floor    law N  +stiff N  faded N  passive  a_req  a_law  credit  guarded N    out N    VDV^4")
    for k in np.flatnonzero((r["time_s"] >= args.t0 - 1e-9) & (r["time_s"] <= args.t1 + 1e-9)):
        print(f"{r['time_s'][k]:6.3f} {r['floor_acc_mps2'][k]:8.2f} {r['law_n'][k]:8.1f} {r['stiffened_n'][k]:9.1f} "
              f"{r['faded_n'][k]:8.1f} {r['passive_n'][k]:8.1f} {r['a_req_mps2'][k]:6.2f} {r['a_law_mps2'][k]:6.2f} "
              f"{r['credit_mps2'][k]:7.2f} {r['guarded_n'][k]:10.1f} {r['out_n'][k]:8.1f} {r['vdv4'][k]:8.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
