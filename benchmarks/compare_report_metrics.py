"""Compare two study reports' metrics.json, every number of every case, and their sets of files.

Usage::

    python benchmarks/compare_report_metrics.py REPORT_A REPORT_B [--rtol 1e-12]

Each REPORT is a report folder (``workbench study run ... --out REPORT``).  Every value under
``cases`` (matched by ``case_id``: status, metrics, margins, responses...), ``truths``, ``redesigns``,
``fronts``, ``inputs`` and ``shock_bounds`` is compared: strings and booleans equal, numbers within
``--rtol`` relative (0: bit-equal; NaN equals NaN), the same keys.  ``provenance`` is left out except
``report_files`` (the set of files, which must be the same), as it records the machine, the time and
the executor.  Prints the largest relative difference and every mismatch (the first 20) and exits 1
on any.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

BLOCKS = ("cases", "truths", "redesigns", "fronts", "inputs", "shock_bounds", "study", "warnings")


def _walk(a, b, where: str, rtol: float, out: list, worst: list) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            out.append(f"{where}: keys differ: {sorted(set(a) ^ set(b))}")
        for k in sorted(set(a) & set(b)):
            _walk(a[k], b[k], f"{where}.{k}", rtol, out, worst)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: lengths {len(a)} and {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            _walk(x, y, f"{where}[{i}]", rtol, out, worst)
    elif isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, (int, float)) \
            or not isinstance(b, (int, float)):
        if a != b:
            out.append(f"{where}: {a!r} != {b!r}")
    else:
        a, b = float(a), float(b)
        if math.isnan(a) and math.isnan(b):
            return
        rel = 0.0 if a == b else abs(a - b) / max(abs(a), abs(b))
        if rel > worst[0]:
            worst[0], worst[1] = rel, where
        if rel > rtol:
            out.append(f"{where}: {a!r} != {b!r} (rel {rel:.3g})")


def compare(folder_a, folder_b, rtol: float = 0.0) -> tuple[list, list]:
    """(mismatches, [largest relative difference, where]) of two report folders' metrics.json."""
    docs = [json.loads((Path(f) / "metrics.json").read_text()) for f in (folder_a, folder_b)]
    out: list = []
    worst = [0.0, ""]
    for block in BLOCKS:
        x, y = (d.get(block) for d in docs)
        if block == "cases":
            x = {c["case_id"]: c for c in x}
            y = {c["case_id"]: c for c in y}
        _walk(x, y, block, rtol, out, worst)
    files = [set(d["provenance"].get("report_files", [])) for d in docs]
    if files[0] != files[1]:
        out.append(f"report_files differ: {sorted(files[0] ^ files[1])}")
    return out, worst


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--rtol", type=float, default=0.0)
    args = p.parse_args(argv)
    out, worst = compare(args.a, args.b, args.rtol)
    n = len(json.loads((Path(args.a) / "metrics.json").read_text())["cases"])
    print(f"{n} cases; largest relative difference {worst[0]:.3g}" + (f" at {worst[1]}" if worst[1] else ""))
    for line in out[:20]:
        print(line)
    if out:
        print(f"{len(out)} mismatches (rtol {args.rtol:g})")
        return 1
    print(f"equal (rtol {args.rtol:g}); the same {len(json.loads((Path(args.a) / 'metrics.json').read_text())['provenance']['report_files'])} files")
    return 0


if __name__ == "__main__":
    sys.exit(main())
