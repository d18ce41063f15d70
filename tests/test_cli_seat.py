"""``workbench seat``: passive design output and bad input."""

from __future__ import annotations

import json

import matplotlib.image
import numpy as np
import pytest

from workbench.cli.figures import FIGURE_DPI
from workbench.cli.main import main
from workbench.seat.passive_design import design_passive_seat_for_class


def test_design_json_matches_the_library(tmp_path):
    out = tmp_path / "design.json"
    assert main(["seat", "design", "--em", "EM1", "--human", "paper", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    lib = design_passive_seat_for_class("EM1", human="paper")
    assert data["ks_n_per_m"] == pytest.approx(lib.ks, rel=1e-12)
    assert data["cs_ns_per_m"] == pytest.approx(lib.cs, rel=1e-12)
    # EM1 is the class where the stroke budget binds (docs/seat.md).
    assert data["constraint_active"] is True
    assert data["stroke_rms_m"] <= data["stroke_budget_m"] * (1 + 1e-4)


def test_bode_writes_a_png(tmp_path):
    out = tmp_path / "bode.png"
    assert main(["seat", "bode", "--human", "paper", "--out", str(out)]) == 0
    image = matplotlib.image.imread(out)
    assert image.shape[:2] == (round(6.0 * FIGURE_DPI), round(8.4 * FIGURE_DPI))  # two 4.2 x 6 in panels
    rgb = image[..., :3]
    assert rgb.std() > 0.05
    assert np.mean(rgb.max(axis=-1) - rgb.min(axis=-1) > 0.3) > 0.001  # coloured curves drawn


@pytest.mark.parametrize("args, message", [
    (["--em", "EM12"], "unknown class 'EM12'"),
    (["--human", "/nonexistent.toml"], "file not found"),
    (["--stroke-budget-m", "-0.01"], "stroke_budget_m must be positive"),
])
def test_bad_design_input(tmp_path, capsys, args, message):
    out = tmp_path / "d.json"
    assert main(["seat", "design", *args, "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and message in err and "\n" not in err
    assert not out.exists()
