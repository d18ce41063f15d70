"""``workbench rig simulate CONFIG --effect NAME:param=value ... --out CASE_DIR``: record a virtual case.

The config is a virtual-rig TOML (:mod:`workbench.rig.virtual`); ``--effect``
adds unmodelled effects (:mod:`workbench.rig.effects`).  Runs naming a
controller other than ``passive`` get it from the controller entry points
(:func:`workbench.plugins.controller_factory`), designed on the rig's nominal
occupant, seat and actuator.  All runs are written or none.  A run that
diverges is stopped at the simulator's divergence bound and written marked
``"status": "unstable"`` (see :mod:`workbench.rig.virtual`); the command says
which.
"""

from __future__ import annotations

import argparse

__all__ = ["add_parser", "run_simulate", "resolve_controller"]

#: The effects ``--effect`` takes, in :data:`workbench.rig.effects.EFFECTS`' order: kept here so that
#: ``workbench rig --help`` imports no rig module (nor numpy, python-control, CasADi ...); a test holds
#: them equal.
EFFECT_NAMES = ("actuator-lag", "suspension-friction", "end-stop", "occupant-softening", "occupant-mass",
                "cushion-hardening", "backrest-contact")


def add_parser(subparsers) -> None:
    """Register ``rig simulate``."""
    p = subparsers.add_parser("rig", help="the virtual rig: record rig logs with unmodelled effects")
    sub = p.add_subparsers(dest="rig_command", required=True)
    s = sub.add_parser("simulate", help="record a case of rig logs from a virtual-rig config",
                       description="Simulate every run of CONFIG on the virtual rig and write NAME.csv + "
                                   "NAME.json per run into CASE_DIR.")
    s.add_argument("config", metavar="CONFIG", help="virtual-rig TOML (rig sections plus [virtual])")
    s.add_argument("--effect", action="append", default=[], metavar="NAME:param=value,...",
                   help=f"unmodelled effect, repeatable; one of {', '.join(EFFECT_NAMES)}")
    s.add_argument("--out", required=True, metavar="CASE_DIR", help="case folder to write")
    s.add_argument("--seed", type=int, default=None, help="base seed (overrides the config's)")
    s.set_defaults(run=run_simulate)


def resolve_controller(name: str, rig, force_limit_n: float = 1000.0):
    """A controller for ``rig`` from the entry point ``name``, designed on the nominal rig and its actuator's
    force limit (``[virtual] force_limit_n``: a controller designed for 1000 N on a 300 N rig commanded 1000 N,
    and its guard braked with force the rig did not deliver)."""
    from workbench.plugins import controller_factory
    from workbench.seat.design_context import DesignContext

    from workbench.simulation.interface import COMMAND_DAMPER, COMMAND_FORCE, check_command_fits

    factory = controller_factory(name)
    command = getattr(factory, "command", COMMAND_FORCE)
    # Refused before the design: a semi-active family needs the rig's damper, an active one cannot drive it.
    check_command_fits(name, command, rig.semi_active is not None)
    semi = rig.semi_active if command == COMMAND_DAMPER else None
    context = DesignContext(axis=rig.axis, human=rig.human, seat=rig.seat, actuator=rig.actuator,
                            controller_rate_hz=rig.controller_rate_hz, semi_active=semi, force_limit_n=force_limit_n)
    return factory(context)


def run_simulate(args: argparse.Namespace) -> int:
    """Simulate and write the case."""
    from dataclasses import replace

    from workbench.fileio import OutputSet
    from workbench.rig.effects import parse_effect
    from workbench.rig.virtual import load_virtual_rig, simulate_case, write_case

    from workbench.errors import InputError

    if args.seed is not None and args.seed < 0:  # numpy's generators take no negative seed (a traceback before)
        raise InputError(f"--seed: must be a whole number >= 0, got {args.seed}")
    effects = [parse_effect(text) for text in args.effect]
    config = load_virtual_rig(args.config, extra_effects=effects, controller_resolver=resolve_controller)
    if args.seed is not None:
        config = replace(config, seed=args.seed)
    records = simulate_case(config)
    with OutputSet() as out:
        names = write_case(out, args.out, config, records)
    label = ", ".join(e.name for e in config.effects) or "no effect"
    print(f"wrote {len(names)} runs ({label}) to {args.out}: {', '.join(names)}")
    for spec, cols in records:
        if "divergence" in cols:
            print(f"{spec.name}: unstable ({cols['divergence'].describe()}); its sidecar says "
                  f"\"status\": \"unstable\" and its CSV ends there")
    return 0
