"""``workbench study``: run a design study into a report folder, or list the shipped studies.

``workbench study run FILE --out DIR [--workers N] [--scheduler ADDRESS] [--force] [--strict]``
(``workbench study bounds FILE --out BOUNDS.json`` computes the active bounds on its shock inputs
that ``[report] shock_bounds`` shows, :mod:`workbench.study.bounds`)
loads the study (:func:`workbench.study.schema.load_study`; its warnings, e.g.
an implausible value, on stderr, and ``--strict`` makes them an error), refuses an output
folder that holds another study's report before anything runs, runs the cases
(:func:`workbench.study.runner.run_study`, a progress bar on stderr), writes
the report (:func:`workbench.report.document.write_report`, all files or none)
and prints a summary table.  ``workbench study list`` names the shipped studies (a study with
``[tune]`` marked so).  ``workbench study tune FILE --out DIR [--workers N] [--scheduler ADDRESS]
[--no-progress]`` runs or resumes the study's ``[tune]`` (:mod:`workbench.tune`, docs/tuning.md).

Exit status: 0 when every case ran (an ``unstable`` case, or one worse than
the passive seat, is a result: the report says why); 1 when a case failed to
run (a design or simulation error), or, with ``--fail-on unstable`` or
``--fail-on worse-than-passive`` (repeatable), when a case is so, after the
report is written and with the count on stderr; 2 for bad input, or any
warning with ``--strict`` (nothing is written).
"""

from __future__ import annotations

import argparse
import os
import sys

__all__ = ["add_parser", "run_bounds_command", "run_list", "run_study_command", "run_tune_command",
           "summary_table"]


def add_parser(subparsers) -> None:
    """Register ``study run`` and ``study list``."""
    p = subparsers.add_parser("study", help="controller design studies and their reports")
    sub = p.add_subparsers(dest="study_command", required=True)
    r = sub.add_parser("run", help="run a study file into a report folder",
                       description="Run every case of a study and write index.html, metrics.json, "
                                   "figures and time series into --out.")
    r.add_argument("file", metavar="FILE", help="a study file, or a shipped study's name (see 'study list')")
    r.add_argument("--out", required=True, metavar="DIR", help="report folder")
    r.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the number of CPUs; 1 runs in this process)")
    r.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run the cases on a Dask distributed scheduler, e.g. tcp://host:8786")
    r.add_argument("--force", action="store_true", help="replace a report of another study in --out")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--strict", action="store_true",
                   help="make any warning about the study (an implausible value, ...) an error: exit 2, "
                        "nothing written")
    r.add_argument("--fail-on", action="append", default=[], metavar="KIND", type=_fail_on,
                   help="exit 1 (after the report is written) when a case is KIND: "
                        f"{' or '.join(FAIL_ON)}; repeatable")
    r.set_defaults(run=run_study_command)
    b = sub.add_parser("bounds", help="the active bounds on a study's shock inputs, for its report",
                       description="Compute, on each shock input and truth of a study, the least seat VDV a force "
                                   "within the seat's limit can reach with the stroke within its limit, (a) knowing "
                                   "the whole record and (b) acting only from the shock's onset; write them as JSON "
                                   "for the study's [report] shock_bounds.  Minutes per input and truth.")
    b.add_argument("file", metavar="FILE", help="a study file, or a shipped study's name (see 'study list')")
    b.add_argument("--out", required=True, metavar="JSON", help="the bounds file to write")
    b.add_argument("--inputs", default="", metavar="A,B", help="the inputs to bound (default: every shock input "
                   "with a still floor before its shocks: kinds shock, bump, pothole, a shocks ride without background)")
    b.add_argument("--truths", default="", metavar="A,B", help="the truths (default: all of the study's)")
    b.add_argument("--window", type=float, default=4.0, metavar="S",
                   help="optimise over the record up to the last onset + S seconds (default 4; 'inf': the whole "
                        "record); a shorter record still gives a lower bound, a looser one")
    b.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="the bound's force rate (default the study's controller rate)")
    b.add_argument("--max-iter", type=int, default=300, help="L-BFGS-B iterations per round (default 300)")
    b.add_argument("--rounds", type=int, default=8, help="augmented-Lagrangian rounds at most (default 8)")
    b.set_defaults(run=run_bounds_command)
    t = sub.add_parser("tune", help="tune a study's [tune] controller or passive seat, resumably",
                       description="Run the trials of a study's [tune] (docs/tuning.md) into DIR/tune.db; killed, "
                                   "the same command resumes. Writes tune.json, tuned.toml and tune.html.")
    t.add_argument("file", metavar="FILE", help="a study file with [tune], or a shipped study's name")
    t.add_argument("--out", required=True, metavar="DIR", help="tune folder (tune.db, the outputs)")
    t.add_argument("--workers", type=int, default=1, help="trials evaluated at once on local processes (default 1)")
    t.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="evaluate the trials on a Dask distributed scheduler, e.g. tcp://host:8786")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.set_defaults(run=run_tune_command)
    ls = sub.add_parser("list", help="the shipped studies")
    ls.set_defaults(run=run_list)


#: The values of ``study run --fail-on``: a case's status or flag that makes the run exit 1.
FAIL_ON = ("unstable", "worse-than-passive")


def _fail_on(value: str) -> str:
    """``--fail-on``'s type: one of :data:`FAIL_ON` (argparse gives the one-line error and exit 2)."""
    if value not in FAIL_ON:
        raise argparse.ArgumentTypeError(f"{value!r} is not one of {', '.join(FAIL_ON)}")
    return value


def summary_table(metrics: dict) -> str:
    """One line per case: controller, input, occupant, truth, SEAT, head aw, stroke, force, stop contacts, or why not."""
    rows = [("controller", "input", "occupant", "truth", "SEAT", "head aw", "stroke rms mm", "force rms N",
             "stop contacts")]
    for c in metrics["cases"]:
        if c["status"] == "failed":
            rows.append((c["controller"], c["input"], c["occupant"], c["truth"], "FAILED: " + c["error"],
                         "", "", "", ""))
            continue
        if c["status"] == "unstable" and "seat_value" not in c:
            rows.append((c["controller"], c["input"], c["occupant"], c["truth"],
                         "UNSTABLE: " + c["unstable"]["reason"], "", "", "", ""))
            continue
        rows.append((c["controller"], c["input"], c["occupant"], c["truth"], f"{c['seat_value']:.3f}",
                     f"{c['head']['aw_mps2']:.3f}", f"{1e3 * c['stroke_rms_m']:.2f}", f"{c['force_rms_n']:.1f}",
                     str(c["endstop_contact_samples"])))
        # An unstable case with the numbers of its record, a case worse than passive: said after them.
        if c["status"] == "unstable":
            rows[-1] += ("UNSTABLE: " + c["unstable"]["reason"],)
        elif c.get("worse_than_passive"):
            rows[-1] += ("worse than passive",)
    flagged = ("FAILED", "UNSTABLE")
    widths = [max(len(r[i]) for r in rows if not r[4].startswith(flagged) or i < 4) for i in range(len(rows[0]))]
    lines = []
    for r in rows:
        if r[4].startswith(flagged):
            lines.append("  ".join(v.ljust(w) for v, w in zip(r[:4], widths)) + "  " + r[4])
        else:
            lines.append(("  ".join(v.ljust(w) for v, w in zip(r[:9], widths)) + "  " + "".join(r[9:])).rstrip())
    return "\n".join(lines)


def _early_pool(workers: int, scheduler):
    """(pool or None, close): ``workers`` local processes started now (:mod:`workbench.pool`), for the study and
    its report; none for one worker, a scheduler, or a bad count (the runner refuses it)."""
    if scheduler or workers < 2:
        return None, lambda abort=False: None
    from workbench.pool import study_pool

    return study_pool(workers)


def run_study_command(args: argparse.Namespace) -> int:
    """Load, check the folder, run, write, summarise."""
    import time

    t0 = time.perf_counter()
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    # The pool first: its workers start and import while this process imports and loads the study.
    pool, close = _early_pool(workers, args.scheduler)
    try:
        from workbench.errors import InputError
        from workbench.report.document import ReportPrep, check_output_folder, write_report
        from workbench.study.runner import run_study
        from workbench.study.schema import load_study
        from workbench.study.shipped import resolve_study_path

        spec = load_study(resolve_study_path(args.file))
        if spec.warnings and args.strict:
            for w in spec.warnings[1:]:
                print(f"warning: {w}", file=sys.stderr)
            more = f"; {len(spec.warnings) - 1} more above" if len(spec.warnings) > 1 else ""
            raise InputError(f"{spec.warnings[0]} (--strict{more})")
        for w in spec.warnings:
            print(f"warning: {w}", file=sys.stderr)
        check_output_folder(args.out, spec.name, args.force)  # before anything runs
        prep = ReportPrep()  # the report's per-case work, done here while the pool runs the cases
        run = run_study(spec, workers=workers, scheduler=args.scheduler, progress=not args.no_progress, pool=pool,
                        on_case=prep)
        metrics, paths = write_report(run, args.out, force=args.force, workers=1 if args.scheduler else workers,
                                      pool=pool, prep=prep)
    except BaseException:
        close(abort=True)
        raise
    close()
    failed = sum(1 for c in metrics["cases"] if c["status"] == "failed")
    unstable = sum(1 for c in metrics["cases"] if c["status"] == "unstable")
    worse = sum(1 for c in metrics["cases"] if c.get("worse_than_passive"))
    print(summary_table(metrics))
    print(f"\n{len(metrics['cases'])} cases ({unstable} unstable, {worse} worse than passive, {failed} failed) on "
          f"{run.executor} in {time.perf_counter() - t0:.1f} s; report: {os.path.join(args.out, 'index.html')} "
          f"({len(paths)} files)")
    if run.front_note and run.spec.front_points > 0:  # a study that asks for no front is not told so
        print(f"front: {run.front_note}", file=sys.stderr)
    if failed:
        # The report is written (it says what failed); a script must still see it.
        print(f"error: {failed} of {len(metrics['cases'])} cases failed (see the report)", file=sys.stderr)
        return 1
    gate = {"unstable": unstable, "worse-than-passive": worse}
    hit = [f"{gate[k]} {k.replace('-', ' ')}" for k in dict.fromkeys(getattr(args, "fail_on", None) or ()) if gate[k]]
    if hit:
        print(f"error: {' and '.join(hit)} of {len(metrics['cases'])} cases (--fail-on; see the report)",
              file=sys.stderr)
        return 1
    return 0


def run_bounds_command(args: argparse.Namespace) -> int:
    """Compute a study's shock bounds and write them as one JSON file (all or nothing)."""
    import json
    from pathlib import Path

    from workbench.errors import InputError
    from workbench.fileio import atomic_write_text
    from workbench.study.bounds import shock_bounds
    from workbench.study.schema import load_study
    from workbench.study.shipped import resolve_study_path

    spec = load_study(resolve_study_path(args.file), read_shock_bounds=False)  # it writes that file
    out = Path(args.out)
    folder = out.parent if str(out.parent) else Path(".")
    if out.is_dir() or not folder.is_dir() or not os.access(folder, os.W_OK):
        raise InputError(f"--out {args.out}: cannot write a file there (a folder, or no writable folder '{folder}')")
    for name, value in (("--max-iter", args.max_iter), ("--rounds", args.rounds)):
        if value < 1:
            raise InputError(f"{name}: must be at least 1, got {value}")
    names = lambda text: [n.strip() for n in text.split(",") if n.strip()] or None  # noqa: E731
    doc = shock_bounds(spec, inputs=names(args.inputs), truths=names(args.truths), rate_hz=args.rate,
                       window_s=args.window, max_iter=args.max_iter, rounds=args.rounds,
                       log=lambda line: print(line, file=sys.stderr, flush=True))
    if not doc["bounds"]:
        raise InputError(f"{spec.path}: no input the from-onset bound applies to (kinds shock, bump, pothole, "
                         f"or a shocks ride with background = \"none\")")
    atomic_write_text(out, json.dumps(doc, indent=1) + "\n")
    print(f"{out}: the bounds of {sum(len(t) for t in doc['bounds'].values())} input-truth pairs; "
          f"set [report] shock_bounds = \"{out.name}\" in the study (path relative to the study file)")
    return 0


def run_tune_command(args: argparse.Namespace) -> int:
    """Load the study, run or resume its tune, write the outputs, print the best design.

    Exit status: 0 with a feasible trial, 1 when no trial is feasible (the outputs are written), 2 for
    bad input (nothing written).
    """
    from workbench.errors import InputError
    from workbench.study.schema import load_study
    from workbench.study.shipped import resolve_study_path
    from workbench.tune import run_tune, write_tune
    from workbench.tune.tuner import check_tune_folder

    spec = load_study(resolve_study_path(args.file))
    if spec.tune is None:
        raise InputError(f"{spec.path}: has no [tune] table (see docs/tuning.md)")
    check_tune_folder(args.out, spec)  # before anything is written
    for w in spec.warnings:
        print(f"warning: {w}", file=sys.stderr)
    result = run_tune(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                      progress=not args.no_progress)
    doc, paths = write_tune(spec, result, args.out)
    best = doc["best"]
    print(f"{doc['finished_trials']} trials ({doc['feasible_trials']} feasible) on {doc['executor']}; "
          f"outputs: {', '.join(str(p) for p in paths)}")
    if best is None:
        print(f"error: no feasible trial of {doc['finished_trials']} (see {os.path.join(args.out, 'tune.html')})",
              file=sys.stderr)
        return 1
    params = ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}" for k, v in best["params"].items())
    print(f"best: trial #{best['number']}, {spec.tune.aggregate} {spec.tune.objective} = {best['objective']:.4g} "
          f"(the study's design: {doc['default']['objective']:.4g}); {params}")
    return 0


def run_list(args: argparse.Namespace) -> int:
    """Print the shipped studies with their titles."""
    from workbench.study.schema import load_study
    from workbench.study.shipped import shipped_studies

    for name, path in shipped_studies().items():
        spec = load_study(path)
        first = spec.description.splitlines()[0] if spec.description else ""
        print(f"{name:24s} {spec.title or first}{'  [tune: workbench study tune]' if spec.tune else ''}")
    return 0
