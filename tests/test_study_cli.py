"""``workbench study``: bad input gives exit 2 and one line, nothing written; failures of single cases do not stop a study."""

from __future__ import annotations

import json

import pytest

import study_fakes
from workbench.cli.main import main
from workbench.study import resolve_study_path


@pytest.fixture
def fakes(monkeypatch):
    study_fakes.install(monkeypatch)


def _run(capsys, *argv):
    status = main(["study", "run", *map(str, argv), "--workers", "1", "--no-progress"])
    out, err = capsys.readouterr()
    return status, out, err


def _assert_refused(status, err, *words):
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for w in words:
        assert w in lines[0]


def test_unknown_key(tmp_path, capsys, fakes):
    study_fakes.write_study(tmp_path / "s.toml", extra="gravity = 9.81\n")
    status, _, err = _run(capsys, tmp_path / "s.toml", "--out", tmp_path / "out")
    _assert_refused(status, err, "s.toml", "unknown key 'gravity'")
    assert not (tmp_path / "out").exists()


def test_missing_parameter_file(tmp_path, capsys, fakes):
    study_fakes.write_study(tmp_path / "s.toml", occupants=['name = "me"\nparameters = "no_such_fit.toml"'])
    status, _, err = _run(capsys, tmp_path / "s.toml", "--out", tmp_path / "out")
    _assert_refused(status, err, "occupant 'me'", "no_such_fit.toml", "not found")
    assert not (tmp_path / "out").exists()


def test_unknown_controller(tmp_path, capsys, fakes):
    study_fakes.write_study(tmp_path / "s.toml", controllers=("passive", "warp-drive"))
    status, _, err = _run(capsys, tmp_path / "s.toml", "--out", tmp_path / "out")
    _assert_refused(status, err, "warp-drive", "damper")
    assert not (tmp_path / "out").exists()


def test_unknown_controller_without_fakes_names_installed(tmp_path, capsys):
    study_fakes.write_study(tmp_path / "s.toml", controllers=("no-such-family",))
    status, _, err = _run(capsys, tmp_path / "s.toml", "--out", tmp_path / "out")
    _assert_refused(status, err, "no-such-family", "passive")


def test_other_studys_report_is_refused_then_replaced_with_force(tmp_path, capsys, monkeypatch, fakes):
    # Which files a report holds, which it replaces and which it refuses: not its pictures.  Three reports of
    # the passive seat on EM1 (and a bump) are written with their figures built but not drawn (the same
    # figures are drawn in test_report_metrics), and without a front (neither its analysis nor its figure).
    study_fakes.skip_drawing(monkeypatch)
    out = tmp_path / "out"
    study_fakes.write_study(tmp_path / "a.toml", name="first", inputs=['kind = "iso7096"\nclass = "EM1"',
                                                                       'kind = "bump"\nduration_s = 3.0'],
                            controllers=("passive",), front_points=0)
    assert _run(capsys, tmp_path / "a.toml", "--out", out)[0] == 0
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    old_csvs = sorted((out / "timeseries").iterdir())
    assert len(old_csvs) == 2
    study_fakes.write_study(tmp_path / "b.toml", name="second", controllers=("passive",), front_points=0)
    status, _, err = _run(capsys, tmp_path / "b.toml", "--out", out)
    _assert_refused(status, err, "study 'first'", "--force")
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
    # with --force: the old report is replaced wholly (its bump CSV and figures go)
    status = main(["study", "run", str(tmp_path / "b.toml"), "--out", str(out), "--workers", "1",
                   "--no-progress", "--force"])
    assert status == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["study"]["name"] == "second"
    on_disk = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert on_disk == sorted(metrics["provenance"]["report_files"])
    assert not any("bump" in f for f in on_disk)
    # the same study again needs no --force
    assert _run(capsys, tmp_path / "b.toml", "--out", out)[0] == 0


def test_folder_with_other_files_is_refused(tmp_path, capsys, fakes):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    study_fakes.write_study(tmp_path / "s.toml", controllers=("passive",))
    status, _, err = _run(capsys, tmp_path / "s.toml", "--out", out)
    _assert_refused(status, err, "not empty")
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_failed_cases_are_reported_and_the_rest_written(tmp_path, capsys, monkeypatch, fakes):
    # No front: the failures are the cases' (its analysis and figure are the study's, checked elsewhere).
    text = study_fakes.write_study(tmp_path / "s.toml", controllers=("passive", "nan"),
                                   inputs=['kind = "iso7096"\nclass = "EM1"', 'kind = "iso7096"\nclass = "EM6"'],
                                   front_points=0)
    text += '\n[[controllers]]\nname = "picky"\nfamily = "damper"\noptions = { fail_on = "EM6" }\n'
    # negative damping beyond the seat's own: a stable-looking record (finite for 4 s), an unstable loop
    text += '\n[[controllers]]\nname = "pusher"\nfamily = "damper"\noptions = { c_ns_per_m = -3000.0 }\n'
    (tmp_path / "s.toml").write_text(text)
    status, out, err = _run(capsys, tmp_path / "s.toml", "--out", tmp_path / "out")
    # The report is written, then the run says how many cases failed and exits 1.
    assert status == 1
    assert err.strip().splitlines()[-1] == "error: 3 of 8 cases failed (see the report)"
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    status_of = {(c["controller"], c["input"]): c["status"] for c in metrics["cases"]}
    errors = {(c["controller"], c["input"]): c.get("error") for c in metrics["cases"]}
    assert status_of[("passive", "EM1")] == status_of[("picky", "EM1")] == "ok"
    assert errors[("passive", "EM1")] is None and errors[("picky", "EM1")] is None
    assert status_of[("nan", "EM1")] == "failed" and "returned nan" in errors[("nan", "EM1")]
    assert status_of[("picky", "EM6")] == "failed" and "refusing to design for EM6" in errors[("picky", "EM6")]
    # An unstable loop is a result, not a failure: flagged, worse than passive; its run diverged (stopped
    # at the force bound), so it has no metric.
    for inp in ("EM1", "EM6"):
        case = next(c for c in metrics["cases"] if (c["controller"], c["input"]) == ("pusher", inp))
        assert case["status"] == "unstable" and "error" not in case and "seat_value" not in case
        assert case["closed_loop_spectral_radius"] > 1.0 and case["worse_than_passive"] is True
    radius = {(c["controller"], c["input"]): c.get("closed_loop_spectral_radius") for c in metrics["cases"]}
    assert radius[("passive", "EM1")] < 1.0 and radius[("picky", "EM1")] < 1.0
    assert out.count("FAILED") == 3 and out.count("UNSTABLE") == 2
    worse = sum(1 for c in metrics["cases"] if c["worse_than_passive"])
    assert f"(2 unstable, {worse} worse than passive, 3 failed)" in out
    written = {p.name for p in (tmp_path / "out" / "timeseries").iterdir()}
    assert written == {c["timeseries"].split("/")[1] for c in metrics["cases"] if "timeseries" in c}
    never_ran = [c for c in metrics["cases"] if c["status"] == "failed"]
    assert len(never_ran) == 3 and all("timeseries" not in c for c in never_ran)
    page = (tmp_path / "out" / "index.html").read_text()
    assert "failed: " in page and "unstable: " in page and f"2 unstable, {worse} worse than passive, 3 failed" in page


@pytest.mark.parametrize("family, option, value, kind", [
    ("skyhook", "damping_n_s_per_m", '"lots"', "float"),
    ("lqg", "endstop_guard", "1.0", "bool"),
    ("mpc-osqp", "horizon", "25.5", "int"),
    ("lqg", "stroke_weight", "true", "float"),
])
def test_a_controller_option_of_the_wrong_type_is_refused_when_the_study_is_loaded(tmp_path, capsys, family,
                                                                                  option, value, kind):
    """A value of the wrong type for its family's declared option (a string where a number is declared): one
    line at load, exit 2, nothing written.  Before, the design failed, its cases "failed", exit 1, a report."""
    path = tmp_path / "s.toml"
    text = study_fakes.write_study(path, controllers=("passive",))
    text += f'\n[[controllers]]\nname = "c"\nfamily = "{family}"\noptions = {{ {option} = {value} }}\n'
    path.write_text(text)
    status, out, err = _run(capsys, path, "--out", tmp_path / "out")
    assert status == 2 and out == "" and not (tmp_path / "out").exists()
    got = "True" if value == "true" else value.strip('"') if value.startswith('"') else value
    want = f"error: {path}: controller 'c' ({family}): option '{option}' must be a {kind}, got "
    assert err.strip().startswith(want) and "\n" not in err.strip(), err
    assert got in err


def test_unknown_controller_option_is_refused_when_the_study_is_loaded(tmp_path, capsys):
    """A misspelt option of a registered family: one line naming file, controller and option; nothing runs."""
    path = tmp_path / "s.toml"
    text = study_fakes.write_study(path, controllers=("passive",))
    text += '\n[[controllers]]\nname = "lqg-a"\nfamily = "lqg"\noptions = { stroke_wieght = 3.0 }\n'
    path.write_text(text)
    status, out, err = _run(capsys, path, "--out", tmp_path / "out")
    assert status == 2 and out == ""
    line = err.strip()
    assert "\n" not in line and "Traceback" not in line
    assert line.startswith(f"error: {path}: controller 'lqg-a' (lqg): unknown option 'stroke_wieght' (known: ")
    from workbench.plugins import controller_factory
    assert line.endswith(", ".join(controller_factory("lqg").option_names) + ")")
    assert "stroke_weight" in line
    assert not (tmp_path / "out").exists()


def test_list_and_shipped_names(capsys):
    assert main(["study", "list"]) == 0
    out = capsys.readouterr().out
    assert "passive_vs_active" in out and "occupant_variation" in out
    assert resolve_study_path("passive_vs_active").name == "passive_vs_active.toml"
    assert resolve_study_path("passive_vs_active.toml").name == "passive_vs_active.toml"
    with pytest.raises(Exception, match="unknown study 'nope'"):
        resolve_study_path("nope")


def test_without_the_front_analysis_the_report_says_so(tmp_path, capsys, monkeypatch, fakes):
    import workbench.plugins as plugins

    study_fakes.skip_drawing(monkeypatch, keep=("front_",))  # the front's figure (with the note) is drawn
    from workbench.errors import InputError

    def analysis(name):
        raise InputError(f"no installed package provides the '{name}' analysis (test)")

    monkeypatch.setattr(plugins, "analysis", analysis)
    study_fakes.write_study(tmp_path / "s.toml", controllers=("passive",), duration_s=2.0)
    status, _, err = _run(capsys, tmp_path / "s.toml", "--out", tmp_path / "out")
    assert status == 0 and "front: no installed package provides the 'front' analysis" in err
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["fronts"] == {}
    assert "no installed package provides the 'front' analysis" in metrics["provenance"]["front_note"]
    html = (tmp_path / "out" / "index.html").read_text()
    assert "The front: no installed package provides" in html
    assert (tmp_path / "out" / "figures" / "front_EM1.png").is_file()   # the points, with the note
