"""Compile (or load) the stepper once, in the fork server of ``workbench study run``, before it forks the workers.

The truth simulator's loop is Numba code compiled on its first call and cached on disk
(:mod:`workbench.physics.stepper`).  Each worker process would otherwise load it from the cache (about
0.4 s of CPU) or, with a cold cache (a fresh install), compile it (measured: about 15 s of CPU a worker
on the default study, both workers at once).  :func:`warm_compiled` runs a tiny study, 0.05 s of the
ISO 7096 EM1 input with the passive seat, skyhook, the LQG and the OSQP MPC on the ideal and the
realistic truth, in one process; the fork server (:func:`workbench.pool.study_pool`, its preload
:data:`workbench.pool.WARM_MODULES` ends with :mod:`workbench.study.warm_preload`) runs it once, and
every worker forked from it starts with the machine code in memory.  It changes no result: a worker
computes the same numbers with the code loaded or compiled (``benchmarks/compare_report_metrics.py``).
"""

from __future__ import annotations

__all__ = ["WARM_STUDY", "warm_compiled"]

#: The tiny study :func:`warm_compiled` runs: the default study's controllers and truths, 0.05 s.
WARM_STUDY = """
[study]
name = "warm"
duration_s = 0.05
controller_rate_hz = 500.0
floor_rate_hz = 250.0
front_points = 0

[[occupants]]
name = "fitted"
parameters = "default"

[seat]
force_limit_n = 1000.0
stroke_limit_m = 0.05

[[inputs]]
name = "EM1"
kind = "iso7096"
class = "EM1"

[[truths]]
name = "ideal"

[[truths]]
name = "realistic"
preset = "realistic"

[[controllers]]
name = "passive"

[[controllers]]
name = "skyhook"

[[controllers]]
name = "lqg"

[[controllers]]
name = "mpc"
family = "mpc-osqp"
controller_rate_hz = 500.0
"""


def warm_compiled() -> bool:
    """Run :data:`WARM_STUDY` in this process (no report); ``True`` if it ran without an exception.

    Never raises: a warm-up that fails (a missing controller package, a changed preset) leaves the
    workers to compile or load the code themselves, as without it.

    Returns
    -------
    bool
    """
    try:
        from workbench.study.runner import run_study
        from workbench.study.schema import parse_study

        run_study(parse_study(WARM_STUDY, "<warm-up study>"), workers=1, progress=False)
        return True
    except Exception:
        return False
