"""The diagnosis on short virtual cases: null -> none, known effects named with their parameters."""

from __future__ import annotations

import json

import numpy as np
import pytest

from workbench.cli.main import main
from workbench.rig.diagnosis import DiagnosisSettings, diagnose
from workbench.rig.effects import Effect
from workbench.rig.gap import band_edges_hz

from test_rig_cases import case


@pytest.fixture(scope="module")
def null_case():
    return case(())


def _coherent_over_noise(u, r, y, fs_hz, segment_s=4.0):
    """Per channel: mean over runs and 1/3-octave bands of C / N, from scipy's Welch spectra.

    ``C = |S_ru|^2 / S_uu`` is the residual's part coherent with the floor ``u``; ``N`` the
    incoherent part of ``y`` over ``L - 1`` segments (at least 1e-4 of its band power).
    u (..., R, n), r and y (..., R, 3, n): any leading axes are a batch of independent cases
    (each row's spectra are computed alone, so a batch equals its cases one by one); (..., 3) out."""
    from scipy import signal

    nper = int(round(segment_s * fs_hz))
    kw = dict(fs=fs_hz, window=np.hanning(nper), nperseg=nper, noverlap=nper // 2, detrend="constant")
    f, suu = signal.welch(u, **kw)
    _, sur = signal.csd(u[..., None, :], r, **kw)
    suy = sur if y is r else signal.csd(u[..., None, :], y, **kw)[1]  # the noise draws pass y as r
    _, syy = signal.welch(y, **kw)
    n_seg = (u.shape[-1] - nper) // (nper // 2) + 1
    coherent = np.abs(sur) ** 2 / suu[..., None, :]
    noise = (syy - np.abs(suy) ** 2 / suu[..., None, :]) / (n_seg - 1)

    def bands(x):
        return np.stack([x[..., (f >= lo) & (f < hi)].sum(-1) for lo, hi in band_edges_hz()], -1)

    return np.mean(bands(coherent) / np.maximum(bands(noise), 1e-4 * bands(syy)), axis=(-3, -1))


def test_null_case_is_none(null_case):
    """A right model: the residual is noise, and the reported gap is that of noise.

    * the gap ratio equals an independent recomputation (scipy Welch spectra of the logs and
      the nominal residual; the diagnosis' max over channels of mean C / N) to round-off;
    * the residual's coherent part in units of its own incoherent part lies inside the
      1-99 % range of 100 seeded draws of pure noise with the same runs and segments: it
      is noise, so the verdict is none."""
    from workbench.rig.candidates import prepare_run

    _, _, logs = null_case
    result = diagnose(logs)
    assert result.verdict == "none" and result.runs_used == 5 and result.effects == []
    fs = logs[0].sample_rate_hz
    data = [prepare_run(log) for log in logs]
    u = np.stack([log.floor_acc_mps2 for log in logs])
    r = np.stack([(d.y - d.y0).T for d in data])
    y = np.stack([d.y.T for d in data])
    assert result.gap_ratio == pytest.approx(float(_coherent_over_noise(u, r, y, fs).max()), rel=1e-9)
    rng = np.random.default_rng(11)
    draws = []
    for _ in range(5):  # the same 100 draws in the same order as one at a time, spectra taken 20 at once
        pairs = [(rng.standard_normal(r.shape), rng.standard_normal(u.shape)) for _ in range(20)]
        noise = np.stack([n for n, _ in pairs])
        draws.extend(_coherent_over_noise(np.stack([f for _, f in pairs]), noise, noise, fs).max(-1))
    assert len(draws) == 100
    lo, hi = np.percentile(draws, [1, 99])
    assert lo <= float(_coherent_over_noise(u, r, r, fs).max()) <= hi, (lo, hi)


def test_actuator_lag_is_named_and_its_parameters_recovered():
    _, _, logs = case((Effect("actuator-lag", {"bandwidth_hz": 6.0, "delay_s": 0.008}),))
    result = diagnose(logs)
    assert result.verdict == "actuator-lag"
    best = result.effects[0]
    assert best.name == "actuator-lag" and best.shrink > 0.8
    # Lag and delay trade off against each other over 12 s runs; their sum at low
    # frequency, the effective delay d + 1 / (2 pi f_b), is what the data pin down.
    tau = best.parameters["delay_s"] + 1 / (2 * np.pi * best.parameters["bandwidth_hz"])
    assert abs(tau / (0.008 + 1 / (2 * np.pi * 6.0)) - 1) < 0.1
    assert abs(best.parameters["bandwidth_hz"] / 6.0 - 1) < 0.3
    assert abs(best.parameters["delay_s"] / 0.008 - 1) < 0.3
    assert set(result.where["runs"]) <= {"a05", "a08"}  # the gap lies where the actuator acts


def test_friction_with_another_smoothing_law_is_named():
    """arctan smoothing generated, tanh fitted: Coulomb level within 25 %."""
    _, _, logs = case((Effect("suspension-friction", {"force_n": 30.0, "smoothing_mps": 0.004}, "arctan"),))
    result = diagnose(logs, settings=DiagnosisSettings(candidates=("suspension-friction", "end-stop",
                                                                   "occupant-mass", "actuator-lag")))
    assert result.verdict == "suspension-friction"
    assert abs(result.effects[0].parameters["force_n"] / 30.0 - 1) < 0.25


def test_cli_simulate_then_diagnose(tmp_path, capsys):
    config = tmp_path / "v.toml"
    config.write_text('[rig]\nhuman = "default"\n[seat]\nms = 20.0\nks = 6662.0\ncs = 424.1\n'
                      '[virtual]\nduration_s = 10.0\nseed = 2\n'
                      + "".join(f'[[virtual.run]]\nname = "r{i}"\nlevel = {lv}\n' for i, lv in
                                enumerate((0.4, 0.7, 1.0))))
    case_dir = tmp_path / "case"
    assert main(["rig", "simulate", str(config), "--effect", "end-stop:travel_m=0.013,stiffness_n_per_m=30000",
                 "--out", str(case_dir)]) == 0
    assert sorted(p.name for p in case_dir.iterdir()) == sorted(f"r{i}.{e}" for i in range(3) for e in ("csv", "json"))
    capsys.readouterr()
    assert main(["diagnose", str(case_dir), "--json", "-", "--out", str(tmp_path / "rep")]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) >= {"verdict", "where", "effects", "runs_used"}
    assert doc["verdict"] == "end-stop" and doc["runs_used"] == 3
    assert set(doc["where"]) == {"channel", "band_hz", "runs"} and len(doc["where"]["band_hz"]) == 2
    first = doc["effects"][0]
    assert set(first) == {"name", "parameters", "gap_heldout_before", "gap_heldout_after", "shrink"}
    assert abs(first["parameters"]["travel_m"] / 0.013 - 1) < 0.1
    html = (tmp_path / "rep" / "diagnosis.html").read_text()
    assert "data:image/png;base64," in html and "end-stop" in html


def test_unexplained_when_no_candidate_fits_and_where_points_at_the_gap():
    """Friction generated, only linear occupant candidates offered: no candidate removes half the gap."""
    _, _, logs = case((Effect("suspension-friction", {"force_n": 30.0}),), duration_s=8.0)
    result = diagnose(logs, settings=DiagnosisSettings(candidates=("occupant-mass",)))
    assert result.verdict == "unexplained"
    assert result.effects[0].shrink < 0.5
    assert result.where["runs"] and result.where["channel"] in ("seat_acc", "head_acc", "stroke")


@pytest.mark.parametrize("argv, message", [
    (["--effect", "gearbox:x=1"], "unknown effect 'gearbox'"),
    (["--effect", "end-stop:travel_m=-0.01"], "'travel_m' must be positive"),
])
def test_rig_simulate_bad_effects_exit_2(tmp_path, capsys, argv, message):
    config = tmp_path / "v.toml"
    config.write_text('[rig]\n[seat]\nms = 20.0\n[[virtual.run]]\nname = "r"\n')
    out = tmp_path / "case"
    assert main(["rig", "simulate", str(config), *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and err.count("\n") == 1
    assert not out.exists()
