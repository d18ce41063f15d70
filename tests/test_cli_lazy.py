"""``workbench --help`` lists every subcommand without importing any (issue 24): the help texts kept in
``workbench.cli.main.SUBCOMMANDS`` are the ones the modules register, and a subcommand's parser is built
in full only when that subcommand runs."""

from __future__ import annotations

import subprocess
import sys

import pytest

from workbench.cli import main as cli_main


def _choices(parser):
    action = next(a for a in parser._actions if a.dest == "command")  # argparse's subparsers action
    return action, {c.dest: c.help for c in action._choices_actions}


def test_kept_help_texts_are_the_modules_own():
    _, full = _choices(cli_main.build_parser())
    _, listed = _choices(cli_main.build_parser(only=""))
    assert set(full) == set(listed)
    for name, text in cli_main.SUBCOMMANDS.items():
        assert full[name] == text == listed[name], name


def test_one_subcommand_in_full_the_others_listed():
    action, _ = _choices(cli_main.build_parser(only="iso"))
    assert "evaluate" in action.choices["iso"].format_help()
    assert action.choices["fit"].format_help().count("--axis") == 0  # listed only: no arguments
    args = cli_main.build_parser(only="iso").parse_args(["iso", "evaluate", "x.csv", "--column", "a"])
    assert args.command == "iso"


def test_help_imports_no_subcommand():
    code = ("import sys; from workbench.cli.main import build_parser; build_parser(only=''); "
            "print(sorted(m for m in ('control', 'casadi', 'scipy', 'matplotlib', 'numpy', 'workbench.fitting', "
            "'controllers', 'workbench.cli.fit') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_command_of_argv():
    assert cli_main._command_of(["--help"]) == ""
    assert cli_main._command_of(["study", "run", "x.toml"]) == "study"
    assert cli_main._command_of([]) == ""


#: What ``--help`` must not import (issue 24): each costs seconds, and only a subcommand that runs needs it.
HEAVY_MODULES = ("control", "scipy", "scipy.signal", "matplotlib", "casadi", "osqp", "numba", "numpy")

#: Every ``--help`` of the workbench's own subcommands, down to their actions.
HELP_ARGVS = [[], ["fit"], ["iso"], ["iso", "evaluate"], ["seat"], ["seat", "design"], ["seat", "bode"],
              ["study"], ["study", "run"], ["study", "bounds"], ["study", "tune"], ["study", "list"],
              ["rig"], ["rig", "simulate"], ["diagnose"],
              # the controllers' subcommand (an entry point of the seat_workbench.commands group)
              ["control"], ["control", "front"], ["control", "export"]]


def test_help_argvs_cover_every_workbench_subcommand():
    action, _ = _choices(cli_main.build_parser())
    listed = {tuple(a) for a in HELP_ARGVS}
    for name in cli_main.SUBCOMMANDS:
        assert (name,) in listed, name
        for sub_action in action.choices[name]._actions:
            for sub in getattr(sub_action, "_name_parser_map", {}):
                assert (name, sub) in listed, (name, sub)


def test_help_imports_no_heavy_module():
    """Every ``--help`` of HELP_ARGVS, in turn in one fresh interpreter, exits 0 with the usage and has imported
    none of HEAVY_MODULES after it (a module, once imported, stays: the first ``--help`` that imports one is
    the one named)."""
    import json

    code = ("import contextlib, io, json, sys\n"
            "from workbench.cli.main import main\n"
            "seen = []\n"
            f"for argv in {HELP_ARGVS!r}:\n"
            "    with contextlib.redirect_stdout(io.StringIO()) as text:\n"
            "        try:\n"
            "            main(argv + ['--help'])\n"
            "            code = None\n"
            "        except SystemExit as exc:\n"
            "            code = exc.code\n"
            f"    heavy = sorted(m for m in {HEAVY_MODULES!r} if m in sys.modules)\n"
            "    seen.append([argv, code, 'usage: workbench' in text.getvalue(), heavy])\n"
            "print(json.dumps(seen))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    seen = json.loads(out)
    assert [argv for argv, *_ in seen] == HELP_ARGVS
    for argv, code, usage, heavy in seen:
        assert code == 0 and usage, argv
        assert heavy == [], argv


def test_kept_choices_are_the_libraries():
    from workbench.cli import fit as cli_fit
    from workbench.cli import iso as cli_iso
    from workbench.cli import rig as cli_rig
    from workbench.fitting.identification import AXES
    from workbench.iso.spine import DEFAULT_SHOCK_EXPOSURE, SEXES
    from workbench.rig.effects import EFFECTS

    assert cli_fit.AXIS_CHOICES == tuple(AXES)
    assert cli_iso.SEX_CHOICES == tuple(SEXES)
    assert (cli_iso.DEFAULT_START_AGE_Y, cli_iso.DEFAULT_YEARS, cli_iso.DEFAULT_DAYS_PER_YEAR) == (
        DEFAULT_SHOCK_EXPOSURE.start_age_y, DEFAULT_SHOCK_EXPOSURE.years, DEFAULT_SHOCK_EXPOSURE.days_per_year)
    assert cli_rig.EFFECT_NAMES == tuple(EFFECTS)


def test_python_m_workbench_is_the_script(capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main.main(["iso", "--help"])
    assert exc.value.code == 0
    expected = capsys.readouterr().out
    run = subprocess.run([sys.executable, "-m", "workbench", "iso", "--help"], capture_output=True, text=True)
    assert (run.returncode, run.stdout) == (0, expected)
    bad = subprocess.run([sys.executable, "-m", "workbench", "iso", "evaluate", "no-such-file.csv", "--column", "a"],
                         capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr.startswith("error: no-such-file.csv") and "Traceback" not in bad.stderr, bad.stderr


def test_control_help_states_the_libraries_defaults():
    """``control``'s parser reads the axes and rates from workbench.defaults; they are the ones the design
    context, the rig loader, the study schema and the MPC families use."""
    from controllers.mpc import DEFAULT_RATE_HZ
    from workbench import defaults
    from workbench.rig import description
    from workbench.seat import design_context
    from workbench.study.schema import StudySpec

    assert design_context.AXES is description.AXES is defaults.AXES == ("vertical", "fore-aft")
    assert DEFAULT_RATE_HZ == StudySpec.controller_rate_hz == defaults.CONTROLLER_RATE_HZ == 500.0
    action, _ = _choices(cli_main.build_parser(only="control"))
    export = action.choices["control"]._subparsers._group_actions[0].choices["export"]
    assert f"{defaults.CONTROLLER_RATE_HZ:g} Hz for mpc-osqp" in " ".join(export.format_help().split())


def test_controllers_package_names_resolve_to_their_modules():
    """The package imports its public names on first use: each is the object its module defines (and the
    functions ``front`` and ``design_model`` stay functions once their submodules are imported)."""
    import importlib
    import inspect

    import controllers
    import controllers.design_model
    import controllers.front

    for name in controllers.__all__:
        source = controllers._SOURCES[name]
        assert getattr(controllers, name) is getattr(importlib.import_module(source, "controllers"), name), name
    assert inspect.isfunction(controllers.front) and inspect.isfunction(controllers.design_model)
    assert set(controllers.__all__) <= set(dir(controllers))
    with pytest.raises(AttributeError):
        controllers.no_such_name  # noqa: B018
