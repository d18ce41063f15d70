"""The stepper's Numba cache follows an edit to a law (Numba keys a cached function on its own file only).

A copy of ``workbench/physics`` is imported in a fresh interpreter, the compiled loop runs (and is
cached), then ``laws.saturate`` is edited in the copy alone and the next interpreter must run the
edited law, not the cached machine code of the old one.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import workbench.physics

PROBE = """
import sys
sys.path.insert(0, sys.argv[1])
import numpy as np
from physics_copy import stepper
# One 'sat' friction (law code 2) of 40 N at 1 m/s, past its 0.01 m/s smoothing: -40 N.
print(repr(float(stepper.frame_force_sum(np.array([stepper.FRAME_FRICTION]), np.array([2]),
                                          np.array([[40.0, 0.01, 0.0]]), 0.0, 1.0))))
"""


def _run(root: Path) -> float:
    out = subprocess.run([sys.executable, "-c", PROBE, str(root)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return float(out.stdout.strip().splitlines()[-1])


def test_an_edited_law_is_not_served_from_the_cache(tmp_path):
    source = Path(workbench.physics.__file__).parent
    copy = tmp_path / "physics_copy"
    shutil.copytree(source, copy, ignore=shutil.ignore_patterns("__pycache__"))
    for f in copy.glob("*.py"):     # the copy imports itself, not the installed package
        f.write_text(f.read_text().replace("workbench.physics", "physics_copy"))
    assert _run(tmp_path) == -40.0                   # compiled, and cached beside the copy
    assert list((copy / "__pycache__").glob("stepper.frame_force_sum*.nbi"))
    laws = copy / "laws.py"
    text = laws.read_text()
    old = "shape = xp.minimum(xp.maximum(x, -1.0), 1.0)"
    assert text.count(old) == 1
    laws.write_text(text.replace(old, "shape = 0.5 * xp.minimum(xp.maximum(x, -1.0), 1.0)"))  # laws.py alone
    assert _run(tmp_path) == -20.0                   # the edited law, not the cached loop
