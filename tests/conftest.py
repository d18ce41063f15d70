"""Shared fixtures and hypothesis strategies for the tests."""

from __future__ import annotations

import functools
import os
import sys

# Bytecode caches are written even where PYTHONDONTWRITEBYTECODE is set (as in some sandboxes and CI images):
# without them every xdist worker, subprocess and spawned pool worker compiles the workbench's modules again
# and pytest rewrites every test module's asserts again (collection 8.4 s -> 2.2 s of one worker's wall
# time on this 2-core machine once they exist).  They go to __pycache__, beside Numba's (gitignored).
sys.dont_write_bytecode = False

# One BLAS thread per test process, as workbench.pool gives its workers: `-n 2` already runs a test on each
# core, and OpenBLAS's own threads on top of that only oversubscribe them (the suite on this 2-core machine:
# 167 s wall, 318 s CPU with OpenBLAS's default threads; 81 s, 148 s CPU with one).  Set before NumPy is
# imported here, and inherited by the xdist workers, which this process starts after reading this file.
# A user's own setting wins.
from workbench.pool import SINGLE_THREAD_ENV  # noqa: E402 - the standard library only, no NumPy

for _name, _value in SINGLE_THREAD_ENV.items():
    os.environ.setdefault(_name, _value)

import matplotlib  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

# Property tests run a modest number of examples: enough to find a sign or index
# error, cheap enough for a 2-core CI machine.  No deadline: shared machines are noisy.
# Derandomized, so CI runs the same examples every time (reproducible); the
# "stress" profile (HYPOTHESIS_PROFILE=stress) draws many fresh ones for a local hunt.
settings.register_profile("workbench", max_examples=60, deadline=None, derandomize=True)
settings.register_profile("stress", max_examples=400, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "workbench"))

from workbench.human.parameter_files import resolve_parameter_file  # noqa: E402
from workbench.human.parameters import P_V, VerticalParameters, ForeAftParameters, MASS_SYMBOLS  # noqa: E402


@pytest.fixture(scope="session")
def paper_file():
    """The paper's Table 3."""
    return resolve_parameter_file("paper")


@pytest.fixture(scope="session")
def default_file():
    """The project's fitted set."""
    return resolve_parameter_file("default")


@functools.lru_cache(maxsize=None)
def log_uniform(lo: float, hi: float):
    """A float strategy spread evenly in log space between lo and hi.

    One strategy object per range: the composites below draw from it 14 times an example, and a strategy
    built afresh is validated afresh at its first draw (a third of a 60-example property's time, measured);
    the values drawn are the same."""
    return st.floats(np.log(lo), np.log(hi)).map(np.exp)


# Parameter ranges for property tests: every element positive, spanning the
# physiological bounds and beyond (two decades of stiffness and damping).
_VERTICAL_RANGES = {
    **{m: (1.0, 30.0) for m in MASS_SYMBOLS},
    **{c: (10.0, 1.0e4) for c in P_V if c.startswith("c")},
    **{k: (1.0e3, 1.0e6) for k in P_V if k.startswith("k")},
}


@st.composite
def vertical_parameters(draw) -> VerticalParameters:
    """Random positive vertical parameter sets."""
    return VerticalParameters(**{s: draw(log_uniform(*_VERTICAL_RANGES[s])) for s in P_V})


@st.composite
def fore_aft_parameters(draw) -> ForeAftParameters:
    """Random fore-and-aft sets whose head stands (kt above the gravity term)."""
    masses = {m: draw(log_uniform(1.0, 30.0)) for m in MASS_SYMBOLS}
    ln = draw(st.floats(0.1, 0.3))
    gravity = masses["m5"] * 9.80665 * ln
    return ForeAftParameters(
        cb=draw(log_uniform(10.0, 1.0e4)), ct=draw(log_uniform(0.5, 300.0)),
        kb=draw(log_uniform(1.0e3, 1.0e6)), kt=gravity * draw(log_uniform(1.2, 100.0)), ln=ln, **masses)


@st.composite
def extended_parameters(draw):
    """Random extended fore-and-aft sets whose head stands."""
    from workbench.human.fore_aft_extended import ExtendedForeAftParameters

    masses = {m: draw(log_uniform(1.0, 30.0)) for m in MASS_SYMBOLS}
    ln = draw(st.floats(0.1, 0.3))
    springs = {k: draw(log_uniform(1.0e3, 1.0e6)) for k in ("kp", "ku", "kb")}
    dampers = {c: draw(log_uniform(10.0, 1.0e4)) for c in ("cp", "cu", "cb")}
    return ExtendedForeAftParameters(ct=draw(log_uniform(0.5, 300.0)),
                                     kt=masses["m5"] * 9.80665 * ln * draw(log_uniform(1.2, 100.0)),
                                     ln=ln, **springs, **dampers, **masses)


def pytest_collection_modifyitems(config, items):
    """Under xdist (``--dist loadgroup``, pyproject), every test of a file that uses a module-scoped
    fixture runs on one worker, so that fixture (a study run, a design, the wheel) is built once per
    suite run rather than once per worker.  xdist queues the largest groups first (loadscopereorder),
    which balances the two workers; the tests' order is not changed."""
    grouped = set()
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        defs = info.name2fixturedefs.values() if info is not None else ()
        if any(d.scope == "module" for chain in defs for d in chain):
            grouped.add(item.nodeid.split("::")[0])
    for item in items:
        path = item.nodeid.split("::")[0]
        if path in grouped:
            item.add_marker(pytest.mark.xdist_group(path))
