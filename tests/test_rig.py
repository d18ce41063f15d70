"""Rig descriptions rebuild the nominal plant; bad descriptions get one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.seat.actuator import DelayedActuator
from workbench.seat.coupling import coupled_vertical_plant
from workbench.errors import InputError
from workbench.rig.description import load_rig
from workbench.seat.suspension import RIGID, VerticalSeatParameters
from workbench.data_files import DATA_DIR

EXAMPLE = DATA_DIR / "rigs" / "example_vertical_rig.toml"
W = 2 * np.pi * np.geomspace(0.5, 30, 25)


def test_example_rig_rebuilds_the_coupled_plant(default_file):
    rig = load_rig(EXAMPLE)
    assert rig.human == default_file.vertical
    assert rig.seat == VerticalSeatParameters(ms=20.0, ks=6662.0, cs=424.1, stroke_limit_m=0.05)
    assert rig.actuator == DelayedActuator(bandwidth_hz=20.0, delay_s=0.005, pade_order=3)
    by_hand = coupled_vertical_plant(default_file.vertical, rig.seat, rig.actuator)
    a = rig.nominal_plant().frequency_response(W).complex
    b = by_hand.frequency_response(W).complex
    assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))  # the same system, element by element
    settings = rig.simulation_settings()
    assert settings.controller_rate_hz == 1000.0 and settings.actuator_delay_s == 0.005


def test_pade_and_exact_delay_plants_agree_below_the_pade_limit():
    """force -> stroke: the Padé plant equals the delay-free plant times e^{-jwd} to 1e-3 below 30 Hz.

    A 3rd-order Padé approximant of 5 ms has phase error well below 0.05 deg for
    w d < 1 rad (about 30 Hz): |e^{j err} - 1| < 1e-3.
    """
    rig = load_rig(EXAMPLE)
    pade, exact = rig.nominal_plant(pade=True), rig.nominal_plant(pade=False)
    i = pade.output_labels.index("stroke")
    hp = pade.frequency_response(W).complex[i, 1]
    he = exact.frequency_response(W).complex[i, 1] * np.exp(-1j * W * 0.005)
    assert np.max(np.abs(hp / he - 1)) < 1e-3


def _write(tmp_path, text, name="rig.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_no_seat_table_means_a_rigid_frame_and_relative_human_paths(tmp_path, paper_file):
    (tmp_path / "people").mkdir()
    (tmp_path / "people" / "h.toml").write_text((DATA_DIR / "gan2013_table3.toml").read_text())
    rig = load_rig(_write(tmp_path, '[rig]\nhuman = "people/h.toml"\n'))
    assert rig.seat == RIGID and rig.human == paper_file.vertical and rig.actuator.delay_s == 0.0
    # A rigid frame: the seat moves with the floor.
    H = rig.nominal_plant().frequency_response(W).complex
    assert np.allclose(H[rig.nominal_plant().output_labels.index("seat_acc"), 0], 1.0, atol=1e-12)


@pytest.mark.parametrize("text, message", [
    ("[rig]\naxis = \"lateral\"\n", "axis must be one of"),
    ("[rig]\n[seats]\n", "[top level] unknown key 'seats' (expected: rig, seat, cushion, actuator)"),
    ("[rig]\ncolour = 1\n", "[rig] unknown key 'colour'"),
    ("[rig]\n[seat]\nms = -3.0\n", "[seat]: 'ms' must be positive"),
    ("[rig]\n[seat]\nks = { value = 5000, unit = \"N/mm\" }\n", "unit must be 'N/m'"),
    ("[rig]\n[seat]\nmass = 20\n", "[seat] unknown key 'mass'"),
    ("[rig]\n[actuator]\nmodel = \"hydraulic\"\n", "model must be one of"),
    ("[rig]\n[actuator]\nmodel = \"ideal\"\ndelay_s = 0.01\n", "[actuator] unknown key 'delay_s' (expected: model)"),
    ("[rig]\n[actuator]\nmodel = \"delayed\"\npade_order = 40\n", "'pade_order' must be between 1 and"),
    ("[rig]\naxis = \"fore-aft\"\n[cushion]\nmp = 2\n", "vertical rig only"),
    ("[rig]\nhuman = \"missing.toml\"\n", "file not found"),
    ("[seat]\nms = 20\n", "missing section [rig]"),
])
def test_bad_rig_descriptions(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_rig(path)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert str(path) in str(info.value) or "missing.toml" in str(info.value)
