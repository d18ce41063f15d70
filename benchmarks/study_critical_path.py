"""The critical path of ``workbench study run STUDY --out DIR --workers N``: where the wall time goes.

Usage::

    python benchmarks/study_critical_path.py [STUDY] [--workers 2] [--out /tmp/cp_report] [--json FILE]

Runs the command in this process (as ``python -m workbench study run ...`` would, the imports
included) with the timing log on (:mod:`workbench.timing`) and prints:

* the parent's serial seconds before the pool's first task starts (imports, setup, the pool's start);
* the pool's makespan (first task start to the last study task's end) against the sum of the study's
  task times over the workers (the best a perfect schedule could do) and the longest task
  (a schedule cannot end before it);
* the parent's seconds after the last study task (report: metrics, figures, margins, writing);
* the CPU seconds of the parent and of each worker (the sum of its tasks; for the pool of
  ``workbench.pool.study_pool``, each worker's and the fork server's whole CPU read from ``/proc``
  before the pool closes, their start, imports and warm-up included; for spawned workers
  ``children``), and the wall time.

The machine is shared: run it a few times and read ``uptime``'s load beside each figure.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time


def _proc_cpu_s(pid: int) -> float | None:
    """User + system CPU seconds of a live process (``/proc/PID/stat``), or ``None``."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def main(argv=None) -> int:
    t_start = time.time()
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("study", nargs="?", default="studies/passive_vs_active.toml")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="/tmp/study_critical_path_report")
    p.add_argument("--json", default=None, help="also write the record as JSON")
    args = p.parse_args(argv)
    load = os.getloadavg()

    from workbench import pool as pools
    from workbench import timing

    timing.enable()
    from workbench.cli.main import main as cli

    pool_cpu = {}
    made = pools.study_pool

    def study_pool(workers):  # read the workers' and the fork server's CPU from /proc before they end
        pool, close = made(workers)

        def close_and_count(abort=False):
            procs = {f"worker {pid}": pid for pid in (getattr(pool, "_processes", None) or {})}
            try:
                from multiprocessing import forkserver
                server = getattr(forkserver._forkserver, "_forkserver_pid", None)
                if server:
                    procs["fork server"] = server
            except Exception:
                pass
            for name, pid in procs.items():
                pool_cpu[name] = _proc_cpu_s(pid)
            close(abort)
        return pool, close_and_count

    pools.study_pool = study_pool

    rc = cli(["study", "run", args.study, "--out", args.out, "--workers", str(args.workers), "--no-progress",
              "--force"])
    t_end = time.time()
    cpu = os.times()
    marks = timing.marks()
    tasks = timing.task_times()
    study = [t for t in tasks if t.name.split()[0] in ("case", "design", "group", "margins")]
    report = [t for t in tasks if t not in study]
    first = min((t.start_s for t in tasks), default=t_end)
    last_study = max((t.end_s for t in study), default=first)
    pids = sorted({t.pid for t in tasks})
    per_pid = {pid: (sum(t.cpu_s for t in tasks if t.pid == pid), sum(t.end_s - t.start_s for t in tasks
                                                                        if t.pid == pid)) for pid in pids}
    study_wall = sum(t.end_s - t.start_s for t in study)
    longest = max(study, key=lambda t: t.end_s - t.start_s, default=None)
    rec = {
        "study": args.study, "workers": args.workers, "exit": rc, "load_before": load, "load_after": os.getloadavg(),
        "wall_s": t_end - t_start,
        "serial_before_first_task_s": first - t_start,
        "study_makespan_s": last_study - first,
        "study_task_sum_s": study_wall,
        "study_task_sum_over_workers_s": study_wall / max(1, args.workers),
        "longest_study_task": None if longest is None else [longest.name, longest.end_s - longest.start_s],
        "after_last_study_task_s": t_end - last_study,
        "report_task_sum_s": sum(t.end_s - t.start_s for t in report),
        "parent_cpu_s": cpu.user + cpu.system,
        "children_cpu_s": cpu.children_user + cpu.children_system,
        "pool_process_cpu_s": pool_cpu,
        "worker_task_cpu_s": {str(pid): round(c, 3) for pid, (c, _) in per_pid.items()},
        "worker_task_wall_s": {str(pid): round(w, 3) for pid, (_, w) in per_pid.items()},
        "marks_s": [[label, round(t - t_start, 3), round(c, 3)] for label, t, c in marks],
        "tasks": [[t.name, t.pid, round(t.start_s - t_start, 3), round(t.end_s - t_start, 3), round(t.cpu_s, 3)]
                  for t in sorted(tasks, key=lambda t: t.start_s)],
    }
    print(f"\nload {load[0]:.2f} before, {rec['load_after'][0]:.2f} after; wall {rec['wall_s']:.2f} s")
    print(f"parent serial before the first pool task: {rec['serial_before_first_task_s']:.2f} s")
    print(f"study tasks: makespan {rec['study_makespan_s']:.2f} s; sum {study_wall:.2f} s, / {args.workers} = "
          f"{rec['study_task_sum_over_workers_s']:.2f} s; longest {rec['longest_study_task']}")
    print(f"after the last study task: {rec['after_last_study_task_s']:.2f} s "
          f"(report tasks on the pool: {rec['report_task_sum_s']:.2f} s)")
    print(f"CPU: parent {rec['parent_cpu_s']:.2f} s, workers' tasks "
          + ", ".join(f"{pid}: {c:.2f} s ({w:.2f} s wall)" for pid, (c, w) in per_pid.items())
          + f"; children in all {rec['children_cpu_s']:.2f} s")
    if pool_cpu:
        total = rec["parent_cpu_s"] + sum(v for v in pool_cpu.values() if v)
        print("whole process CPU (start and imports included): " + ", ".join(
            f"{k} {v:.2f} s" for k, v in pool_cpu.items() if v is not None) + f"; with the parent {total:.2f} s")
        rec["total_cpu_s"] = total
    print("marks (s from start, parent CPU s): " + "; ".join(f"{m[0]} {m[1]:.2f} ({m[2]:.2f})"
                                                             for m in rec["marks_s"]))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rec, fh, indent=1)
    return rc


if __name__ == "__main__":
    sys.exit(main())
