"""``workbench control``: controller analyses and exports on the command line.

``workbench control front --input EM1 [--axis vertical] --json -`` prints the
full-information LQR front (:func:`controllers.front.front`) as
``{"input", "axis", "points": [...]}``, points in order of growing stroke.

``workbench control export FAMILY --input EM1 [--axis vertical] [--option KEY=VALUE ...]
[--study FILE --controller LABEL] [--controller-rate-hz HZ] --format json|c [--precision double|single] [--target pc|mcu]
--out PATH`` designs one controller exactly as a study does
(:func:`workbench.study.runner.design_controller`) and writes it for a seat
(:mod:`controllers.export`, ``docs/export.md``).  The controller runs at
``--controller-rate-hz``; by default at the rate its family declares
(``default_rate_hz`` of the factory, :func:`controllers.base.declare_options`:
500 Hz for the MPCs, :data:`controllers.mpc.DEFAULT_RATE_HZ`), else a study's
default 500 Hz (both :data:`workbench.defaults.CONTROLLER_RATE_HZ`); with ``--study``, at the entry's ``controller_rate_hz`` (else
the study's rate).  It prints what the export costs a board (code size, static
data, worst-case operations per step: :func:`controllers.export.export_figures`);
``--json PATH|-`` writes them as JSON (``code_bytes``, ``ram_bytes``,
``ops_per_step``, with ``measured`` and ``method``).

Registered under the ``seat_workbench.commands`` entry point group, so the
workbench finds it without importing the controllers.
"""

from __future__ import annotations

import math

from workbench.defaults import AXES, CONTROLLER_RATE_HZ
from workbench.errors import InputError

# Nothing numerical is imported at module level: ``workbench control --help`` builds this parser, and a
# subcommand's dependencies (python-control, CasADi, OSQP, Numba, the export) are imported by the
# function that runs it (issue 24).

__all__ = [
    "add_parser",
    "default_rate_hz",
    "design_export",
    "parse_option",
    "run_export",
    "run_front",
]


def add_parser(subparsers) -> None:
    """Register ``control front``."""
    p = subparsers.add_parser("control", help="controller analyses (the limit of linear control)")
    sub = p.add_subparsers(dest="control_command", required=True)
    f = sub.add_parser("front", help="full-information LQR front: Wk head aw vs stroke r.m.s. (exact covariances)",
                       description="The limit of linear control for an ISO 7096 input class: head aw, SEAT and "
                                   "force r.m.s. against stroke r.m.s. of the full-information LQR, from "
                                   "steady-state covariances.")
    f.add_argument("--input", default="EM1", help="ISO 7096 input class EM1..EM9 (default EM1)")
    f.add_argument("--axis", default="vertical", help=f"one of {', '.join(AXES)} (default vertical)")
    f.add_argument("--input-level", type=float, default=1.0, help="scale on the class acceleration (default 1)")
    f.add_argument("--human", default=None, metavar="paper|default|FILE", help="occupant parameter set")
    f.add_argument("--n-points", type=int, default=25, help="number of front points (default 25)")
    f.add_argument("--force-limit-n", type=float, default=1000.0, help="actuator force limit, N (default 1000)")
    f.add_argument("--json", metavar="PATH|-", help="write the front as JSON to PATH, or '-' for stdout")
    f.set_defaults(run=run_front)
    _add_export_parser(sub)



def _input_class(text: str) -> str:
    """``--input``'s ISO 7096 class, upper-cased; an unknown one is one line naming the option (the generator's
    message named only the class)."""
    from workbench.iso.excitation import ISO7096_CLASSES  # lazy: the CLI's start stays light

    cls = text.strip().upper()
    if cls not in ISO7096_CLASSES:
        raise InputError(f"--input: unknown ISO 7096 class {text!r} (valid: {', '.join(ISO7096_CLASSES)})")
    return cls

def run_front(args) -> int:
    """Compute the front and write/print it.

    Returns
    -------
    int
        0 on success (bad input raises InputError: exit status 2).
    """
    from workbench.cli.output import emit
    from workbench.seat.design_context import DesignContext

    from .front import front

    if args.axis not in AXES:
        raise InputError(f"--axis: must be one of {', '.join(AXES)}, got {args.axis!r}")
    ctx = DesignContext(axis=args.axis, human=args.human, input_name=_input_class(args.input),
                        input_level=args.input_level,
                        force_limit_n=args.force_limit_n)
    points = front(ctx, n_points=args.n_points)
    doc = {"input": args.input, "axis": args.axis, "points": points}
    table = "\n".join([f"front on {args.input} ({args.axis}): stroke rms (mm)  head aw (m/s^2)  SEAT  force rms (N)"]
                      + [f"  {1e3 * p['stroke_rms_m']:8.2f}  {p['head_aw_mps2']:8.3f}  {p['seat_value']:6.3f}  "
                         f"{p['force_rms_n']:8.1f}" for p in points])
    emit(doc, table, args.json, table_to_stderr=False, table_with_json_file=False)
    return 0


# ---------------------------------------------------------------------------
# control export
# ---------------------------------------------------------------------------

def _add_export_parser(sub) -> None:
    e = sub.add_parser("export", help="write one controller for a seat: JSON state space or self-contained C",
                       description="Design one controller as a study does and write it for a seat's controller "
                                   "board: --format json (linear laws, the seat-controller format) or --format c "
                                   "(seat_controller.h/.c, C99). See docs/export.md.")
    e.add_argument("family", metavar="FAMILY", help="controller family (passive, skyhook, lqg, mpc-osqp, ...)")
    e.add_argument("--input", default="EM1",
                   help="ISO 7096 class designed for (default EM1); with --study, the name of one of its inputs")
    e.add_argument("--axis", default=None, help=f"one of {', '.join(AXES)} (default vertical; a study's own)")
    e.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="a design option; VALUE is read as a TOML value (else a string); repeatable, "
                        "overrides the study entry's")
    e.add_argument("--study", metavar="FILE", help="take the design (seat, occupant, design_on, options) "
                                                   "from this study file's entry --controller")
    e.add_argument("--controller", metavar="LABEL", help="the label of the study's controller entry")
    e.add_argument("--controller-rate-hz", type=float, default=None, metavar="HZ",
                   help="the rate the exported controller runs at (its sample time is 1/HZ); default: the "
                        f"family's declared rate ({CONTROLLER_RATE_HZ:g} Hz for mpc-osqp and mpc-casadi), else "
                        f"{CONTROLLER_RATE_HZ:g} Hz (passive, skyhook, lqg, ...); with --study, the entry's "
                        "controller_rate_hz (else the study's rate)")
    e.add_argument("--format", required=True, help="json or c")
    e.add_argument("--precision", default="double", help="C arithmetic: double (default) or single")
    e.add_argument("--target", default="pc", metavar="pc|mcu",
                   help="C for a PC or rig computer (pc, default) or for a seat's microcontroller (mcu: an MPC "
                        "fits 512 KB of flash and 128 KB of RAM; a linear law is the same C)")
    e.add_argument("--out", required=True, metavar="PATH",
                   help="the JSON file (--format json) or the folder of the C sources (--format c)")
    e.add_argument("--json", dest="json_path", default=None, metavar="PATH|-",
                   help="write what the export costs a board (code_bytes, ram_bytes, ops_per_step) as JSON "
                        "to PATH, or '-' for stdout")
    e.set_defaults(run=run_export)


def parse_option(text: str):
    """``KEY=VALUE`` -> ``(key, value)``, the value read as TOML (``1e3``, ``true``, ``[1, 2]``), else a string.

    Raises
    ------
    InputError
        Without ``=`` or with an empty key.
    """
    import tomllib

    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise InputError(f"--option {text!r}: expected KEY=VALUE")
    try:
        return key, tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return key, value


def default_rate_hz(family: str) -> float:
    """The rate a family is exported at when no rate is given, Hz.

    The factory's declared ``default_rate_hz``
    (:func:`controllers.base.declare_options`; the MPC families declare
    :data:`controllers.mpc.DEFAULT_RATE_HZ`), else the rate of a study file
    that names none (``StudySpec.controller_rate_hz``, 500 Hz).

    Raises
    ------
    InputError
        An unknown family.
    """
    from workbench import plugins
    from workbench.study.schema import StudySpec

    declared = getattr(plugins.controller_factory(family), "default_rate_hz", None)
    return float(StudySpec.controller_rate_hz if declared is None else declared)


def _rate_hz(args) -> float | None:
    """``--controller-rate-hz`` checked (positive, finite), or None when not given."""
    rate = args.controller_rate_hz
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        raise InputError(f"--controller-rate-hz must be a positive number of Hz, got {rate!r}")
    return rate


def _cli_study(args, options: dict):
    """A study in code for a design from the command line: the default study with one controller, one input,
    run at ``--controller-rate-hz`` or the family's :func:`default_rate_hz`."""
    from workbench.study.schema import ControllerSpec, InputSpec, StudySpec, check_controllers

    axis = args.axis or "vertical"
    if axis not in AXES:
        raise InputError(f"--axis: must be one of {', '.join(AXES)}, got {args.axis!r}")
    rate = _rate_hz(args)
    if rate is None:
        rate = default_rate_hz(args.family)
    cls = _input_class(args.input)
    spec = StudySpec(name="export", path="<command line>", text="", sha256="", axis=axis,
                     controller_rate_hz=rate, inputs=(InputSpec(cls, "iso7096", {"class": cls}, cls),),
                     controllers=(ControllerSpec(args.family, args.family, options),))
    check_controllers(spec)
    return spec, spec.controllers[0], spec.inputs[0]


def _file_study(args, options: dict):
    """The study file's entry ``--controller`` (its options overridden by ``--option``, its rate by
    ``--controller-rate-hz``) and input ``--input``."""
    import dataclasses

    from workbench import plugins
    from workbench.study.schema import load_study

    spec = load_study(args.study)
    entries = {c.name: c for c in spec.controllers}
    if args.controller not in entries:
        raise InputError(f"{args.study}: no controller labelled {args.controller!r} "
                         f"(labels: {', '.join(entries)})")
    entry = entries[args.controller]
    if entry.family != args.family:
        raise InputError(f"{args.study}: controller {args.controller!r} is a {entry.family!r}, not {args.family!r}")
    if args.axis is not None and args.axis != spec.axis:
        raise InputError(f"--axis {args.axis}: the study {args.study} is {spec.axis}")
    entry = dataclasses.replace(entry, options={**entry.options, **options})
    rate = _rate_hz(args)
    if rate is not None:
        ratio = spec.controller_rate_hz / rate
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise InputError(f"--controller-rate-hz {rate:g}: not a whole fraction of the study's "
                             f"{spec.controller_rate_hz:g} Hz ({args.study})")
        entry = dataclasses.replace(entry, controller_rate_hz=rate)
    plugins.check_controller_options(entry.family, entry.options, f"{args.study}: controller '{entry.name}'")
    inputs = {i.name: i for i in spec.inputs}
    if args.input not in inputs:
        raise InputError(f"{args.study}: no input named {args.input!r} (inputs: {', '.join(inputs)})")
    return spec, entry, inputs[args.input]


def design_export(args):
    """Design what ``control export`` would write, as :func:`workbench.study.runner.run_study` does.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``control export`` arguments (``family``, ``--input``,
        ``--option``, ``--study``/``--controller``, ``--controller-rate-hz``...).

    Returns
    -------
    controller : object
        The Python controller the export is written from (its sample time is
        1 / the rate).
    context : DesignContext
        What it was designed on (the rate included).
    design : workbench.study.cases.Design
    spec : StudySpec
        The study it was designed in (the command line's, or the file's).

    Raises
    ------
    InputError
        Bad options, labels, inputs or rate; a design the family refuses.
    """
    from workbench.study.cases import Design
    from workbench.study.inputs import floor_record
    from workbench.study.occupants import resolve_occupants
    from workbench.study.runner import design_controller, record_level_rms
    from workbench.study.setup import study_setup

    options = dict(parse_option(o) for o in args.option)
    if args.study is None and args.controller is not None:
        raise InputError("--controller names an entry of a study: give --study FILE too")
    if args.study is not None and args.controller is None:
        raise InputError("--study needs --controller LABEL (the entry to export)")
    spec, entry, inp = _file_study(args, options) if args.study else _cli_study(args, options)
    setup = study_setup(spec)
    occupants = {o.name: o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path)}
    # The nominal occupant: the first one's design occupant (the one the study's front is drawn for).
    occupant = occupants[spec.occupants[0].design_on or spec.occupants[0].name]
    truth = {t.name: t for t in spec.truths}.get(entry.design_on) if entry.design_on else None
    design = Design((entry.name, occupant.name, inp.name), entry, occupant, inp, truth)
    level = 1.0
    if truth is not None:  # only a design_on truth's occupant depends on the record's level
        index = list(spec.inputs).index(inp)
        level = record_level_rms(floor_record(inp, index, duration_s=spec.duration_s, fs_hz=spec.floor_rate_hz,
                                              seed=spec.seed, folder=spec.folder, fade_in_s=spec.fade_in_s))
    controller, context = design_controller(setup, design, level)
    # The export's sample time is the rate it was designed at: a family that ignored the context's rate
    # would write a file whose sample_time_s contradicts its provenance.
    ts = controller.sample_time_s
    if ts is None or abs(float(ts) * context.controller_rate_hz - 1.0) > 1e-9:
        raise InputError(f"controller '{entry.name}' ({entry.family}): sample time {ts!r} s is not "
                         f"1 / {context.controller_rate_hz:g} Hz, the rate it was designed at")
    return controller, context, design, spec


def _values(obj) -> dict:
    """A parameter object's values as plain JSON data (its class name under ``model``)."""
    import dataclasses

    if hasattr(obj, "as_dict"):
        values = dict(obj.as_dict())
    elif dataclasses.is_dataclass(obj):
        values = dataclasses.asdict(obj)
    else:
        values = {k: v for k, v in vars(obj).items() if not k.startswith("_")}
    # numpy scalars as Python numbers (json writes those; an int stays an int)
    return {"model": type(obj).__name__, **{k: (v.item() if hasattr(v, "item") else v) for k, v in values.items()}}


def _design_block(args, context, design, spec) -> dict:
    from workbench.provenance import provenance

    occ = design.occupant
    study = {"study_file": str(args.study) if args.study else None,
             "study_sha256": spec.sha256 if args.study else None,
             "controller": design.controller.name,
             "design_on": design.truth.name if design.truth is not None else None,
             "controller_rate_hz": float(context.controller_rate_hz),
             "input_design_class": context.input_name, "input_level": float(context.input_level)}
    return {
        "occupant": {"name": occ.name, "source": occ.source, "sha256": occ.sha256, "values": _values(context.human)},
        "seat": {"values": _values(context.seat), "actuator": _values(context.actuator),
                 "force_limit_n": float(context.force_limit_n), "stroke_limit_m": float(context.stroke_limit_m),
                 "sensor_noise": {k: float(v) for k, v in context.sensor_noise}},
        "input": design.input.name,
        "options": dict(design.controller.options),
        "provenance": {**provenance(), **study},
    }


def run_export(args) -> int:
    """Design one controller and write it as seat-controller JSON or C sources.

    Returns
    -------
    int
        0 on success (bad input raises InputError: exit status 2, nothing written).
    """
    from pathlib import Path

    from workbench.cli.output import emit

    from .export import DesignInfo, c_sources, export_figures, exportable_law, to_seat_json
    from .export.c_common import check_precision
    from .export.c_mpc_mcu import check_target
    from .export.seat_json import dumps_seat_json

    if args.format not in ("json", "c"):
        raise InputError(f"--format must be json or c, got {args.format!r}")
    check_precision(args.precision)
    check_target(args.target)
    if args.format == "json" and args.precision != "double":
        raise InputError("--precision applies to --format c only (JSON numbers are doubles)")
    if args.format == "json" and args.target != "pc":
        raise InputError("--target applies to --format c only")
    controller, context, design, spec = design_export(args)
    if args.format == "json":
        exportable_law(controller)  # refuse (an MPC) before building its C or the design block
    # What the export costs a board: its C (the JSON's law as C, for --format json), compiled and measured
    # before anything is written.
    files = c_sources(controller, args.precision, force_limit_n=float(context.force_limit_n), target=args.target)
    figures = export_figures(files)
    if args.format == "json":
        info = DesignInfo(args.family, spec.axis, float(context.force_limit_n),
                          _design_block(args, context, design, spec))
        outputs = {args.out: dumps_seat_json(to_seat_json(controller, info))}
    else:
        outputs = {str(Path(args.out) / name): text for name, text in files.items()}
    rate_hz = 1.0 / controller.sample_time_s
    doc = {"controller": design.controller.name, "family": args.family, "format": args.format,
           "precision": args.precision, "target": args.target, "controller_rate_hz": rate_hz, "written": list(outputs),
           "code_bytes": figures["code_bytes"], "ram_bytes": figures["ram_bytes"],
           "ops_per_step": figures["ops_per_step"], "measured": figures["measured"], "method": figures["method"]}
    if "ops" in figures:
        doc["ops"] = figures["ops"]
    how = "measured: " + figures["method"] if figures["measured"] else figures["method"]
    summary = (f"{design.controller.name} ({args.family}, {rate_hz:g} Hz): wrote {', '.join(outputs)}\n"
               f"  {'as C: ' if args.format == 'json' else ''}code {figures['code_bytes']} bytes, "
               f"RAM (static data) {figures['ram_bytes']} bytes ({how}); worst case "
               f"{figures['ops_per_step']} floating-point operations per step (counted)")

    def stage(out):
        for path, text in outputs.items():
            out.write_text(path, text)

    emit(doc, summary, args.json_path, indent=1, stage=stage, table_to_stderr=False)
    return 0
