"""A frozen copy of controllers.design_model.design_model as it was at commit 5ed17b5 (index arithmetic), kept
beside the tests so tests/test_design_model_frozen.py can check that the named interconnection builds the same
matrices.  Not imported by the package; do not edit (it is the reference)."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import scipy.linalg as sla

from controllers.filters import cascade_sections, iso7096_shaping_filter, series_rows, weighting_filter, with_broadband
from workbench.errors import InputError
from workbench.validation import positive_number

# The module constants as they were.
NOISE_INTENSITY = 0.5
EMPHASIS_CENTRE_HZ = 4.9
EMPHASIS_Q = 2.5


def legacy_design_model(context, *, shaping: control.StateSpace | None = None, human=None,
                 monitor: tuple[str, ...] = (), broadband_psd_m2ps4_per_hz: float = 0.0,
                 emphasis: bool = False, floor_drift_mps2: float = 0.0,
                 floor_drift_time_s: float = 100.0, force_disturbance_n: float = 0.0,
                 force_disturbance_time_s: float = 0.1, sensor_bias_mps2: float = 0.0,
                 sensor_bias_time_s: float = 1000.0, stroke_lowpass_hz: float = 0.0,
                 force_highpass_hz: float = 0.0) -> dict:
    """Today's design_model (commit 5ed17b5), verbatim but for its name and return value: a dict of the
    DesignModel's fields."""
    if shaping is None:
        shaping = iso7096_shaping_filter(context.input_name, context.input_level)
    if broadband_psd_m2ps4_per_hz:
        shaping = with_broadband(shaping, broadband_psd_m2ps4_per_hz)
    if human is not None:
        context = dataclasses.replace(context, human=human)
    plant = context.plant(pade=True)
    weighting = "Wk" if context.axis == "vertical" else "Wd"
    outs = list(plant.output_labels)
    ins = list(plant.input_labels)
    iw, iu = ins.index("floor_acc"), ins.index("force")
    ap, bp, cp, dp = (np.asarray(getattr(plant, k), float) for k in "ABCD")
    af, bf, cf, df = series_rows(shaping)
    n_noise = bf.shape[1]
    if np.any(df != 0):
        raise InputError("design model: the shaping filter must be strictly proper (white noise has no finite r.m.s.)")
    wf = weighting_filter(weighting)
    aw, bw, cw, dw = series_rows(wf)
    nf, npl, nw = af.shape[0], ap.shape[0], aw.shape[0]
    ih = outs.index("head_acc")
    mon = []
    for name in monitor:
        if name not in outs:
            raise InputError(f"design model: monitor output '{name}' is not a plant output")
        mon.append(outs.index(name))
    nm = nw * len(mon)
    ne = 2 if emphasis else 0
    floor_drift_mps2 = positive_number("design model", "floor_drift_mps2", floor_drift_mps2, "m/s^2",
                                       allow_zero=True)
    nb = 1 if floor_drift_mps2 > 0 else 0
    if nb:
        tau_b = positive_number("design model", "floor_drift_time_s", floor_drift_time_s)
    force_disturbance_n, sensor_bias_mps2, stroke_lowpass_hz, force_highpass_hz = (
        positive_number("design model", key, value, unit, allow_zero=True)
        for key, value, unit in (("force_disturbance_n", force_disturbance_n, "N"),
                                 ("sensor_bias_mps2", sensor_bias_mps2, "m/s^2"),
                                 ("stroke_lowpass_hz", stroke_lowpass_hz, "Hz"),
                                 ("force_highpass_hz", force_highpass_hz, "Hz")))
    nd = 1 if force_disturbance_n > 0 else 0
    nsb = 2 if sensor_bias_mps2 > 0 else 0
    nl = 1 if stroke_lowpass_hz > 0 else 0
    nh = 1 if force_highpass_hz > 0 else 0
    if nd:
        tau_d = positive_number("design model", "force_disturbance_time_s", force_disturbance_time_s, "s")
    if nsb:
        tau_s = positive_number("design model", "sensor_bias_time_s", sensor_bias_time_s, "s")
    n_base = nf + npl + nw + nm + ne + nb
    n = n_base + nd + nsb + nl + nh
    i_d, i_sb, i_l, i_h = n_base, n_base + nd, n_base + nd + nsb, n_base + nd + nsb + nl
    a = np.zeros((n, n))
    bu = np.zeros((n, 1))
    bx = np.zeros((n, n_noise + nb + nd + nsb))

    def gauss_markov(i, col, sigma, tau):
        # x' = -x / tau + g xi: with intensity NOISE_INTENSITY the stationary
        # variance is NOISE_INTENSITY g^2 tau / 2, so g = sigma sqrt(2 / (q tau)).
        a[i, i] = -1.0 / tau
        bx[i, col] = sigma * math.sqrt(2.0 / (NOISE_INTENSITY * tau))
    sf, sp, sw = slice(0, nf), slice(nf, nf + npl), slice(nf + npl, nf + npl + nw)
    a[sf, sf] = af
    bx[sf, :n_noise] = bf
    # The floor acceleration: the shaping filter's output (plus the slow drift).
    floor = np.zeros(n)
    floor[sf] = cf[0]
    if nb:
        gauss_markov(n_base - 1, n_noise, floor_drift_mps2, tau_b)
        floor[n_base - 1] = 1.0
    # What the plant's force input carries besides the command: the force disturbance.
    dist = np.zeros(n)
    if nd:
        gauss_markov(i_d, n_noise + nb, force_disturbance_n, tau_d)
        dist[i_d] = 1.0
    a[sp, sp] = ap
    a[sp] += np.outer(bp[:, iw], floor) + np.outer(bp[:, iu], dist)
    bu[sp, 0] = bp[:, iu]

    def plant_row(i):
        c = np.zeros(n)
        c[sp] = cp[i]
        c += dp[i, iw] * floor + dp[i, iu] * dist
        return c, float(dp[i, iu])

    def attach_weight(sl, i):
        c, d = plant_row(i)
        a[sl, sl] = aw
        a[sl] += np.outer(bw[:, 0], c)
        bu[sl, 0] += bw[:, 0] * d
        crow = np.zeros(n)
        crow[sl] = cw[0]
        crow += dw[0, 0] * c
        return crow, float(dw[0, 0] * d)

    rows = {}
    rows["head_aw"] = attach_weight(sw, ih)
    blocks = {"filter": sf, "plant": sp, "weight": sw}
    for j, i in enumerate(mon):
        sl = slice(nf + npl + nw * (j + 1), nf + npl + nw * (j + 2))
        rows[outs[i].replace("_acc", "") + "_aw"] = attach_weight(sl, i)
        blocks["monitor" if j == 0 else f"monitor{j}"] = sl
    if emphasis:
        w0, qf = 2.0 * math.pi * EMPHASIS_CENTRE_HZ, EMPHASIS_Q
        bp = cascade_sections([(np.array([w0 / qf, 0.0]), np.array([1.0, w0 / qf, w0 * w0]))])
        ae, be, ce, de = series_rows(bp)
        se = slice(n_base - nb - 2, n_base - nb)
        c, d = plant_row(ih)
        a[se, se] = ae
        a[se] += np.outer(be[:, 0], c)
        bu[se, 0] += be[:, 0] * d
        crow = np.zeros(n)
        crow[se] = ce[0]
        rows["head_emphasis"] = (crow + de[0, 0] * c, float(de[0, 0] * d))
        blocks["emphasis"] = se
    rows["floor_acc"] = (floor, 0.0)
    if nb:
        blocks["drift"] = slice(n_base - 1, n_base)
    for i, name in enumerate(outs):
        rows[name] = plant_row(i)
    if nd:
        blocks["force_disturbance"] = slice(i_d, i_d + 1)
        rows["force_disturbance"] = (dist, 0.0)
    if nsb:
        # Measurement-only states: added to the two accelerometer rows after
        # every filter and cost row has been built from the true signals.
        for j, name in enumerate(("floor_acc", "seat_acc")):
            gauss_markov(i_sb + j, n_noise + nb + nd + j, sensor_bias_mps2, tau_s)
            e = np.zeros(n)
            e[i_sb + j] = 1.0
            rows[name + "_bias"] = (e, 0.0)
            rows[name] = (rows[name][0] + e, rows[name][1])
        blocks["sensor_bias"] = slice(i_sb, i_sb + 2)
    if nl:
        # stroke_lf' = wl (stroke - stroke_lf); stroke has no force feedthrough.
        wl = 2.0 * math.pi * stroke_lowpass_hz
        c_s, d_s = rows["stroke"]
        a[i_l] += wl * c_s
        a[i_l, i_l] -= wl
        bu[i_l, 0] += wl * d_s
        e = np.zeros(n)
        e[i_l] = 1.0
        rows["stroke_lf"] = (e, 0.0)
        blocks["stroke_lowpass"] = slice(i_l, i_l + 1)
    if nh:
        # x_h' = wh (u - x_h) is the force low-passed; force_hf = u - x_h.
        wh = 2.0 * math.pi * force_highpass_hz
        a[i_h, i_h] = -wh
        bu[i_h, 0] = wh
        e = np.zeros(n)
        e[i_h] = -1.0
        rows["force_hf"] = (e, 1.0)
        blocks["force_lowpass"] = slice(i_h, i_h + 1)
    force = np.zeros(n)
    rows["force"] = (force, 1.0)
    psel = np.zeros((npl, n))
    psel[:, sp] = np.eye(npl)
    # Diagonal balancing (a similarity X = D Xs) so rows and columns of A have
    # comparable norms; everything is expressed on the scaled state.
    _, (scale, _) = sla.matrix_balance(a, permute=False, separate=True)
    dinv = 1.0 / scale
    a_s = (a * dinv[:, None]) * scale[None, :]
    rows = {k: (c * scale, d) for k, (c, d) in rows.items()}
    return dict(a=a_s, b_force=bu * dinv[:, None], b_noise=bx * dinv[:, None],
                rows=rows, plant_state_rows=psel * scale[None, :], blocks=blocks, weighting=weighting)
