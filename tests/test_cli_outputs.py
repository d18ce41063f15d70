"""Every CLI command's outputs: write failures, all-or-none, file modes, figure formats, ignored flags.

A failure is always: exit status 2, one ``error:`` line on stderr naming the
path, no traceback, and not one new file anywhere under the test's folder.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from workbench.cli import main as cli_main
from workbench.cli.figures import FIGURE_DPI
from workbench.cli.main import main

FS = 200.0


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.fixture
def acc_csv(tmp_path):
    t = np.arange(int(3 * FS)) / FS
    rows = ["time_s,acc_z,floor_z"] + [f"{x:.9g},{np.sin(2 * np.pi * 5 * x):.9g},{2 * np.sin(2 * np.pi * 5 * x):.9g}"
                                       for x in t]
    path = tmp_path / "acc.csv"
    path.write_text("\n".join(rows) + "\n")
    return path


def _expect_failure(tmp_path, capsys, argv, *fragments):
    before = _tree(tmp_path)
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err
    assert _tree(tmp_path) == before  # nothing new, no temporary file, no folder
    return err


def _commands(tmp_path, acc_csv):
    """name -> (argv with {json}/{out} placeholders) for every command with a file output."""
    return {
        "fit": ["fit", "--axis", "vertical", "--params", "paper", "--json", "{path}"],
        "iso": ["iso", "evaluate", str(acc_csv), "--column", "acc_z", "--json", "{path}"],
        "seat-design": ["seat", "design", "--em", "EM6", "--human", "paper", "--json", "{path}"],
        "seat-bode": ["seat", "bode", "--human", "paper", "--out", "{path}"],
    }


BAD_TARGETS = {
    # case -> (path builder, expected fragment)
    "unwritable": (lambda tmp, suffix: Path("/sys") / f"x{suffix}", "cannot write"),  # EACCES even for root
    "proc": (lambda tmp, suffix: Path("/proc") / f"x{suffix}", "cannot write"),
    "folder-given": (lambda tmp, suffix: tmp / f"a_folder{suffix}", "it is a folder"),
    "file-as-folder": (lambda tmp, suffix: tmp / "a_file.txt" / f"x{suffix}", "is not a folder"),
    "dev-null-parent": (lambda tmp, suffix: Path("/dev/null") / f"x{suffix}", "/dev/null"),
}


@pytest.mark.parametrize("case", sorted(BAD_TARGETS))
@pytest.mark.parametrize("command", ["fit", "iso", "seat-design", "seat-bode"])
def test_unwritable_output_is_one_line_and_writes_nothing(tmp_path, capsys, acc_csv, command, case):
    (tmp_path / "a_folder.json").mkdir()
    (tmp_path / "a_folder.png").mkdir()
    (tmp_path / "a_file.txt").write_text("keep")
    build, fragment = BAD_TARGETS[case]
    path = build(tmp_path, ".png" if command == "seat-bode" else ".json")
    argv = [a.replace("{path}", str(path)) for a in _commands(tmp_path, acc_csv)[command]]
    err = _expect_failure(tmp_path, capsys, argv, fragment)
    assert str(path) in err or str(path.parent) in err
    assert (tmp_path / "a_file.txt").read_text() == "keep"


def test_fit_out_existing_file(tmp_path, capsys):
    target = tmp_path / "results"
    target.write_text("not a folder")
    _expect_failure(tmp_path, capsys, ["fit", "--params", "paper", "--out", str(target)],
                    str(target), "must be a folder")
    assert target.read_text() == "not a folder"


def test_fit_partial_outputs_are_all_or_none(tmp_path, capsys):
    """--out DIR would succeed, --json cannot: DIR must not appear (nor parameters.toml or fit.png)."""
    out_dir = tmp_path / "out"
    _expect_failure(tmp_path, capsys, ["fit", "--params", "paper", "--out", str(out_dir),
                                       "--json", "/proc/x.json"], "/proc/x.json")
    assert not out_dir.exists()


def test_fit_same_path_twice_is_refused(tmp_path, capsys):
    out_dir = tmp_path / "out"
    _expect_failure(tmp_path, capsys, ["fit", "--params", "paper", "--out", str(out_dir),
                                       "--json", str(out_dir / "parameters.toml")], "named twice")


def test_console_script_write_failure_has_no_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "workbench.cli.main", "fit", "--params", "paper",
                           "--json", "/proc/x.json"], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: /proc/x.json: cannot write")
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_an_escaping_oserror_becomes_one_line(monkeypatch, capsys):
    """The last line of defence in main(): any OSError, not only the file layer's InputError."""
    def broken(args):
        raise PermissionError(13, "Permission denied", "/somewhere/report.json")

    parser = cli_main.build_parser()
    args = parser.parse_args(["fit", "--params", "paper"])
    monkeypatch.setattr(cli_main, "build_parser", lambda **_: _FixedParser(args, broken))
    assert main(["fit"]) == 2
    assert capsys.readouterr().err == "error: /somewhere/report.json: Permission denied\n"


class _FixedParser:
    def __init__(self, args, run):
        self.args = args
        self.args.run = run

    def parse_args(self, argv):
        return self.args


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640), (0o077, 0o600)])
def test_output_modes_follow_the_umask(tmp_path, capsys, acc_csv, umask, mode):
    old = os.umask(umask)
    try:
        out_dir, js = tmp_path / "out", tmp_path / "r.json"
        assert main(["fit", "--params", "paper", "--out", str(out_dir), "--json", str(js)]) == 0
        iso_js = tmp_path / "iso.json"
        assert main(["iso", "evaluate", str(acc_csv), "--column", "acc_z", "--json", str(iso_js)]) == 0
    finally:
        os.umask(old)
    for path in (js, iso_js, out_dir / "parameters.toml", out_dir / "fit.png"):
        assert path.stat().st_mode & 0o777 == mode, path
    # The folder created for --out gets the umask's folder mode.
    assert out_dir.stat().st_mode & 0o777 == 0o777 & ~umask


# ---------------------------------------------------------------- figures
def _decoded(path: Path) -> np.ndarray:
    import matplotlib.image

    return matplotlib.image.imread(path)


def _assert_drawn(image: np.ndarray, width_px: int, height_px: int):
    """Decodes to the figure's size and holds drawn content (not a blank canvas)."""
    assert image.shape[:2] == (height_px, width_px)
    rgb = image[..., :3].astype(float)
    if rgb.max() > 1.0:  # JPEG decodes to uint8
        rgb = rgb / 255.0
    dark = np.mean(rgb.mean(axis=-1) < 0.5)  # axes, ticks, text and curves
    colour = np.mean(rgb.max(axis=-1) - rgb.min(axis=-1) > 0.3)  # the coloured curves
    assert 0.005 < dark < 0.3, dark
    assert colour > 0.001, colour
    assert rgb.std() > 0.05


def test_bode_pngs_decode_with_drawn_curves_and_the_axes_differ(tmp_path, capsys):
    """Each axis' Bode PNG decodes to its size with drawn curves, and the fore-aft Bode plot is a different
    figure, not the vertical one relabelled (one test: the same two files checked for both)."""
    v, x = tmp_path / "v.png", tmp_path / "x.png"
    assert main(["seat", "bode", "--human", "paper", "--axis", "vertical", "--out", str(v)]) == 0
    assert main(["seat", "bode", "--human", "paper", "--axis", "fore-aft", "--out", str(x)]) == 0
    # plot_bode draws two panels of 4.2 x 6 in each.
    for out in (v, x):
        _assert_drawn(_decoded(out), round(8.4 * FIGURE_DPI), round(6.0 * FIGURE_DPI))
    assert np.mean(np.abs(_decoded(v) - _decoded(x))) > 0.005


@pytest.mark.parametrize("suffix, magic", [(".pdf", b"%PDF"), (".svg", b"<?xml"), (".jpg", b"\xff\xd8\xff"),
                                           (".JPEG", b"\xff\xd8\xff")])
def test_bode_suffix_chooses_the_format(tmp_path, capsys, suffix, magic):
    out = tmp_path / f"bode{suffix}"
    assert main(["seat", "bode", "--human", "paper", "--out", str(out)]) == 0
    assert out.read_bytes()[:len(magic)] == magic
    if suffix.lower() in (".jpg", ".jpeg"):
        _assert_drawn(_decoded(out), round(8.4 * FIGURE_DPI), round(6.0 * FIGURE_DPI))


@pytest.mark.parametrize("name", ["bode.xyz", "bode"])
def test_bode_unknown_suffix_is_refused(tmp_path, capsys, name):
    out = tmp_path / name
    _expect_failure(tmp_path, capsys, ["seat", "bode", "--human", "paper", "--out", str(out)],
                    str(out), "cannot write a figure", ".png")


def test_fit_figure_decodes_with_drawn_curves(tmp_path, capsys):
    out_dir = tmp_path / "out"
    assert main(["fit", "--params", "paper", "--out", str(out_dir)]) == 0
    # plot_fit: 2 x 3 panels on 13 x 7 in.
    _assert_drawn(_decoded(out_dir / "fit.png"), round(13 * FIGURE_DPI), round(7 * FIGURE_DPI))


# ---------------------------------------------------------------- flags
@pytest.mark.parametrize("flags, fragment", [
    (["--weight", "stht=garbage", "--seed", "5"], "--weight: expected CURVE=W"),
    (["--weight", "apm_mag=garbage"], "'garbage' is not a number"),
    (["--seed", "5"], "--seed: only applies to a fit"),
    (["--weight", "apm_mag=2"], "--weight: only applies to a fit"),
    (["--no-progress"], "--no-progress: only applies to a fit"),
    (["--seed", "5", "--weight", "apm_mag=2"], "--seed, --weight: only applies"),
])
def test_fit_flags_that_do_not_apply_are_errors(tmp_path, capsys, flags, fragment):
    _expect_failure(tmp_path, capsys, ["fit", "--params", "paper", *flags, "--out", str(tmp_path / "o"),
                                       "--json", str(tmp_path / "r.json")], fragment)


def test_unparsable_seed_is_a_one_line_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["fit", "--seed", "five"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "invalid int value: 'five'" in err


def _subcommand_parsers():
    import argparse

    out = {}

    def walk(parser, name):
        out[name] = parser
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub_name, sub in action.choices.items():
                    walk(sub, f"{name} {sub_name}")

    walk(cli_main.build_parser(), "workbench")
    return out


def test_every_help_text_is_plain_sentences():
    parsers = _subcommand_parsers()
    assert {"workbench fit", "workbench iso evaluate", "workbench seat design", "workbench seat bode"} <= set(parsers)
    for name, parser in parsers.items():  # the plugins' commands too
        text = parser.format_help()
        for markup in ("``", ":func:", ":class:", ":mod:", ":data:", ":meth:"):
            assert markup not in text, (name, markup)
    for name in ("workbench", "workbench fit", "workbench iso", "workbench iso evaluate", "workbench seat",
                 "workbench seat design", "workbench seat bode"):
        assert parsers[name].description, name  # says what the command does, above the options


# ---------------------------------------------------------------- stdout outputs
def test_seat_design_json_to_stdout(capsys):
    assert main(["seat", "design", "--em", "EM6", "--human", "paper", "--json", "-"]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)  # stdout holds the JSON only
    from workbench.seat.passive_design import design_passive_seat_for_class

    lib = design_passive_seat_for_class("EM6", human="paper")
    assert data["ks_n_per_m"] == pytest.approx(lib.ks, rel=1e-12)
    assert data["damping_ratio"] == pytest.approx(lib.damping_ratio, rel=1e-12)
    assert "ks =" in captured.err  # the table goes to stderr


def test_iso_json_to_stdout_is_pure_json(acc_csv, capsys):
    assert main(["iso", "evaluate", str(acc_csv), "--column", "acc_z", "--json", "-"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["exposure_from"] == "default"
    assert "A(8)" in captured.err
