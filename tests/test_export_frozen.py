"""The exported C is the text it was before the C moved into template files (issue 24, item 3).

tests/data/export_frozen/ holds, for each export of tests/export_frozen_cases.py (a linear LQG with and
without its end-stop guard, in double and single precision, a skyhook with and without a force limit and
with the guard's friction compensation, the passive seat, the pc MPC in double, in single with a slew
limit and on qrqp, the MCU MPC in single and in double with a slew limit), the text written at 5ed17b5
(before the change) with its floating-point constants masked, and the SHA-256 of the exact text.  Both
were written by ``python tests/export_frozen_cases.py`` on the unchanged code.
"""

from __future__ import annotations

import difflib
import json

import pytest

import numpy as np

from export_frozen_cases import FROZEN, cases, frozen_files, masked, numbers

DIGESTS = json.loads((FROZEN / "sha256.json").read_text(encoding="utf-8"))
NUMBERS = {k: [float(v) for v in vs] for k, vs in json.loads((FROZEN / "numbers.json").read_text(encoding="utf-8")).items()}
CASES = cases()


def test_every_frozen_file_has_a_case():
    names = {p.name for p in FROZEN.iterdir() if p.name not in ("sha256.json", "numbers.json")}
    assert names == set(DIGESTS) == set(NUMBERS)
    assert {n.split(".seat_")[0] for n in names} == set(CASES)


@pytest.mark.parametrize("case", sorted(CASES))
def test_generated_c_is_the_frozen_text(case):
    files = frozen_files(CASES[case]())
    assert sorted(f"{case}.{name}" for name in files) == sorted(k for k in DIGESTS if k.startswith(case + "."))
    for name, text in files.items():
        key = f"{case}.{name}"
        want = (FROZEN / key).read_text(encoding="utf-8")
        got = masked(text)
        diff = "".join(list(difflib.unified_diff(want.splitlines(True), got.splitlines(True), key, "generated"))[:40])
        assert got == want, diff
        # The numbers too, to what a BLAS build or its thread count may move in a design's last digits:
        # 1e-6 relative (measured: multithreaded OpenBLAS moves 6 of the MPC's ~4100 constants by 2.2e-8;
        # a changed design moves them by orders more).  The exact text's digest, sha256.json, holds on
        # single-threaded BLAS.
        got_n, want_n = np.array(numbers(text)), np.array(NUMBERS[key])
        assert got_n.shape == want_n.shape, f"{key}: {got_n.size} constants, frozen {want_n.size}"
        rtol = 1e-6
        np.testing.assert_allclose(got_n, want_n, rtol=rtol, atol=1e-12 * max(1.0, float(np.max(np.abs(want_n), initial=0))),
                                   err_msg=f"{key}: same structure, other numbers")
