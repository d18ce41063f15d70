"""benchmarks/guard_replay.py: the guard's arithmetic, step by step, reproduces the study's own command."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.cli.main import main as workbench

from repo_scripts import script_module

STUDY = """
[study]
name = "replay"
axis = "vertical"
duration_s = 1.5
seed = 1
controller_rate_hz = 500.0
floor_rate_hz = 250.0
front_points = 0

[[occupants]]
name = "fitted"
parameters = "default"

[seat]
force_limit_n = 1000.0
stroke_limit_m = 0.05

[[inputs]]
name = "pulse"
kind = "shock"
peak_mps2 = 20.0
pulse_s = 0.04
start_s = 0.5

[[truths]]
name = "ideal"

[[controllers]]
name = "passive"

[[controllers]]
name = "lqg"
"""


def _replay_module():
    return script_module("benchmarks/guard_replay.py")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("replay")
    (folder / "s.toml").write_text(STUDY)
    assert workbench(["study", "run", str(folder / "s.toml"), "--out", str(folder / "out"), "--workers", "1"]) == 0
    return folder


def test_the_replay_is_the_recorded_command(run):
    # Exact sensors (the ideal truth): the guard's functions one by one give the study's force command to
    # rounding (the CSV holds 7 significant digits: 1e-3 N at 1 kN), and the guard acts on this pulse
    # (the output differs from the law's faded force somewhere).
    from workbench.study import load_study

    r = _replay_module().replay(load_study(run / "s.toml"), run / "out", "pulse", "ideal", "lqg")
    assert np.max(np.abs(r["out_n"] - r["recorded_n"])) <= 1e-3
    assert np.max(np.abs(r["out_n"] - r["faded_n"])) > 10.0
    assert np.all(np.diff(r["vdv4"]) >= 0) and r["vdv4"][-1] > 0


@pytest.mark.parametrize("argv, match", [(["--controller", "passive"], "not a linear law with the end-stop guard"),
                                         (["--controller", "nobody"], "no case with a time series")])
def test_bad_input_is_one_line_exit_2(run, capsys, argv, match):
    base = [str(run / "s.toml"), str(run / "out"), "--input", "pulse", "--truth", "ideal"]
    assert _replay_module().main(base + argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and match in err
