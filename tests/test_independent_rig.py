"""The benchmark's independent case generator (benchmarks/independent_rig.py) against the workbench's engine."""

import sys
from pathlib import Path

import control
import numpy as np
import pytest

from test_rig_cases import nominal_rig, skyhook_like
from workbench.rig.log import read_case
from workbench.rig.model import RunModel

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import independent_rig as ir  # noqa: E402


@pytest.fixture(scope="module")
def rig():
    return nominal_rig()


def _rel_rms(a, b):
    return np.sqrt(np.mean((a - b) ** 2, axis=0)) / np.sqrt(np.mean(b ** 2, axis=0))


@pytest.fixture(scope="module")
def linear_records(rig):
    # 3 s records: the two tests' numbers are those of 6 s records (measured: worst relative r.m.s. 2.22e-6 on
    # the active run, error ratio 22.8 between 2 and 4 sub-steps, on 2, 3 and 6 s alike).
    runs = [ir.Run("p05", "EM1", 0.5, seed=1), ir.Run("a08", "EM3", 0.8, skyhook_like(), "skyhook-like", seed=2)]
    return {m: ir.simulate_runs(rig, [], runs, 3.0, noise=ir.Noise(0.0, 0.0, 0.0), substeps=m) for m in (2, 4)}


def test_no_effect_matches_the_workbench_linear_simulation(rig, linear_records):
    # The workbench's exact discretisation (RunModel.simulate, same triangle-hold floor, held
    # command) driven by the generator's own floor and recorded command.  RK4 at 0.25 ms: the
    # fastest mode has |lambda h| = 0.41, local error (lambda h)^5 / 120 ~ 1e-4 on a mode that
    # decays within a few steps; measured 2e-6 relative r.m.s. on the active seat acceleration
    # (the command's steps excite the fast modes), below 1e-8 on the passive one.  1e-5 is five
    # times the measured worst and 2000x below the sensor noise (2 %-ish of the signal).
    model = RunModel.from_rig(rig)
    for rec in linear_records[4]:
        y = model.simulate(rec["floor_acc_mps2"], rec["force_cmd_n"], 1000.0)
        yi = np.column_stack([rec["seat_acc_mps2"], rec["head_acc_mps2"], rec["stroke_m"]])
        assert np.all(_rel_rms(yi, y) < 1e-5)


def test_the_error_is_the_rk4_truncation_error(rig, linear_records):
    # Halving the step divides a fourth-order method's error by about 16 (measured 23 on the
    # active run: the fast modes' error is still in its pre-asymptotic range); 8 is the bound.
    model = RunModel.from_rig(rig)
    rec2, rec4 = linear_records[2][1], linear_records[4][1]
    errs = []
    for rec in (rec2, rec4):
        y = model.simulate(rec["floor_acc_mps2"], rec["force_cmd_n"], 1000.0)
        errs.append(_rel_rms(rec["seat_acc_mps2"], y[:, 0]))
    assert errs[0] / errs[1] > 8.0


def test_mck_frequency_response_equals_the_coupled_plant(rig):
    # Two derivations of the same plant: M, C, K assembled element by element here, and the
    # workbench's interconnection of seat, actuator and human state spaces.  Agreement to
    # round-off (1e-9 relative) is the check.
    f = np.logspace(-0.5, 1.7, 60)
    h = ir.frequency_response(rig.human.as_dict(), rig.seat, f)
    plant = rig.nominal_plant(pade=False)
    resp = control.frequency_response(plant, 2 * np.pi * f)
    fr = np.asarray(resp.frdata)                                        # (outputs, inputs, F)
    outs = list(plant.output_labels)
    ins = list(plant.input_labels)
    for c, name in enumerate(("seat_acc", "head_acc", "stroke")):
        for j, inp in enumerate(("floor_acc", "force")):
            ref = fr[outs.index(name), ins.index(inp)]
            assert np.max(np.abs(h[:, c, j] - ref) / np.abs(ref)) < 1e-9


def test_case_is_written_in_the_rig_log_format(rig, tmp_path):
    from workbench.fileio import OutputSet

    runs = [ir.Run("p03", "EM1", 0.3, seed=1), ir.Run("p06", "EM1", 0.6, seed=2)]
    eff = ir.IndependentEffect("cushion-hardening", "piecewise", {"ratio": 3.0, "knee_m": 0.0005})
    records = ir.simulate_runs(rig, [eff], runs, 1.0, seed=5)  # the format's digits do not depend on the length
    with OutputSet() as out:
        ir.write_case(out, tmp_path, rig, runs, records)
    logs, skipped = read_case(tmp_path)
    assert skipped == [] and [r.name for r in logs] == ["p03", "p06"]
    # The CSV keeps 10 significant digits: the read stroke equals the record to 1e-9 relative.
    np.testing.assert_allclose(logs[0].stroke_m, records[0]["stroke_m"], rtol=1e-9, atol=1e-15)


def test_each_alternative_law_changes_the_record(rig):
    # Every law the candidates lack, as the benchmark draws it, moves the noise-free record by
    # more than the sensor noise's r.m.s. (0.02 m/s^2, 20 um) on some channel.  2 s records: the
    # smallest ratio is the piecewise cushion's, 4.6 (6.5 on 4 s records); the others 10 to 590.
    from bench_diagnosis import draw_independent_case

    rng = np.random.default_rng(0)
    wanted = {(n, law) for n, laws in ir.LAWS.items() for law in laws if (n, law) not in ir.CANDIDATE_LAWS}
    seen = {}
    while len(seen) < len(wanted):
        eff, levels, exc = draw_independent_case(rng, lawless_share=1.0)
        if eff is not None and not eff.candidate_form:
            seen.setdefault((eff.name, eff.law), eff)
    runs = [ir.Run("p", "EM1", 1.0, seed=1), ir.Run("a", "EM1", 1.0, skyhook_like(), "skyhook-like", seed=1)]
    base = ir.simulate_runs(rig, [], runs, 2.0, noise=ir.Noise(0.0, 0.0, 0.0), substeps=2)
    peak = max(float(np.max(np.abs(b["stroke_m"]))) for b in base)
    for eff in seen.values():
        if eff.name == "end-stop":  # travel drawn as a fraction of the peak stroke (as the benchmark scales it)
            eff = ir.IndependentEffect(eff.name, eff.law, {**eff.parameters,
                                                           "travel_m": eff.parameters["travel_m"] * peak})
        rec = ir.simulate_runs(rig, [eff], runs, 2.0, noise=ir.Noise(0.0, 0.0, 0.0), substeps=2)
        diff = max(np.sqrt(np.mean((r[c] - b[c]) ** 2)) / scale for r, b in zip(rec, base)
                   for c, scale in (("seat_acc_mps2", 0.02), ("head_acc_mps2", 0.02), ("stroke_m", 2e-5)))
        assert diff > 1.0, (eff.name, eff.law, diff)
