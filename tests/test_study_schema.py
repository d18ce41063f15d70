"""The study file loader: what it accepts, and the one-line errors for what it does not."""

from __future__ import annotations

import pytest

from workbench.errors import InputError
from workbench.study import load_study, parse_study, shipped_studies
from workbench.study.cases import expand_cases

BASE = """
[study]
name = "s"
[[inputs]]
kind = "iso7096"
class = "em6"
[[controllers]]
name = "passive"
"""


def test_defaults_and_normalisation(tmp_path):
    spec = parse_study(BASE, tmp_path / "s.toml")
    assert spec.duration_s == 60.0 and spec.daily_exposure_h == 8.0 and spec.seed == 1
    assert spec.inputs[0].name == "EM6" and spec.inputs[0].design_class == "EM6"
    assert spec.controllers[0].family == "passive"
    assert [o.name for o in spec.occupants] == ["fitted"]


@pytest.mark.parametrize("snippet, words", [
    ("[study]\nname='s'\ncolour='red'\n", ["[study]", "unknown key 'colour'"]),
    ("[extra]\na=1\n", ["[top level]", "unknown key 'extra'"]),
    ("[study]\nduration_s='long'\n", ["'duration_s'", "finite number", "'long'"]),
    ("[study]\nseed=1.5\n", ["'seed'", "integer"]),
    ("[[inputs]]\nkind='iso7096'\nclass='EM1'\nspeed_mps=3\n", ["inputs #2", "unknown key 'speed_mps'"]),
    ("[[inputs]]\nkind='warp'\n", ["'kind'", "warp"]),
    ("[[inputs]]\nkind='sine'\nfrequency_hz=5\n", ["'amplitude_mps2' is missing"]),
    ("[[controllers]]\nname='lqr'\nweight=3\n", ["controllers #2", "unknown key 'weight'"]),
    ("[[occupants]]\nname='a'\ndesign_on='b'\n", ["design_on", "'b'"]),
    ("[seat]\nks=-3\n", ["[seat]", "'ks'", "positive"]),
    ("[seat]\nactuator={model='warp'}\n", ["seat.actuator", "warp"]),
    ("[seat]\nactuator={model='ideal', delay_s=0.01}\n", ["seat.actuator", "unknown key 'delay_s'"]),
    ("[monte_carlo]\nmass_range_kg=[100, 50]\n", ["mass_range_kg"]),
    ("[study\n", ["not valid TOML"]),
])
def test_bad_study_files_name_file_and_key(tmp_path, snippet, words):
    path = tmp_path / "bad.toml"
    text = BASE + "\n" + snippet if not snippet.startswith("[study]") else snippet + BASE.split("[study]\nname = \"s\"", 1)[1]
    with pytest.raises(InputError) as err:
        parse_study(text, path)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg
    for w in words:
        assert w in msg


def test_missing_file_is_input_error(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        load_study(tmp_path / "nope.toml")


def test_sweep_expands_into_named_controllers(tmp_path):
    text = BASE + "\n[[controllers]]\nname='lqr'\noptions={force_weight=2.0}\nsweep={stroke_weight=[10.0, 1e4]}\n"
    spec = parse_study(text, tmp_path / "s.toml")
    names = [c.name for c in spec.controllers]
    assert names == ["passive", "lqr[stroke_weight=10]", "lqr[stroke_weight=10000]"]
    assert spec.controllers[2].options == {"force_weight": 2.0, "stroke_weight": 1e4}


def test_case_expansion_designs_once_per_design_occupant_and_input(tmp_path):
    from workbench.study.occupants import resolve_occupants

    text = BASE + """
[[inputs]]
kind = "bump"
[[controllers]]
name = "lqr"
[[occupants]]
name = "a"
[[occupants]]
name = "b"
parameters = "paper"
design_on = "a"
[[occupants]]
name = "c"
parameters = "wan_schimmels"
design_on = "a"
"""
    spec = parse_study(text, tmp_path / "s.toml")
    occ = resolve_occupants(spec.occupants, "vertical", tmp_path, "s")
    designs, cases = expand_cases(spec, occ)
    assert len(cases) == 2 * 2 * 3          # controllers x inputs x occupants
    assert len(designs) == 2 * 2            # all three occupants designed on 'a'
    assert len({c.case_id for c in cases}) == len(cases)


def test_wan_schimmels_cannot_be_designed_on(tmp_path):
    from workbench.study.occupants import resolve_occupants

    spec = parse_study(BASE + "\n[[occupants]]\nname='w'\nparameters='wan_schimmels'\n", tmp_path / "s.toml")
    with pytest.raises(InputError, match="cannot be designed on 'w'"):
        resolve_occupants(spec.occupants, "vertical", tmp_path, "s")


def test_shipped_studies_load():
    shipped = shipped_studies()
    assert set(shipped) >= {"passive_vs_active", "controller_comparison", "occupant_variation",
                            "weight_sweep", "fit_to_control"}
    for name, path in shipped.items():
        spec = load_study(path)
        assert spec.name == name
    mc = load_study(shipped["occupant_variation"]).monte_carlo
    assert mc.count == 200 and mc.mass_range_kg == (50.0, 100.0)


def test_fade_in_ramps_random_inputs_only(tmp_path):
    import numpy as np

    from workbench.study.inputs import floor_record

    spec = parse_study(BASE + "\n[[inputs]]\nkind='bump'\n", tmp_path / "s.toml")
    em, bump = spec.inputs
    raw = floor_record(em, 0, duration_s=4.0, fs_hz=200.0, seed=1, folder=tmp_path)
    faded = floor_record(em, 0, duration_s=4.0, fs_hz=200.0, seed=1, folder=tmp_path, fade_in_s=1.0)
    t = raw.time_s
    np.testing.assert_array_equal(faded.acc_mps2[t >= 1.0], raw.acc_mps2[t >= 1.0])
    assert faded.acc_mps2[0] == 0.0 and raw.acc_mps2[0] != 0.0
    i = int(np.searchsorted(t, 0.5))
    assert faded.acc_mps2[i] == pytest.approx(0.5 * raw.acc_mps2[i], rel=1e-12)   # (1 - cos(pi/2)) / 2
    b0 = floor_record(bump, 1, duration_s=4.0, fs_hz=200.0, seed=1, folder=tmp_path)
    b1 = floor_record(bump, 1, duration_s=4.0, fs_hz=200.0, seed=1, folder=tmp_path, fade_in_s=1.0)
    np.testing.assert_array_equal(b0.acc_mps2, b1.acc_mps2)
