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

from export_frozen_cases import FROZEN, cases, frozen_files, masked, sha256

DIGESTS = json.loads((FROZEN / "sha256.json").read_text(encoding="utf-8"))
CASES = cases()


def test_every_frozen_file_has_a_case():
    names = {p.name for p in FROZEN.iterdir() if p.name != "sha256.json"}
    assert names == set(DIGESTS)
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
        # The numbers too: the exact text's digest (on this project's environment; a LAPACK build that moves
        # a design's last digit changes it while the masked text above stays equal).
        assert sha256(text) == DIGESTS[key], f"{key}: same structure, other numbers"
