"""Wall time of the full default fit of both axes, all restarts included.

    python3 benchmarks/bench_fit.py

Runs the vertical fit, then the fore-and-aft and extended fore-and-aft fits with
the fitted masses (what ``studies/fit_default_parameters.py`` does), and prints
each time against the 20 s budget of the foundation issue.  The fore-and-aft
fit is also timed with a naive peer: scipy's least_squares with its own
finite-difference Jacobian (one model call per column) instead of our batched
central differences.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import least_squares

from workbench.fitting.fit import _objective, fore_aft_problem
from workbench.fitting.identification import default_settings, identify
from workbench.human.parameters import MASS_SYMBOLS
from workbench.fitting.targets import paper_targets

BUDGET_S = 20.0


def main() -> None:
    t0 = time.perf_counter()
    vertical = identify("vertical", progress=False)
    masses = [getattr(vertical.parameters, m) for m in MASS_SYMBOLS]
    fore_aft = identify("fore-aft", masses_kg=masses, progress=False)
    extended = identify("fore-aft-extended", masses_kg=masses, progress=False)
    total = time.perf_counter() - t0
    for r in (vertical, fore_aft, extended):
        s = r.settings
        print(f"{r.axis:18s} {r.seconds:6.2f} s  ({s.n_candidates} screened, {s.n_starts} starts, "
              f"{s.n_refine} refined)  mean GOF {r.gof.mean:.4f}  worst {r.gof.worst:.4f}")
    print(f"both axes, all restarts: {total:.2f} s  (budget {BUDGET_S:.0f} s: "
          f"{'within' if total < BUDGET_S else 'OVER'})")

    # Peer: the same local fits with scipy's serial finite-difference Jacobian.
    settings = default_settings("fore-aft")
    problem = fore_aft_problem(paper_targets("fore-aft"), masses)
    obj = _objective(problem, settings)
    lo, hi = np.log(problem.lower), np.log(problem.upper)
    starts = lo + (hi - lo) * np.random.default_rng(0).random((8, lo.size))

    def run(jac):
        for x0 in starts:
            least_squares(lambda x: obj.residuals(x, 2.0), x0, jac=jac, bounds=(lo, hi), method="trf",
                          max_nfev=settings.max_nfev, xtol=1e-10, ftol=1e-10, gtol=1e-10)

    t_batched = time.perf_counter()
    run(lambda x: obj.jacobian(x, 2.0))
    t_batched = time.perf_counter() - t_batched
    t_serial = time.perf_counter()
    run("2-point")
    t_serial = time.perf_counter() - t_serial
    print(f"8 fore-and-aft local fits: batched Jacobian {t_batched:.2f} s, scipy 2-point {t_serial:.2f} s "
          f"({t_serial / t_batched:.1f}x)")


if __name__ == "__main__":
    main()
