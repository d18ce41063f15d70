"""The shipped data and the validation of targets and parameter files."""

from __future__ import annotations

import re

import numpy as np
import pytest

from workbench.errors import InputError
from workbench.human.parameter_files import (
    DEFAULT_PARAMETER_FILE,
    PAPER_PARAMETER_FILE,
    format_parameter_file,
    load_parameter_file,
)
from workbench.data_files import DATA_DIR
from workbench.fitting.targets import load_targets, paper_targets
from workbench.provenance import git_commit

#: What ``provenance.git_commit`` documents: a 40-hex commit, ``-dirty`` if the
#: checkout had uncommitted changes, or ``unknown`` outside a git checkout.
COMMIT_FORM = re.compile(r"[0-9a-f]{40}(-dirty)?|unknown")

TABLE1 = DATA_DIR / "gan2013_vertical_targets.csv"


def test_tables_transcribed():
    t1, t2 = paper_targets("vertical"), paper_targets("fore-aft")
    assert t1.frequency_hz.size == 20 and t2.frequency_hz.size == 21
    # Spot checks against the paper's Tables 1 and 2.
    assert t1.magnitude["stht"][7] == 1.45 and t1.phase_deg["dpmi"][4] == 82
    assert t2.magnitude["apm"][6] == 70.2 and t2.phase_deg["stht"][-1] == -252
    assert np.all(np.diff(t1.frequency_hz) > 0) and np.all(np.diff(t2.frequency_hz) > 0)


def test_table3_transcribed(paper_file):
    v, f = paper_file.vertical, paper_file.fore_aft
    assert (v.m5, v.k41, v.c41, v.k5) == (5.6, 128198.6, 4023.2, 292010.0)
    assert (f.cb, f.ct, f.kb, f.kt, f.ln) == (621.9, 18.9, 9925.7, 772.4, 0.19)
    assert v.total_mass_kg == pytest.approx(53.1)  # not the 55.2 kg of section 4


def test_parameter_file_round_trip(tmp_path, default_file):
    path = tmp_path / "p.toml"
    path.write_text(format_parameter_file(default_file.sets, {"name": "x"}))
    again = load_parameter_file(path)
    assert again.sets == default_file.sets


def test_default_file_records_a_commit():
    """The shipped default set names the commit it was fitted at: a clean one."""
    commit = load_parameter_file(DEFAULT_PARAMETER_FILE).meta["git_commit"]
    assert COMMIT_FORM.fullmatch(commit), commit
    assert not commit.endswith("-dirty"), "refit the default set from a clean checkout"


def test_git_commit_forms(tmp_path):
    assert COMMIT_FORM.fullmatch(git_commit()), git_commit()
    assert git_commit(tmp_path) == "unknown"  # not a git checkout


def _table_with(tmp_path, edit):
    lines = TABLE1.read_text().splitlines()
    path = tmp_path / "t.csv"
    path.write_text("\n".join(edit(lines)) + "\n")
    return path


HEADER = 5  # index of the header line in the shipped table (after 5 comment lines)


@pytest.mark.parametrize("edit, message", [
    (lambda L: L[:HEADER] + [L[HEADER].replace(",apm_phase_deg", "")] + [",".join(r.split(",")[:-1]) for r in L[HEADER + 1:]],
     "missing column 'apm_phase_deg'"),
    (lambda L: L[:HEADER + 3] + [L[HEADER + 3].replace("1.01", "abc", 1)] + L[HEADER + 4:], "'abc' is not a number"),
    (lambda L: L[:HEADER + 3] + [L[HEADER + 3].replace("1.01", "nan", 1)] + L[HEADER + 4:], "is not finite"),
    (lambda L: L[:HEADER + 2] + [L[HEADER + 3], L[HEADER + 2]] + L[HEADER + 4:], "frequencies must increase"),
    (lambda L: L[:HEADER + 2] + [L[HEADER + 2].replace(",175,", ",-175,")] + L[HEADER + 3:],
     "magnitude must not be negative"),
])
def test_bad_target_tables(tmp_path, edit, message):
    path = _table_with(tmp_path, edit)
    with pytest.raises(InputError, match=message) as info:
        load_targets(path)
    text = str(info.value)
    assert str(path) in text and "\n" not in text
    assert "row" in text or "column" in text


def _paper_text():
    return PAPER_PARAMETER_FILE.read_text()


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace('k41 = { value = 128198.6, unit = "N/m" }\n', ""), r"\[vertical\]: missing key 'k41'"),
    (lambda s: s.replace("[vertical]\n", '[vertical]\nk99 = 1.0\n'), "unknown key 'k99'"),
    (lambda s: s.replace("m2 = { value = 9.2,", "m2 = { value = 0.0,"), r"\[vertical\]: 'm2' must be positive, got 0 kg"),
    (lambda s: s.replace("k3 = { value = 13177.7,", "k3 = { value = -5.0,"), r"\[vertical\]: 'k3' must be positive, got -5 N/m"),
    (lambda s: s.replace("c5 = { value = 977.4,", "c5 = { value = 0,"), r"\[vertical\]: 'c5' must be positive"),
    (lambda s: s.replace("c2 = { value = 675.8,", 'c2 = { value = "675.8",'), "'c2' must be a number"),
    (lambda s: s.replace('kt = { value = 772.4, unit = "N*m/rad" }', 'kt = { value = 772.4, unit = "N/m" }'),
     "unit must be 'N\\*m/rad'"),
    (lambda s: s.replace("[fore_aft]", "[sideways]"), r"\[top level\] unknown key 'sideways' \(expected: meta, vertical"),
    (lambda s: s.replace('m2 = { value = 9.2,', 'm2 = { value = 9.2, scale = 2,'),
     r"\[vertical\] m2: unknown key 'scale' \(expected: value, unit\)"),
    (lambda s: s + "\nbroken = = 1\n", "not valid TOML"),
])
def test_bad_parameter_files(tmp_path, edit, message):
    path = tmp_path / "p.toml"
    path.write_text(edit(_paper_text()))
    with pytest.raises(InputError, match=message) as info:
        load_parameter_file(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_fore_aft_without_masses_needs_a_vertical_section(tmp_path):
    text = _paper_text()
    path = tmp_path / "p.toml"
    path.write_text(text[text.index("[fore_aft]"):])
    with pytest.raises(InputError, match="no \\[vertical\\] section to share the masses"):
        load_parameter_file(path)


def test_missing_file():
    with pytest.raises(InputError, match="file not found") as info:
        load_parameter_file("/nonexistent/p.toml")
    assert "/nonexistent/p.toml" in str(info.value)
