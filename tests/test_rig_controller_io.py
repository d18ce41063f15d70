"""The virtual rig's controller interface: the floor accelerometer, a controller slower than the rig."""

import numpy as np
import pytest

from controllers import LinearController
from workbench.errors import InputError
from workbench.rig.description import build_rig
from workbench.rig.virtual import RunSpec, simulate_run

FS = 1000.0


def _rig():
    return build_rig(name="t", axis="vertical", human="default", human_source="default",
                     seat_values={"ms": 20.0, "ks": 6662.0, "cs": 424.1, "stroke_limit_m": 0.05},
                     cushion_values=None, actuator_model="ideal", actuator_values={}, controller_rate_hz=FS,
                     source="<t>", where="<t>")


def _floor_gain(gain, sample_time_s):
    """u = -gain * floor_acc (a static law, so the command shows exactly what the controller read)."""
    return LinearController([[0.0]], [[0.0]], [[0.0]], [[-gain]], ("floor_acc",), sample_time_s, name="floor")


def test_controller_reads_the_recorded_floor_accelerometer():
    cols = simulate_run(_rig(), (), RunSpec("a", "EM1", 0.5, _floor_gain(30.0, 1 / FS), "floor"), 2.0)
    # The controller reads the same noisy floor sensor the log records, sample by sample.
    np.testing.assert_allclose(cols["force_cmd_n"], -30.0 * cols["floor_acc_mps2"], rtol=1e-12, atol=1e-12)


def test_slower_controller_is_stepped_every_n_samples_and_held():
    cols = simulate_run(_rig(), (), RunSpec("a", "EM1", 0.5, _floor_gain(30.0, 10 / FS), "floor"), 2.0)
    u, w = cols["force_cmd_n"], cols["floor_acc_mps2"]
    k = np.arange(u.size)
    held_from = 10 * (k // 10)
    np.testing.assert_allclose(u, -30.0 * w[held_from], rtol=1e-12, atol=1e-12)
    assert np.count_nonzero(np.diff(u)) <= u.size // 10  # changes only at the controller's steps


def test_sample_time_not_a_multiple_of_the_rig_is_refused():
    with pytest.raises(InputError, match="whole multiple"):
        simulate_run(_rig(), (), RunSpec("a", "EM1", 0.5, _floor_gain(30.0, 1.5 / FS), "floor"), 1.0)


def _law_output(law, measurements):
    """Force of a discrete linear law on a measurement sequence (N, nm), from its initial state (scipy)."""
    from scipy import signal

    _, u, _ = signal.dlsim((law.a, law.b, law.c, law.d, 1.0), measurements, x0=law.initial_state)
    return u[:, 0]


@pytest.mark.parametrize("name", ["skyhook", "lqg"])
def test_cli_records_active_runs_with_a_registered_controller(tmp_path, monkeypatch, name):
    """`workbench rig simulate` resolves a registered controller by name, and the logged command is that
    controller's linear law applied to the logged sensors (lqg reads floor_acc, seat_acc and stroke).  The
    default controllers carry the end-stop guard, which leaves the law's force exactly as it is far from the
    stops (0.5x EM1, 2 s: it never acts here, checked): the law is their small-signal law."""
    import json

    import workbench.plugins as plugins
    from workbench.cli.main import main
    from workbench.rig.log import read_case

    built = []
    real_factory = plugins.controller_factory

    def recording_factory(family):
        factory = real_factory(family)

        def design(context, **options):
            built.append(factory(context, **options))
            return built[-1]
        return design

    monkeypatch.setattr(plugins, "controller_factory", recording_factory)
    config = tmp_path / "v.toml"
    config.write_text('[rig]\nhuman = "default"\n[seat]\nms = 20.0\nks = 6662.0\ncs = 424.1\n'
                      '[virtual]\nduration_s = 2.0\nseed = 2\n'
                      '[[virtual.run]]\nname = "p"\nlevel = 0.5\n'
                      f'[[virtual.run]]\nname = "a"\nlevel = 0.5\ncontroller = "{name}"\n')
    case_dir = tmp_path / "case"
    assert main(["rig", "simulate", str(config), "--out", str(case_dir)]) == 0
    assert json.loads((case_dir / "a.json").read_text())["controller"] == {"name": name}
    runs, skipped = read_case(case_dir)
    active = {r.name: r for r in runs}["a"]
    assert not skipped and len(built) == 1
    (ctrl,) = built
    law = ctrl.small_signal_law()
    assert ctrl.guard is not None and ctrl.guard.active_steps == 0
    assert law is not None and ctrl.sample_time_s * active.sample_rate_hz == pytest.approx(1.0, rel=1e-12)
    u = np.asarray(active.force_cmd_n)
    # What the controller read at step k, from the log: the floor and stroke as logged; the seat-frame
    # accelerometer is logged just after the force update, the controller read it just before, when the
    # previous command still acted: an ideal actuator's force reaches the 20 kg frame directly, 1/ms.
    logged = {"floor_acc": active.floor_acc_mps2, "stroke": active.stroke_m,
              "seat_acc": active.seat_acc_mps2 - np.diff(u, prepend=0.0) / 20.0}
    expected = _law_output(law, np.column_stack([logged[m] for m in ctrl.measurement_names]))
    # The log holds 10 significant digits; the LQG's filter carries their rounding forward to 2.7e-9 of
    # the peak force (measured), hence 1e-8 here (the exact, in-memory check below holds to 1e-9).
    np.testing.assert_allclose(u, expected, rtol=1e-8, atol=1e-8 * np.abs(expected).max())
    assert np.abs(expected).max() > 1.0  # the law did act on the run
    assert float(np.max(np.abs(active.stroke_m))) < 0.05


@pytest.mark.parametrize("name", ["skyhook", "lqg"])
def test_recorded_command_is_the_law_on_the_recorded_sensors(name):
    """In memory (no CSV rounding): the command is the registered controller's linear law run on the
    sensors the rig records, to 1e-9 relative (dlsim against the rig's own loop: round-off only); the
    end-stop guard never acts on this run (checked), so the law is the controller's small-signal law."""
    from workbench.cli.rig import resolve_controller

    rig = _rig()
    ctrl = resolve_controller(name, rig)
    cols = simulate_run(rig, (), RunSpec("a", "EM1", 0.5, ctrl, name, seed=3), 2.0)
    u = cols["force_cmd_n"]
    # seat_acc is recorded after the force update, read before it (see the CLI test above): 1 / ms.
    logged = {"floor_acc": cols["floor_acc_mps2"], "stroke": cols["stroke_m"],
              "seat_acc": cols["seat_acc_mps2"] - np.diff(u, prepend=0.0) / 20.0}
    assert ctrl.guard is not None and ctrl.guard.active_steps == 0
    expected = _law_output(ctrl.small_signal_law(), np.column_stack([logged[m] for m in ctrl.measurement_names]))
    np.testing.assert_allclose(u, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    assert np.abs(expected).max() > 1.0


def test_a_rigs_controller_is_designed_for_its_force_limit(tmp_path):
    """`[virtual] force_limit_n` reaches the design: a 300 N rig's LQG was designed for 1000 N, commanded up to
    1000 N on a run the rig delivered 300 N of, and ran a 30 mm seat's stroke to 81 mm (the diagnosis then
    called the gap "unexplained"); its guard and law are clipped at 300 N now."""
    from workbench.cli.rig import resolve_controller
    from workbench.rig.virtual import load_virtual_rig

    config = tmp_path / "rig.toml"
    config.write_text('[rig]\nname = "vr"\naxis = "vertical"\nhuman = "default"\ncontroller_rate_hz = 500\n'
                      '[seat]\nms = 20.0\nks = 6662.0\ncs = 424.1\nstroke_limit_m = 0.03\n[actuator]\nmodel = "ideal"\n'
                      '[virtual]\nduration_s = 2.0\nforce_limit_n = 300.0\n'
                      '[[virtual.run]]\nname = "a"\nexcitation = "EM1"\nlevel = 3.0\ncontroller = "lqg"\n')
    cfg = load_virtual_rig(config, controller_resolver=resolve_controller)
    ctrl = cfg.runs[0].controller
    assert cfg.force_limit_n == 300.0
    assert ctrl.guard.params.force_limit_n == 300.0 and ctrl.force_limit_n == 300.0
    cols = simulate_run(cfg.rig, (), cfg.runs[0], cfg.duration_s, force_limit_n=cfg.force_limit_n)
    assert np.max(np.abs(cols["force_cmd_n"])) <= 300.0 + 1e-9


def test_a_negative_seed_on_the_command_line_is_one_line(tmp_path, capsys):
    """`--seed -1` reached numpy and printed its traceback (exit 1); as `seed = -5` in the file already was, it is
    one line now, exit 2, nothing written."""
    from workbench.cli.main import main

    config = tmp_path / "v.toml"
    config.write_text('[rig]\nhuman = "default"\n[seat]\nms = 20.0\n[virtual]\nduration_s = 1.0\n'
                      '[[virtual.run]]\nname = "ok"\n')
    assert main(["rig", "simulate", str(config), "--out", str(tmp_path / "case"), "--seed", "-1"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == ["error: --seed: must be a whole number >= 0, got -1"]
    assert not (tmp_path / "case").exists()


def test_a_controller_reading_what_the_rig_does_not_measure_is_refused_at_load(tmp_path):
    """The full-information LQR reads the plant state: refused when the config is read, naming the file and the
    run (the simulation raised "controller measurement 'state' is not available", naming neither)."""
    from workbench.cli.rig import resolve_controller
    from workbench.rig.virtual import load_virtual_rig

    config = tmp_path / "rig.toml"
    config.write_text('[rig]\nname = "vr"\nhuman = "default"\ncontroller_rate_hz = 500\n[seat]\nms = 20.0\n'
                      '[virtual]\nduration_s = 2.0\n[[virtual.run]]\nname = "full"\ncontroller = "lqr"\n')
    with pytest.raises(InputError) as err:
        load_virtual_rig(config, controller_resolver=resolve_controller)
    assert str(err.value) == (f"{config}: run 'full': controller 'lqr' cannot run on the rig: it reads the plant "
                              f"state, which a seat cannot measure (the rig records floor_acc, seat_acc, stroke, "
                              f"stroke_vel)")
