"""Close the sim-to-real loop: design, meet the rig, diagnose, redesign, see how much comes back.

    python studies/sim_to_real_loop.py [--bandwidth-hz 4] [--delay-s 0.015] [--json PATH]

1. Design a controller on the nominal model (ideal actuator).  ``--family lqg``
   designs the registered ``lqg`` through ``controller_factory("lqg")`` at
   100 Hz (the rig holds its command over 10 samples), picking stroke and force
   weights by simulation like the skyhook gain, with a margin check on the
   actuator (+-1.5 ms delay, bandwidth x/ 1.2).  By default (``--family
   skyhook``) the script designs a skyhook-like law built from :class:`controllers.LinearController`
   (``u = -c (v_seat + lead a_seat)``, the seat's absolute velocity from a leaky
   integral of its acceleration, with a phase lead) whose gain and lead
   minimise the model's SEAT under stroke and force budgets (grid search).
2. Run it on the virtual rig whose actuator lags (``actuator-lag``): promised
   versus achieved SEAT and head transmissibility.
3. Record a case (three passive runs, two with the controller), diagnose it
   from the logs alone.
4. Put the identified actuator (``DelayedActuator`` with the fitted bandwidth
   and delay) into the design model, redesign, run on the rig again.
5. Report the share of the SEAT degradation that came back.

The default scenario: an actuator 8 Hz lag and 8 ms delay the design model
does not know; skyhook gains up to 3000 N s/m (the gain the feedback may use
before sensor noise and actuator rating forbid more); stroke within 1.1 x the
passive seat's.  How much comes back depends on what limits the design: with
a force budget instead (``--force-rms-n 40 --max-gain inf``) both designs sit
on that budget and the redesign gains nothing (see the report of the
branch).

Why skyhook stays the default: measured (``--family lqg``), the LQG promises
SEAT 0.024, achieves 0.189 with the lag, and its redesign achieves 0.020
(102 % back), but the redesign uses 55 mm r.m.s. of stroke on the 20 s run
(budget 12.3 mm, limit 50 mm): the LQG isolates the seat from the floor's
slow motion, so its stroke grows with the record's lowest frequencies, and
10 s design runs do not see it; designed on 20 s runs no weight meets the
budget.  The script prints a warning when a design exceeds the budget.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace

import numpy as np

from controllers import LinearController
from workbench.errors import InputError
from workbench.fileio import atomic_write_text
from workbench.iso.evaluation import seat_effective_amplitude_transmissibility
from workbench.provenance import provenance
from workbench.rig.description import build_rig
from workbench.rig.diagnosis import diagnose
from workbench.rig.effects import Effect
from workbench.rig.virtual import Noise, RunSpec, VirtualRigConfig, as_run_logs, simulate_case, simulate_run
from workbench.seat.actuator import DelayedActuator

FS = 1000.0
GAINS = np.geomspace(100.0, 20000.0, 22)
DESIGN_S = 10.0  # length of the design runs, s (the grid search simulates 132 of them)


def nominal_rig():
    return build_rig(name="loop", axis="vertical", human="default", human_source="default",
                     seat_values={"ms": 20.0, "ks": 6662.0, "cs": 424.1, "stroke_limit_m": 0.05},
                     cushion_values=None, actuator_model="ideal", actuator_values={}, controller_rate_hz=FS,
                     source="<study>", where="<study>")


LEADS_S = (0.0, 0.005, 0.01, 0.015, 0.02, 0.03)


def skyhook(c_sky: float, lead_s: float = 0.0) -> LinearController:
    """``u = -c (v + lead a)``: skyhook on the seat's velocity (leaky integral of its acceleration) with a phase lead."""
    T = 1.0 / FS
    return LinearController([[math.exp(-2 * math.pi * 0.2 * T)]], [[T]], [[-c_sky]], [[-c_sky * lead_s]],
                            ("seat_acc",), T, name=f"skyhook-like c={c_sky:.0f} lead={lead_s:g}")


def performance(rig, effects, controller, level, duration, seed=11, noise=Noise(0.0, 0.0, 0.0)):
    """SEAT (Wk, r.m.s.), stroke r.m.s. and force r.m.s. of one run, and the signals."""
    try:
        with np.errstate(all="ignore"):
            cols = simulate_run(rig, effects, RunSpec("perf", "EM1", level, controller, seed=seed), duration,
                                noise=noise)
    except InputError:  # the rig's loop stops when the command is no longer finite: unstable
        return math.inf, math.inf, math.inf, None
    if not np.all(np.isfinite(cols["seat_acc_mps2"])) or np.max(np.abs(cols["stroke_m"])) > 1.0:
        return math.inf, math.inf, math.inf, cols  # unstable on this rig
    seat = seat_effective_amplitude_transmissibility(cols["seat_acc_mps2"], cols["floor_acc_mps2"], FS).seat_rms
    return float(seat), float(np.std(cols["stroke_m"])), float(np.std(cols["force_cmd_n"])), cols


def design(design_rig, level, duration, stroke_budget_m, force_budget_n, max_gain=np.inf):
    """The skyhook gain and lead with the lowest SEAT on the design model within the stroke and force budgets.

    Returns (gain, lead, SEAT on the design model)."""
    best = None
    for lead in LEADS_S:
        for c in GAINS[GAINS <= max_gain]:
            s, st, fr, _ = performance(design_rig, (), skyhook(c, lead), level, duration)
            if st <= stroke_budget_m and fr <= force_budget_n and (best is None or s < best[2]):
                best = (c, lead, s)
    if best is None:
        raise InputError("no skyhook gain meets the stroke budget on the design model")
    return best


LQG_RATE_HZ = 100.0  # the controllers' design rate (docs/controllers.md); the rig holds its command 10 samples
STROKE_WEIGHTS = (0.1, 0.3, 1.0, 3.0)
FORCE_WEIGHTS = (0.01, 0.1, 1.0)
ROBUST_DELAY_S = 0.0015
ROBUST_BANDWIDTH = 1.2


def _actuator_variants(design_rig):
    """(rig, effects) pairs around the design rig: what the identified actuator may be off by.

    The delay ROBUST_DELAY_S longer; when the design model has a lagging actuator also the delay
    that much shorter and the bandwidth ROBUST_BANDWIDTH times higher and lower."""
    longer = Effect("actuator-lag", {"delay_s": ROBUST_DELAY_S}, "delay-only")
    act = design_rig.actuator
    if not isinstance(act, DelayedActuator):
        return [(design_rig, (longer,))]
    others = [replace(act, delay_s=max(act.delay_s - ROBUST_DELAY_S, 0.0)),
              replace(act, bandwidth_hz=act.bandwidth_hz * ROBUST_BANDWIDTH),
              replace(act, bandwidth_hz=act.bandwidth_hz / ROBUST_BANDWIDTH)]
    return [(design_rig, (longer,))] + [(replace(design_rig, actuator=a), ()) for a in others]


def _holds(perf, stroke_m) -> bool:
    """A variant's run is stable: finite, stroke within 1.5 x ``stroke_m``, not growing (second half vs first)."""
    seat, st, _, cols = perf
    if not (math.isfinite(seat) and st <= 1.5 * stroke_m):
        return False
    x = cols["stroke_m"]
    half = x.size // 2
    return float(np.std(x[half:])) <= 2.0 * float(np.std(x[:half]))


def design_lqg(design_rig, level, duration, stroke_budget_m, force_budget_n):
    """The registered ``lqg`` designed on ``design_rig``, its stroke weight picked like the skyhook's gain.

    The LQG's own stroke prediction comes from its design model's floor spectrum
    (the class's shaping filter plus a broadband component), not from the recorded
    floor, so the stroke budget is checked by simulating the design rig instead: the
    weight with the lowest SEAT within the stroke and force budgets.

    Returns ((stroke weight, force weight), controller, SEAT on the design model)."""
    from workbench.plugins import controller_factory
    from workbench.seat.design_context import DesignContext

    context = DesignContext(axis="vertical", human=design_rig.human, seat=design_rig.seat,
                            actuator=design_rig.actuator, input_name="EM1", input_level=level,
                            controller_rate_hz=LQG_RATE_HZ)
    best = None
    for w, fw in ((w, fw) for w in STROKE_WEIGHTS for fw in FORCE_WEIGHTS):
        try:
            ctrl = controller_factory("lqg")(context, stroke_weight=float(w), force_weight=float(fw))
        except InputError:  # a weight the design refuses (e.g. an unstable predicted loop)
            continue
        s, st, fr, _ = performance(design_rig, (), ctrl, level, duration)
        if not (st <= stroke_budget_m and fr <= force_budget_n and (best is None or s < best[2])):
            continue
        # A margin for what the design model gets wrong: the loop must stay stable, its stroke within
        # 1.5 x the design's own, on the actuator variants (an LQG at the lowest stroke weight has no
        # margin: an identified delay 1 ms off destabilises it).
        if all(_holds(performance(r, e, ctrl, level, duration), st) for r, e in _actuator_variants(design_rig)):
            best = ((float(w), float(fw)), ctrl, s)
    if best is None:
        raise InputError("no lqg stroke weight meets the stroke budget on the design model")
    return best


def head_transmissibility(cols, f_hz):
    import scipy.signal
    f, pxy = scipy.signal.csd(cols["floor_acc_mps2"], cols["head_acc_mps2"], FS, nperseg=4096)
    _, pxx = scipy.signal.welch(cols["floor_acc_mps2"], FS, nperseg=4096)
    h = np.abs(pxy / pxx)
    return np.interp(f_hz, f, h)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bandwidth-hz", type=float, default=8.0, help="the rig actuator's unmodelled lag, Hz")
    ap.add_argument("--delay-s", type=float, default=0.008, help="the rig actuator's unmodelled delay, s")
    ap.add_argument("--level", type=float, default=0.6, help="EM1 level of the performance runs")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--force-rms-n", type=float, default=math.inf, help="actuator force r.m.s. budget, N")
    ap.add_argument("--max-gain", type=float, default=3000.0, help="largest skyhook gain the design may pick, N s/m")
    ap.add_argument("--family", choices=("skyhook", "lqg"), default="skyhook",
                    help="controller family: the in-script skyhook-like design, or the 'lqg' entry point")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    nominal = nominal_rig()
    lag = Effect("actuator-lag", {"bandwidth_hz": args.bandwidth_hz, "delay_s": args.delay_s})
    passive_seat, passive_stroke, _, cols_p = performance(nominal, (), None, args.level, args.duration)
    budget = 1.1 * passive_stroke  # the active seat may use 10 % more stroke than the passive one
    force_budget = args.force_rms_n

    def designer(design_rig):
        """(controller, description) designed on ``design_rig``."""
        if args.family == "lqg":
            (w, fw), ctrl, _ = design_lqg(design_rig, args.level, DESIGN_S, budget, force_budget)
            return ctrl, f"lqg stroke_weight = {w:g}, force_weight = {fw:g} at {LQG_RATE_HZ:g} Hz"
        c, lead, _ = design(design_rig, args.level, DESIGN_S, budget, force_budget, args.max_gain)
        return skyhook(c, lead), f"skyhook-like c_sky = {c:.0f} N s/m, lead {lead:g} s"

    ctrl0, label0 = designer(nominal)
    promised0, _, _, promised_cols = performance(nominal, (), ctrl0, args.level, args.duration)
    achieved0, stroke0, force0, cols0 = performance(nominal, (lag,), ctrl0, args.level, args.duration)
    print(f"passive seat: SEAT {passive_seat:.3f}")
    print(f"design 1 (nominal model): {label0}, promised SEAT {promised0:.3f}, "
          f"achieved on the rig with {lag.name} {achieved0:.3f}")

    # Record a case on the rig with that controller and diagnose it from the logs.
    runs = (RunSpec("p1", "EM1", 0.3, None, seed=1), RunSpec("p2", "EM1", 0.6, None, seed=2),
            RunSpec("p3", "EM1", 0.9, None, seed=3), RunSpec("a1", "EM1", 0.4, ctrl0, label0, seed=4),
            RunSpec("a2", "EM1", 0.8, ctrl0, label0, seed=5))
    config = VirtualRigConfig(rig=nominal, effects=(lag,), runs=runs, duration_s=args.duration, seed=7)
    result = diagnose(as_run_logs(config, simulate_case(config)))
    print(f"diagnosis: {result.verdict}; " + (f"{result.effects[0].name} {result.effects[0].parameters}, "
                                             f"held-out shrink {result.effects[0].shrink:.3f}"
                                             if result.effects else ""))
    if result.verdict != "actuator-lag":
        print("the diagnosis did not name actuator-lag; no redesign")
        return
    p = result.effects[0].parameters
    identified = DelayedActuator(bandwidth_hz=p["bandwidth_hz"], delay_s=p["delay_s"])
    design_rig = replace(nominal, actuator=identified)
    ctrl1, label1 = designer(design_rig)
    promised1, _, _, _ = performance(design_rig, (), ctrl1, args.level, args.duration)
    achieved1, stroke1, force1, cols1 = performance(nominal, (lag,), ctrl1, args.level, args.duration)
    degradation = achieved0 - promised0
    recovered = (achieved0 - achieved1) / degradation if degradation > 0 else float("nan")
    print(f"design 2 (model with the identified actuator): {label1}, promised SEAT {promised1:.3f}, "
          f"achieved {achieved1:.3f}")
    print(f"budgets on the rig: stroke r.m.s. <= {1000 * budget:.2f} mm, force r.m.s. <= {force_budget:g} N; "
          f"design 1 uses {1000 * stroke0:.2f} mm, {force0:.1f} N; design 2 uses {1000 * stroke1:.2f} mm, {force1:.1f} N")
    over = [n for n, st in (("design 1", stroke0), ("design 2", stroke1)) if not st <= budget]
    if over:
        # A SEAT bought with stroke the seat does not have is no recovery: say so next to the figure.
        print(f"WARNING: {' and '.join(over)} exceed the stroke budget on the {args.duration:g} s rig run "
              f"(the design runs are {DESIGN_S:g} s); the recovered fraction below is not comparable")
    print(f"SEAT degradation {degradation:.3f}; recovered by the redesign {achieved0 - achieved1:.3f} "
          f"= {100 * recovered:.0f} % (target >= 50 %)")
    f = np.array([1.0, 2.0, 4.0, 6.0, 8.0, 12.0])
    table = {"frequency_hz": f.tolist(),
             "passive": head_transmissibility(cols_p, f).tolist(),
             "promised_design1": head_transmissibility(promised_cols, f).tolist(),
             "achieved_design1": head_transmissibility(cols0, f).tolist(),
             "achieved_design2": head_transmissibility(cols1, f).tolist()}
    print("head transmissibility |head/floor|:")
    for k in ("passive", "promised_design1", "achieved_design1", "achieved_design2"):
        print(f"  {k:18s} " + " ".join(f"{v:6.3f}" for v in table[k]) + "   at " + ", ".join(f"{x:g}" for x in f) + " Hz")
    out = {"lag": lag.parameters, "stroke_budget_m": budget, "passive_seat": passive_seat,
           "design1": {"controller": label0, "promised_seat": promised0, "achieved_seat": achieved0, "stroke_rms_m": stroke0,
                        "force_rms_n": force0},
           "diagnosis": result.to_json(),
           "design2": {"controller": label1, "promised_seat": promised1, "achieved_seat": achieved1, "stroke_rms_m": stroke1,
                        "force_rms_n": force1},
           "recovered_fraction": recovered, "over_stroke_budget": over, "head_transmissibility": table, "provenance": provenance()}
    if args.json:
        atomic_write_text(args.json, json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
