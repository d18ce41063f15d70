"""Acceptance figures of the controllers (issue 9, "Numbers it must reach"), with pass/fail.

Usage::

    python3 benchmarks/controller_acceptance.py [--json PATH] [--quick]

Defaults: the fitted occupant, ``VerticalSeatParameters()`` (20 kg, 1.5 Hz,
zeta 0.3, +-50 mm), +-1000 N, 100 Hz, the controllers' default options.
How each figure is measured:

* front vs an independent covariance: the front (scaled sections, balanced,
  SciPy CARE/Lyapunov) against a model assembled independently with
  python-control (transfer functions of the Butterworth class and of the
  weighting sections, ``interconnect``, ``control.lqr`` with the cross term),
  whose closed loop is integrated in frequency against the exact PSD and
  ``weighting_response``; head aw compared at equal stroke.
* SEAT, stroke and VDV: simulations (the workbench simulator, 100 Hz) of a
  seeded EM record with a 5 s raised-cosine fade-in, the first 10 s dropped;
  weighted after a 4x band-limited resampling to 400 Hz (the ISO weightings
  need fs >= 200 Hz; the 100 Hz record holds everything below 50 Hz).
* transmissibilities: the sampled closed loop's frequency response
  (``closed_loop_frequency_response``; MPCs through ``SmallSignal`` with their
  unconstrained law).
* hard case: EM1 at twice its level plus a 50 mm bump at 5 m/s through the
  quarter car, with end-stops (2e5 N/m, 2000 N s/m) at the stroke limit.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import scipy.signal as sg
from scipy.integrate import trapezoid


CHECKS: list[dict] = []


def check(name: str, value, target: str, passed: bool, **extra) -> bool:
    """Record and print one figure with its verdict."""
    CHECKS.append({"name": name, "value": value, "target": target, "pass": bool(passed), **extra})
    v = f"{value:.4g}" if isinstance(value, float) else str(value)
    print(f"[{'PASS' if passed else 'FAIL'}] {name}: {v}   (target {target})", flush=True)
    return passed


def info(name: str, value) -> None:
    """Record and print a figure without a target."""
    CHECKS.append({"name": name, "value": value, "target": None, "pass": None})
    v = f"{value:.4g}" if isinstance(value, float) else str(value)
    print(f"[info] {name}: {v}", flush=True)


# --------------------------------------------------------------------------- helpers

F = np.geomspace(0.05, 49.9, 6000)


def freq_rms(ctx, ctl, settings, psd_ctx=None):
    """r.m.s. of head aw, seat aw (SEAT), stroke, force of a linear loop, by frequency integral."""
    from workbench.iso.weighting import weighting_response
    from workbench.simulation.frequency import closed_loop_frequency_response
    pc = psd_ctx or ctx
    g = pc.input_psd(F)
    wname = "Wk" if ctx.axis == "vertical" else "Wd"
    w = weighting_response(wname, F)
    r = closed_loop_frequency_response(ctx.plant(), ctl, F, settings)
    fl = math.sqrt(trapezoid(np.abs(w) ** 2 * g, F))
    out = {"head_aw": math.sqrt(trapezoid(np.abs(w * r["head_acc"]) ** 2 * g, F)),
           "seat": math.sqrt(trapezoid(np.abs(w * r["seat_acc"]) ** 2 * g, F)) / fl,
           "stroke": math.sqrt(trapezoid(np.abs(r["stroke"]) ** 2 * g, F)),
           "force": math.sqrt(trapezoid(np.abs(r["force"]) ** 2 * g, F))}
    return out


def faded(ex_acc, fs, fade_s=5.0):
    """Raised-cosine fade-in, so a periodic record does not start with a step."""
    n = int(fade_s * fs)
    ramp = np.ones(ex_acc.size)
    ramp[:n] = 0.5 - 0.5 * np.cos(np.pi * np.arange(n) / n)
    return ex_acc * ramp


def weighted(x, fs, name="Wk", up=4):
    """Band-limited resampling to ``up * fs`` and ISO weighting."""
    from workbench.iso.weighting import apply_weighting
    return apply_weighting(sg.resample_poly(x, up, 1), fs * up, name), fs * up


def sim_metrics(ctx, ctl, t, w, settings, elements=(), drop_s=10.0):
    """Simulate; SEAT (rms), seat VDV, stroke rms and max |stroke| after ``drop_s``."""
    from workbench.iso.evaluation import rms, vibration_dose_value
    from workbench.simulation import simulate
    res = simulate(ctx.plant(), ctl, t, w, settings, elements=elements)
    fs = 1.0 / (t[1] - t[0])
    k = int(drop_s * fs)
    seat, fs_w = weighted(res.channel("seat_acc"), fs)
    floor, _ = weighted(w, fs)
    kw = k * 4
    s = res.channel("stroke")[k:]
    return {"seat": float(rms(seat[kw:]) / rms(floor[kw:])),
            "vdv": float(vibration_dose_value(seat[kw:], fs_w)),
            "stroke_rms": float(np.sqrt(np.mean(s ** 2))),
            "stroke_max": float(np.abs(res.channel("stroke")).max()),
            "force_max": float(np.abs(res.channel("force")).max()),
            "fallbacks": int(getattr(ctl, "fallback_count", 0))}


class SaturatedLaw:
    """A linear law whose force is clipped to +-limit (the state update sees the clipped force)."""

    def __init__(self, ctl, limit_n):
        self._c = ctl
        self.limit = limit_n
        self.measurement_names = ctl.measurement_names
        self.sample_time_s = ctl.sample_time_s
        self.name = "lqg-saturated"

    def reset(self):
        self._c.reset()

    def step(self, m):
        # The compensator's state carries u[k-1] last when a sensor has force
        # feedthrough: overwrite it with the force actually applied.
        u = self._c.step(m)
        uc = min(max(u, -self.limit), self.limit)
        if self._c.n_states and uc != u:
            self._c._x[-1] = uc
            law = self._c.design
            # the predicted state used the unclipped command: correct its force term
            self._c._x[:-1] += law.sampled.bd[:, 0] * (uc - u)
        return uc


def independent_front(ctx, stroke_weights, force_weight=0.01):
    """Front points from an independently assembled python-control model (see the module docstring)."""
    import control
    from workbench.iso.excitation import ISO7096_CLASSES
    from workbench.iso.weighting import weighting_response, weighting_sections
    c = ISO7096_CLASSES[ctx.input_name]
    bh, ah = sg.butter(c.highpass_order, 2 * np.pi * c.highpass_hz, "high", analog=True)
    bl, al = sg.butter(c.lowpass_order, 2 * np.pi * c.lowpass_hz, "low", analog=True)
    shaping = control.ss(control.tf(np.polymul(bh, bl) * math.sqrt(c.c_m2ps4_per_hz) * ctx.input_level,
                                    np.polymul(ah, al)))
    shaping.update_names(inputs=["xi"], outputs=["floor_acc"], name="shaping")
    wname = "Wk" if ctx.axis == "vertical" else "Wd"

    def wfilter(inp, out, name):
        sys = None
        for _, b, a in weighting_sections(wname):
            part = control.tf(b, a)
            sys = part if sys is None else sys * part
        s = control.ss(sys)
        s.update_names(inputs=[inp], outputs=[out], name=name)
        return s

    plant = ctx.plant()
    sys = control.interconnect([shaping, plant, wfilter("head_acc", "head_aw", "wh")],
                               inputs=["xi", "force"], outputs=["head_aw", "stroke", "head_acc", "seat_acc"])
    a, b, cc, d = (np.asarray(getattr(sys, k)) for k in "ABCD")
    bxi, bu = b[:, :1], b[:, 1:]
    s_ref, f_ref = ctx.stroke_limit_m / 3, ctx.force_limit_n / 3
    g = ctx.input_psd(F)
    ww = weighting_response(wname, F)
    pts = []
    for sw in stroke_weights:
        cz = np.vstack([cc[0], cc[1] * math.sqrt(sw) / s_ref, np.zeros(a.shape[0])])
        dz = np.array([[d[0, 1]], [d[1, 1] * math.sqrt(sw) / s_ref], [math.sqrt(force_weight) / f_ref]])
        k, _, _ = control.lqr(a, bu, cz.T @ cz, dz.T @ dz, cz.T @ dz)
        acl = a - bu @ k
        ccl = cc - d[:, 1:] @ k
        # floor acceleration -> outputs: xi -> floor is the shaping filter, divide it out exactly
        sj = 2j * np.pi * F
        x = np.linalg.solve(sj[:, None, None] * np.eye(a.shape[0]) - acl[None], np.broadcast_to(bxi, (F.size,) + bxi.shape))[..., 0]
        y = x @ ccl.T
        hs = shaping(sj)  # shaping response, to turn xi-responses into floor-responses
        hs = np.asarray(hs).reshape(-1)
        head = y[:, 2] / hs
        stroke = y[:, 1] / hs
        pts.append({"stroke": math.sqrt(trapezoid(np.abs(stroke) ** 2 * g, F)),
                    "head_aw": math.sqrt(trapezoid(np.abs(ww * head) ** 2 * g, F))})
    return pts


def load_bench():
    path = Path(__file__).with_name("bench_mpc.py")
    spec = importlib.util.spec_from_file_location("bench_mpc", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# --------------------------------------------------------------------------- main

def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", metavar="PATH", help="write every figure as JSON")
    parser.add_argument("--quick", action="store_true", help="shorter records (60 s instead of 130 s)")
    parser.add_argument("--with-nlp", action="store_true", help="also run the IPOPT MPC on the hard case (slow)")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")

    from controllers.front import front, head_aw_at_stroke
    from controllers.lqg import design_lqg
    from controllers.lqr import design_lqr
    from controllers.mpc_casadi import design_mpc_casadi, design_mpc_casadi_nlp
    from controllers.mpc_osqp import design_mpc_osqp
    from controllers.passive import design_passive
    from workbench.iso.excitation import bump_excitation, iso7096_excitation
    from workbench.provenance import provenance
    from workbench.seat.design_context import DesignContext
    from workbench.simulation import SimulationSettings, Simulator
    from workbench.simulation.elements import EndStop
    from workbench.simulation.frequency import SmallSignal, closed_loop_frequency_response

    t_start = time.time()
    rate = 100.0
    settings = SimulationSettings(controller_rate_hz=rate)
    duration = 60.0 if args.quick else 130.0
    PURE = dict(emphasis_weight=0.0, broadband_psd_m2ps4_per_hz=0.0)

    # ---------------------------------------------------------------- references
    ctx1 = DesignContext()
    pas1 = freq_rms(ctx1, design_passive(ctx1), settings)
    info("passive EM1 SEAT (reference 0.965)", pas1["seat"])
    info("passive EM1 stroke rms m (reference 0.0186)", pas1["stroke"])
    info("passive EM1 head aw m/s2 (reference 1.07)", pas1["head_aw"])
    pts1 = front(ctx1, n_points=41)
    info("front EM1 head aw at 9.9 mm (reference 0.17)", head_aw_at_stroke(pts1, 0.0099))
    info("front EM1 head aw at 4.5 mm (reference 0.55)", head_aw_at_stroke(pts1, 0.0045))

    # ---------------------------------------------------------------- front vs independent
    for em in ("EM1", "EM3"):
        ctx = DesignContext(input_name=em)
        pts = front(ctx, n_points=41)
        ind = independent_front(ctx, [10.0, 3.0, 1.0, 0.3, 0.1])
        errs = [abs(head_aw_at_stroke(pts, p["stroke"]) / p["head_aw"] - 1) for p in ind]
        check(f"front vs independent covariance, {em}: max head aw difference at equal stroke", max(errs),
              "<= 0.03", max(errs) <= 0.03)

    # ---------------------------------------------------------------- active vs passive
    factories = {"lqg": design_lqg, "mpc-casadi": design_mpc_casadi, "mpc-osqp": design_mpc_osqp}
    f_tr = np.linspace(0.5, 20.0, 800)
    band = (f_tr >= 4.0) & (f_tr <= 6.0)
    for em, seed in (("EM1", 11), ("EM3", 12)):
        ctx = DesignContext(input_name=em)
        ex = iso7096_excitation(em, duration_s=duration, fs_hz=rate, seed=seed)
        w = faded(ex.acc_mps2, rate)
        pas = sim_metrics(ctx, design_passive(ctx), ex.time_s, w, settings)
        info(f"{em} passive (simulated) SEAT", pas["seat"])
        info(f"{em} passive (simulated) stroke rms m", pas["stroke_rms"])
        h_pas = closed_loop_frequency_response(ctx.plant(), design_passive(ctx), f_tr, settings)
        for name, factory in factories.items():
            ctl = factory(ctx)
            m = sim_metrics(ctx, ctl, ex.time_s, w, settings)
            check(f"{em} {name}: SEAT", m["seat"], "<= 0.25", m["seat"] <= 0.25)
            check(f"{em} {name}: stroke rms vs passive", m["stroke_rms"] / pas["stroke_rms"], "<= 1",
                  m["stroke_rms"] <= pas["stroke_rms"])
            if m["fallbacks"]:
                info(f"{em} {name}: solver fallbacks", m["fallbacks"])
            lin = ctl if name == "lqg" else SmallSignal(ctl, ctl.small_signal_law())
            h = closed_loop_frequency_response(ctx.plant(), lin, f_tr, settings)
            for ch in ("head_acc", "seat_acc"):
                db = 20 * np.log10(np.abs(h[ch]) / np.abs(h_pas[ch]))
                if ch == "head_acc":
                    check(f"{em} {name}: floor->head 4-6 Hz, worst dB vs passive", float(db[band].max()), "<= -20",
                          db[band].max() <= -20.0)
                    check(f"{em} {name}: floor->head 0.5-20 Hz, max dB above passive", float(db.max()), "<= 3",
                          db.max() <= 3.0, at_hz=float(f_tr[db.argmax()]))
                else:
                    info(f"{em} {name}: floor->seat frame 0.5-20 Hz, max dB above passive (at "
                         f"{f_tr[db.argmax()]:.1f} Hz)", float(db.max()))
            if name != "lqg":
                continue
            # ---------------------------------------------------------- close to the limit
            half = 0.5 * pas1["stroke"] if em == "EM1" else 0.5 * freq_rms(ctx, design_passive(ctx), settings)["stroke"]
            near = design_lqg(ctx, stroke_rms_target_m=half, **PURE)
            r = freq_rms(ctx, near, settings)
            bound = head_aw_at_stroke(front(ctx, n_points=41), r["stroke"])
            check(f"{em} LQG (front's cost) at half the passive stroke ({1e3 * r['stroke']:.2f} mm): head aw / front",
                  r["head_aw"] / bound, "<= 1.25", r["head_aw"] <= 1.25 * bound)

    # ---------------------------------------------------------------- operating points vs the front
    from controllers.skyhook import design_skyhook
    for name, ctl in (("skyhook", design_skyhook(ctx1)), ("lqr", design_lqr(ctx1)), ("lqg", design_lqg(ctx1)),
                      ("lqr (front's cost)", design_lqr(ctx1, **PURE)), ("lqg (front's cost)", design_lqg(ctx1, **PURE))):
        r = freq_rms(ctx1, ctl, settings)
        s_ = min(max(r["stroke"], pts1[0]["stroke_rms_m"]), pts1[-1]["stroke_rms_m"])
        info(f"EM1 operating point {name}: stroke {1e3 * r['stroke']:.2f} mm, SEAT {r['seat']:.3f}, force rms "
             f"{r['force']:.0f} N, head aw (front at that stroke {head_aw_at_stroke(pts1, s_):.3f})", r["head_aw"])

    # ---------------------------------------------------------------- hard case
    ctx = DesignContext()
    hdur = 40.0 if args.quick else 60.0
    ex = iso7096_excitation("EM1", duration_s=hdur, fs_hz=rate, seed=21)
    bump = bump_excitation(duration_s=hdur, fs_hz=rate, start_s=25.0)
    w = faded(2.0 * ex.acc_mps2, rate) + bump.acc_mps2[: ex.acc_mps2.size]
    stops = (EndStop(stroke_limit_m=ctx.stroke_limit_m, stiffness_n_per_m=2e5, damping_n_s_per_m=2000.0),)
    lim = ctx.stroke_limit_m
    hard = {}
    lqg = design_lqg(ctx)
    hard["lqg-saturated"] = sim_metrics(ctx, SaturatedLaw(lqg, ctx.force_limit_n), ex.time_s, w, settings, stops, 5.0)
    mpcs = {"mpc-casadi": design_mpc_casadi(ctx), "mpc-osqp": design_mpc_osqp(ctx)}
    if args.with_nlp:
        mpcs["mpc-casadi-nlp"] = design_mpc_casadi_nlp(ctx)
    seen = []
    solve = mpcs["mpc-casadi"]._solve

    def recording(x0, up):
        seen.append((x0.copy(), up))
        return solve(x0, up)

    mpcs["mpc-casadi"]._solve = recording
    for name, ctl in mpcs.items():
        hard[name] = sim_metrics(ctx, ctl, ex.time_s, w, settings, stops, 5.0)
    info("hard case: passive max |stroke| m (no stops in the linear model would be)",
         sim_metrics(ctx, design_passive(ctx), ex.time_s, w, settings, stops, 5.0)["stroke_max"])
    s_lqg = hard["lqg-saturated"]
    check("hard case: saturated LQG exceeds the stroke limit", s_lqg["stroke_max"] / lim, "> 1",
          s_lqg["stroke_max"] > lim)
    for name in mpcs:
        m = hard[name]
        check(f"hard case: {name} max |stroke| / limit", m["stroke_max"] / lim, "<= 1", m["stroke_max"] <= lim)
        check(f"hard case: {name} seat VDV / saturated LQG's", m["vdv"] / s_lqg["vdv"], "<= 0.8",
              m["vdv"] <= 0.8 * s_lqg["vdv"])
        info(f"hard case: {name} solver fallbacks", m["fallbacks"])

    # ---------------------------------------------------------------- agreement
    a, b = mpcs["mpc-casadi"], mpcs["mpc-osqp"]
    a._solve = solve
    k = a.design.gain[0]
    unc = [x0 for x0, up in seen[:600] if 1.0 < abs(k @ x0) < 300.0]
    rel = max(abs(a.first_move(x0) / float(-(k @ x0)) - 1) for x0 in unc[:50])
    rel_o = max(abs(b.first_move(x0) / float(-(k @ x0)) - 1) for x0 in unc[:50])
    check("unconstrained: casadi-qp first force vs LQR, max relative difference", rel, "<= 1e-6", rel <= 1e-6)
    check("unconstrained: osqp first force vs LQR, max relative difference", rel_o, "<= 1e-6", rel_o <= 1e-6)
    dev = []
    n_act = 0
    for x0, up in seen:
        ua, ub = a.first_move(x0, 1000 * up), b.first_move(x0, 1000 * up)
        dev.append(abs(ua - ub))
    dev = np.array(dev)
    check("hard-case states: casadi-qp vs osqp first force, max |difference| N", float(dev.max()),
          "<= 1 N (OSQP polished + KKT-checked, else continued to 1e-5)", dev.max() <= 1.0,
          p99_n=float(np.percentile(dev, 99)))

    # ---------------------------------------------------------------- occupant mass
    lqg = design_lqg(ctx1)
    nominal = freq_rms(ctx1, lqg, settings)
    gain_nom = pas1["seat"] - nominal["seat"]
    rel_nom = 1.0 - nominal["seat"] / pas1["seat"]
    worst = (None, np.inf)
    worst_abs = (None, np.inf)
    for mass in (50.0, 60.0, 70.0, 80.0, 90.0, 100.0):
        hum = ctx1.human
        s = mass / hum.total_mass_kg
        scaled = hum.replace(**{k_: getattr(hum, k_) * s for k_ in hum.as_dict()})
        c2 = replace(ctx1, human=scaled)
        sim = Simulator(c2.plant(), lqg, settings)
        rho = float(np.max(np.abs(np.linalg.eigvals(sim.closed_loop()[0]))))
        pm = freq_rms(c2, design_passive(c2), settings)
        am = freq_rms(c2, lqg, settings) if rho < 1 else {"seat": np.inf}
        # improvement = relative SEAT reduction against the passive seat with the same occupant
        keep = (1.0 - am["seat"] / pm["seat"]) / rel_nom
        keep_abs = (pm["seat"] - am["seat"]) / gain_nom
        if keep < worst[1]:
            worst = (mass, keep)
        if keep_abs < worst_abs[1]:
            worst_abs = (mass, keep_abs)
        info(f"occupant {mass:.0f} kg: closed-loop spectral radius {rho:.5f}; SEAT passive {pm['seat']:.3f} "
             f"LQG {am['seat']:.3f}; relative SEAT reduction kept (absolute SEAT difference kept "
             f"{keep_abs:.3f})", float(keep))
        if rho >= 1:
            check(f"occupant {mass:.0f} kg: nominal LQG stable", rho, "< 1", False)
    check(f"occupant 50-100 kg: worst kept relative SEAT reduction ({worst[0]:.0f} kg)", float(worst[1]),
          ">= 0.7", worst[1] >= 0.7)
    info(f"occupant 50-100 kg: worst kept absolute SEAT difference ({worst_abs[0]:.0f} kg; the passive seat "
         f"itself improves with mass, the LQG's SEAT stays put)", float(worst_abs[1]))

    # ------------------------------------------- occupant population at the study's rate
    # studies/occupant_variation.toml: 200 occupants, 50-100 kg, log-normal scatter 0.15 on every
    # stiffness and damping, 250 Hz.  Stability of all; kept SEAT improvement of the 10 heaviest.
    from workbench.study.occupants import Occupant, draw_population
    from workbench.study.schema import MonteCarloSpec
    ctx250 = DesignContext(controller_rate_hz=250.0)
    set250 = SimulationSettings(controller_rate_hz=250.0)
    base = Occupant("fitted", "gan", ctx250.human, "fitted", "", "")
    pop = draw_population(base, MonteCarloSpec("fitted", 200, (50.0, 100.0), 0.15, 11))
    masses = np.array([sum(getattr(o.parameters, k_) for k_ in ("m1", "m2", "m3", "m4", "m5")) for o in pop])
    lqg250 = design_lqg(ctx250)
    rel250 = 1.0 - freq_rms(ctx250, lqg250, set250)["seat"] / freq_rms(ctx250, design_passive(ctx250), set250)["seat"]
    rhos = []
    for o in pop:
        c2 = replace(ctx250, human=o.parameters)
        rhos.append(float(np.max(np.abs(np.linalg.eigvals(Simulator(c2.plant(pade=False), lqg250,
                                                                     set250).closed_loop()[0])))))
    rhos = np.array(rhos)
    check("occupant population (study, 250 Hz): nominal LQG stable on all 200", float(np.sum(rhos < 1)),
          "== 200", bool(np.all(rhos < 1)), max_spectral_radius=float(rhos.max()))
    keeps = []
    for i in np.argsort(masses)[-10:]:
        c2 = replace(ctx250, human=pop[i].parameters)
        keeps.append(((1.0 - freq_rms(c2, lqg250, set250)["seat"] / freq_rms(c2, design_passive(c2), set250)["seat"])
                      / rel250, masses[i]))
    wk = min(keeps)
    check(f"occupant population (study, 250 Hz): worst kept relative SEAT reduction of the 10 heaviest "
          f"({wk[1]:.1f} kg)", float(wk[0]), ">= 0.7", wk[0] >= 0.7)

    # ---------------------------------------------------------------- fore-and-aft
    cfa = DesignContext(axis="fore-aft")
    pfa = freq_rms(cfa, design_passive(cfa), settings)
    for label, opts in (("front's cost", PURE), ("default options", {})):
        for name, fac in (("lqr", design_lqr), ("lqg", design_lqg)):
            r = freq_rms(cfa, fac(cfa, **opts), settings)
            info(f"fore-aft {name} ({label}): Wd head aw / passive (stroke {1e3 * r['stroke']:.1f} mm vs passive "
                 f"{1e3 * pfa['stroke']:.1f} mm; passive aw {pfa['head_aw']:.3f} m/s2)", r["head_aw"] / pfa["head_aw"])

    # ---------------------------------------------------------------- real time
    bench = load_bench()
    from workbench.simulation import simulate
    ex = iso7096_excitation("EM1", duration_s=10.0, fs_hz=rate, seed=7)
    times = {}
    for name, fac in (("casadi-qp", design_mpc_casadi), ("osqp", design_mpc_osqp)):
        ctl = fac(ctx1)
        if name == "casadi-qp":
            seen_rt = bench._record_states(ctl)
            ref = ctl
        simulate(ctx1.plant(), ctl, ex.time_s, 2.0 * ex.acc_mps2, settings)
        times[name] = bench._percentiles(ctl.solve_times_s) + (bench._percentiles(ctl.solve_cpu_times_s)[1],)
    prob = bench._peer_problem(ref.design, ref.qp, ref.options.stroke_margin)
    dm_times, _ = bench.bench_do_mpc(prob, seen_rt[::50][:10], ref.horizon, ref.options.stroke_penalty)
    dm = bench._percentiles(dm_times)
    for name, (med, p99, cp99) in times.items():
        check(f"real time {name}: median ms per step", med, "<= 0.2", med <= 0.2)
        check(f"real time {name}: p99 ms per step", p99, "<= 1", p99 <= 1.0)
        info(f"real time {name}: p99 thread CPU ms per step", cp99)
        check(f"real time {name}: do-mpc median / median", dm[0] / med, ">= 50", dm[0] / med >= 50)
    info("load average during the run", list(os.getloadavg()))

    n_pass = sum(1 for c in CHECKS if c["pass"] is True)
    n_fail = sum(1 for c in CHECKS if c["pass"] is False)
    print(f"{n_pass} passed, {n_fail} failed ({time.time() - t_start:.0f} s)")
    if args.json:
        from workbench.fileio import OutputSet
        with OutputSet() as out:
            out.write_text(args.json, json.dumps({"checks": CHECKS, "provenance": provenance()}, indent=2,
                                                 default=float) + "\n")
    return 0 if n_fail == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
