"""``workbench fit``: fit a seated-human model, or evaluate a given parameter set."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
import time
from pathlib import Path

from workbench.errors import InputError

__all__ = ["add_parser", "run"]

#: The models ``--axis`` takes: the keys of :data:`workbench.fitting.identification.AXES`, kept here so
#: that ``workbench fit --help`` imports no fitting (nor numpy, python-control ...); a test holds them equal.
AXIS_CHOICES = ("vertical", "fore-aft", "fore-aft-extended")


def add_parser(subparsers) -> None:
    """Register ``fit`` on the top-level parser."""
    p = subparsers.add_parser(
        "fit", help="fit the seated-human model to the paper's tables, or evaluate a parameter set",
        description="Fit (without --params) or evaluate (with --params) the seated-human model of one axis "
                    "against the paper's Table 1 (vertical) or Table 2 (fore-and-aft).")
    p.add_argument("--axis", choices=list(AXIS_CHOICES), default="vertical",
                   help="model: vertical, fore-aft, or fore-aft-extended (the fore-and-aft model with "
                        "backrest elements); default vertical")
    p.add_argument("--params", metavar="paper|default|FILE",
                   help="evaluate this parameter set instead of fitting: 'paper' = Table 3, "
                        "'default' = the project's fitted set, or a parameter file")
    p.add_argument("--targets", metavar="FILE",
                   help="fit or evaluate against this target table (CSV with the columns of data/"
                        "gan2013_vertical_targets.csv) instead of the paper's")
    p.add_argument("--json", metavar="PATH|-", help="write the result as JSON to PATH, or '-' for stdout")
    p.add_argument("--out", metavar="DIR", help="write parameters.toml and fit.png into DIR")
    p.add_argument("--seed", type=int, help="seed of the multi-start (default: the project's); fit only")
    p.add_argument("--weight", action="append", default=[], metavar="CURVE=W",
                   help="weight of one curve in the objective (repeatable; curves: "
                        "stht_mag, stht_phase, dpmi_mag, dpmi_phase, apm_mag, apm_phase; default 1); fit only")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar; fit only")
    p.set_defaults(run=run)


def _parameters_json(axis: str, params) -> dict[str, float]:
    from workbench.human.parameters import MASS_SYMBOLS

    values = params.as_dict()
    if axis == "vertical":
        return values
    # Fore-and-aft sets list their own symbols first, then the masses they used.
    own = {k: v for k, v in values.items() if k not in MASS_SYMBOLS}
    return {**own, **{m: values[m] for m in MASS_SYMBOLS}}


#: Flags that only apply to a fit (not to ``--params``), with their "not given" values.
FIT_ONLY_FLAGS = {"--seed": ("seed", None), "--weight": ("weight", []), "--no-progress": ("no_progress", False)}


def _check_flags(args: argparse.Namespace) -> dict[str, float] | None:
    """Parse every value first, then refuse flags that do not apply to the mode."""
    weights = _parse_weights(args.weight) if args.weight else None
    if args.params is not None:
        given = [flag for flag, (attr, unset) in FIT_ONLY_FLAGS.items() if getattr(args, attr) != unset]
        if given:
            raise InputError(f"{', '.join(given)}: only applies to a fit; --params {args.params} "
                             f"evaluates a given parameter set")
    return weights


def run(args: argparse.Namespace) -> int:
    """Fit or evaluate; print the GOF table; write --json and --out outputs."""
    from workbench.cli.output import emit
    from workbench.fitting.bounds import parameters_on_bounds
    from workbench.fitting.identification import (AXES, SECTION_OF_AXIS, comparison_rows, default_settings,
                                                  evaluate, identify)
    from workbench.fitting.targets import load_targets, paper_targets
    from workbench.human.parameter_files import format_parameter_file, resolve_parameter_file

    t0 = time.perf_counter()
    weights = _check_flags(args)
    if args.out and Path(args.out).exists() and not Path(args.out).is_dir():
        # Found before a fit that may take minutes; OutputSet would refuse it too.
        raise InputError(f"{args.out}: --out must be a folder, and this is a file")
    axis = args.axis
    section = SECTION_OF_AXIS[axis]
    custom_targets = load_targets(args.targets) if args.targets else None
    targets = custom_targets or paper_targets(AXES[axis])
    if args.params is not None:
        source = resolve_parameter_file(args.params)
        params = source.require(section)
        gof = evaluate(axis, params, targets)
        label, on_bounds = f"--params {args.params}", parameters_on_bounds(params)
        provenance = {"evaluated": source.path}
    else:
        settings = default_settings(axis)
        if args.seed is not None:
            settings = replace(settings, seed=args.seed)
        if weights is not None:
            settings = replace(settings, weights=weights)
        result = identify(axis, settings=settings, targets=targets, progress=not args.no_progress)
        params, gof, on_bounds, label = result.parameters, result.gof, result.on_bounds, "this fit"
        provenance = {"fitted": f"workbench fit --axis {axis}", "seed": result.settings.seed}
    seconds = time.perf_counter() - t0

    rows = {**comparison_rows(axis, custom_targets), label: gof}
    table = _table_text(rows, params, on_bounds, seconds)
    payload = {
        "axis": axis,
        "parameters": _parameters_json(axis, params),
        "gof": gof.as_dict(),
        "seconds": seconds,
        "on_bounds": list(on_bounds),
    }
    def stage(out):
        if args.out:
            folder = Path(args.out)
            text = format_parameter_file({section: params}, {"name": label, **provenance},
                                         comments=[f"workbench fit --axis {axis}: GOF {json.dumps(gof.as_dict())}"])
            out.write_text(folder / "parameters.toml", text)
            _stage_figure(out, folder / "fit.png", axis, targets, params, label)

    # Every output is staged and moved into place together: all or none.
    emit(payload, table, args.json, stage=stage)
    return 0


def _parse_weights(items: list[str]) -> dict[str, float]:
    """``["stht_phase=2", ...]`` -> curve weights; bad entries are InputErrors."""
    import numpy as np

    from workbench.fitting.goodness_of_fit import CURVES

    weights = {}
    for item in items:
        curve, sep, value = item.partition("=")
        if not sep or curve not in CURVES:
            raise InputError(f"--weight: expected CURVE=W with CURVE one of {', '.join(CURVES)}, got '{item}'")
        try:
            w = float(value)
        except ValueError:
            raise InputError(f"--weight {curve}: '{value}' is not a number") from None
        if not np.isfinite(w) or w < 0:
            raise InputError(f"--weight {curve}: must be finite and non-negative, got {value}")
        weights[curve] = w
    if not any(weights.get(c, 1.0) > 0 for c in CURVES):
        raise InputError("--weight: at least one curve must have a positive weight")
    return weights


def _table_text(rows, params, on_bounds, seconds) -> str:
    from workbench.fitting.report import format_gof_table

    lines = [format_gof_table(rows), ""]
    if hasattr(params, "total_mass_kg"):
        lines.append(f"total mass: {params.total_mass_kg:.2f} kg")
    lines.append("on a bound: " + (", ".join(on_bounds) if on_bounds else "none"))
    lines.append(f"seconds: {seconds:.2f}")
    return "\n".join(lines)


def _stage_figure(out, path: Path, axis: str, targets, params, label: str) -> None:
    import numpy as np

    from workbench.cli.figures import stage_figure
    from workbench.fitting.identification import SECTION_OF_AXIS, model_response
    from workbench.fitting.report import plot_fit
    from workbench.human.parameter_files import resolve_parameter_file

    f = np.geomspace(targets.frequency_hz[0], targets.frequency_hz[-1], 200)
    paper = resolve_parameter_file("paper")
    table3_axis = "vertical" if axis == "vertical" else "fore-aft"
    models = {
        "paper Table 3": model_response(table3_axis, paper.require(SECTION_OF_AXIS[table3_axis]), f),
        label: model_response(axis, params, f),
    }
    fig, _ = plot_fit(targets, models, title=f"{axis}: targets, paper Table 3 and {label}")
    stage_figure(out, path, fig)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit("use: workbench fit ...")
