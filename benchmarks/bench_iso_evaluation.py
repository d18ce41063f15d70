"""Benchmark: ISO 2631-1 evaluation of one hour of 1 kHz data (3.6 M samples, Wk).

Prints the wall time of :func:`workbench.iso.evaluation.evaluate_acceleration`,
its real-time ratio, and ratios against two peers run in the same process:

* "plain scipy": bilinear Wk (``scipy.signal.bilinear_zpk`` + ``sosfilt``) and a
  running r.m.s. by ``scipy.ndimage.uniform_filter1d`` — what one writes without
  this module (less accurate: 34 % magnitude error at fs/5 = 200 Hz for fs = 1 kHz);
* "naive loop": the per-window Python loop for the running r.m.s. (MTVV), timed
  on the first 60 s and scaled linearly to the hour (it is O(n) windows of
  O(fs) work each, so linear scaling is fair).

Then the CSV side of ``workbench iso evaluate``: one hour of 1 kHz data with
six columns (time and five channels, written with 9 significant digits) read
by :func:`workbench.fileio.read_numeric_csv` against ``numpy.loadtxt`` on the
same file, in the same run (target: at most 1.5x loadtxt), and the whole
command, CSV to JSON, in-process.

Run: ``python3 benchmarks/bench_iso_evaluation.py`` (``--no-csv`` skips the
CSV part, which writes a ~250 MB temporary file).  No assertions; figures only.
"""

from __future__ import annotations

import contextlib
import io
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.signal as sg
from scipy.ndimage import uniform_filter1d

from workbench.cli.main import main as cli_main
from workbench.fileio import read_numeric_csv
from workbench.iso.evaluation import evaluate_acceleration
from workbench.iso.weighting import weighting_sections

FS = 1000.0
SECONDS = 3600.0


def best_of(fn, repeat=3):
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def plain_scipy(x, fs):
    num, den = np.array([1.0]), np.array([1.0])
    for _, b, a in weighting_sections("Wk"):
        num, den = np.polymul(num, b), np.polymul(den, a)
    z, p, k = sg.tf2zpk(num, den)
    sos = sg.zpk2sos(*sg.bilinear_zpk(z, p, k, fs))
    w = sg.sosfilt(sos, x)
    aw = math.sqrt(np.mean(w * w))
    vdv = (np.sum(w ** 4) / fs) ** 0.25
    m = int(fs)
    run = np.sqrt(uniform_filter1d(w * w, size=m, mode="constant")[m // 2: len(w) - m // 2])
    return aw, vdv, float(run.max()), float(np.max(np.abs(w)) / aw)


def naive_mtvv(w, fs):
    m = int(fs)
    best = 0.0
    for i in range(len(w) - m + 1):   # one window per output sample, np.dot inside
        seg = w[i:i + m]
        s = float(np.dot(seg, seg))
        if s > best:
            best = s
    return math.sqrt(best / m)


def main():
    rng = np.random.default_rng(0)
    x = rng.standard_normal(int(SECONDS * FS))
    print(f"signal: {len(x):,} samples ({SECONDS:g} s at {FS:g} Hz), weighting Wk")

    t_eval, ev = best_of(lambda: evaluate_acceleration(x, FS, "Wk"))
    print(f"workbench evaluate_acceleration: {t_eval:.3f} s  "
          f"(real-time ratio {SECONDS / t_eval:,.0f}x)  aw={ev.aw_mps2:.4f} vdv={ev.vdv_mps175:.3f} "
          f"mtvv={ev.mtvv_mps2:.4f}")

    t_scipy, res = best_of(lambda: plain_scipy(x, FS))
    print(f"plain scipy (bilinear sosfilt + uniform_filter1d): {t_scipy:.3f} s  aw={res[0]:.4f}  "
          f"-> workbench/scipy time ratio {t_eval / t_scipy:.2f}")

    sample_s = 60.0
    wseg = x[: int(sample_s * FS)]
    t0 = time.perf_counter()
    naive_mtvv(wseg, FS)
    t_naive = (time.perf_counter() - t0) * SECONDS / sample_s
    print(f"naive per-window Python loop for the running r.m.s. alone (60 s timed, scaled to 1 h): "
          f"{t_naive:.1f} s  -> naive/workbench ratio {t_naive / t_eval:,.0f}x")
    print(f"target: < 2 s for one hour at 1 kHz -> {'met' if t_eval < 2.0 else 'NOT met'}")
    if "--no-csv" not in sys.argv:
        csv_benchmark(rng)


def csv_benchmark(rng):
    n = int(SECONDS * FS)
    names = ["time_s", "acc_x", "acc_y", "acc_z", "floor_z", "force_n"]
    table = np.column_stack([np.arange(n) / FS, rng.standard_normal((n, len(names) - 1))])
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "hour.csv"
        np.savetxt(path, table, fmt="%.9g", delimiter=",", header=",".join(names), comments="")
        print(f"CSV: {n:,} rows x {len(names)} columns, {path.stat().st_size / 1e6:.0f} MB")
        t_np, ref = best_of(lambda: np.loadtxt(path, delimiter=",", skiprows=1), repeat=2)
        t_wb, got = best_of(lambda: read_numeric_csv(path, names), repeat=2)
        same = all(np.array_equal(got[c], ref[:, i]) for i, c in enumerate(names))
        print(f"numpy.loadtxt: {t_np:.2f} s   read_numeric_csv: {t_wb:.2f} s   "
              f"-> read_numeric_csv/loadtxt {t_wb / t_np:.2f}x (target <= 1.5x; same values: {same})")
        out = Path(folder) / "r.json"
        with contextlib.redirect_stdout(io.StringIO()):  # the command's table is not the benchmark's
            t_cli, _ = best_of(lambda: cli_main(["iso", "evaluate", str(path), "--column", "acc_z",
                                                 "--floor-column", "floor_z", "--json", str(out)]), repeat=1)
        print(f"workbench iso evaluate (CSV read, aw/VDV/MTVV of the seat, SEAT against the floor, JSON): "
              f"{t_cli:.2f} s for one hour")


if __name__ == "__main__":
    main()
