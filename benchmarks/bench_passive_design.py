"""Passive-design grid evaluation: vectorised condensed FRF vs a per-point python-control loop.

Run: ``python3 benchmarks/bench_passive_design.py``.  Both paths compute aw (Wk) and
r.m.s. stroke on the same ISO 7096 EM6 PSD and frequency grid; the script prints
the time per design point of each and their largest relative disagreement.
"""

from __future__ import annotations

import time

import control
import numpy as np
from scipy.integrate import trapezoid

from workbench.seat.coupling import coupled_vertical_plant
from workbench.iso.weighting import weighting_magnitude
from workbench.human.parameter_files import resolve_parameter_file
from workbench.seat.passive_design import DEFAULT_FREQUENCY_HZ, em_floor_psd, passive_metrics
from workbench.seat.suspension import VerticalSeatParameters


def main() -> None:
    human = resolve_parameter_file("paper").vertical
    f = DEFAULT_FREQUENCY_HZ
    psd = em_floor_psd("EM6", f)
    ks = np.geomspace(3000.0, 40000.0, 41)
    cs = np.geomspace(50.0, 4000.0, 41)
    K, Cg = np.meshgrid(ks, cs, indexing="ij")

    t0 = time.perf_counter()
    aw, st = passive_metrics(K, Cg, f, psd, human=human)
    t_vec = time.perf_counter() - t0

    # Per-point reference: build the interconnected plant and call control.frequency_response.
    rng = np.random.default_rng(0)
    picks = [tuple(rng.integers(0, 41, 2)) for _ in range(20)]
    wk2 = weighting_magnitude("Wk", f) ** 2
    t0 = time.perf_counter()
    worst = 0.0
    for i, j in picks:
        plant = coupled_vertical_plant(human, VerticalSeatParameters(ks=ks[i], cs=cs[j]))
        H = np.asarray(control.frequency_response(plant, 2 * np.pi * f, squeeze=False).complex)
        t = H[plant.output_labels.index("seat_acc"), 0]
        s = H[plant.output_labels.index("stroke"), 0]
        aw_ref = np.sqrt(trapezoid(np.abs(t) ** 2 * wk2 * psd, f))
        st_ref = np.sqrt(trapezoid(np.abs(s) ** 2 * psd, f))
        worst = max(worst, abs(aw[i, j] / aw_ref - 1), abs(st[i, j] / st_ref - 1))
    t_loop = time.perf_counter() - t0

    n = K.size
    print(f"grid {K.shape[0]}x{K.shape[1]} = {n} points, {f.size} frequencies")
    print(f"vectorised : {t_vec:.3f} s total, {1e6 * t_vec / n:.1f} us/point")
    print(f"python-control loop : {t_loop:.3f} s for {len(picks)} points, {1e3 * t_loop / len(picks):.1f} ms/point "
          f"(full grid would take ~{t_loop / len(picks) * n:.0f} s)")
    print(f"speed-up : {(t_loop / len(picks)) / (t_vec / n):.0f}x; max relative difference {worst:.2e}")


if __name__ == "__main__":
    main()
