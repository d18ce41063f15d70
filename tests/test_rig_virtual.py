"""The virtual rig against the workbench simulator (an independent engine), and its effect laws."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from workbench.errors import InputError
from workbench.human.vertical import vertical_response
from workbench.rig.effects import Effect, parse_effect, softening_scale
from workbench.rig.virtual import Noise, RunSpec, occupant_for_run, simulate_run
from workbench.simulation import CoulombFriction, SimulationSettings, simulate

from test_rig_cases import nominal_rig, skyhook_like

QUIET = Noise(0.0, 0.0, 0.0)


def _sim_reference(rig, controller, w, elements=(), substeps=4):
    t = np.arange(w.size) / rig.controller_rate_hz
    settings = SimulationSettings(controller_rate_hz=rig.controller_rate_hz, path="per_sample", rk4_substeps=substeps)
    return simulate(rig.nominal_plant(pade=False), controller, t, w, settings, elements=elements)


def test_active_linear_run_matches_the_simulator():
    """Skyhook-like feedback, no effect: the rig's loop and the simulator agree to 1e-9 (both exact)."""
    rig = nominal_rig()
    spec = RunSpec("a", "EM1", 0.7, skyhook_like(), seed=2)
    cols = simulate_run(rig, [], spec, 4.0, noise=QUIET)
    ref = _sim_reference(rig, skyhook_like(), cols["floor_acc_mps2"])
    for ours, theirs in (("seat_acc_mps2", "seat_acc"), ("head_acc_mps2", "head_acc"), ("stroke_m", "stroke"),
                         ("force_cmd_n", "force")):
        scale = np.max(np.abs(ref.channels[theirs]))
        assert np.max(np.abs(cols[ours] - ref.channels[theirs])) <= 1e-9 * scale


def test_friction_matches_the_simulators_coulomb_element():
    """tanh friction (ideal actuator): the rig's sub-steps against the simulator's Lawson-RK4 element.

    Both integrate the friction by the same scheme, fourth-order Lawson-RK4 on the exact linear part (the
    rig's compiled stepper at 8 sub-steps, the simulator's ElementIntegrator at 4).  Measured: stroke
    within 6.2e-8 of its peak, seat acceleration (which carries the friction force directly, 2 m/s^2 of it)
    within 1.8e-6 (with the forces held over each sub-step, before the one stepper: 0.5 % and 1.5 %).
    Bounds: about three times those.
    """
    rig = nominal_rig()
    eff = Effect("suspension-friction", {"force_n": 40.0, "smoothing_mps": 0.01})
    cols = simulate_run(rig, [eff], RunSpec("p", "EM1", 0.6, None, seed=4), 4.0, noise=QUIET, substeps=8)
    zero = skyhook_like(c_sky_ns_per_m=0.0)
    ref = _sim_reference(rig, zero, cols["floor_acc_mps2"], [CoulombFriction(40.0, 0.01)])
    for ours, theirs, tol in (("stroke_m", "stroke", 2e-7), ("seat_acc_mps2", "seat_acc", 5e-6)):
        scale = np.max(np.abs(ref.channels[theirs]))
        assert np.max(np.abs(cols[ours] - ref.channels[theirs])) <= tol * scale
    free = simulate_run(rig, [], RunSpec("p", "EM1", 0.6, None, seed=4), 4.0, noise=QUIET)
    assert np.std(cols["stroke_m"]) < 0.8 * np.std(free["stroke_m"])  # friction visibly holds the seat


def test_softening_moves_the_apparent_mass_resonance_from_about_5_towards_4_hz():
    """Exponent 0.2: the fitted occupant's APM peak falls by 15-30 % from 0.3 to 3 m/s^2 floor r.m.s."""
    rig = nominal_rig()
    eff = Effect("occupant-softening", {"exponent": 0.2})
    f = np.linspace(1.0, 12.0, 2201)
    peaks = []
    for level in (0.3, 3.0):
        h = occupant_for_run(rig, [eff], level)
        peaks.append(f[np.argmax(np.abs(vertical_response(h, f).apm))])
    assert 0.70 <= peaks[1] / peaks[0] <= 0.85
    assert softening_scale("power", 0.2, 1.0) == 1.0 and softening_scale("log", 0.3, 1.0) == 1.0


def test_noise_is_seeded_and_at_the_stated_level():
    rig = nominal_rig()
    spec = RunSpec("p", "EM1", 0.5, None, seed=1)
    a = simulate_run(rig, [], spec, 4.0, noise=Noise(0.05, 0.0, 0.0))
    b = simulate_run(rig, [], spec, 4.0, noise=Noise(0.05, 0.0, 0.0))
    quiet = simulate_run(rig, [], spec, 4.0, noise=QUIET)
    assert np.array_equal(a["head_acc_mps2"], b["head_acc_mps2"])
    assert abs(np.std(a["head_acc_mps2"] - quiet["head_acc_mps2"]) / 0.05 - 1) < 0.05  # 4000 samples: 1.1 % s.e.


@pytest.mark.parametrize("text, message", [
    ("gearbox-backlash", "unknown effect 'gearbox-backlash'"),
    ("end-stop:travel=0.01", r"effect 'end-stop': unknown key 'travel' \(expected: travel_m"),
    ("end-stop:travel_m=abc", "'travel_m' must be a number"),
    ("suspension-friction:law=coulomb", "law must be one of tanh, arctan, sat"),
    ("occupant-mass:factor=-1", "'factor' must be positive"),
])
def test_bad_effects(text, message):
    with pytest.raises(InputError, match=message):
        parse_effect(text)


_VIRTUAL = (Path(__file__).resolve().parents[1] / "data" / "rigs" / "example_virtual_rig.toml").read_text()


@pytest.mark.parametrize("old, new, message", [
    ("substeps = 4", "substeps = 4\ncolour = 1", "[virtual] unknown key 'colour' (expected: duration_s, "),
    ("force_n = 1.0 }", "force_n = 1.0, gyro = 1 }", "[virtual.noise] unknown key 'gyro' (expected: acc_mps2, "),
    ("level = 0.3", "level = 0.3\nspeed = 2", "[[virtual.run]] 1: unknown key 'speed' (expected: name, "),
    ("substeps = 4", "substeps = 0", "[virtual] 'substeps' must be an integer >= 1, got 0"),
    ("duration_s = 20.0", "duration_s = nan", "[virtual] 'duration_s' must be a finite number, got nan"),
    ("stroke_m = 2e-5", "stroke_m = -2e-5", "[virtual.noise] 'stroke_m' must be non-negative, got -2e-05"),
    ("level = 0.3", "level = -0.3", "[[virtual.run]] em1_l030: 'level' must be positive, got -0.3"),
])
def test_bad_virtual_configs_name_file_and_key(tmp_path, old, new, message):
    from workbench.rig.virtual import load_virtual_rig

    path = tmp_path / "v.toml"
    path.write_text(_VIRTUAL.replace(old, new, 1))
    with pytest.raises(InputError) as err:
        load_virtual_rig(path)
    assert str(err.value).startswith(f"{path}: ") and message in str(err.value) and "\n" not in str(err.value)
