"""Truths in studies: the realistic seat beside the design model, simulated as declared.

References nobody here wrote: the simulator's exact fast path (an "ideal" seat
run through the truth simulator must agree with it), scipy's ``lsim`` for the
actuator's lag of the saturated command, and the sensor errors' own statistics.
"""

from __future__ import annotations

import json
import math
import textwrap

import numpy as np
import pytest
import scipy.signal

from workbench.cli.main import main
from workbench.report.document import report_metrics
from workbench.simulation.result import SimulationResult
from workbench.study.runner import run_study
from workbench.errors import InputError
from workbench.study.schema import load_study

SEAT = "[seat]\nforce_limit_n = 1000.0\nstroke_limit_m = 0.05\n"


def _study(tmp_path, truths: str, *, controllers=("passive", "skyhook"), duration_s=4.0, extra_study="",
           extra=""):
    ctrl = "".join(f'\n[[controllers]]\nname = "{c}"\n' for c in controllers)
    text = textwrap.dedent(f"""\
        [study]
        name = "truths"
        duration_s = {duration_s}
        controller_rate_hz = 500.0
        front_points = 0
        {extra_study}
        [[occupants]]
        name = "fitted"

        [[inputs]]
        name = "EM1"
        kind = "iso7096"
        class = "EM1"
        """) + SEAT + truths + ctrl + extra
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def _run(path):
    """(run, metrics): the study run and its metrics.json document (``report_metrics``, the document
    ``write_report`` writes less each case's margins, which no test here reads).  No report is written:
    its figures were 4-6 s of each run here, and what these tests check is the simulation."""
    run = run_study(load_study(path), progress=False)
    return run, report_metrics(run)


def _record(run, case) -> SimulationResult:
    """The simulation of the metrics entry ``case``, as the run made it: the full-precision record behind
    the report's time-series CSV (which rounds it to 9 significant digits), so every comparison below is
    at least as tight as on the CSV."""
    (made,) = [c for c in run.cases if c.case.case_id == case["case_id"]]
    return made.result


@pytest.fixture(scope="module")
def two_engines(tmp_path_factory):
    """One study, two truths ('ideal': the exact fast path; 'exact': the truth simulator with nothing declared
    but a force limit no command reaches) and two skyhooks: 'skyhook' (its linear law, without the end-stop
    guard: a nonlinear law has no exact fast path) and 'slow' (controller_rate_hz = 100 in the 500 Hz study).
    Cases are independent: each test reads its controller's two cases.  (run, metrics)"""
    tmp = tmp_path_factory.mktemp("two_engines")
    extra = ('\n[[controllers]]\nname = "skyhook"\noptions = { endstop_guard = false }\n'
             '\n[[controllers]]\nname = "slow"\nfamily = "skyhook"\ncontroller_rate_hz = 100.0\n')
    path = _study(tmp, '[[truths]]\nname = "ideal"\n\n[[truths]]\nname = "exact"\nforce_limit_n = 1e9\n',
                  controllers=(), extra=extra)
    return _run(path)


def test_a_seat_without_effects_on_the_truth_simulator_equals_the_exact_simulator(two_engines):
    """Two engines: the ideal truth (exact fast path) and the truth simulator with nothing declared but a
    force limit no command reaches; the skyhook's records agree to round-off."""
    run, metrics = two_engines
    by_truth = {c["truth"]: c for c in metrics["cases"] if c["controller"] == "skyhook"}
    assert by_truth["ideal"]["status"] == by_truth["exact"]["status"] == "ok"
    a, b = _record(run, by_truth["ideal"]), _record(run, by_truth["exact"])
    assert a.path == "fast" and b.path == "truth"
    for name in ("seat_acc", "head_acc", "stroke", "stroke_vel", "force", "force_cmd", "seat_acc_meas"):
        scale = np.max(np.abs(a.channels[name]))
        np.testing.assert_allclose(b.channels[name], a.channels[name], rtol=0, atol=1e-9 * scale, err_msg=name)
    assert by_truth["exact"]["seat_value"] == pytest.approx(by_truth["ideal"]["seat_value"], rel=1e-9)


def test_realistic_truth_is_simulated_as_declared(tmp_path):
    """Saturation, actuator lag and delay, and the sensor errors, each against an independent reference."""
    truths = textwrap.dedent("""\
        [[truths]]
        name = "real"
        preset = "realistic"
        effects = ["actuator-lag:bandwidth_hz=20,delay_s=0.004"]
        without = ["suspension-friction", "end-stop"]
        sensors = { acc_noise_mps2 = 0.05, acc_bias_mps2 = 0.3, stroke_noise_m = 2e-4, stroke_bias_m = 0.001 }
        force_limit_n = 60.0
        """)
    path = _study(tmp_path, truths, controllers=("skyhook",), duration_s=8.0)
    run, metrics = _run(path)
    (case,) = metrics["cases"]
    assert case["truth"] == "real" and case["status"] == "ok"
    assert metrics["truths"]["real"]["source"] == "file"
    assert metrics["truths"]["real"]["effects"] == ["actuator-lag:bandwidth_hz=20,delay_s=0.004"]
    res = _record(run, case)
    ch = res.channels
    cmd, delivered = ch["force_cmd"], ch["force"]
    # The skyhook asks for more than 60 N: the actuator delivers at most that.
    assert np.max(np.abs(cmd)) > 100.0 and np.max(np.abs(delivered)) <= 60.0 + 1e-9
    # Delivered = 20 Hz first-order lag of clip(command), 4 ms later (2 periods at 500 Hz), ZOH:
    # scipy's exact discretisation of the lag, independently of the workbench.
    fs = 500.0
    wb = 2 * math.pi * 20.0
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((np.array([[-wb]]), np.array([[wb]]), np.eye(1), np.zeros((1, 1))),
                                                   1.0 / fs, method="zoh")
    held = np.concatenate([np.zeros(2), np.clip(cmd, -60.0, 60.0)[:-2]])
    ref = scipy.signal.dlsim((ad, bd, cd, dd, 1.0 / fs), held)[1].ravel()
    # A lag's output cannot jump: at t_k (after the update) it is the state the held inputs left.
    # The bound was set for the report's CSV at 9 significant digits (half a unit of the 9th digit of a ~50 N
    # force is 5e-8 N, in the delivered force and in the command the reference is built from); the record
    # here is the unrounded one, so it holds with that margin to spare.
    np.testing.assert_allclose(delivered, ref, rtol=0, atol=2e-7)
    # Sensor errors: the biases by their means, the noise by its spread (N = 4000 samples:
    # the sample mean of N(0, s) is within 4 s / sqrt(N), the spread within 5 %).
    n = ch["seat_acc"].size
    for meas, true, bias, noise in (("floor_acc_meas", "floor_acc", 0.3, 0.05),
                                    ("seat_acc_meas", "seat_acc", -0.3, 0.05),
                                    ("stroke_meas", "stroke", 0.001, 2e-4)):
        # (with a lagging actuator the force has no direct feedthrough: before and after the update agree)
        err = ch[meas] - ch[true]
        assert np.mean(err) == pytest.approx(bias, abs=4 * noise / math.sqrt(n)), meas
        assert np.std(err) == pytest.approx(noise, rel=0.05), meas


def test_an_ablation_truth_that_takes_a_studys_truth_name_is_refused(tmp_path):
    """A realistic truth named "ideal" with ``ablation = true``: the ablation added its own "ideal" (the
    waterfall's start), two truths of one name, and the passive case on the real ideal truth was judged
    against the realistic one's passive (worse than passive)."""
    path = _study(tmp_path, '[[truths]]\nname = "ideal"\npreset = "realistic"\n', controllers=("passive",),
                  extra_study="ablation = true")
    with pytest.raises(InputError) as err:
        load_study(path)
    assert str(err.value) == (f"{path}: [study] ablation adds a truth named 'ideal' (the waterfall's start), and a "
                              f"[[truths]] entry that is not it has that name: rename the entry")
    path = _study(tmp_path, '[[truths]]\nname = "r"\npreset = "realistic"\n\n'
                  '[[truths]]\nname = "r: sensors only"\npreset = "realistic"\n', controllers=("passive",),
                  extra_study="ablation = true")
    with pytest.raises(InputError, match=r"ablation adds a truth named 'r: sensors only' \(a part of 'r'\)"):
        load_study(path)


def test_ablation_runs_each_part_alone_and_records_every_truth(tmp_path):
    path = _study(tmp_path, '[[truths]]\nname = "realistic"\npreset = "realistic"\n', controllers=("passive",),
                  extra_study="ablation = true")
    _, metrics = _run(path)
    truths = [c["truth"] for c in metrics["cases"]]
    assert truths == ["realistic", "ideal", "realistic: suspension-friction only", "realistic: actuator-lag only",
                      "realistic: end-stop only", "realistic: sensors only", "realistic: force-limit only"]
    assert set(metrics["truths"]) == set(truths)
    assert metrics["truths"]["realistic: end-stop only"]["effects"] == ["end-stop:travel_m=0.05"]
    assert metrics["truths"]["realistic: end-stop only"]["ablation_of"] == "realistic"
    for c in metrics["cases"]:
        assert c["status"] == "ok" and isinstance(c["endstop_contact_samples"], int)
    # Friction on a passive seat stiffens it: less stroke than without (the other parts do not move a passive seat).
    stroke = {c["truth"]: c["stroke_rms_m"] for c in metrics["cases"]}
    assert stroke["realistic: suspension-friction only"] < 0.9 * stroke["ideal"]
    assert stroke["realistic: sensors only"] == pytest.approx(stroke["ideal"], rel=1e-9)


def test_design_on_a_truth_designs_on_its_lagging_actuator(tmp_path):
    """design_on: the design context has the truth's actuator (lag and delay) and its sensor noise."""
    import workbench.study.runner as runner
    from workbench.study.cases import expand_cases
    from workbench.study.occupants import resolve_occupants
    from workbench.study.setup import study_setup

    extra = '\n[[controllers]]\nname = "sky-on-real"\nfamily = "skyhook"\ndesign_on = "real"\n'
    path = _study(tmp_path, '[[truths]]\nname = "real"\neffects = ["actuator-lag:bandwidth_hz=15,delay_s=0.006"]\n',
                  controllers=("passive",), extra=extra)
    spec = load_study(path)
    designs, _ = expand_cases(spec, resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path))
    d = next(d for d in designs if d.controller.name == "sky-on-real")
    ctx = runner._design_context(study_setup(spec), d, 1.0)
    assert type(ctx.actuator).__name__ == "DelayedActuator"
    assert ctx.actuator.bandwidth_hz == 15.0 and ctx.actuator.delay_s == pytest.approx(0.006)
    assert dict(ctx.sensor_noise) == {"floor_acc": 0.0, "seat_acc": 0.0, "stroke": 0.0}


@pytest.mark.parametrize("truths, words", [
    ('[[truths]]\nname = "t"\npreset = "fancy"\n', ["truth 't'", "unknown preset 'fancy'"]),
    ('[[truths]]\nname = "t"\neffects = ["gremlins"]\n', ["truth 't'", "unknown effect 'gremlins'"]),
    ('[[truths]]\nname = "t"\neffects = ["suspension-friction:law=stick"]\n', ["truth 't'", "law must be one of"]),
    ('[[truths]]\nname = "t"\neffects = ["end-stop:depth_m=0.1"]\n', ["truth 't'", "unknown key 'depth_m' (expected: "]),
    ('[[truths]]\nname = "t"\nsensors = { gyro_noise = 1.0 }\n', ["truth 't'", "sensors: unknown key 'gyro_noise'"]),
    ('[[truths]]\nname = "t"\nsensors = { acc_noise_mps2 = -0.1 }\n', ["truth 't'", "'acc_noise_mps2'", "non-negative"]),
    ('[[truths]]\nname = "t"\nsensors = { acc_bias_mps2 = "big" }\n', ["truth 't'", "sensors: 'acc_bias_mps2' must be a finite number"]),
    ('[[truths]]\nname = "t"\nforce_limit_n = -5.0\n', ["truth 't'", "'force_limit_n' must be positive, got -5.0"]),
    ('[[truths]]\npreset = "realistic"\n', ["[[truths]] #1", "'name' is missing"]),
    ('[[truths]]\nname = "t"\n\n[[truths]]\nname = "t"\n', ["truth name 't' is used twice"]),
    ('[[truths]]\nname = "t"\nwobble = 1\n', ["[[truths]] #1", "unknown key 'wobble'"]),
])
def test_bad_truths_are_one_line_exit_2_nothing_written(tmp_path, capsys, truths, words):
    path = _study(tmp_path, truths)
    status = main(["study", "run", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert status == 2 and "\n" not in err and err.startswith(f"error: {path}")
    for w in words:
        assert w in err, err
    assert not (tmp_path / "out").exists()


def test_an_lqg_designs_on_a_delay_only_truth(tmp_path):
    """design_on a truth whose actuator is a pure delay: the design models it as a lag at 50 x the controller
    rate (25 kHz) with the delay's Pade; that fast mode overflowed the sampled cost's exponential and every LQG
    design failed ('combined cost weight not positive semidefinite, -1.7e+111').  Now it designs, runs stable
    and beats passive's seat aw on EM1 by far (measured 0.106 against passive's 0.950 m/s^2 over 4 s): held at
    <= 0.2 x passive.  The linear laws compared without the stroke stiffening (which both add alike): designed on
    the truth, 0.0883, against the nominal design's 0.0921 without the floor path's lead (``floor_lead_s = 0``)
    and 0.0886 with the default 3 ms lead (issue 23's twenty-third pass; 0.0870 with 5 ms), which stands in for
    the lag the nominal design does not model; a design on the truth models it and takes no lead."""
    extra = ('\n[[controllers]]\nname = "lqg-d"\nfamily = "lqg"\ndesign_on = "d"\n'
             '\n[[controllers]]\nname = "lqg-d-linear"\nfamily = "lqg"\ndesign_on = "d"\n'
             'options = { stiffening_stroke_lf_weight = 0.0 }\n'
             '\n[[controllers]]\nname = "lqg-linear"\nfamily = "lqg"\n'
             'options = { stiffening_stroke_lf_weight = 0.0 }\n'
             '\n[[controllers]]\nname = "lqg-linear-nolead"\nfamily = "lqg"\n'
             'options = { stiffening_stroke_lf_weight = 0.0, floor_lead_s = 0.0 }\n')
    path = _study(tmp_path, '[[truths]]\nname = "d"\neffects = ["actuator-lag:law=delay-only,delay_s=0.003"]\n',
                  controllers=("passive", "lqg"), extra=extra)
    _, metrics = _run(path)
    cases = {c["controller"]: c for c in metrics["cases"]}
    assert {c["status"] for c in cases.values()} == {"ok"}
    aw = {name: c["seat"]["aw_mps2"] for name, c in cases.items()}
    assert aw["lqg-d"] <= 0.2 * aw["passive"]
    assert aw["lqg-d-linear"] <= aw["lqg-linear-nolead"]  # modelling the delay beats not modelling it
    assert aw["lqg-linear"] <= aw["lqg-linear-nolead"]    # and so does the lead that stands in for it


def test_design_on_naming_no_truth_is_refused(tmp_path, capsys):
    extra = '\n[[controllers]]\nname = "x"\nfamily = "skyhook"\ndesign_on = "nowhere"\n'
    path = _study(tmp_path, '[[truths]]\nname = "real"\npreset = "realistic"\n', extra=extra)
    assert main(["study", "run", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "controller 'x': 'design_on' names no truth: 'nowhere'" in err and "\n" not in err


@pytest.mark.parametrize("doc, words", [
    ({"hello": 1}, "not a 'workbench diagnose --json' output"),
    ({"verdict": "none", "effects": [], "runs_used": 3}, "the verdict is 'none'"),
    ({"verdict": "unexplained", "effects": [], "runs_used": 3}, "the verdict is 'unexplained'"),
])
def test_a_diagnosis_that_names_no_effect_is_refused(tmp_path, capsys, doc, words):
    (tmp_path / "diag.json").write_text(json.dumps(doc))
    path = _study(tmp_path, '[[truths]]\nname = "d"\ndiagnosis = "diag.json"\n')
    assert main(["study", "run", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "truth 'd'" in err and "\n" not in err


def test_a_diagnosis_truth_takes_the_best_candidate(tmp_path):
    doc = {"verdict": "actuator-lag", "runs_used": 5, "effects": [
        {"name": "actuator-lag", "parameters": {"bandwidth_hz": 12.5, "delay_s": 0.007}, "shrink": 0.9},
        {"name": "occupant-mass", "parameters": {"factor": 1.1}, "shrink": 0.2}]}
    (tmp_path / "diag.json").write_text(json.dumps(doc))
    path = _study(tmp_path, '[[truths]]\nname = "d"\ndiagnosis = "diag.json"\n')
    (truth,) = load_study(path).truths
    assert truth.source == "diagnosis" and [e.name for e in truth.effects] == ["actuator-lag"]
    assert truth.effects[0].parameters == {"bandwidth_hz": 12.5, "delay_s": 0.007}


def test_a_controller_at_a_fraction_of_the_study_rate_holds_its_command(two_engines):
    """controller_rate_hz = 100 in a 500 Hz study: a force every 5th sample, held; the same on both engines."""
    run, metrics = two_engines
    by_truth = {c["truth"]: _record(run, c) for c in metrics["cases"] if c["controller"] == "slow"}
    assert set(by_truth) == {"ideal", "exact"}
    cmd = by_truth["ideal"].channels["force_cmd"]
    blocks = cmd[: cmd.size // 5 * 5].reshape(-1, 5)
    assert np.all(blocks == blocks[:, :1]) and np.ptp(blocks[:, 0]) > 10.0
    assert by_truth["ideal"].path == "per_sample"
    np.testing.assert_allclose(by_truth["exact"].channels["stroke"], by_truth["ideal"].channels["stroke"],
                               rtol=0, atol=1e-9 * np.max(np.abs(by_truth["ideal"].channels["stroke"])))


def test_a_controller_rate_that_is_no_whole_fraction_is_refused(tmp_path, capsys):
    extra = '\n[[controllers]]\nname = "odd"\nfamily = "skyhook"\ncontroller_rate_hz = 300.0\n'
    path = _study(tmp_path, "", extra=extra)
    assert main(["study", "run", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "controller 'odd': 'controller_rate_hz' = 300 Hz is not a whole fraction of the study's 500 Hz" in err


def test_a_truths_sensor_noise_raises_the_filters_noise_only_above_its_defaults():
    """design_on passes the truth's sensor noise; the LQG takes it where it is above its own margins."""
    from controllers.options import DEFAULT_NOISE, pop_noise_options
    from workbench.seat.design_context import DesignContext

    quiet = DesignContext(sensor_noise=(("floor_acc", 1e-4), ("seat_acc", 1e-4), ("stroke", 1e-6)))
    assert pop_noise_options({}, "lqg", quiet) == DEFAULT_NOISE
    loud = DesignContext(sensor_noise=(("floor_acc", 0.3), ("seat_acc", 0.05), ("stroke", 1e-3)))
    assert pop_noise_options({}, "lqg", loud) == {"floor_acc": 0.3, "seat_acc": DEFAULT_NOISE["seat_acc"],
                                                   "stroke": 1e-3}
    assert pop_noise_options({"floor_noise_mps2": 0.01}, "lqg", loud)["floor_acc"] == 0.01


def test_the_realistic_presets_stops_sit_at_the_seats_stroke_limit(tmp_path):
    """A 75 mm seat with the realistic preset has its stops at 75 mm (they were at the default seat's 50 mm,
    inside the travel its controllers' end-stop guard plans on); an explicit end-stop keeps its own travel, and
    the default seat's text is unchanged."""
    truths = '[[truths]]\nname = "realistic"\npreset = "realistic"\n'
    path = _study(tmp_path, truths)
    text = path.read_text().replace("stroke_limit_m = 0.05", "stroke_limit_m = 0.075")
    path.write_text(text)
    (truth,) = load_study(path).truths
    stop = [e for e in truth.effects if e.name == "end-stop"][0]
    assert stop.parameters["travel_m"] == 0.075 and "end-stop:travel_m=0.075" in truth.effect_texts
    path.write_text(text.replace('preset = "realistic"\n', 'preset = "realistic"\neffects = ["end-stop:travel_m=0.06"]\n'))
    (truth,) = load_study(path).truths
    assert [e for e in truth.effects if e.name == "end-stop"][0].parameters["travel_m"] == 0.06
    (truth,) = load_study(_study(tmp_path, truths)).truths
    assert "end-stop:travel_m=0.05" in truth.effect_texts


def test_an_occupant_named_as_a_monte_carlo_draw_is_refused(tmp_path):
    """An occupant called "fitted-mc000" beside `[monte_carlo] base = "fitted"`: two occupants of one name, and
    the draw was judged against the other one's passive seat (worse than passive)."""
    path = _study(tmp_path, "", controllers=("passive",),
                  extra='\n[[occupants]]\nname = "fitted-mc000"\nmass_kg = 110.0\n'
                        '\n[monte_carlo]\nbase = "fitted"\ncount = 2\n')
    with pytest.raises(InputError) as err:
        load_study(path)
    assert str(err.value) == (f"{path}: [monte_carlo] its draws are named fitted-mc000 to fitted-mc001, and "
                              f"occupant 'fitted-mc000' has one of those names: rename the occupant")
