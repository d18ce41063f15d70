"""benchmarks/shock_scoreboard.py's option handling: what a probe's ``--option`` gives the study, and its refusals."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from workbench.errors import InputError
from workbench.study import load_study

ROOT = Path(__file__).resolve().parents[1]


def _scoreboard():
    spec = importlib.util.spec_from_file_location("shock_scoreboard", ROOT / "benchmarks" / "shock_scoreboard.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_an_option_reaches_every_controller_of_that_name_and_only_those():
    sb = _scoreboard()
    options = sb.parse_options(["lqg:shock_fade=0.9", "lqg:endstop_guard=false", 'mpc:stroke_forecast="model"'])
    assert options == {"lqg": {"shock_fade": 0.9, "endstop_guard": False}, "mpc": {"stroke_forecast": "model"}}
    spec = load_study(ROOT / "studies" / "shocks.toml")
    changed = {c.name: c.options for c in sb.with_options(spec, options).controllers}
    before = {c.name: c.options for c in spec.controllers}
    assert changed["lqg"] == {**before["lqg"], "shock_fade": 0.9, "endstop_guard": False}
    assert changed["mpc"] == {**before["mpc"], "stroke_forecast": "model"}
    assert {k: v for k, v in changed.items() if k not in ("lqg", "mpc")} == \
        {k: v for k, v in before.items() if k not in ("lqg", "mpc")}
    sb.check_options([spec], options)  # known names and options: no error


@pytest.mark.parametrize("text", ["lqgshock_fade=0.9", "lqg:=0.9", "lqg:shock_fade=", ":shock_fade=1"])
def test_a_malformed_option_is_refused(text):
    with pytest.raises(ValueError, match="CONTROLLER:KEY=VALUE"):
        _scoreboard().parse_options([text])


@pytest.mark.parametrize("text, message", [("nobody:shock_fade=1", "no controller 'nobody'"),
                                           ("lqg:no_such_option=1", "unknown option 'no_such_option'")])
def test_an_unknown_controller_or_option_is_one_line(text, message):
    sb = _scoreboard()
    spec = load_study(ROOT / "studies" / "shocks.toml")
    with pytest.raises(InputError, match=message) as err:
        sb.check_options([spec], sb.parse_options([text]))
    assert "\n" not in str(err.value)


def test_the_command_refuses_bad_input_with_status_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "rows.json"
    assert _scoreboard().main(["--option", "lqg:no_such_option=1", "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and not out.exists()
