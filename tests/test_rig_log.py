"""The rig-log format: round trip, one nominal-plant path for sidecar and TOML, bad inputs."""

from __future__ import annotations


import numpy as np
import pytest

from workbench.cli.main import main
from workbench.errors import InputError
from workbench.fileio import OutputSet
from workbench.rig.description import load_rig
from workbench.rig.log import read_case, read_run, sidecar, write_run
from workbench.rig.model import RunModel

from test_rig_cases import nominal_rig

W = 2 * np.pi * np.geomspace(0.5, 30, 20)


def _columns(n=400, fs=1000.0, seed=0):
    rng = np.random.default_rng(seed)
    return {"time_s": np.arange(n) / fs, "floor_acc_mps2": rng.normal(size=n), "force_cmd_n": np.zeros(n),
            "seat_acc_mps2": rng.normal(size=n), "head_acc_mps2": rng.normal(size=n),
            "stroke_m": 1e-3 * rng.normal(size=n)}


def _write(tmp_path, name="run1", cols=None, doc=None, rig=None):
    rig = rig or nominal_rig()
    cols = cols or _columns()
    doc = doc or sidecar(rig, excitation={"kind": "EM1", "level": 1.0}, controller={"name": "passive"},
                         n_samples=cols["time_s"].size)
    with OutputSet() as out:
        write_run(out, tmp_path, name, cols, doc)
    return tmp_path / f"{name}.json"


def test_round_trip_keeps_signals_and_rig(tmp_path):
    cols = _columns()
    run = read_run(_write(tmp_path, cols=cols))
    for key in ("floor_acc_mps2", "seat_acc_mps2", "head_acc_mps2", "stroke_m"):
        assert np.allclose(getattr(run, key), cols[key], rtol=1e-9, atol=1e-15)  # 10 significant digits
    assert run.passive and run.sample_rate_hz == 1000.0
    assert run.rig.human == nominal_rig().human and run.rig.seat == nominal_rig().seat


def test_sidecar_and_toml_build_the_same_nominal_plant(tmp_path):
    """The same numbers in a TOML rig description and a sidecar: the same A, B to the last bit."""
    toml = tmp_path / "rig.toml"
    toml.write_text('[rig]\nhuman = "default"\ncontroller_rate_hz = 1000\n[seat]\nms = 20.0\nks = 6662.0\n'
                    'cs = 424.1\nstroke_limit_m = 0.05\n[actuator]\nmodel = "first_order"\nbandwidth_hz = 15.0\n')
    from_toml = load_rig(toml)
    doc = sidecar(from_toml, n_samples=400)
    assert doc["actuator"] == {"model": "first_order", "bandwidth_hz": 15.0}
    from_json = read_run(_write(tmp_path, doc=doc)).rig
    a, b = from_toml.nominal_plant(), from_json.nominal_plant()
    assert np.array_equal(a.A, b.A) and np.array_equal(a.B, b.B)
    ha, hb = a.frequency_response(W).complex, b.frequency_response(W).complex
    assert np.max(np.abs(ha - hb)) == 0.0
    assert np.array_equal(RunModel.from_rig(from_toml).a, RunModel.from_rig(from_json).a)


def test_preset_occupant(tmp_path):
    doc = sidecar(nominal_rig(), n_samples=400)
    doc["occupant"] = {"model": "gan-vertical-5dof", "preset": "paper"}
    run = read_run(_write(tmp_path, doc=doc))
    from workbench.human.parameter_files import resolve_parameter_file
    assert run.rig.human == resolve_parameter_file("paper").vertical


def _bad_doc(change):
    doc = sidecar(nominal_rig(), n_samples=400)
    change(doc)
    return doc


@pytest.mark.parametrize("change, message", [
    (lambda d: d.update(sample_rate_hz=500), "sampled at 1000 Hz but run1.json says sample_rate_hz = 500"),
    (lambda d: d.update(n_samples=399), "400 data rows but run1.json says n_samples = 399"),
    (lambda d: d["occupant"].update(model="wan-schimmels"), "occupant.model must be one of gan-vertical-5dof"),
    (lambda d: d.update(occupant={"model": "gan-vertical-5dof", "preset": "tall"}), "occupant.preset must be one of"),
    (lambda d: d["occupant"]["parameters"].pop("k5"), "missing symbol 'k5'"),
    (lambda d: d["seat"].update(frame_mass_kg=-1.0), "[seat] 'frame_mass_kg' must be positive"),
    (lambda d: d["seat"].update(frame_mass=20.0), "[seat] unknown key 'frame_mass' (expected: frame_mass_kg, "),
    (lambda d: d.update(colour="red"), "run1.json: unknown key 'colour' (expected: "),
    (lambda d: d["occupant"]["parameters"].update(k99=1.0), "[occupant.parameters] unknown key 'k99'"),
    (lambda d: d["occupant"].update(height_m=1.8), "[occupant] unknown key 'height_m' (expected: model, parameters, preset)"),
    (lambda d: d["actuator"].update(delay_s=float("nan")), "[actuator] 'delay_s' must be a finite number, got nan"),
    (lambda d: d.pop("sample_rate_hz"), "'sample_rate_hz' is missing"),
    (lambda d: d.update(format="other"), "'format' must be 'seat-rig-log'"),
    (lambda d: d.update(actuator={"model": "hydraulic"}), "model must be one of ideal, first_order, delayed"),
])
def test_bad_sidecars(tmp_path, change, message):
    path = _write(tmp_path, doc=_bad_doc(change))
    with pytest.raises(InputError) as info:
        read_run(path)
    text = str(info.value)
    assert message in text and "\n" not in text and "run1." in text


def _csv_text(tmp_path, mutate):
    path = _write(tmp_path)
    csv = path.with_suffix(".csv")
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join(mutate(lines)) + "\n")
    return path


@pytest.mark.parametrize("mutate, message", [
    (lambda L: [L[0].replace("stroke_m", "travel_m")] + L[1:], "missing column 'stroke_m'"),
    (lambda L: L[:5] + [L[5].replace(L[5].split(",")[3], "nan", 1)] + L[6:], "is not finite"),
    (lambda L: L[:3] + [L[4], L[3]] + L[5:], "time_s is not increasing at data row"),
    (lambda L: L[:100] + L[101:], "not uniformly sampled"),
])
def test_bad_csvs(tmp_path, mutate, message):
    path = _csv_text(tmp_path, mutate)
    with pytest.raises(InputError) as info:
        read_run(path)
    assert message in str(info.value) and "run1.csv" in str(info.value) and "\n" not in str(info.value)


def test_a_bad_run_is_reported_and_skipped_and_mixed_rigs_are_refused(tmp_path):
    _write(tmp_path, "good")
    bad = _write(tmp_path, "bad")
    bad.with_suffix(".csv").write_text("time_s,floor_acc_mps2\n0,1\n")
    runs, skipped = read_case(tmp_path)
    assert [r.name for r in runs] == ["good"]
    assert len(skipped) == 1 and "bad.csv" in skipped[0] and "missing column 'force_cmd_n'" in skipped[0]
    other = sidecar(nominal_rig(), n_samples=400)
    other["seat"]["stiffness_n_per_m"] = 9000.0
    _write(tmp_path, "zz_other", doc=other)
    with pytest.raises(InputError, match="zz_other.json: recorded on a different rig"):
        read_case(tmp_path)


def test_diagnose_cli_on_a_folder_without_runs(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["diagnose", str(tmp_path / "empty"), "--json", str(tmp_path / "d.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "no runs" in err and err.count("\n") == 1
    assert not (tmp_path / "d.json").exists()
