"""Batched biodynamic FRF throughput against two peers, in one run.

    python3 benchmarks/bench_frf.py [--sets 10000]

Counts "FRF evaluations" as (parameter set, frequency) pairs of the vertical
model's three functions.  Peers on the same model and frequencies:
- a per-frequency Python loop solving Eq. 4 with numpy.linalg.solve;
- python-control's ``frequency_response`` on the model's StateSpace.
The peers run on a subset of the sets (they are slow) and are scaled per pair.
"""

from __future__ import annotations

import argparse
import time

import control
import numpy as np

from workbench.human.vertical import vertical_matrices, vertical_response, vertical_state_space
from workbench.human.parameter_files import resolve_parameter_file
from workbench.human.parameters import VerticalParameters
from workbench.fitting.targets import paper_targets


def _best_of(fn, repeats=3):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", type=int, default=10_000)
    args = parser.parse_args()
    f = paper_targets("vertical").frequency_hz
    w = 2 * np.pi * f
    base = resolve_parameter_file("default").vertical.as_vector()
    batch = base * np.exp(np.random.default_rng(0).normal(0, 0.3, (args.sets, base.size)))

    t_batch = _best_of(lambda: vertical_response(batch, f))
    n_loop = min(200, args.sets)

    def loop():
        for p in batch[:n_loop]:
            M, C, K = vertical_matrices(p)
            for wi in w:
                rhs = np.zeros(5, complex)
                rhs[0] = p[6] + 1j * wi * p[0]  # k1 + jw c1
                np.linalg.solve(K + 1j * wi * C - wi**2 * M, rhs)

    t_loop = _best_of(loop, 1)
    n_ct = min(50, args.sets)
    systems = [vertical_state_space(VerticalParameters.from_vector(p), input_form="acceleration")
               for p in batch[:n_ct]]
    t_ct = _best_of(lambda: [control.frequency_response(s, w) for s in systems], 1)

    pairs = args.sets * f.size
    rate_batch = pairs / t_batch
    rate_loop = n_loop * f.size / t_loop
    rate_ct = n_ct * f.size / t_ct
    print(f"{args.sets} parameter sets x {f.size} frequencies ({pairs} FRF evaluations)")
    print(f"  batched closed form           {t_batch * 1e3:9.1f} ms   {rate_batch:12.3e} evaluations/s")
    print(f"  per-frequency numpy loop      {'':9s}      {rate_loop:12.3e} evaluations/s"
          f"   batched is {rate_batch / rate_loop:7.0f}x faster")
    print(f"  python-control frequency_response  {'':2s}      {rate_ct:12.3e} evaluations/s"
          f"   batched is {rate_batch / rate_ct:7.0f}x faster (StateSpace build excluded)")


if __name__ == "__main__":
    main()
