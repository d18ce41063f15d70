"""The study's rate: at least the ISO 2631-1 weighting's lowest rate, and a whole multiple of the floor rate.

Before these checks a study at 100 Hz ran and called every case, passive's included, ``unstable`` ("a metric
(sample rate: 100 Hz is too low for Wk ...) is not finite"), and a study at 200 Hz over 250 Hz floor records
ran and failed every case; both are now one line at load time, exit status 2, nothing written.
"""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import study_fakes
from workbench.cli.main import main
from workbench.errors import InputError
from workbench.iso.weighting import minimum_sample_rate_hz
from workbench.report import report_metrics
from workbench.study import load_study, run_study
from workbench.study.schema import check_study_rates, parse_study


def _text(tmp_path, rate: float, floor: float, axis: str = "vertical", inputs=None) -> str:
    text = study_fakes.write_study(tmp_path / "x.toml", controllers=("passive",), inputs=inputs, duration_s=2.0,
                                   front_points=0)
    text = text.replace("controller_rate_hz = 500.0", f"controller_rate_hz = {rate}").replace(
        "floor_rate_hz = 250.0", f"floor_rate_hz = {floor}")
    if axis != "vertical":
        text = text.replace("[study]\n", f'[study]\naxis = "{axis}"\n', 1)
    (tmp_path / "x.toml").write_text(text)
    return text


def test_the_weightings_lowest_rate_is_200_hz():
    """ISO 2631-1's Wk and Wd band-limit at 100 Hz (f2), so their lowest sample rate is 200 Hz."""
    assert minimum_sample_rate_hz("Wk") == 200.0
    assert minimum_sample_rate_hz("Wd") == 200.0


@pytest.mark.parametrize("rate, floor, axis, message", [
    (100.0, 100.0, "vertical", "[study] 'controller_rate_hz' = 100 Hz is below 200 Hz: the records are simulated at "
                               "the study's rate and ISO 2631-1's Wk needs at least 200 Hz (a slower controller: its "
                               "[[controllers]] 'controller_rate_hz')"),
    (199.0, 199.0, "vertical", "'controller_rate_hz' = 199 Hz is below 200 Hz"),
    (100.0, 100.0, "fore-aft", "ISO 2631-1's Wd needs at least 200 Hz"),
    (200.0, 250.0, "vertical", "[study] 'controller_rate_hz' = 200 Hz is not a whole multiple of 'floor_rate_hz' = "
                               "250 Hz: the generated floor records are sampled at floor_rate_hz and held over whole "
                               "simulation steps"),
    (500.0, 1000.0, "vertical", "'controller_rate_hz' = 500 Hz is not a whole multiple of 'floor_rate_hz' = 1000 Hz"),
])
def test_a_rate_the_records_cannot_take_is_refused(tmp_path, rate, floor, axis, message):
    text = _text(tmp_path, rate, floor, axis)
    with pytest.raises(InputError) as err:
        parse_study(text, tmp_path / "x.toml")
    assert str(err.value).startswith(f"{tmp_path / 'x.toml'}: ")
    assert message in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("rate, floor", [(200.0, 200.0), (250.0, 250.0), (500.0, 250.0), (1000.0, 250.0),
                                         (750.0, 250.0)])
def test_rates_the_records_can_take_are_accepted(tmp_path, rate, floor):
    spec = parse_study(_text(tmp_path, rate, floor), tmp_path / "x.toml")
    assert (spec.controller_rate_hz, spec.floor_rate_hz) == (rate, floor)


def test_a_csv_record_keeps_its_own_rate(tmp_path):
    """Only generated records are sampled at floor_rate_hz; a CSV's own rate is checked when it is read."""
    text = _text(tmp_path, 200.0, 250.0, inputs=['name = "rec"\nkind = "csv"\npath = "floor.csv"'])
    assert parse_study(text, tmp_path / "x.toml").controller_rate_hz == 200.0


def test_the_cli_refuses_it_in_one_line_and_writes_nothing(tmp_path, capsys):
    _text(tmp_path, 100.0, 100.0)
    out = tmp_path / "out"
    assert main(["study", "run", str(tmp_path / "x.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {tmp_path / 'x.toml'}: [study] 'controller_rate_hz' = 100 Hz is below 200 Hz: the records "
                   "are simulated at the study's rate and ISO 2631-1's Wk needs at least 200 Hz (a slower controller: "
                   "its [[controllers]] 'controller_rate_hz')"]
    assert not out.exists()


def test_at_the_lowest_rate_every_case_has_its_metrics(tmp_path):
    """At 200 Hz, the lowest rate accepted, passive's case is ``ok`` with a finite seat VDV and Dz: the bound
    is where the metrics start to work, not above it."""
    _text(tmp_path, 200.0, 200.0)
    run = run_study(load_study(tmp_path / "x.toml"), progress=False)
    (case,) = report_metrics(run)["cases"]
    assert case["status"] == "ok"
    assert case["seat"]["vdv_mps175"] > 0.0 and case["seat"]["dz_mps2"] >= 0.0
    json.dumps(case)  # the entry is plain JSON


@given(floor_hz=st.sampled_from([100.0, 125.0, 200.0, 250.0, 400.0, 500.0]), multiple=st.integers(1, 8),
       offset=st.floats(0.01, 0.99))
@settings(max_examples=60, deadline=None)
def test_a_whole_multiple_of_the_floor_rate_at_or_above_200_hz_is_what_is_accepted(floor_hz, multiple, offset):
    """Property: with generated inputs, a study rate is accepted exactly when it is at least 200 Hz and a whole
    multiple of the floor rate; a rate a fraction of the floor rate off a multiple is refused."""
    rate = floor_hz * multiple
    if rate >= 200.0:
        check_study_rates("s.toml", rate, floor_hz, "vertical", ["bump"])
    else:
        with pytest.raises(InputError, match="is below 200 Hz"):
            check_study_rates("s.toml", rate, floor_hz, "vertical", ["bump"])
    off = floor_hz * (multiple + offset)
    if off >= 200.0:
        with pytest.raises(InputError, match="is not a whole multiple of 'floor_rate_hz'"):
            check_study_rates("s.toml", off, floor_hz, "vertical", ["shocks"])
        check_study_rates("s.toml", off, floor_hz, "vertical", ["csv"])  # a CSV keeps its own rate
