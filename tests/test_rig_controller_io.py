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


@pytest.mark.parametrize("name", ["skyhook", "lqg"])
def test_cli_records_active_runs_with_a_registered_controller(tmp_path, name):
    """`workbench rig simulate` resolves a registered controller by name (lqg reads floor_acc)."""
    import json

    from workbench.cli.main import main
    from workbench.rig.log import read_case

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
    assert not skipped and np.all(np.isfinite(active.force_cmd_n))
    # A working controller on a stable loop: it acts (tens of N) and the seat stays within its stroke.
    assert 1.0 < float(np.std(active.force_cmd_n)) < 1000.0
    assert float(np.max(np.abs(active.stroke_m))) < 0.05
