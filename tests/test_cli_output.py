"""The one output tail of the CLIs (:func:`workbench.cli.output.emit`): --json PATH|-, the table, all or none."""

from __future__ import annotations

import json

import numpy as np
import pytest

from workbench.cli.main import main
from workbench.cli.output import emit, json_text
from workbench.errors import InputError

DOC = {"a": 1.5, "b": [1, 2], "name": "x"}


def test_json_to_stdout_the_table_to_stderr(capsys):
    emit(DOC, "the table", "-")
    out, err = capsys.readouterr()
    assert out == json.dumps(DOC, indent=2) + "\n" and err == "the table\n"
    emit(DOC, "the table", "-", indent=1, table_to_stderr=False)
    out, err = capsys.readouterr()
    assert out == json.dumps(DOC, indent=1) + "\n" and err == ""


def test_json_to_a_file_with_the_other_outputs(tmp_path, capsys):
    path = tmp_path / "r.json"
    emit(DOC, "the table", str(path), stage=lambda out: out.write_text(tmp_path / "other.txt", "other"))
    assert path.read_text() == json_text(DOC) and (tmp_path / "other.txt").read_text() == "other"
    assert capsys.readouterr() == ("the table\n", "")
    emit(DOC, "the table", str(path), table_with_json_file=False)
    assert capsys.readouterr() == ("", "")
    emit(DOC, "the table", None)
    assert capsys.readouterr() == ("the table\n", "")


def test_nothing_is_written_when_one_output_fails(tmp_path, capsys):
    def stage(out):
        out.write_text(tmp_path / "first.txt", "first")
        raise InputError("second output refused")

    with pytest.raises(InputError):
        emit(DOC, "t", str(tmp_path / "r.json"), stage=stage)
    assert list(tmp_path.iterdir()) == [] and capsys.readouterr() == ("", "")


def test_iso_and_seat_json_to_stdout_and_to_a_file_are_the_same_bytes(tmp_path, capsys):
    t = np.arange(0.0, 10.0, 1 / 500)
    rows = ["time_s,acc_z"] + [f"{ti:.6f},{np.sin(2 * np.pi * 5 * ti):.9g}" for ti in t]
    (tmp_path / "a.csv").write_text("\n".join(rows) + "\n")
    for argv in (["iso", "evaluate", str(tmp_path / "a.csv"), "--column", "acc_z"],
                 ["seat", "design", "--em", "EM1", "--human", "paper"]):
        assert main(argv) == 0
        table = capsys.readouterr().out
        assert main(argv + ["--json", "-"]) == 0
        out, err = capsys.readouterr()
        assert main(argv + ["--json", str(tmp_path / "r.json")]) == 0
        assert capsys.readouterr() == (table, "")
        # The file and stdout hold the same JSON, written as json.dumps(indent=2) + newline; the table on stderr.
        assert (tmp_path / "r.json").read_text() == out == json.dumps(json.loads(out), indent=2) + "\n"
        assert err == table
