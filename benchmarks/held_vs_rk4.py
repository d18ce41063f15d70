"""What moving simulation/nonlinear.py's Lawson-RK4 with located contacts onto the truth's held-force
scheme would move: the stroke error against solve_ivp (DOP853, rtol 1e-11) on the end-stop case of
tests/test_nonlinear_elements.py (2e5 N/m stops at 2 cm hit every half cycle, 200 Hz, 1 s).

Run: ``python benchmarks/held_vs_rk4.py`` (about 10 s of CPU).  Measured (2026-12-23): the held force is
first order, 1.3e-2 of the peak stroke at 4 sub-steps and 3.3e-3 at 16, where the located Lawson-RK4 is
1.2e-6 and 5.2e-9 (fourth order); on the tanh friction (50 N, 1 cm/s) 1.5e-4 against 1.8e-5 at 4.
"""
import sys
from pathlib import Path

import numpy as np
import scipy.linalg

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from stand_in_plant import seat_plant  # noqa: E402
from test_nonlinear_elements import FLOOR, GAIN, RATE, T_GRID, _rel_err, _sim, reference  # noqa: E402
from workbench.simulation.elements import CoulombFriction, EndStop  # noqa: E402


def held(el, M):
    """The truth's scheme: the element force at each sub-step's start held over it, the rest exact."""
    p = seat_plant()
    a, b, c = np.asarray(p.A), np.asarray(p.B), np.asarray(p.C)
    labels = list(p.output_labels)
    nx, T = a.shape[0], 1.0 / RATE
    h = T / M
    # z = [x, w, w_slope, u, g]: the floor ramps, the command and the element force are held over a sub-step.
    n = nx + 4
    A = np.zeros((n, n))
    A[:nx, :nx], A[:nx, nx], A[nx, nx + 1] = a, b[:, 0], 1.0
    A[:nx, nx + 2] = A[:nx, nx + 3] = b[:, 1]
    E = scipy.linalg.expm(A * h)
    x = np.zeros(nx)
    out = [c[labels.index("stroke")] @ x]
    for k in range(T_GRID.size - 1):
        u = -(GAIN @ x)
        z = np.concatenate([x, [FLOOR[k], (FLOOR[k + 1] - FLOOR[k]) / T, u, 0.0]])
        for j in range(M):
            y = c @ z[:nx]
            z[nx + 3] = el.force_n({name: float(y[i]) for i, name in enumerate(labels)})
            z = E @ z
        x = z[:nx]
        out.append(c[labels.index("stroke")] @ x)
    return np.array(out)


def main():
    """Print the stroke errors of both schemes at 4 to 64 sub-steps."""
    for el in (EndStop(0.02, 2e5), CoulombFriction(50.0, 1e-2)):
        ref = reference(seat_plant(), el, T_GRID, FLOOR, GAIN)
        peak = np.max(np.abs(ref))
        print(type(el).__name__, f"peak stroke {peak * 1000:.2f} mm")
        for M in (4, 8, 16, 64):
            e_h = np.max(np.abs(held(el, M) - ref)) / peak
            e_r = _rel_err(_sim(el, M), ref) if M <= 16 else float("nan")
            print(f"  substeps {M:3d}: held-force {e_h:.3e}   Lawson-RK4 located {e_r:.3e}  (of the peak stroke)")


if __name__ == "__main__":
    main()
