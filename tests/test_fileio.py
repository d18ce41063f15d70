"""workbench.fileio (OutputSet, the CSV reader) and the one uniform-time check (workbench.validation)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from workbench.errors import InputError
from workbench.fileio import OutputSet, atomic_write_text, read_numeric_csv
from workbench.validation import TIME_STEP_TOLERANCE, uniform_sample_rate_hz


# ---------------------------------------------------------------- OutputSet
def test_output_set_commits_all_together(tmp_path):
    with OutputSet() as out:
        out.write_text(tmp_path / "a" / "x.txt", "x")
        out.write_bytes(tmp_path / "y.bin", b"\x00\x01")
        # Nothing is in place before the commit, only hidden temporary files.
        assert not (tmp_path / "a" / "x.txt").exists() and not (tmp_path / "y.bin").exists()
    assert (tmp_path / "a" / "x.txt").read_text() == "x" and (tmp_path / "y.bin").read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "x.txt", "y.bin"]


def test_output_set_discards_everything_on_error(tmp_path):
    (tmp_path / "keep.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with OutputSet() as out:
            out.write_text(tmp_path / "new" / "deep" / "x.txt", "x")
            out.write_text(tmp_path / "keep.txt", "new")
            raise RuntimeError("later step failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]
    assert (tmp_path / "keep.txt").read_text() == "old"


def test_a_failing_writer_leaves_nothing(tmp_path):
    def writer(tmp):
        tmp.write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(InputError, match=r"x.txt: cannot write \(No space left on device\)"):
        with OutputSet() as out:
            out.write_text(tmp_path / "a.txt", "a")
            out.write_with(tmp_path / "x.txt", writer)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o027, 0o077])
def test_modes_are_those_of_a_plain_open(tmp_path, umask):
    old = os.umask(umask)
    try:
        atomic_write_text(tmp_path / "atomic.txt", "a")
        with open(tmp_path / "plain.txt", "w") as fh:
            fh.write("p")
    finally:
        os.umask(old)
    plain = (tmp_path / "plain.txt").stat().st_mode & 0o777
    assert plain == 0o666 & ~umask
    assert (tmp_path / "atomic.txt").stat().st_mode & 0o777 == plain


# ---------------------------------------------------------------- CSV
def _csv(tmp_path, text, name="d.csv", encoding="utf-8"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


def test_bom_is_accepted(tmp_path):
    path = _csv(tmp_path, "time_s,acc\n0,1\n0.1,2\n", encoding="utf-8-sig")
    assert path.read_bytes()[:3] == b"\xef\xbb\xbf"
    data = read_numeric_csv(path, ["time_s", "acc"])
    np.testing.assert_array_equal(data["time_s"], [0.0, 0.1])


def test_duplicate_column_is_refused_by_name(tmp_path):
    path = _csv(tmp_path, "time_s,acc,acc\n0,1,2\n")
    with pytest.raises(InputError, match=r"d.csv: column 'acc' appears twice"):
        read_numeric_csv(path, ["time_s"])


def test_comments_blank_lines_crlf_and_spaces(tmp_path):
    path = _csv(tmp_path, "# a comment\r\n\r\n time_s , acc \r\n0, 1\r\n# mid\r\n\r\n1 ,2 \r\n")
    data = read_numeric_csv(path, ["time_s", "acc"])
    np.testing.assert_array_equal(data["acc"], [1.0, 2.0])


def test_text_in_an_unread_column_is_ignored(tmp_path):
    path = _csv(tmp_path, "time_s,label,acc\n0,start,1\n1,end,2\n")
    data = read_numeric_csv(path, ["time_s", "acc"])
    assert list(data) == ["time_s", "acc"]
    np.testing.assert_array_equal(data["acc"], [1.0, 2.0])


@pytest.mark.parametrize("body, message", [
    ("0,1\n1,x\n", r"row 3, column 'acc': 'x' is not a number"),
    ("0,1\n# c\n1,\n", r"row 4, column 'acc': '' is not a number"),
    ("0,1\n1,inf\n", r"row 3, column 'acc': value 'inf' is not finite"),
    ("0,1\nnan,2\n", r"row 3, column 'time_s': value 'nan' is not finite"),
    ("0,1\n1,2,3\n", r"row 3: expected 2 cells, found 3"),
    ("0\n1\n", r"row 2: expected 2 cells, found 1"),
    ("", r"no data rows"),
])
def test_bad_rows_are_named_by_line_and_column(tmp_path, body, message):
    path = _csv(tmp_path, "time_s,acc\n" + body)
    with pytest.raises(InputError, match=message):
        read_numeric_csv(path, ["time_s", "acc"])


def test_missing_column_and_empty_file(tmp_path):
    with pytest.raises(InputError, match=r"missing column 'acc' \(header has: time_s, ac\)"):
        read_numeric_csv(_csv(tmp_path, "time_s,ac\n0,1\n"), ["time_s", "acc"])
    with pytest.raises(InputError, match="no header row"):
        read_numeric_csv(_csv(tmp_path, "# only a comment\n\n", name="e.csv"), ["time_s"])


@settings(max_examples=40, deadline=None)
@given(values=st.lists(st.lists(st.floats(allow_nan=False, allow_infinity=False, width=64),
                                min_size=3, max_size=3), min_size=1, max_size=30))
def test_vectorised_read_round_trips_every_float(tmp_path_factory, values):
    """repr() of a float64 parses back to the same bits, through the vectorised path."""
    path = tmp_path_factory.mktemp("csv") / "r.csv"
    path.write_text("a,b,c\n" + "".join(",".join(repr(v) for v in row) + "\n" for row in values))
    data = read_numeric_csv(path, ["a", "b", "c"])
    np.testing.assert_array_equal(np.column_stack([data["a"], data["b"], data["c"]]), np.array(values))


# ---------------------------------------------------------------- uniform time
def test_uniform_rate_and_tolerated_rounding():
    fs = 3000.0
    t = np.round(np.arange(3000) / fs, 6)  # written with microsecond resolution: steps off by 0.15 %
    # The rate comes from the end points, each rounded by <= 0.5 us over ~1 s.
    assert uniform_sample_rate_hz(t, "f") == pytest.approx(fs, rel=1.1e-6)


def test_one_bad_step_is_named():
    t = np.arange(1000) / 1000.0
    t[500:] += 0.02e-3  # one step 2 % long
    with pytest.raises(InputError, match=r"f: non-uniform time step at data row 501 "):
        uniform_sample_rate_hz(t, "f", row_name="data row", first_row=1)
    t = np.arange(1000) / 1000.0
    t[500:] += 0.5 * TIME_STEP_TOLERANCE * 1e-3  # half the tolerance: accepted
    uniform_sample_rate_hz(t, "f")


def test_slow_drift_is_refused_although_every_step_is_within_tolerance():
    """Steps 0.9 % long then 0.9 % short: each within 1 %, but the times wander 4.5 steps off the grid."""
    dt = np.r_[np.full(500, 1.009e-3), np.full(500, 0.991e-3)]
    t = np.r_[0.0, np.cumsum(dt)]
    with pytest.raises(InputError, match=r"time of sample 500 drifts"):
        uniform_sample_rate_hz(t, "f")


@pytest.mark.parametrize("t, message", [
    ([0.0], "at least two samples"),
    ([0.0, np.nan, 2.0], "time of sample 1 is nan"),
    ([0.0, 1.0, 1.0, 2.0], "not increasing at sample 2"),
])
def test_bad_time_vectors(t, message):
    with pytest.raises(InputError, match=message):
        uniform_sample_rate_hz(np.array(t), "f")


def test_the_simulator_uses_the_same_check():
    from workbench.simulation.settings import controller_grid

    t = np.round(np.arange(300) / 3000.0, 6)  # accepted by both the ISO CLI and the simulator
    grid, _, n = controller_grid(t, np.zeros(t.size), 3000.0)
    assert n == 1 and grid.size == t.size
    t = np.arange(300) / 1000.0
    t[100:] += 0.02e-3
    with pytest.raises(InputError, match="floor signal: time_s: non-uniform time step at sample 100 "):
        controller_grid(t, np.zeros(t.size), 1000.0)


def test_controller_rate_ratio_tolerance_scales_with_the_record_length():
    """The controller grid may drift at most 1 % of a step from the floor's times by the last sample."""
    from workbench.simulation.settings import controller_grid

    short = np.arange(100) / (1000.0 * (1 + 5e-5))  # drifts 0.5 % of a step over 99 steps: accepted
    assert controller_grid(short, np.zeros(short.size), 1000.0)[2] == 1
    long = np.arange(100_000) / (1000.0 * (1 + 5e-7))  # drifts 5 % of a step by the end: refused
    with pytest.raises(InputError, match="not an integer multiple"):
        controller_grid(long, np.zeros(long.size), 1000.0)


def test_the_same_destination_spelled_twice_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError, match="named twice"):
        with OutputSet() as out:
            out.write_text("out/x.json", "a")
            out.write_text(tmp_path / "out" / ".." / "out" / "x.json", "b")
    assert list(tmp_path.iterdir()) == []
