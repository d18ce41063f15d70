"""``workbench fit``: outputs, JSON schema, and bad input (exit 2, one line, nothing written)."""

from __future__ import annotations

import contextlib
import io
import json

import matplotlib.image
import numpy as np
import pytest

from workbench.cli.figures import FIGURE_DPI
from workbench.cli.main import main
from workbench.fitting.goodness_of_fit import CURVES
from workbench.fitting.identification import evaluate
from workbench.fitting.targets import load_targets
from workbench.human.parameter_files import resolve_parameter_file
from workbench.human.parameter_files import PAPER_PARAMETER_FILE, load_parameter_file
from workbench.data_files import DATA_DIR


def test_evaluate_paper_json(tmp_path, paper_file):
    out = tmp_path / "r.json"
    assert main(["fit", "--axis", "vertical", "--params", "paper", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert set(data) >= {"axis", "parameters", "gof", "seconds"}
    assert set(data["gof"]) == set(CURVES)
    expected = evaluate("vertical", paper_file.vertical).as_dict()
    assert data["gof"]["stht_mag"] == pytest.approx(expected["stht_mag"], abs=1e-12)
    assert 0.5 < data["gof"]["stht_mag"] < 1.0  # a fraction, not a percentage
    assert data["parameters"]["k41"] == 128198.6


def test_fore_aft_json_lists_masses(capsys):
    assert main(["fit", "--axis", "fore-aft", "--params", "default", "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"cb", "ct", "kb", "kt", "ln", "m1", "m2", "m3", "m4", "m5"} == set(data["parameters"])


@pytest.fixture(scope="module")
def default_fore_aft_fit(tmp_path_factory):
    """(out folder, JSON path, stdout) of ``workbench fit --axis fore-aft --no-progress --out DIR --json PATH``,
    run once: the default fore-and-aft fit that test_fit_writes_parameters_and_figure checks the outputs of and
    test_curve_weights_change_the_fit compares the weighted fit with (--out adds files, not another fit)."""
    tmp = tmp_path_factory.mktemp("fit_fore_aft")
    out_dir, js = tmp / "out", tmp / "fit.json"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        assert main(["fit", "--axis", "fore-aft", "--no-progress", "--out", str(out_dir), "--json", str(js)]) == 0
    return out_dir, js, stdout.getvalue()


@pytest.fixture(scope="module")
def seed7_fit(tmp_path_factory):
    """(JSON document, parameters.toml text) of ``workbench fit --axis fore-aft --no-progress --seed 7 --out DIR
    --json PATH``, run once: the first seeded fit of test_seed_reproducibility_and_custom_targets and the
    parameter file test_seed_is_recorded_in_the_parameter_file reads the seed in."""
    tmp = tmp_path_factory.mktemp("fit_seed7")
    with contextlib.redirect_stdout(io.StringIO()):
        data = _fit_json(tmp, "a.json", "--axis", "fore-aft", "--seed", "7", "--out", str(tmp / "out"))
    return data, (tmp / "out" / "parameters.toml").read_text()


def test_fit_writes_parameters_and_figure(default_fore_aft_fit):
    out_dir, js, printed = default_fore_aft_fit
    assert "paper Table 3" in printed and "this fit" in printed
    written = load_parameter_file(out_dir / "parameters.toml")
    data = json.loads(js.read_text())
    assert written.fore_aft.kb == pytest.approx(data["parameters"]["kb"], rel=1e-12)
    image = matplotlib.image.imread(out_dir / "fit.png")
    assert image.shape[:2] == (round(7 * FIGURE_DPI), round(13 * FIGURE_DPI))  # plot_fit: 13 x 7 in
    assert image[..., :3].std() > 0.05 and np.mean(image[..., :3].mean(axis=-1) < 0.5) > 0.005  # drawn
    # The printed table and the JSON report the same duration.
    assert f"seconds: {data['seconds']:.2f}" in printed
    assert sorted(p.name for p in out_dir.iterdir()) == ["fit.png", "parameters.toml"]  # no temp files left


def _run_bad(tmp_path, capsys, args):
    out_dir = tmp_path / "out"
    js = tmp_path / "r.json"
    rc = main(["fit", *args, "--out", str(out_dir), "--json", str(js)])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert err.startswith("error: ") and "\n" not in err
    assert not out_dir.exists() and not js.exists()
    return err


@pytest.mark.parametrize("edit, message", [
    (lambda L: [L[5].replace("stht_mag,", "")] + [",".join(r.split(",")[:1] + r.split(",")[2:]) for r in L[6:]],
     "missing column 'stht_mag'"),
    (lambda L: L[:8] + [L[8].replace("310", "x310")] + L[9:], "'x310' is not a number"),
    (lambda L: L[:8] + [L[8].replace("310", "NaN")] + L[9:], "not finite"),
    (lambda L: L[:7] + [L[8], L[7]] + L[9:], "frequencies must increase"),
    (lambda L: L[:8] + [L[8].replace(",60,", ",-60,")] + L[9:], "must not be negative"),
])
def test_bad_targets_table(tmp_path, capsys, edit, message):
    lines = (DATA_DIR / "gan2013_vertical_targets.csv").read_text().splitlines()
    bad = tmp_path / "targets.csv"
    bad.write_text("\n".join(edit(lines)) + "\n")
    err = _run_bad(tmp_path, capsys, ["--axis", "vertical", "--params", "paper", "--targets", str(bad)])
    assert message in err and str(bad) in err


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace('m3 = { value = 8.0, unit = "kg" }\n', ""), "missing key 'm3'"),
    (lambda s: s.replace("[vertical]\n", "[vertical]\nq1 = 2.0\n"), "unknown key 'q1'"),
    (lambda s: s.replace("m1 = { value = 10.0,", "m1 = { value = -10.0,"), "'m1' must be positive"),
    (lambda s: s.replace("k2 = { value = 5300.3,", "k2 = { value = 0.0,"), "'k2' must be positive"),
    (lambda s: s.replace("c3 = { value = 145.8,", "c3 = { value = -1,"), "'c3' must be positive"),
    (lambda s: s.replace("k1 = { value = 120123.3,", 'k1 = { value = "stiff",'), "'k1' must be a number"),
])
def test_bad_parameter_file(tmp_path, capsys, edit, message):
    bad = tmp_path / "params.toml"
    bad.write_text(edit(PAPER_PARAMETER_FILE.read_text()))
    err = _run_bad(tmp_path, capsys, ["--axis", "vertical", "--params", str(bad)])
    assert message in err and str(bad) in err


def test_missing_section_is_reported(tmp_path, capsys):
    text = PAPER_PARAMETER_FILE.read_text()
    bad = tmp_path / "vertical_only.toml"
    bad.write_text(text[: text.index("[fore_aft]")])
    err = _run_bad(tmp_path, capsys, ["--axis", "fore-aft", "--params", str(bad)])
    assert "no [fore_aft] section" in err


def test_console_script_exit_status_and_no_traceback(tmp_path, capsys):
    """A bad parameter file: exit 2 and a single stderr line, no traceback.  In this process (``main``, what
    the console script returns as its exit status): the same command through a real process, its exit
    status and stderr, is tests/test_cli_outputs.py::test_console_script_write_failure_has_no_traceback."""
    bad = tmp_path / "p.toml"
    bad.write_text("[vertical]\nm1 = 0\n")
    assert main(["fit", "--params", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and "Traceback" not in err


def test_curve_weights_change_the_fit(tmp_path, capsys, default_fore_aft_fit):
    """Weighting the DPMI phase heavily lifts it above the default fit's value."""
    plain, heavy = default_fore_aft_fit[1], tmp_path / "heavy.json"
    assert main(["fit", "--axis", "fore-aft", "--no-progress", "--weight", "dpmi_phase=20",
                 "--json", str(heavy)]) == 0
    g_plain = json.loads(plain.read_text())["gof"]
    g_heavy = json.loads(heavy.read_text())["gof"]
    assert g_heavy["dpmi_phase"] > g_plain["dpmi_phase"] + 0.005


@pytest.mark.parametrize("weight, message", [
    ("stht=2", "expected CURVE=W"),
    ("apm_mag=heavy", "'heavy' is not a number"),
    ("apm_mag=-1", "non-negative"),
])
def test_bad_weights(tmp_path, capsys, weight, message):
    err = _run_bad(tmp_path, capsys, ["--axis", "fore-aft", "--no-progress", "--weight", weight])
    assert message in err


def _fit_json(tmp_path, name, *args):
    path = tmp_path / name
    assert main(["fit", "--no-progress", *args, "--json", str(path)]) == 0
    return json.loads(path.read_text())


def test_seed_reproducibility_and_custom_targets(tmp_path, capsys, seed7_fit):
    """Same seed, same fit; a --targets copy of the paper's table fits exactly like the paper's."""
    copy = tmp_path / "targets.csv"
    copy.write_text((DATA_DIR / "gan2013_fore_aft_targets.csv").read_text())
    a = seed7_fit[0]  # with --out as well: the same fit
    b = _fit_json(tmp_path, "b.json", "--axis", "fore-aft", "--seed", "7")
    c = _fit_json(tmp_path, "c.json", "--axis", "fore-aft", "--seed", "7", "--targets", str(copy))
    for key, value in a["parameters"].items():
        assert b["parameters"][key] == value
        assert c["parameters"][key] == pytest.approx(value, rel=1e-12)
    assert c["gof"] == pytest.approx(a["gof"], rel=1e-12)
    capsys.readouterr()


def test_seed_is_recorded_in_the_parameter_file(seed7_fit):
    # seed 7 (it was 11): any seed other than the default 2013 is the same check
    assert "seed = 7" in seed7_fit[1] and "seed = 2013" not in seed7_fit[1]


def test_evaluate_against_custom_targets(tmp_path, capsys, paper_file):
    """--params with --targets: the GOF is against the given table, not the paper's."""
    lines = (DATA_DIR / "gan2013_fore_aft_targets.csv").read_text().splitlines()
    head = [i for i, line in enumerate(lines) if line.startswith("frequency_hz")][0]
    scaled = lines[:head + 1]
    for row in lines[head + 1:]:
        cells = row.split(",")
        cells[5] = f"{1.2 * float(cells[5]):g}"  # apparent mass magnitude x 1.2
        scaled.append(",".join(cells))
    path = tmp_path / "scaled.csv"
    path.write_text("\n".join(scaled) + "\n")
    data = _fit_json_eval(tmp_path, ["--axis", "fore-aft", "--params", "paper", "--targets", str(path)])
    expected = evaluate("fore-aft", paper_file.fore_aft, load_targets(path)).as_dict()
    paper = evaluate("fore-aft", paper_file.fore_aft).as_dict()
    assert data["gof"]["apm_mag"] == pytest.approx(expected["apm_mag"], abs=1e-12)
    assert abs(expected["apm_mag"] - paper["apm_mag"]) > 0.01  # the scaled table is a different target
    assert data["gof"]["stht_mag"] == pytest.approx(paper["stht_mag"], abs=1e-12)  # unscaled curve


def _fit_json_eval(tmp_path, args):
    path = tmp_path / "eval.json"
    assert main(["fit", *args, "--json", str(path)]) == 0
    return json.loads(path.read_text())


def test_fore_aft_extended_through_the_cli(tmp_path, capsys):
    """Evaluate the committed extended set, then fit it: both agree with the library."""
    default = resolve_parameter_file("default").require("fore_aft_extended")
    data = _fit_json_eval(tmp_path, ["--axis", "fore-aft-extended", "--params", "default"])
    expected = evaluate("fore-aft-extended", default).as_dict()
    assert data["gof"] == pytest.approx(expected, abs=1e-12)
    out_dir = tmp_path / "out"
    fitted = _fit_json(tmp_path, "x.json", "--axis", "fore-aft-extended", "--out", str(out_dir))
    written = load_parameter_file(out_dir / "parameters.toml").require("fore_aft_extended")
    assert evaluate("fore-aft-extended", written).as_dict() == pytest.approx(fitted["gof"], abs=1e-9)
