"""The study report's parts timed, today's way against the way before it, in one process.

    python3 benchmarks/bench_report.py [--study studies/passive_vs_active.toml] [--duration-s 20] [--workers 2]

Runs the study's cases once (in this process, the record shortened to ``--duration-s``), then times:
- ``report_margins`` with the partial-fraction response (today), the dense solve in blocks of points (before)
  and a dense solve per point (the reference), and checks every margin against the reference (1e-9 relative);
- the figures: built, then drawn in this process and on ``--workers`` processes (the PNG bytes compared);
- each figure built and drawn with today's figure modules and with those of ``--before`` (a commit: its
  ``workbench/report/figures.py`` and ``shock_figures.py`` loaded from git into this process), CPU per figure,
  the fastest of ``--repeat`` builds and draws (``--before ''`` leaves it out);
- the CSVs: ``np.savetxt`` (before) against one format operation (today), the texts compared; gzip at
  level 6 (before) and :data:`~workbench.report.document.CSV_GZIP_LEVEL` (today), with the sizes;
- ``write_report`` whole, with 1 and ``--workers`` processes.
CPU seconds of this process and wall seconds are printed; on a loaded machine only the CPU column compares.
"""

from __future__ import annotations

import argparse
import dataclasses
import gzip
import io
import math
import tempfile
import time
from pathlib import Path

import numpy as np

#: The commit before fixed margins and collection minor ticks (constrained layout, one tick object a minor tick).
BEFORE_COMMIT = "2d4b9f5"


class _Clock:
    def __init__(self, rows: list, name: str):
        self.rows, self.name = rows, name

    def __enter__(self):
        self.c0, self.w0 = time.process_time(), time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.rows.append((self.name, time.process_time() - self.c0, time.perf_counter() - self.w0))


def _per_point(lg, w):
    """Reference: one dense solve per frequency point (python-control's frequency_response without slycot)."""
    a, b, c, d = (np.asarray(m, dtype=float) for m in (lg.A, lg.B, lg.C, lg.D))
    eye = np.eye(a.shape[0])
    return np.array([(c @ np.linalg.solve(z * eye - a, b))[0, 0] + d[0, 0]
                     for z in np.exp(1j * np.asarray(w) * float(lg.dt))])


def _savetxt_csv(result, digits: int) -> str:
    """The CSV text as ``SimulationResult.to_csv_text`` wrote it before: the same header, ``np.savetxt`` rows."""
    text = result.to_csv_text(digits=digits)
    header = text[:text.index(",".join(result.column_names) + "\n")] + ",".join(result.column_names) + "\n"
    buf = io.StringIO()
    buf.write(header)
    np.savetxt(buf, np.column_stack([result.time_s, *result.channels.values()]), fmt=f"%.{digits}g", delimiter=",")
    return buf.getvalue()


def _margins_equal(got: dict, want: dict) -> float:
    """Largest relative difference of two report_margins results (asserting the same None / bool pattern)."""
    worst = 0.0
    for case_id, entry in want.items():
        if entry is None or case_id == "__note__":
            assert got.get(case_id) == entry, case_id
            continue
        for key, value in entry.items():
            other = got[case_id][key]
            if value is None or isinstance(value, bool):
                assert other == value, (case_id, key)
            else:
                worst = max(worst, abs(other - value) / abs(value) if value else abs(other))
    return worst


def _modules_at(commit: str) -> dict:
    """``{"figures": module, "shock_figures": module}``: the report's figure modules as they were at ``commit``."""
    import subprocess
    import sys
    import types

    root = Path(__file__).resolve().parents[1]
    out = {}
    for name in ("figures", "shock_figures"):
        text = subprocess.run(["git", "-C", str(root), "show", f"{commit}:workbench/report/{name}.py"], check=True,
                              capture_output=True, text=True).stdout
        module = types.ModuleType(f"_before_{name}")
        module.__file__ = f"{commit}:workbench/report/{name}.py"
        sys.modules[module.__name__] = module  # dataclasses and pickling look a module up by name
        if name == "shock_figures":  # it imports style_of from figures: the old one
            text = text.replace("from workbench.report.figures import", "from _before_figures import")
        exec(compile(text, module.__file__, "exec"), module.__dict__)
        out[name] = module
    return out


def _figure_times(document, run, metrics, modules, repeat: int) -> dict:
    """``stem -> (build CPU s, draw CPU s)`` of report_figures' figures built with ``modules``' functions."""
    from workbench.report.render import png_bytes

    names = ("bode_figure", "controller_styles", "distribution_figure", "front_figure", "psd_figure",
             "robustness_figure", "style_of", "time_history_figure", "usage_figure", "waterfall_figure")
    saved = {n: getattr(document, n) for n in names + ("shock_bounds_figure", "shock_figure")}
    best: dict = {}
    try:
        if modules is not None:
            for n in names:
                setattr(document, n, getattr(modules["figures"], n))
            for n in ("shock_bounds_figure", "shock_figure"):
                setattr(document, n, getattr(modules["shock_figures"], n))
        built: dict = {}
        original = {n: getattr(document, n) for n in saved if n.endswith("_figure")}

        def timed(fn):
            def wrapper(*args, **kwargs):
                c0 = time.process_time()
                fig = fn(*args, **kwargs)
                built[id(fig)] = time.process_time() - c0
                return fig
            return wrapper

        for n, fn in original.items():
            setattr(document, n, timed(fn))
        for _ in range(repeat):
            built.clear()
            figs = document.report_figures(run, metrics)
            for stem, (fig, _) in figs.items():
                c0 = time.process_time()
                png_bytes(fig)
                draw = time.process_time() - c0
                b, d = best.get(stem, (math.inf, math.inf))
                best[stem] = (min(b, built.get(id(fig), 0.0)), min(d, draw))
    finally:
        for n, fn in saved.items():
            setattr(document, n, fn)
    return best


def main() -> None:
    import controllers.margins as margins_module
    from workbench.report import document
    from workbench.report.render import png_bytes, render_pngs
    from workbench.pool import process_pool
    from workbench.study.runner import run_study
    from workbench.study.schema import load_study
    from workbench.study.shipped import resolve_study_path

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default="studies/passive_vs_active.toml")
    parser.add_argument("--duration-s", type=float, default=20.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--before", default=BEFORE_COMMIT,
                        help="the commit whose figure modules are timed against today's ('' for none)")
    parser.add_argument("--repeat", type=int, default=2, help="builds and draws of each figure (the fastest kept)")
    args = parser.parse_args()

    spec = load_study(resolve_study_path(args.study))
    spec = dataclasses.replace(spec, duration_s=args.duration_s)
    t0 = time.perf_counter()
    run = run_study(spec, workers=1, progress=False)
    print(f"{spec.name}: {len(run.cases)} cases of {args.duration_s:g} s run in {time.perf_counter() - t0:.1f} s")
    rows: list = []

    with _Clock(rows, "report_metrics"):
        metrics = document.report_metrics(run)
    with _Clock(rows, "report_margins, partial fractions (today)"):
        new = document.report_margins(run)
    saved = margins_module.EIG_ERROR_MAX
    margins_module.EIG_ERROR_MAX = -1.0  # always the dense fallback: the blocked solve of before
    try:
        with _Clock(rows, "report_margins, dense solve in blocks (before)"):
            blocked = document.report_margins(run)
    finally:
        margins_module.EIG_ERROR_MAX = saved
    fast = margins_module._response
    margins_module._response = _per_point
    try:
        with _Clock(rows, "report_margins, dense solve per point (reference)"):
            reference = document.report_margins(run)
    finally:
        margins_module._response = fast
    worst = max(_margins_equal(new, reference), _margins_equal(blocked, reference))
    assert worst <= 1e-9, worst
    print(f"margins of {sum(v is not None for k, v in new.items() if k != '__note__')} cases: largest relative "
          f"difference to the per-point reference {worst:.1e}")

    with _Clock(rows, "report_figures (built)"):
        figs = document.report_figures(run, metrics)
    with _Clock(rows, f"{len(figs)} PNGs drawn here"):
        here = {stem: png_bytes(fig) for stem, (fig, _) in figs.items()}
    figs = document.report_figures(run, metrics)  # afresh: a drawn figure keeps its layout and ticks
    pool, close = process_pool(args.workers, "spawn")
    try:
        with _Clock(rows, f"{len(figs)} PNGs on {args.workers} processes (start included)"):
            futures = render_pngs({stem: fig for stem, (fig, _) in figs.items()}, pool)
            there = {stem: f.result() for stem, f in futures.items()}
    finally:
        close()
    print(f"PNGs identical here and on the pool: {sum(here[s] == there[s] for s in here)} of {len(here)}")

    if args.before:
        today = _figure_times(document, run, metrics, None, args.repeat)
        before = _figure_times(document, run, metrics, _modules_at(args.before), args.repeat)
        width = max(map(len, today))
        print(f"\nper figure, CPU s (fastest of {args.repeat}): built and drawn with {args.before}'s figure modules, "
              "then today's")
        print(f"{'figure':{width}}  {'build':>6} {'draw':>6}  {'build':>6} {'draw':>6}  {'total x':>7}")
        sums = np.zeros(4)
        for stem, (b_now, d_now) in today.items():
            b_old, d_old = before.get(stem, (math.nan, math.nan))
            sums += (b_old, d_old, b_now, d_now)
            print(f"{stem:{width}}  {b_old:6.3f} {d_old:6.3f}  {b_now:6.3f} {d_now:6.3f}  "
                  f"{(b_old + d_old) / (b_now + d_now):7.2f}")
        print(f"{'all ' + str(len(today)):{width}}  {sums[0]:6.2f} {sums[1]:6.2f}  {sums[2]:6.2f} {sums[3]:6.2f}  "
              f"{(sums[0] + sums[1]) / (sums[2] + sums[3]):7.2f}\n")

    results = [c.result for c in run.cases if document.timeseries_path(run.spec, c) is not None]
    with _Clock(rows, f"{len(results)} CSV texts, np.savetxt (before)"):
        before = [_savetxt_csv(r, document.CSV_DIGITS) for r in results]
    with _Clock(rows, f"{len(results)} CSV texts, one format (today)"):
        today = [r.to_csv_text(digits=document.CSV_DIGITS) for r in results]
    assert before == today
    data = [t.encode("utf-8") for t in today]
    sizes = {}
    for level in (6, document.CSV_GZIP_LEVEL):
        with _Clock(rows, f"gzip level {level}"):
            sizes[level] = sum(len(gzip.compress(d, compresslevel=level, mtime=0)) for d in data)
    print(f"CSV text {sum(map(len, data)) / 1e6:.1f} MB; gzip level 6 {sizes[6] / 1e6:.2f} MB, level "
          f"{document.CSV_GZIP_LEVEL} {sizes[document.CSV_GZIP_LEVEL] / 1e6:.2f} MB")

    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, args.workers):
            with _Clock(rows, f"write_report, workers={workers}"):
                document.write_report(run, Path(tmp) / f"w{workers}", workers=workers)
        same = all((Path(tmp) / "w1" / p.relative_to(Path(tmp) / f"w{args.workers}")).read_bytes() == p.read_bytes()
                   for p in (Path(tmp) / f"w{args.workers}").rglob("*") if p.is_file())
        print(f"write_report's files identical with 1 and {args.workers} workers: {same}")

    width = max(len(r[0]) for r in rows)
    print(f"\n{'part':{width}}  {'CPU s':>7}  {'wall s':>7}")
    for name, cpu, wall in rows:
        print(f"{name:{width}}  {cpu:7.2f}  {wall:7.2f}")
    assert math.isfinite(worst)


if __name__ == "__main__":
    main()
