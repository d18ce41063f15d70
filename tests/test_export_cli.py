"""``workbench control export``: it designs as a study does, writes JSON or C, and refuses bad input.

A refusal is always: exit status 2, one ``error:`` line on stderr, and not one
new file under the test's folder.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from workbench.cli.main import main
from workbench.study.cases import expand_cases
from workbench.study.occupants import resolve_occupants
from workbench.study.runner import _design
from workbench.study.schema import load_study
from workbench.study.setup import study_setup

from controllers.cli import default_rate_hz, parse_option
from controllers.export.c_common import find_compiler

STUDIES = Path(__file__).resolve().parents[1] / "studies"


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _refused(tmp_path, capsys, argv, *fragments):
    before = _tree(tmp_path)
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "error: " in err and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err
    assert _tree(tmp_path) == before
    return err


def test_json_export_of_the_default_lqg(tmp_path, capsys):
    out = tmp_path / "lqg.json"
    # the default lqg has the end-stop guard (issue 23), which the version-1 JSON refuses: off here
    assert main(["control", "export", "lqg", "--input", "EM1", "--option", "stroke_weight=2.0", "--option", "endstop_guard=false",
                 "--format", "json", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert list(doc)[:7] == ["format", "version", "family", "axis", "sample_time_s", "measurements",
                             "force_limit_n"]
    assert (doc["family"], doc["sample_time_s"], doc["force_limit_n"]) == ("lqg", 0.002, 1000.0)
    design = doc["design"]
    assert list(design) == ["occupant", "seat", "input", "options", "provenance"]
    assert design["options"] == {"stroke_weight": 2.0, "endstop_guard": False} and design["input"] == "EM1"
    assert design["seat"]["values"]["ks"] == 6662.0 and design["occupant"]["name"] == "fitted"
    assert "git_commit" in design["provenance"] and "version_numpy" in design["provenance"]


def test_study_entry_is_designed_as_the_study_designs_it(tmp_path):
    """closing_the_loop's ``lqg-redesigned`` (designed on the diagnosed truth: actuator lag, delay): the
    exported law is the one the study's own design step makes, to the last bit."""
    study = STUDIES / "closing_the_loop.toml"
    out = tmp_path / "lqg.json"
    # the study's lqg has the end-stop guard (issue 23), which the JSON refuses: off by --option, which leaves
    # the law (the guard sits after it) as the study designs it
    assert main(["control", "export", "lqg", "--study", str(study), "--controller", "lqg-redesigned",
                 "--option", "endstop_guard=false", "--format", "json", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    spec = load_study(study)
    setup = study_setup(spec)
    designs, _ = expand_cases(spec, resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path))
    design = next(d for d in designs if d.controller.name == "lqg-redesigned")
    ctrl, error, _ = _design(setup, design)
    assert error is None
    law = ctrl.small_signal_law()
    assert np.array_equal(np.asarray(doc["A"]), law.a) and np.array_equal(np.asarray(doc["D"]), law.d)
    assert np.array_equal(np.asarray(doc["E"])[:, 0], law.antiwindup)
    assert doc["design"]["provenance"]["design_on"] == "diagnosed"
    assert doc["design"]["seat"]["actuator"]["model"] == "DelayedActuator"
    assert doc["design"]["provenance"]["study_sha256"] == spec.sha256


def test_c_export_writes_the_api_and_compiles(tmp_path):
    out = tmp_path / "c"
    assert main(["control", "export", "skyhook", "--format", "c", "--precision", "single",
                 "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["seat_controller.c", "seat_controller.h"]
    header = (out / "seat_controller.h").read_text()
    # NY 3: the skyhook reads seat_acc and, for the end-stop guard (on by default since issue 23), the stroke and
    # (its floor credit, issue 23's ninth shock pass) the floor acceleration
    for line in ("#define SEAT_CTRL_NY 3", "extern const char *const seat_ctrl_measurements[SEAT_CTRL_NY];",
                 "extern const double seat_ctrl_sample_time_s;", "void seat_ctrl_reset(void);",
                 "double seat_ctrl_step(const double y[SEAT_CTRL_NY]);"):
        assert line in header
    assert "typedef float real_t;" in (out / "seat_controller.c").read_text()
    if find_compiler() is None:
        if os.environ.get("CI"):
            pytest.fail("no C compiler on a CI machine (.ci/run installs one)")
        pytest.skip("no C compiler: the generated text was checked, not compiled")
    run = subprocess.run([find_compiler(), "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-c",
                          "seat_controller.c"], cwd=out, capture_output=True, text=True)
    assert run.returncode == 0 and run.stderr == "", run.stderr


def _c_constants(folder: Path) -> tuple[float, int | None]:
    """``seat_ctrl_sample_time_s`` of an exported C controller and its MPC horizon (``NH``; None for a law)."""
    import re

    text = (folder / "seat_controller.c").read_text()
    ts = float(re.search(r"seat_ctrl_sample_time_s = ([^;]+);", text).group(1))
    nh = re.search(r"#define NH (\d+)", text)
    return ts, None if nh is None else int(nh.group(1))


def test_default_rates_come_from_the_families():
    """The MPC factories declare 500 Hz (controllers.mpc.DEFAULT_RATE_HZ), the linear ones nothing: 500 Hz.

    Moved from 250 Hz (issue 23): at 250 Hz the MPC's law (= the 250 Hz LQG's with no row active) was
    1.15-1.28x the 500 Hz LQG's seat VDV on the shocks; at the LQG's rate the two are equal (docs/controllers.md,
    "Shocks").  The MPC factories still declare their rate, so a family's default stays its own."""
    from controllers.mpc import DEFAULT_RATE_HZ
    from workbench import plugins

    assert DEFAULT_RATE_HZ == 500.0
    for family in ("mpc-osqp", "mpc-casadi", "mpc-casadi-nlp"):
        assert plugins.controller_factory(family).default_rate_hz == 500.0
        assert default_rate_hz(family) == 500.0
    for family in ("passive", "skyhook", "lqg", "lqr"):
        assert plugins.controller_factory(family).default_rate_hz is None
        assert default_rate_hz(family) == 500.0


def test_help_states_the_default_rates(capsys):
    """``export --help`` names the rates default_rate_hz really gives (500 Hz for the MPCs since issue 23, 500 Hz
    else)."""
    with pytest.raises(SystemExit):
        main(["control", "export", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"({default_rate_hz('mpc-osqp'):g} Hz for mpc-osqp and mpc-casadi)" in text
    assert f"else {default_rate_hz('lqg'):g} Hz" in text and "100 Hz" not in text


def test_export_figures_as_json(tmp_path, capsys):
    """``--json -``: code_bytes, ram_bytes, ops_per_step on stdout (nothing else there); ``--json PATH`` the same
    document in a file, beside the printed lines.  The skyhook is a one-state law reading one signal
    (nx = ny = 1): the guard 4 ny + 2, u = C x + D y 2 (nx + ny), the clip 2, w = cmd - u 1 and the state
    update nx (2 nx + 2 ny + 2): 19, with the end-stop guard off (with it, ny = 2 and ENDSTOP_OPS = 67 more)."""
    out = tmp_path / "sky"
    assert main(["control", "export", "skyhook", "--option", "endstop_guard=false", "--format", "c", "--out", str(out), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"code_bytes", "ram_bytes", "ops_per_step", "measured", "method"} <= set(doc)
    assert doc["ops_per_step"] == (4 + 2) + 2 * 2 + 2 + 1 + (2 + 2 + 2) == 19
    if find_compiler() is not None:
        assert doc["measured"] and 0 < doc["code_bytes"] < 4096 and 0 < doc["ram_bytes"] < 256
    path = tmp_path / "fig.json"
    assert main(["control", "export", "skyhook", "--option", "endstop_guard=false", "--format", "json", "--out", str(tmp_path / "sky.json"),
                 "--json", str(path)]) == 0
    printed = capsys.readouterr().out
    assert "as C: code" in printed and "operations per step" in printed
    assert json.loads(path.read_text())["ops_per_step"] == doc["ops_per_step"]


def test_rate_defaults_and_option(tmp_path):
    """Sample time = 1 / rate, recorded in the JSON (sample_time_s, provenance) and in the C constant: linear
    families at 500 Hz, the MPC at 500 Hz too (250 Hz before issue 23's rate change, 0.004 s) unless
    --controller-rate-hz says otherwise.  The MPC's default horizon is ACTIVE_HORIZON_S = 0.05 s since issue 23's
    tenth shock pass (25 steps at 500 Hz, 10 at 200 Hz; 0.084 s, 42 and 17, from its sixth pass; 0.05 s before it;
    0.25 s, 63 at 250 Hz and 50 at 200 Hz before issue 23: the long horizon let the stationary floor model's forecast
    drive the first move on shocks, docs/controllers.md "Shocks").  The JSON exports turn the end-stop guard off (the JSON refuses it)."""
    for family, rate, ts in (("lqg", None, 0.002), ("skyhook", None, 0.002), ("lqg", 250.0, 0.004)):
        out = tmp_path / f"{family}-{rate}.json"
        extra = [] if rate is None else ["--controller-rate-hz", f"{rate:g}"]
        assert main(["control", "export", family, *extra, "--option", "endstop_guard=false", "--format", "json", "--out", str(out)]) == 0
        doc = json.loads(out.read_text())
        assert doc["sample_time_s"] == ts
        assert doc["design"]["provenance"]["controller_rate_hz"] == 1.0 / ts
    for rate, ts, horizon in ((None, 0.002, 25), (200.0, 0.005, 10)):
        out = tmp_path / f"mpc-{rate}"
        extra = [] if rate is None else ["--controller-rate-hz", f"{rate:g}"]
        assert main(["control", "export", "mpc-osqp", *extra, "--format", "c", "--out", str(out)]) == 0
        assert _c_constants(out) == (ts, horizon)
    out = tmp_path / "lqg-c"
    assert main(["control", "export", "lqg", "--format", "c", "--out", str(out)]) == 0
    assert _c_constants(out) == (0.002, None)


def test_study_rate_is_the_entry_rate(tmp_path):
    """--study: the entry's controller_rate_hz (passive_vs_active's mpc: 500 Hz since issue 23, 250 Hz before; its
    lqg: the study's 500 Hz);
    --controller-rate-hz overrides it with a whole fraction of the study's rate."""
    study = str(STUDIES / "passive_vs_active.toml")
    out = tmp_path / "mpc"
    assert main(["control", "export", "mpc-osqp", "--study", study, "--controller", "mpc", "--format", "c",
                 "--out", str(out)]) == 0
    assert _c_constants(out) == (0.002, 25)  # 0.05 s (ACTIVE_HORIZON_S) at 500 Hz since issue 23's tenth pass (42 before)
    for rate, ts in ((None, 0.002), (250.0, 0.004)):
        path = tmp_path / f"lqg-{rate}.json"
        extra = [] if rate is None else ["--controller-rate-hz", f"{rate:g}"]
        assert main(["control", "export", "lqg", "--study", study, "--controller", "lqg", *extra,
                     "--option", "endstop_guard=false", "--format", "json", "--out", str(path)]) == 0
        doc = json.loads(path.read_text())
        assert doc["sample_time_s"] == ts and doc["design"]["provenance"]["controller_rate_hz"] == 1.0 / ts


def test_option_values_parse_as_toml():
    assert parse_option("stroke_weight=2e3") == ("stroke_weight", 2000.0)
    assert parse_option("horizon=25") == ("horizon", 25)
    assert parse_option("flag=true") == ("flag", True)
    assert parse_option("name=fast") == ("name", "fast")  # not TOML: a string
    assert parse_option('name="fast"') == ("name", "fast")


BAD = {
    "lqr-json": (["lqr", "--format", "json", "--out", "{d}/x.json"], "plant state, which a seat cannot measure"),
    "lqr-c": (["lqr", "--format", "c", "--out", "{d}/c"], "plant state, which a seat cannot measure"),
    "unknown-family": (["lqq", "--format", "json", "--out", "{d}/x.json"], "unknown controller 'lqq'"),
    "unknown-option": (["lqg", "--option", "stroke_wieght=1", "--format", "json", "--out", "{d}/x.json"],
                       "stroke_wieght"),
    "bad-option": (["lqg", "--option", "stroke_weight", "--format", "json", "--out", "{d}/x.json"],
                   "expected KEY=VALUE"),
    "unknown-format": (["lqg", "--format", "yaml", "--out", "{d}/x.yaml"], "--format must be json or c"),
    "precision": (["lqg", "--format", "c", "--precision", "half", "--out", "{d}/c"],
                  "--precision must be double or single"),
    "unwritable": (["passive", "--format", "json", "--out", "/sys/x.json"], "cannot write"),
    "unwritable-c": (["passive", "--format", "c", "--out", "{d}/a_file.txt/c"], "cannot write"),
    "c-out-is-a-file": (["passive", "--format", "c", "--out", "{d}/a_file.txt"], "is not a folder"),
    "study-without-controller": (["lqg", "--study", "{studies}/passive_vs_active.toml", "--format", "json",
                                  "--out", "{d}/x.json"], "--study needs --controller"),
    "controller-without-study": (["lqg", "--controller", "lqg", "--format", "json", "--out", "{d}/x.json"],
                                 "give --study"),
    "unknown-label": (["lqg", "--study", "{studies}/passive_vs_active.toml", "--controller", "lqg2",
                       "--format", "json", "--out", "{d}/x.json"], "no controller labelled 'lqg2'"),
    "family-mismatch": (["skyhook", "--study", "{studies}/passive_vs_active.toml", "--controller", "lqg",
                         "--format", "json", "--out", "{d}/x.json"], "is a 'lqg', not 'skyhook'"),
    "unknown-input": (["lqg", "--study", "{studies}/passive_vs_active.toml", "--controller", "lqg",
                       "--input", "EM6", "--format", "json", "--out", "{d}/x.json"], "no input named 'EM6'"),
    "bad-class": (["lqg", "--input", "EM12", "--format", "json", "--out", "{d}/x.json"],
                  "--input: unknown ISO 7096 class 'EM12' (valid: EM1, "),
    "rate-zero": (["lqg", "--controller-rate-hz", "0", "--format", "json", "--out", "{d}/x.json"],
                  "--controller-rate-hz must be a positive number of Hz"),
    "rate-nan": (["lqg", "--controller-rate-hz", "nan", "--format", "json", "--out", "{d}/x.json"],
                 "--controller-rate-hz must be a positive number of Hz"),
    "rate-not-a-fraction": (["lqg", "--study", "{studies}/passive_vs_active.toml", "--controller", "lqg",
                             "--controller-rate-hz", "300", "--format", "json", "--out", "{d}/x.json"],
                            "not a whole fraction of the study's 500 Hz"),
    "mpc-json": (["mpc-osqp", "--study", "{studies}/passive_vs_active.toml", "--controller", "mpc",
                  "--format", "json", "--out", "{d}/x.json"], "use --format c"),
    # said as what it is: before, "no linear law to export as JSON (an MPC ...: use --format c)" to a C export
    "semi-active-c": (["semi-mpc", "--study", "{studies}/shocks.toml", "--controller", "semi-mpc", "--input",
                       "pulse", "--format", "c", "--out", "{d}/c"],
                      "controller 'semi-mpc' commands a damper coefficient (a semi-active family): the export writes "
                      "force laws only, as JSON or C"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, case):
    (tmp_path / "a_file.txt").write_text("keep")
    argv, fragment = BAD[case]
    argv = [a.replace("{d}", str(tmp_path)).replace("{studies}", str(STUDIES)) for a in argv]
    _refused(tmp_path, capsys, ["control", "export", *argv], fragment)


def test_an_unknown_input_class_names_the_option(tmp_path, capsys):
    """`control export` and `control front` take an ISO 7096 class as --input: an unknown one is named as the
    option (the generator's own message, "ISO 7096 class: unknown class 'EM99'", named neither command nor
    option)."""
    for argv in (["control", "export", "lqg", "--input", "EM99", "--format", "c", "--out", str(tmp_path / "c")],
                 ["control", "front", "--input", "em99", "--json", "-"]):
        err = _refused(tmp_path, capsys, argv)
        assert err.startswith("error: --input: unknown ISO 7096 class ") and "(valid: EM1, EM2" in err
