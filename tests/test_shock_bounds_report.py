"""The active bounds as a study report shows them: ``workbench study bounds`` and ``[report] shock_bounds``.

The optimiser itself is held to the truth simulator in ``tests/test_clairvoyant_active.py``; here the
document's contract: what it holds, that a bound is below what a seat reaches, that the report
shows it only for the study it was computed for, and that bad input is one line, exit 2.
"""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

import study_fakes
from workbench.cli.main import main
from workbench.errors import InputError
from workbench.report import write_report
from workbench.report.document import report_metrics
from workbench.report.html import format_number
from workbench.study import load_study, run_study
from workbench.study.bounds import BOUNDS_FORMAT, bound_fingerprint, load_shock_bounds, shock_bounds

#: A pulse record at 250 Hz with a 0.6 s window: the bound has 200 force values, seconds to solve.
STUDY = """
[study]
name = "bounds-test"
duration_s = 1.6
seed = 2
controller_rate_hz = 250.0
floor_rate_hz = 250.0

[[occupants]]
name = "fitted"
parameters = "default"

[seat]
force_limit_n = 1000.0
stroke_limit_m = 0.05

[[inputs]]
name = "pulse"
kind = "shock"
peak_mps2 = 15.0
pulse_s = 0.05
start_s = 0.2

[[inputs]]
name = "em1"
kind = "iso7096"
class = "EM1"

[[controllers]]
name = "passive"

[[controllers]]
name = "skyhook"
{report}
"""
#: Few iterations, enough rounds for the stroke limit to hold (the test checks it does).
FAST = dict(window_s=0.6, max_iter=60, rounds=5)


def _write(tmp_path, report: str = "") -> object:
    path = tmp_path / "s.toml"
    path.write_text(STUDY.format(report=report))
    return path


@pytest.fixture(scope="module")
def bounds_doc(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bounds")
    spec = load_study(_write(folder))
    return shock_bounds(spec, **FAST)


def test_document_holds_both_bounds_on_the_shock_input_only(bounds_doc):
    assert bounds_doc["format"] == BOUNDS_FORMAT and bounds_doc["version"] == 1
    assert list(bounds_doc["bounds"]) == ["pulse"]           # EM1 has no still floor before a shock
    entry = bounds_doc["bounds"]["pulse"]["ideal"]
    assert entry["onsets_s"] == [0.2]
    assert entry["window_end_s"] == pytest.approx(0.8)
    # Zero force (the passive seat, 33 mm on this pulse) is a feasible point of (b), and (a) starts
    # from (b)'s optimum: passive >= (b) >= (a) in the optimiser's own value.
    assert entry["from_onset_window_iir_vdv_mps175"] <= entry["passive_vdv_mps175"] * (1 + 1e-9)
    assert entry["clairvoyant_window_iir_vdv_mps175"] <= entry["from_onset_window_iir_vdv_mps175"] * (1 + 1e-9)
    # The stroke is kept within the limit, the force within the seat's.
    for key in ("from_onset", "clairvoyant"):
        assert entry[f"{key}_stroke_max_m"] <= 0.05 + 1e-9 and entry[f"{key}_within_stroke_limit"]
        assert entry[f"{key}_force_max_n"] <= 1000.0 + 1e-6
    # The window's FFT-weighted VDV and the optimiser's causal IIR value agree to the weighting's edge effects.
    assert entry["from_onset_vdv_mps175"] == pytest.approx(entry["from_onset_window_iir_vdv_mps175"], rel=0.05)
    # The ideal truth is linear: each bound carries a certificate at or below its own point (weak duality), and
    # passive's whole-record IIR VDV, the certificate's measure, is its FFT one to the weighting's edge effects.
    for key in ("from_onset", "clairvoyant"):
        cert = entry[f"{key}_certified_iir_vdv_mps175"]
        assert 0.0 <= cert <= entry[f"{key}_window_iir_vdv_mps175"] * (1 + 1e-9)
    assert entry["passive_iir_vdv_mps175"] == pytest.approx(entry["passive_vdv_mps175"], rel=0.05)


def test_fingerprint_follows_what_the_bound_depends_on(tmp_path):
    a = load_study(_write(tmp_path))
    other = tmp_path / "o.toml"
    other.write_text(STUDY.format(report="").replace("stroke_limit_m = 0.05", "stroke_limit_m = 0.04"))
    b = load_study(other)
    from workbench.study.occupants import resolve_occupants
    from workbench.study.setup import study_setup

    def fp(spec, i=0):
        occ = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
        return bound_fingerprint(spec, study_setup(spec), occ, i, spec.truths[0])

    assert fp(a) == fp(load_study(_write(tmp_path)))      # the same study: the same problem
    assert fp(a) != fp(b)                                  # another stroke limit
    assert fp(a) != fp(a, 1)                               # another input


@pytest.fixture(scope="module")
def bounded_run(tmp_path_factory, bounds_doc):
    """The study run once, with ``[report] shock_bounds`` naming a copy of the document."""
    folder = tmp_path_factory.mktemp("report")
    (folder / "b.json").write_text(json.dumps(bounds_doc))
    # No front (a 12-point analysis of em1 and its figure; the bounds do not depend on it: bound_fingerprint).
    spec = dataclasses.replace(load_study(_write(folder, '[report]\nshock_bounds = "b.json"')), front_points=0)
    return folder, run_study(spec, progress=False)


def test_report_shows_the_bounds_beside_each_controller(bounded_run, bounds_doc, monkeypatch):
    folder, run = bounded_run
    # The shock figures are drawn (the bounds' own and the pulse's); the others (Bode, time, PSD and usage of
    # both inputs, the kinds test_report_figures draws and checks) are built, not drawn.
    study_fakes.skip_drawing(monkeypatch, keep=("shock",))
    metrics, paths = write_report(run, folder / "out")
    row = metrics["shock_bounds"]["pulse"]["ideal"]
    entry = bounds_doc["bounds"]["pulse"]["ideal"]
    assert row["from_onset_vdv_mps175"] == entry["from_onset_vdv_mps175"]
    passive = next(c for c in metrics["cases"] if c["controller"] == "passive" and c["input"] == "pulse")
    assert row["passive_vdv_mps175"] == passive["seat"]["vdv_mps175"]
    sky = row["controllers"]["skyhook"]
    assert sky["to_passive"] == pytest.approx(sky["vdv_mps175"] / passive["seat"]["vdv_mps175"], rel=1e-12)
    assert sky["to_from_onset_bound"] == pytest.approx(sky["vdv_mps175"] / row["from_onset_vdv_mps175"], rel=1e-12)
    # The bound's zero force replayed over the whole record is the study's passive seat: the same
    # record, seat and truth, through the truth simulator (the study's ideal case runs the linear one).
    assert entry["passive_vdv_mps175"] == pytest.approx(passive["seat"]["vdv_mps175"], rel=1e-6)
    assert "shock_bounds.png" in {p.name for p in paths}
    html = (folder / "out" / "index.html").read_text()
    assert "bound (b) from onset" in html
    # The certificate and passive's VDV in its weighting reach metrics.json, and their ratio the table.
    assert row["from_onset_certified_iir_vdv_mps175"] == entry["from_onset_certified_iir_vdv_mps175"]
    assert row["passive_iir_vdv_mps175"] == entry["passive_iir_vdv_mps175"]
    ratio = entry["from_onset_certified_iir_vdv_mps175"] / entry["passive_iir_vdv_mps175"]
    assert "certified (b) / passive" in html and format_number(ratio) in html
    assert not any("shock_bounds" in w for w in metrics["warnings"])


def test_bounds_of_another_study_are_not_shown(bounded_run, bounds_doc):
    folder, run = bounded_run
    doc = json.loads(json.dumps(bounds_doc))
    doc["bounds"]["pulse"]["ideal"]["fingerprint"] = "0" * 64
    (folder / "b.json").write_text(json.dumps(doc))     # the report reads the file when it is written
    try:
        metrics = report_metrics(run)
    finally:
        (folder / "b.json").write_text(json.dumps(bounds_doc))
    assert metrics["shock_bounds"] == {}
    assert any("[report] shock_bounds" in w and "'pulse'" in w and "not shown" in w for w in metrics["warnings"])


@pytest.mark.parametrize("value, what", [
    ('"missing.json"', "cannot read"),
    ('"bad.json"', "not JSON"),
    ('"other.json"', "not a shock-bounds document"),
    ("3", "must be the path"),
])
def test_bad_shock_bounds_is_one_line_exit_2(tmp_path, capsys, value, what):
    (tmp_path / "bad.json").write_text("{")
    (tmp_path / "other.json").write_text('{"format": "x"}')
    path = _write(tmp_path, f"[report]\nshock_bounds = {value}")
    assert main(["study", "run", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "[report] shock_bounds" in err and what in err
    assert not (tmp_path / "out").exists()


def test_bounds_cli_bad_input_writes_nothing(tmp_path, capsys):
    path = _write(tmp_path)
    out = tmp_path / "b.json"
    for argv, what in (
        (["--inputs", "em1"], "from-onset bound does not apply"),
        (["--inputs", "nope"], "no input 'nope'"),
        (["--truths", "nope"], "no truth 'nope'"),
        (["--window", "0"], "window must be positive"),
        (["--rounds", "0"], "--rounds"),
        (["--rate", "100"], "the bound's force rate (--rate) 100 Hz must be the study's controller_rate_hz = 250 Hz "
                            "divided by a whole number"),
        (["--rate", "500"], "(--rate) 500 Hz must be"),
    ):
        assert main(["study", "bounds", str(path), "--out", str(out), *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and what in err, err
    assert main(["study", "bounds", str(path), "--out", str(tmp_path / "no" / "b.json")]) == 2
    assert "cannot write" in capsys.readouterr().err
    assert not out.exists()


def test_loader_reads_what_the_cli_writes(tmp_path, bounds_doc):
    (tmp_path / "b.json").write_text(json.dumps(bounds_doc))
    got = load_shock_bounds(tmp_path / "b.json", "here")
    assert math.isfinite(got["pulse"]["ideal"]["clairvoyant_vdv_mps175"])


def test_a_bound_that_is_not_a_finite_vdv_is_one_line_exit_2(tmp_path, capsys, bounds_doc):
    """Python's json reads NaN and Infinity: a bounds file holding one was read, and the report's table then
    crashed with a traceback after every case had run."""
    for bad, shown in ((float("nan"), "nan"), (float("inf"), "inf"), (-1.0, "-1.0")):
        doc = json.loads(json.dumps(bounds_doc))
        doc["bounds"]["pulse"]["ideal"]["from_onset_vdv_mps175"] = bad
        (tmp_path / "b.json").write_text(json.dumps(doc))
        path = _write(tmp_path, '[report]\nshock_bounds = "b.json"')
        assert main(["study", "run", str(path), "--out", str(tmp_path / "out"), "--workers", "1",
                     "--no-progress"]) == 2
        err = capsys.readouterr().err.strip()
        assert err == (f"error: {path}: [report] shock_bounds: '{tmp_path / 'b.json'}': bounds.pulse.ideal."
                       f"from_onset_vdv_mps175 must be a finite VDV >= 0, got {shown}")
        assert not (tmp_path / "out").exists()


def test_stale_bounds_are_a_warning_at_load_and_an_error_with_strict(tmp_path, capsys, bounds_doc):
    """The bounds' warnings are known from the study and the file alone: they are the study's warnings from load
    time on, printed before the cases run, and ``--strict`` refuses them (before, they reached metrics.json
    only, after the run, and ``--strict`` let them through)."""
    doc = json.loads(json.dumps(bounds_doc))
    doc["bounds"]["pulse"]["ideal"]["fingerprint"] = "0" * 64
    (tmp_path / "b.json").write_text(json.dumps(doc))
    path = _write(tmp_path, '[report]\nshock_bounds = "b.json"')
    line = (f"{path}: [report] shock_bounds: the bounds of input 'pulse' on truth 'ideal' were computed for "
            f"another record, seat, truth or occupant; not shown (rerun 'workbench study bounds')")
    assert load_study(path).warnings == (line,)
    assert main(["study", "run", str(path), "--out", str(tmp_path / "out"), "--strict", "--workers", "1",
                 "--no-progress"]) == 2
    assert capsys.readouterr().err.strip() == f"error: {line} (--strict)"
    assert not (tmp_path / "out").exists()
    (tmp_path / "b.json").write_text(json.dumps(bounds_doc))
    assert load_study(path).warnings == ()


def test_bounds_compare_the_bounds_own_occupant_with_the_passive_seat_by_family(tmp_path, bounds_doc):
    """With a second occupant the rows mixed occupants (passive's VDV the first's, the controllers the last's),
    and a skyhook labelled "passive" was taken for the reference while the real passive seat, labelled
    "baseline", was listed as an active one.  Now the rows are the bound's own occupant's (the first nominal
    one) and the reference is the passive family's, named in ``passive_controller``."""
    (tmp_path / "b.json").write_text(json.dumps(bounds_doc))
    text = STUDY.format(report='[report]\nshock_bounds = "b.json"')
    text = text.replace('[[controllers]]\nname = "passive"\n\n[[controllers]]\nname = "skyhook"',
                        '[[controllers]]\nname = "baseline"\nfamily = "passive"\n\n'
                        '[[controllers]]\nname = "passive"\nfamily = "skyhook"')
    text = text.replace('[[occupants]]\nname = "fitted"\nparameters = "default"\n',
                        '[[occupants]]\nname = "fitted"\nparameters = "default"\n\n'
                        '[[occupants]]\nname = "heavy"\nparameters = "default"\nmass_kg = 110.0\nsex = "female"\n')
    (tmp_path / "s.toml").write_text(text)
    spec = dataclasses.replace(load_study(tmp_path / "s.toml"), front_points=0, inputs=load_study(
        tmp_path / "s.toml").inputs[:1])
    metrics = report_metrics(run_study(spec, progress=False))
    row = metrics["shock_bounds"]["pulse"]["ideal"]
    mine = {c["controller"]: c["seat"]["vdv_mps175"] for c in metrics["cases"]
            if c["input"] == "pulse" and c["truth"] == "ideal" and c["occupant"] == "fitted"}
    assert row["passive_controller"] == "baseline"
    assert row["passive_vdv_mps175"] == mine["baseline"]
    assert {k: v["vdv_mps175"] for k, v in row["controllers"].items()} == mine
    assert row["controllers"]["baseline"]["to_passive"] == 1.0
    assert row["controllers"]["passive"]["to_passive"] == pytest.approx(mine["passive"] / mine["baseline"])


def test_the_bounds_command_reads_a_study_whose_bounds_file_it_has_not_written_yet(tmp_path, capsys):
    """`workbench study bounds` writes the file `[report] shock_bounds` names: a study naming it before it exists
    was refused ("cannot read"), so the first bounds needed the [report] entry taken out."""
    path = _write(tmp_path, '[report]\nshock_bounds = "b.json"')
    with pytest.raises(InputError, match="cannot read"):
        load_study(path)
    assert load_study(path, read_shock_bounds=False).report_shock_bounds is not None
    assert main(["study", "bounds", str(path), "--out", str(tmp_path / "b.json"), "--window", "0.6",
                 "--max-iter", "60", "--rounds", "5"]) == 0  # FAST
    assert load_shock_bounds(tmp_path / "b.json", "here")["pulse"]["ideal"]["fingerprint"]
    capsys.readouterr()
    assert load_study(path).warnings == ()  # and the study reads it now, its own
