"""``workbench diagnose CASE_DIR [--json PATH|-] [--out DIR]``: where the rig and the model disagree, and why.

Reads every run of the case (bad runs are reported on stderr and skipped),
runs :func:`workbench.rig.diagnosis.diagnose` and prints the verdict; the
JSON has the shape of issue 11; ``--out DIR`` writes ``DIR/diagnosis.html``
(gap spectra before and after per run, the candidate ranking, figures
embedded) and ``DIR/diagnosis.json``.  Outputs are written all or none.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    """Register ``diagnose``."""
    p = subparsers.add_parser("diagnose", help="diagnose the sim-to-real gap of a case of rig logs",
                              description="Drive each run's nominal model with its recorded floor acceleration "
                                          "and force command, locate the gap against the noise floor and rank "
                                          "candidate effects by held-out gap reduction.")
    p.add_argument("case", metavar="CASE_DIR", help="folder of runs NAME.csv + NAME.json")
    p.add_argument("--json", dest="json_path", default=None, metavar="PATH|-",
                   help="write the diagnosis JSON to PATH, or '-' for stdout")
    p.add_argument("--out", default=None, metavar="DIR", help="write diagnosis.html and diagnosis.json here")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Diagnose the case and write the outputs."""
    from workbench.cli.output import emit, json_text
    from workbench.provenance import provenance
    from workbench.rig.diagnosis import diagnose
    from workbench.rig.log import read_case
    from workbench.rig.report import html_report

    runs, skipped = read_case(args.case)
    for line in skipped:
        print(f"warning: skipped run: {line}", file=sys.stderr)
    result = diagnose(runs, skipped)
    doc = result.to_json()
    doc["provenance"] = provenance()

    def stage(out):
        if args.out:
            out.write_text(Path(args.out) / "diagnosis.json", json_text(doc))
            out.write_text(Path(args.out) / "diagnosis.html", html_report(result, str(args.case), doc["provenance"]))

    best = f"; {doc['effects'][0]['name']} removes {100 * doc['effects'][0]['shrink']:.0f} % of the held-out gap" \
        if doc["effects"] else ""
    summary = (f"verdict: {doc['verdict']} (gap {result.gap_ratio:.2f} x noise floor, residual power "
               f"{result.power_ratio:.3g} x noise, in {doc['where']['channel']} "
               f"{doc['where']['band_hz'][0]:.3g}-{doc['where']['band_hz'][1]:.3g} Hz; "
               f"{doc['runs_used']} runs used, {len(skipped)} skipped{best})")
    emit(doc, summary, args.json_path, stage=stage, table_to_stderr=False)
    return 0
