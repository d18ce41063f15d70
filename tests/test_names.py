"""Any name a file system allows works: rig simulate -> diagnose, studies, python-control system names.

Run, rig, study, occupant, input and controller names are labels; python-control
gets :func:`workbench.naming.system_name` of them, files keep them as they are.
"""

from __future__ import annotations

import json
import tempfile
import unicodedata
from dataclasses import replace
from pathlib import Path

import control
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import study_fakes
from test_rig_cases import nominal_rig
from workbench.cli.main import main
from workbench.errors import InputError
from workbench.fileio import OutputSet
from workbench.naming import file_stem, slug, system_name, unique_slugs
from workbench.rig.candidates import CANDIDATES
from workbench.rig.diagnosis import diagnose
from workbench.rig.log import read_case, write_run
from workbench.rig.report import html_report
from workbench.report.document import report_metrics
from workbench.rig.virtual import RunSpec, VirtualRigConfig, as_run_logs, simulate_case, write_case
from workbench.study.runner import run_study
from workbench.study.schema import load_study

VERDICTS = {"none", "unexplained", *CANDIDATES}
# Letters of several scripts, digits, and the punctuation python-control or a file name treats specially.
ALPHABET = "aZé0123456789.-_ ßøЖñ$[]:"
# The issue's four names, and a rig name with the same troubles.
ISSUE_NAMES = ("passive-0.5", "run 2", "vitesse é", "3rd")
RIG_NAME = "rig v1.2 é"
# 3 passive EM1 runs of 8 s (two 4 s spectral segments each): the diagnosis needs several runs, not long ones.
LEVELS = (0.4, 0.7, 1.0)
DURATION_S = 8.0


def _fold(name: str) -> str:
    # Names that one case-insensitive or normalising file system (macOS, Windows) would merge.
    return unicodedata.normalize("NFC", name).casefold()


names_strategy = st.text(ALPHABET, min_size=1, max_size=12)


def _config(rig_name: str, run_names) -> VirtualRigConfig:
    runs = tuple(RunSpec(n, "EM1", lv, None, seed=i + 1) for i, (n, lv) in enumerate(zip(run_names, LEVELS)))
    return VirtualRigConfig(rig=replace(nominal_rig(), name=rig_name), runs=runs, duration_s=DURATION_S, seed=3)


@pytest.fixture(scope="module")
def plain_diagnosis():
    """The same case under plain names: the reference the odd names must reproduce."""
    config = _config("plain", ("r0", "r1", "r2"))
    return diagnose(as_run_logs(config, simulate_case(config)))


@settings(max_examples=5, deadline=None)
@given(rig_name=names_strategy,
       run_names=st.lists(names_strategy, min_size=3, max_size=3, unique_by=_fold))
@example(rig_name=RIG_NAME, run_names=list(ISSUE_NAMES[:3]))
@example(rig_name="sys[0]", run_names=["sys[1]", ".", "x$^$"])
def test_simulate_then_diagnose_round_trips_any_names(plain_diagnosis, rig_name, run_names):
    config = _config(rig_name, run_names)
    with tempfile.TemporaryDirectory() as tmp:
        case_dir = Path(tmp) / "case"
        with OutputSet() as out:
            assert write_case(out, case_dir, config) == run_names
        runs, skipped = read_case(case_dir)
        assert sorted(r.name for r in runs) == sorted(run_names) and skipped == []
        assert main(["diagnose", str(case_dir), "--json", str(Path(tmp) / "d.json")]) == 0
        doc = json.loads((Path(tmp) / "d.json").read_text(encoding="utf-8"))
    assert doc["verdict"] in VERDICTS
    assert sorted(doc["runs"]) == sorted(run_names) and doc["runs_used"] == 3
    # Names change no number: the same signals under plain names give the same gap, to the
    # 10 significant digits the CSV keeps (the reference never went through a file).
    assert doc["verdict"] == plain_diagnosis.verdict
    assert doc["gap_ratio"] == pytest.approx(plain_diagnosis.gap_ratio, rel=1e-6)
    assert doc["power_ratio"] == pytest.approx(plain_diagnosis.power_ratio, rel=1e-6)


def test_cli_round_trip_with_the_issue_names(tmp_path, capsys):
    """rig simulate -> diagnose --json - with the run names of the issue and a dotted rig name."""
    config = tmp_path / "v.toml"
    config.write_text(f'[rig]\nname = "{RIG_NAME}"\nhuman = "default"\n[seat]\nms = 20.0\nks = 6662.0\ncs = 424.1\n'
                      f'[virtual]\nduration_s = {DURATION_S}\nseed = 2\n'
                      + "".join(f'[[virtual.run]]\nname = "{n}"\nlevel = {lv}\n'
                                for n, lv in zip(ISSUE_NAMES, (0.4, 0.6, 0.8, 1.0))), encoding="utf-8")
    case_dir = tmp_path / "case"
    assert main(["rig", "simulate", str(config), "--out", str(case_dir)]) == 0
    assert sorted(p.name for p in case_dir.iterdir()) == sorted(f"{n}.{e}" for n in ISSUE_NAMES for e in ("csv", "json"))
    capsys.readouterr()
    assert main(["diagnose", str(case_dir), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["verdict"] in VERDICTS and sorted(doc["runs"]) == sorted(ISSUE_NAMES) and doc["runs_used"] == 4
    # No effect simulated: the nominal model is right, and its gap sits below the noise floor
    # (0.5-0.8 for a right model, see test_diagnose.test_null_case_is_none).
    assert doc["verdict"] == "none" and doc["gap_ratio"] < 1.0


@pytest.mark.parametrize("name, what", [
    ("a/b", "no path separator"),
    ("", "must not be empty"),
    ("a\\u0000b", "control character"),
    ("line\\nbreak", "control character"),
    ("é" * 130, "bytes long"),
])
def test_names_no_file_can_carry_are_refused_in_one_line(tmp_path, capsys, name, what):
    config = tmp_path / "v.toml"
    config.write_text(f'[rig]\nhuman = "default"\n[seat]\nms = 20.0\n[virtual]\nduration_s = 1.0\n'
                      f'[[virtual.run]]\nname = "ok"\n'
                      f'[[virtual.run]]\nname = "{name}"\n', encoding="utf-8")
    status = main(["rig", "simulate", str(config), "--out", str(tmp_path / "case")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("error: ")
    assert "v.toml: [[virtual.run]] 2: 'name'" in err[0] and what in err[0]
    assert not (tmp_path / "case").exists()


def test_the_longest_file_name_is_written_and_read_back(tmp_path):
    """250 bytes + '.json' is the 255-byte limit: such a run is written (temporary file included) and read."""
    name = "é" * 124 + "ab"  # 250 bytes in UTF-8
    config = _config("r", (name, "b", "c"))
    with OutputSet() as out:
        write_case(out, tmp_path, config)
    assert sorted(r.name for r in read_case(tmp_path)[0]) == sorted([name, "b", "c"])
    with pytest.raises(InputError, match="'name' is 252 bytes long"):
        write_run(OutputSet(), tmp_path, name + "é", {}, {})


def test_dollar_signs_in_run_names_are_drawn_literally():
    """Without literal text a name like 'x$^$' is parsed as mathtext and the figure fails to draw."""
    config = _config("r", ("x$^$", "a$\\foo$", "price $5 and $6"))
    result = diagnose(as_run_logs(config, simulate_case(config)))
    page = html_report(result, "<case>", {})
    assert page.count("data:image/png;base64,") == 3 and "x$^$" in page


@settings(max_examples=30, deadline=None)
@given(st.lists(st.text(ALPHABET + "\U0001F600", max_size=10), min_size=2, max_size=6, unique=True))
def test_system_names_are_valid_distinct_and_stable(labels):
    names = [system_name(lab, "nominal") for lab in labels]
    assert len(set(names)) == len(labels)
    assert names == [system_name(lab, "nominal") for lab in labels]
    # Each is a name python-control takes and finds again in an interconnection by "name.signal".
    blocks = [control.ss([], [], [], [[float(i + 1)]], inputs="u", outputs="y", name=n) for i, n in enumerate(names)]
    chain = control.interconnect(blocks, connections=[[f"{b.name}.u", f"{a.name}.y"] for a, b in zip(blocks, blocks[1:])],
                                 inplist=[f"{names[0]}.u"], outlist=[f"{names[-1]}.y"])
    gain = float(np.real(chain.frequency_response([1.0]).complex.squeeze()))
    assert gain == pytest.approx(float(np.prod(np.arange(1, len(labels) + 1))), rel=1e-12)
    assert not any(n.startswith("sys[") for n in names)


def test_plain_labels_keep_their_name_and_slugs_keep_letters():
    assert system_name("rig_1", "nominal") == "rig_1_nominal"
    assert system_name("a.b") != system_name("a_b") != system_name("a b")
    assert slug("vitesse é.v2") == "vitesse-é.v2" and slug("lqr[stroke_weight=0.3]") == "lqr-stroke-weight-0.3"
    fragments = unique_slugs(["road 1", "road-1", "EM1"])
    assert fragments["EM1"] == "EM1" and len(set(fragments.values())) == 3
    assert file_stem("f", "name", ". 3rd é") == ". 3rd é"


# Every label with '.', ' ', 'é' and a leading digit; the controller's '$^$' would be mathtext in a
# figure; the two inputs' slugs collide ('9-route-é.-v2').
STUDY = dict(name="3. étude v1.2", occupant="2nd occ. é", controller="1st damper v0.5 é $^$",
             inputs=("9 route é.-v2", "9 route é. v2"))


def _write_study(path, labels):
    inputs = [f'kind = "iso7096"\nclass = "EM1"\nname = "{n}"' for n in labels["inputs"]]
    study_fakes.write_study(path, name=labels["name"], controllers=("passive",), inputs=inputs,
                            occupants=[f'name = "{labels["occupant"]}"\nparameters = "default"'])
    # No front (the slow part, and label-free); the damper under its label.
    text = path.read_text(encoding="utf-8").replace("front_points = 5", "front_points = 0")
    path.write_text(text + f'\n[[controllers]]\nname = "{labels["controller"]}"\nfamily = "damper"\n',
                    encoding="utf-8")


def test_a_study_with_odd_labels_runs_and_keeps_them(tmp_path, monkeypatch):
    study_fakes.install(monkeypatch)
    # The labels drawn as text: both inputs' time histories (titles and legends: every label) and the usage
    # chart are drawn; the Bode and PSD figures (the same legends, drawn under the same literal-text switch)
    # are built and written, not drawn.
    study_fakes.skip_drawing(monkeypatch, keep=("time_", "usage"))
    _write_study(tmp_path / "odd.toml", STUDY)
    out = tmp_path / "out"
    assert main(["study", "run", str(tmp_path / "odd.toml"), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    odd = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    on_disk = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert on_disk == sorted(odd["provenance"]["report_files"])
    # The reference: the same study under plain labels (metrics only, no report to draw).
    _write_study(tmp_path / "plain.toml", dict(name="plain", occupant="occ", controller="damper-a",
                                               inputs=("in1", "in2")))
    ref = report_metrics(run_study(load_study(tmp_path / "plain.toml"), progress=False))
    assert odd["study"]["name"] == STUDY["name"]
    assert sorted({c["controller"] for c in odd["cases"]}) == sorted([STUDY["controller"], "passive"])
    assert {c["occupant"] for c in odd["cases"]} == {STUDY["occupant"]}
    assert sorted({c["input"] for c in odd["cases"]}) == sorted(STUDY["inputs"])
    # File names keep the letters of the labels; the two inputs whose slugs collide still
    # get one time-history figure each.
    assert all("é" in c["timeseries"] for c in odd["cases"])
    figures = [f for f in odd["provenance"]["report_files"] if f.startswith("figures/time_")]
    assert len(figures) == 2
    # Labels change no number: the same study under plain labels gives the same head aw.
    for a, b in zip(odd["cases"], ref["cases"]):
        assert a["head"]["aw_mps2"] == pytest.approx(b["head"]["aw_mps2"], rel=1e-12)
