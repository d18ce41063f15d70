"""Tests of ``workbench iso evaluate`` (through workbench.cli.main.main)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from workbench.cli.main import main
from workbench.iso.weighting import weighting_magnitude

FS = 500.0


def _write_csv(path, time_s, columns: dict, fmt="{:.9g}"):
    names = ["time_s", *columns]
    rows = [",".join(names)]
    for i, t in enumerate(time_s):
        rows.append(",".join([fmt.format(t)] + [c if isinstance(c, str) else fmt.format(c)
                                                for c in (col[i] for col in columns.values())]))
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def _sine_csv(tmp_path, seconds=30.0, fs=FS, f_hz=5.0, name="acc.csv"):
    t = np.arange(int(seconds * fs)) / fs
    seat = np.sin(2 * np.pi * f_hz * t)
    return _write_csv(tmp_path / name, t, {"acc_z": list(seat), "floor_z": list(2.0 * seat)})


def test_json_to_file_and_table(tmp_path, capsys):
    src = _sine_csv(tmp_path)
    out = tmp_path / "result.json"
    rc = main(["iso", "evaluate", str(src), "--column", "acc_z", "--json", str(out)])
    assert rc == 0
    data = json.loads(out.read_text())
    for key in ("aw_mps2", "vdv_mps175", "mtvv_mps2", "crest_factor", "mtvv_ratio",
                "vdv_ratio", "comfort"):
        assert key in data
    assert "seat_rms" not in data
    # 5 Hz unit sine, 30 s: aw = Wk(5)/sqrt2 up to the start-up transient (< 0.2 % on 30 s).
    assert data["aw_mps2"] == pytest.approx(float(weighting_magnitude("Wk", 5.0)) / math.sqrt(2), rel=2e-3)
    assert data["weighting"] == "Wk" and data["fs_hz"] == pytest.approx(FS)
    table = capsys.readouterr().out
    assert "aw" in table and "comfort" in table and "fairly uncomfortable" in table
    assert not list(tmp_path.glob(".result.json.*"))  # no temp file left


def test_json_to_stdout_with_seat(tmp_path, capsys):
    src = _sine_csv(tmp_path)
    rc = main(["iso", "evaluate", str(src), "--column", "acc_z", "--floor-column", "floor_z",
               "--json", "-"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    # seat = floor/2 sample by sample: SEAT = 0.5 exactly (linearity).
    assert data["seat_rms"] == pytest.approx(0.5, rel=1e-9)
    assert data["seat_vdv"] == pytest.approx(0.5, rel=1e-9)
    assert data["seat_rms_percent"] == pytest.approx(50.0, rel=1e-9)


def test_axis_x_defaults_to_wd_and_health_factor(tmp_path, capsys):
    src = _sine_csv(tmp_path)
    rc = main(["iso", "evaluate", str(src), "--column", "acc_z", "--axis", "x", "--json", "-",
               "--exposure-hours", "8"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert data["weighting"] == "Wd"
    assert data["a8_mps2"] == pytest.approx(1.4 * data["aw_mps2"], rel=1e-12)


def test_off_the_z_axis_the_text_says_iso_2631_5_does_not_apply(tmp_path, capsys):
    """ISO 2631-5:2018 is vertical only: on x the text says so (``--sex`` and the history are accepted on any
    axis, and were dropped without a word), and on z it gives its lines."""
    src = _sine_csv(tmp_path)
    assert main(["iso", "evaluate", str(src), "--column", "acc_z", "--axis", "x", "--sex", "female"]) == 0
    out = capsys.readouterr().out
    assert "  ISO 2631-5         n/a  (vertical axis z only; axis x)" in out.splitlines()
    assert "Dz" not in out
    assert main(["iso", "evaluate", str(src), "--column", "acc_z"]) == 0
    out = capsys.readouterr().out
    assert "ISO 2631-5 Dz" in out and "n/a  (vertical axis z only" not in out


def _assert_bad(capsys, argv, out_path, *fragments):
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error: ") and err.count("\n") == 1, err
    for fragment in fragments:
        assert fragment in err, err
    assert not out_path.exists()
    assert not list(out_path.parent.glob(f".{out_path.name}.*"))


def test_missing_column(tmp_path, capsys):
    src = _sine_csv(tmp_path)
    out = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(src), "--column", "acc_y", "--json", str(out)],
                out, "missing column 'acc_y'")


def test_missing_floor_column(tmp_path, capsys):
    src = _sine_csv(tmp_path)
    out = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(src), "--column", "acc_z", "--floor-column", "nope",
                         "--json", str(out)], out, "missing column 'nope'")


def test_non_numeric_value(tmp_path, capsys):
    t = np.arange(1000) / FS
    acc = [0.1] * 1000
    acc[10] = "abc"
    src = _write_csv(tmp_path / "a.csv", t, {"acc_z": acc})
    out = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(src), "--column", "acc_z", "--json", str(out)],
                out, "'abc' is not a number", "row 12")


def test_nan_value(tmp_path, capsys):
    t = np.arange(1000) / FS
    acc = [0.1] * 1000
    acc[20] = "nan"
    src = _write_csv(tmp_path / "a.csv", t, {"acc_z": acc})
    out = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(src), "--column", "acc_z", "--json", str(out)],
                out, "not finite")


def test_non_uniform_time(tmp_path, capsys):
    t = np.arange(1000) / FS
    t[500:] += 0.5 / FS   # one step 1.5x the others
    src = _write_csv(tmp_path / "a.csv", t, {"acc_z": list(np.zeros(1000))})
    out = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(src), "--column", "acc_z", "--json", str(out)],
                out, "non-uniform time step", "data row 501")


def test_non_increasing_time(tmp_path, capsys):
    t = np.arange(1000) / FS
    t[300] = t[299]
    src = _write_csv(tmp_path / "a.csv", t, {"acc_z": list(np.zeros(1000))})
    out = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(src), "--column", "acc_z", "--json", str(out)],
                out, "time is not increasing", "data row 301")


def test_signal_shorter_than_window(tmp_path, capsys):
    src = _sine_csv(tmp_path, seconds=0.5)
    out = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(src), "--column", "acc_z", "--json", str(out)],
                out, "shorter than the 1 s running r.m.s. window")


def test_unknown_weighting(tmp_path, capsys):
    src = _sine_csv(tmp_path)
    out = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(src), "--column", "acc_z", "--weighting", "Wz",
                         "--json", str(out)], out, "unknown weighting 'Wz'", "Wk")


def test_sample_rate_too_low(tmp_path, capsys):
    src = _sine_csv(tmp_path, fs=100.0, f_hz=2.0)
    out = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(src), "--column", "acc_z", "--json", str(out)],
                out, "100 Hz is too low for Wk", "200 Hz")


def test_missing_file(tmp_path, capsys):
    out = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(tmp_path / "none.csv"), "--column", "acc_z",
                         "--json", str(out)], out, "file not found")


def test_bad_exposure(tmp_path, capsys):
    src = _sine_csv(tmp_path)
    out = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(src), "--column", "acc_z", "--exposure-hours", "-1",
                         "--json", str(out)], out, "--exposure-hours")


def test_existing_output_untouched_on_error(tmp_path, capsys):
    src = _sine_csv(tmp_path, seconds=0.5)
    out = tmp_path / "o.json"
    out.write_text("old", encoding="utf-8")
    rc = main(["iso", "evaluate", str(src), "--column", "acc_z", "--json", str(out)])
    assert rc == 2 and out.read_text() == "old"
    assert capsys.readouterr().err.startswith("error: ")


def test_exposure_hours_scale_a8_and_daily_vdv(tmp_path, capsys):
    """A(8) = k aw sqrt(T/8 h), daily VDV = k VDV (T/T_meas)^1/4, on the CLI path; default T = 8 h."""
    src = _sine_csv(tmp_path)  # 30 s record
    assert main(["iso", "evaluate", str(src), "--column", "acc_z", "--json", "-"]) == 0
    default = json.loads(capsys.readouterr().out)
    assert default["exposure_duration_s"] == 8 * 3600.0 and default["exposure_from"] == "default"
    assert default["a8_mps2"] == pytest.approx(default["aw_mps2"], rel=1e-12)
    assert main(["iso", "evaluate", str(src), "--column", "acc_z", "--exposure-hours", "2"]) == 0
    table = capsys.readouterr().out
    assert "(exposure 2 h, --exposure-hours; k = 1)" in table
    assert main(["iso", "evaluate", str(src), "--column", "acc_z", "--exposure-hours", "2", "--json", "-"]) == 0
    two = json.loads(capsys.readouterr().out)
    assert two["exposure_duration_s"] == 7200.0
    assert two["a8_mps2"] == pytest.approx(0.5 * default["aw_mps2"], rel=1e-12)
    assert two["vdv_exposure_mps175"] == pytest.approx(two["vdv_mps175"] * (7200.0 / 30.0) ** 0.25, rel=1e-12)
    # 30 s of 0.73 m/s^2 is below the action value only if one pretends the day lasts 30 s.
    assert default["a8_status"] == "above action value"


def test_bom_and_duplicate_columns_on_the_cli(tmp_path, capsys):
    src = _sine_csv(tmp_path)
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + src.read_bytes())
    assert main(["iso", "evaluate", str(bom), "--column", "acc_z", "--json", "-"]) == 0
    with_bom = json.loads(capsys.readouterr().out)
    assert main(["iso", "evaluate", str(src), "--column", "acc_z", "--json", "-"]) == 0
    assert with_bom["aw_mps2"] == json.loads(capsys.readouterr().out)["aw_mps2"]
    dup = tmp_path / "dup.csv"
    dup.write_text(src.read_text().replace("floor_z", "acc_z", 1))
    o = tmp_path / "o.json"
    _assert_bad(capsys, ["iso", "evaluate", str(dup), "--column", "acc_z", "--json", str(o)], o,
                "column 'acc_z' appears twice", str(dup))


def test_a_usage_error_is_one_line_starting_error(tmp_path, capsys):
    """argparse's own errors (a missing option) read as every other bad input's: one line starting ``error:``,
    exit 2 (they began with the command's name before)."""
    with pytest.raises(SystemExit) as exit_:
        main(["iso", "evaluate", str(tmp_path / "x.csv")])
    assert exit_.value.code == 2
    assert capsys.readouterr().err.splitlines() == [
        "error: workbench iso evaluate: the following arguments are required: --column"]
