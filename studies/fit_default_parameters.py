"""Fit the project's default parameter sets and write ``data/workbench_fitted.toml``.

Run from the repository root::

    python3 studies/fit_default_parameters.py [--out PATH]

``--out`` writes the file elsewhere (the tests use it, so that they never
rewrite ``data/``); the default is the project's ``data/workbench_fitted.toml``.

It fits the vertical model (masses held to 55.2 kg), then the fore-and-aft
model and the extended fore-and-aft model with the fitted vertical masses,
all with the default settings of :func:`workbench.fitting.identification.default_settings`
(seeded, so the file is reproducible), and records the GOFs, the wall times,
versions and the git commit in the file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from workbench.fitting.identification import SECTION_OF_AXIS, identify
from workbench.errors import InputError
from workbench.human.parameter_files import DEFAULT_PARAMETER_FILE, write_parameter_file
from workbench.human.parameters import MASS_SYMBOLS
from workbench.provenance import provenance


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Fit the project's default parameter sets.")
    parser.add_argument("--out", type=Path, default=DEFAULT_PARAMETER_FILE,
                        help=f"parameter file to write (default: {DEFAULT_PARAMETER_FILE})")
    args = parser.parse_args(argv)
    results = {"vertical": identify("vertical")}
    masses = [getattr(results["vertical"].parameters, m) for m in MASS_SYMBOLS]
    for axis in ("fore-aft", "fore-aft-extended"):
        results[axis] = identify(axis, masses_kg=masses)
    comments = [
        "The project's own fitted parameter sets: the default for everything downstream.",
        "Written by: python3 studies/fit_default_parameters.py (seeded; rerun to reproduce).",
        "Fore-and-aft sets use the fitted vertical masses (listed in their sections).",
    ]
    for axis, r in results.items():
        gof = {k: round(v, 4) for k, v in r.gof.as_dict().items()}
        comments.append(f"{axis}: GOF {json.dumps(gof)}; mean {r.gof.mean:.4f}; "
                        f"on a bound: {', '.join(r.on_bounds) or 'none'}; {r.seconds:.1f} s; seed {r.settings.seed}")
    meta = {"name": "default", "description": "workbench fit of the paper's Tables 1-2", **provenance()}
    sets = {SECTION_OF_AXIS[a]: r.parameters for a, r in results.items()}
    try:
        write_parameter_file(args.out, sets, meta, comments)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print("\n".join(comments[3:]))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
