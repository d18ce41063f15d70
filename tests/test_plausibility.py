"""Plausibility warnings: a value outside its physical range is named with its file, key, range and unit slip."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

import study_fakes
from workbench.cli.main import main
from workbench.plausibility import RANGES, check_value
from workbench.study import load_study, shipped_studies
from workbench.study.schema import parse_study


@pytest.fixture
def fakes(monkeypatch):
    study_fakes.install(monkeypatch)


def _parse(tmp_path, extra: str = "", seat: str = "", occupant: str = "", truths: str = ""):
    text = study_fakes.write_study(tmp_path / "x.toml", extra=extra, controllers=("passive",),
                                   occupants=['name = "fitted"\nparameters = "default"\n' + occupant])
    text += (f"\n[seat]\n{seat}\n" if seat else "") + truths
    (tmp_path / "x.toml").write_text(text)
    return parse_study(text, tmp_path / "x.toml")


def test_the_issues_unit_slips_are_named(tmp_path):
    spec = _parse(tmp_path, seat="stroke_limit_m = 50\nks = 4.275")
    f = str(tmp_path / "x.toml")
    assert set(spec.warnings) == {
        f"{f}: stroke_limit_m = 50: a seat's stroke is 0.02-0.3 m; mm?",
        f"{f}: ks = 4.275: a seat's suspension stiffness is 1000-100000 N/m; kN/m?",
    }


@pytest.mark.parametrize("seat, occupant, truths, expected", [
    ("cs = 0.43", "", "", "cs = 0.43: a seat's suspension damping is 50-10000 N*s/m; kN*s/m?"),
    ("ms = 20000", "", "", "ms = 20000: a seat's suspended mass is 5-60 kg; g?"),
    ("force_limit_n = 1.5", "", "", "force_limit_n = 1.5: a seat actuator's force limit is 50-5000 N; kN?"),
    ("", "mass_kg = 220", "", "occupant 'fitted' mass_kg = 220: an occupant's body mass is 30-200 kg; lb?"),
    ('actuator = { model = "delayed", bandwidth_hz = 20.0, delay_s = 5.0 }', "", "",
     "[seat.actuator] delay_s = 5: an actuator's dead time is 0-0.1 s; ms?"),
    ("", "", '\n[[truths]]\nname = "slow"\neffects = ["actuator-lag:bandwidth_hz=8,delay_s=30"]\n',
     "truth 'slow' actuator-lag:delay_s = 30: an actuator's dead time is 0-0.1 s; ms?"),
    ("", "", '\n[[truths]]\nname = "sticky"\neffects = ["suspension-friction:force_n=4000"]\n',
     "truth 'sticky' suspension-friction:force_n = 4000: a seat suspension's friction force is 0-500 N"),
    ("", "", '\n[[truths]]\nname = "stops"\neffects = ["end-stop:travel_m=40"]\n',
     "truth 'stops' end-stop:travel_m = 40: an end-stop's travel is 0.005-0.3 m; mm?"),
])
def test_each_kind_of_value_is_checked(tmp_path, seat, occupant, truths, expected):
    spec = _parse(tmp_path, seat=seat, occupant=occupant, truths=truths)
    assert spec.warnings == (f"{tmp_path / 'x.toml'}: {expected}",)


def test_rates_are_checked(tmp_path):
    """An implausible study rate is a warning (above 20 kHz: the study's rate must be at least Wk's 200 Hz,
    below which it is an error, tests/test_study_rates.py); a floor rate written in kHz is one too."""
    # 8 s: at 0.25 Hz a 4 s record is one sample, refused (tests/test_study_records_checks.py)
    text = study_fakes.write_study(tmp_path / "x.toml", controllers=("passive",), duration_s=8.0).replace(
        "controller_rate_hz = 500.0", "controller_rate_hz = 25000.0").replace("floor_rate_hz = 250.0",
                                                                          "floor_rate_hz = 0.25")
    spec = parse_study(text, tmp_path / "x.toml")
    f = tmp_path / "x.toml"
    assert spec.warnings == (f"{f}: [study] controller_rate_hz = 25000: a seat controller's rate is 50-20000 Hz",
                             f"{f}: [study] floor_rate_hz = 0.25: a floor record's sample rate is 40-10000 Hz; kHz?")


def test_the_range_table():
    """Every range is a non-empty interval with its reason; each slip maps some outside value into it."""
    for kind, r in RANGES.items():
        assert r.low < r.high and r.why and r.what, kind
        for unit, factor in r.slips:
            mid = 0.5 * (r.low + r.high)
            written = mid / factor  # the value as a user would write it in the wrong unit
            if r.low <= written <= r.high:
                continue  # this slip cannot be told from a plausible value at mid-range
            assert check_value("f", "k", written, kind).endswith(f"; {r.slip(written)}?")


@given(st.sampled_from(sorted(RANGES)), st.floats(0.0, 1.0))
def test_values_in_range_are_quiet(kind, t):
    r = RANGES[kind]
    assert check_value("f", "k", r.low + t * (r.high - r.low), kind) is None
    above = r.high * 1.5 + 1.0
    message = check_value("f", "k", above, kind)
    assert message.startswith(f"f: k = {above:g}: {r.what} is {r.low:g}-{r.high:g}")
    assert math.isfinite(above)


def test_no_shipped_study_warns():
    for name, path in shipped_studies().items():
        assert load_study(path).warnings == (), name


def _run(capsys, *argv):
    status = main(["study", "run", *map(str, argv), "--workers", "1", "--no-progress"])
    return (status, *capsys.readouterr())


def test_warnings_on_stderr_and_in_metrics_json_and_strict_refuses(tmp_path, capsys, monkeypatch, fakes):
    study_fakes.skip_drawing(monkeypatch)  # the warnings, not the report's figures (built, not drawn)
    text = study_fakes.write_study(tmp_path / "x.toml", controllers=("passive",), duration_s=2.0,
                                   occupants=['name = "driver"\nparameters = "default"\nmass_kg = 98'])
    (tmp_path / "x.toml").write_text(text + "\n[seat]\nstroke_limit_m = 50\nks = 4.275\n")
    f = tmp_path / "x.toml"
    stroke = f"{f}: stroke_limit_m = 50: a seat's stroke is 0.02-0.3 m; mm?"
    ks = f"{f}: ks = 4.275: a seat's suspension stiffness is 1000-100000 N/m; kN/m?"
    # --strict: an error, exit 2, nothing written
    status, _, err = _run(capsys, f, "--out", tmp_path / "strict", "--strict")
    assert status == 2 and not (tmp_path / "strict").exists()
    assert err.strip().splitlines()[-1].startswith(f"error: {ks} (--strict")
    # without it: warned on stderr, recorded in metrics.json, and the case carries both masses
    status, _, err = _run(capsys, f, "--out", tmp_path / "out")
    assert status == 0
    assert f"warning: {stroke}" in err.splitlines() and f"warning: {ks}" in err.splitlines()
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert sorted(metrics["warnings"]) == sorted([stroke, ks])
    (case,) = metrics["cases"]
    assert case["body_mass_kg"] == pytest.approx(98.0, rel=1e-12)
    assert case["occupant_mass_kg"] == pytest.approx(0.736 * 98.0, rel=1e-12)


@pytest.mark.parametrize("occupant, words", [
    ('name = "p"\nmass_kg = 0', ["x.toml", "'mass_kg'", "positive"]),
    ('name = "p"\nparameters = "heavy-driver"', ["x.toml", "'parameters'", "heavy-driver"]),
    ('name = "p"\nsex = "f"', ["x.toml", "'sex'"]),
])
def test_bad_occupant_is_one_line_exit_2(tmp_path, capsys, fakes, occupant, words):
    study_fakes.write_study(tmp_path / "x.toml", controllers=("passive",), occupants=[occupant])
    status, _, err = _run(capsys, tmp_path / "x.toml", "--out", tmp_path / "out")
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and lines[0].startswith("error: ")
    assert all(w in lines[0] for w in words), lines[0]
    assert not (tmp_path / "out").exists()


def test_a_rig_descriptions_values_are_checked(tmp_path):
    rig = (Path(__file__).resolve().parents[1] / "data" / "rigs" / "example_vertical_rig.toml").read_text()
    assert 'ks = { value = 6662.0, unit = "N/m" }' in rig
    (tmp_path / "rig.toml").write_text(rig.replace('ks = { value = 6662.0, unit = "N/m" }',
                                                   'ks = { value = 6.662, unit = "N/m" }'))
    spec = _parse(tmp_path, seat='rig = "rig.toml"')
    assert spec.warnings == (f"{tmp_path / 'rig.toml'}: ks = 6.662: a seat's suspension stiffness is "
                             f"1000-100000 N/m; kN/m?",)
    (tmp_path / "rig.toml").write_text(rig)
    assert _parse(tmp_path, seat='rig = "rig.toml"').warnings == ()


def test_design_on_warnings_join_the_one_list(tmp_path):
    """The composition rule's design_on warning is one of StudySpec.warnings (metrics.json, --strict)."""
    spec = _parse(tmp_path, seat="stroke_limit_m = 50", truths=(
        '\n[[truths]]\nname = "sticky"\neffects = ["suspension-friction:force_n=40"]\n'
        '\n[[controllers]]\nname = "lqg-sticky"\nfamily = "passive"\ndesign_on = "sticky"\n'))
    assert spec.design_warnings and set(spec.design_warnings) <= set(spec.warnings)
    assert len(spec.warnings) == 1 + len(spec.design_warnings)
