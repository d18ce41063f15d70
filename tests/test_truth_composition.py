"""The one composition rule of truths (issue 22 item 2).

* a truth's ``actuator-lag`` is the real actuator: it replaces ``[seat] actuator`` (not in series);
* ``effects`` beside ``preset`` override the preset's effect of the same name and keep the others;
  ``without`` drops one of the preset's effects; a ``without`` naming none is bad input;
* metrics.json ``truths`` shows the resolved effects; designing on a truth with no linear effect warns.

References: the seat's own actuator model (the truth's linear part must be the very plant the
design model is: same frequency response, same delay), and the exact fast path of the simulator
(the "ideal" truth) that the truth simulator must agree with when the truth adds nothing.
"""

from __future__ import annotations

import json
import math
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.cli.main import main
from workbench.rig.effects import parse_effect
from workbench.rig.model import INPUT_COLUMN, SIGNAL_ROW
from workbench.report.document import report_metrics
from workbench.report.html import render_html
from workbench.study.occupants import resolve_occupants
from workbench.study.runner import run_study
from workbench.study.schema import load_study
from workbench.study.setup import study_setup
from workbench.study.truths import (PRESETS, TruthSpec, design_actuator, resolve_effects, truth_parts)

SAME_ACT = "actuator-lag:bandwidth_hz=20,delay_s=0.005"


def _study(tmp_path, truths: str, *, controllers=("passive",), duration_s=2.0,
           actuator='{ model = "delayed", bandwidth_hz = 20.0, delay_s = 0.005 }', extra=""):
    ctrl = "".join(f'\n[[controllers]]\nname = "{c}"\n' for c in controllers)
    text = textwrap.dedent(f"""\
        [study]
        name = "compose"
        duration_s = {duration_s}
        seed = 5
        controller_rate_hz = 500.0
        front_points = 0

        [[occupants]]
        name = "fitted"

        [seat]
        force_limit_n = 1000.0
        stroke_limit_m = 0.05
        actuator = {actuator}

        [[inputs]]
        name = "EM1"
        kind = "iso7096"
        class = "EM1"
        """) + truths + ctrl + extra
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def _frequency_response(model, signal: str, inp: str, frequency_hz: np.ndarray) -> np.ndarray:
    """C (sI - A)^-1 B + D of one input to one signal, times the model's pure delay."""
    b, c = model.b[:, INPUT_COLUMN[inp]], model.c[SIGNAL_ROW[signal]]
    d = model.d[SIGNAL_ROW[signal], INPUT_COLUMN[inp]]
    eye = np.eye(model.a.shape[0])
    s = 2j * math.pi * frequency_hz
    h = np.array([c @ np.linalg.solve(si * eye - model.a, b) + d for si in s])
    return h * (np.exp(-s * model.delay_s) if inp == "force_cmd" else 1.0)


def test_a_truths_actuator_lag_is_the_seats_actuator_not_one_in_series(tmp_path):
    """Seat actuator 20 Hz + 5 ms and a truth with that very actuator-lag: the truth's linear part is the
    design model's plant (same frequency response from the command and the floor, one 5 ms delay), not
    the 10 ms, two-lag series the old rule built."""
    path = _study(tmp_path, f'[[truths]]\nname = "sameact"\neffects = ["{SAME_ACT}"]\n')
    spec = load_study(path)
    setup = study_setup(spec)
    occupant = resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path)[0]
    floor = np.ones(100)  # r.m.s. 1: no occupant effect depends on it here
    _, nominal, _ = truth_parts(setup, occupant, TruthSpec("ideal"), floor)
    _, truth, nonlinear = truth_parts(setup, occupant, spec.truths[0], floor)
    assert nonlinear == []
    assert nominal.delay_s == truth.delay_s == pytest.approx(0.005, abs=1e-15)
    assert truth.a.shape == nominal.a.shape  # one lag state, not two
    f = np.logspace(-1, 2, 25)
    for signal in ("seat_acc", "head_acc", "stroke", "delivered_force"):
        for inp in ("force_cmd", "floor_acc"):
            ref = _frequency_response(nominal, signal, inp, f)
            got = _frequency_response(truth, signal, inp, f)
            # two state-space realisations of one transfer function: agreement to round-off
            np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12 * np.max(np.abs(ref)),
                                       err_msg=f"{inp} -> {signal}")
    # ... and a design on that truth designs on the seat's own actuator
    act = design_actuator(setup, spec.truths[0])
    assert act.bandwidth_hz == setup.actuator.bandwidth_hz == 20.0
    assert act.delay_s == pytest.approx(setup.actuator.delay_s, abs=1e-15)


def _same_actuator_run(tmp, delay_s: float, duration_s: float, *,
                       names=("ideal", "exact", "sameact", "friction")):
    """Default LQG and passive seat, EM1, seat actuator 20 Hz with ``delay_s``; truths (those in ``names``)
    'ideal', 'exact' (the truth simulator with nothing but a force limit no command reaches), 'sameact' (the
    seat's actuator as the truth's actuator-lag) and 'friction' (a truth with no actuator-lag).  Returns
    (case metrics by (controller, truth), the metrics.json document): ``report_metrics``, the document
    ``write_report`` writes less the cases' margins, which no test here reads."""
    lag = f"actuator-lag:bandwidth_hz=20,delay_s={delay_s:g}"
    blocks = {"ideal": '[[truths]]\nname = "ideal"\n',
              "exact": '[[truths]]\nname = "exact"\nforce_limit_n = 1e9\n',
              "sameact": f'[[truths]]\nname = "sameact"\neffects = ["{lag}"]\n',
              "friction": '[[truths]]\nname = "friction"\neffects = ["suspension-friction:force_n=40"]\n'}
    truths = "\n".join(blocks[n] for n in names)
    path = _study(tmp, truths, controllers=("passive", "lqg"), duration_s=duration_s,
                  actuator=f'{{ model = "delayed", bandwidth_hz = 20.0, delay_s = {delay_s} }}')
    run = run_study(load_study(path), progress=False)
    metrics = report_metrics(run)
    return {(c["controller"], c["truth"]): c for c in metrics["cases"]}, metrics


@pytest.fixture(scope="module")
def same_actuator_run(tmp_path_factory):
    """The issue's case: the seat's actuator 20 Hz + 5 ms, declared again as a truth's actuator-lag.
    (by (controller, truth), metrics, the report's index.html text).  The page is ``render_html`` of the
    metrics, which is what ``write_report`` writes as index.html, without the figures (``write_report``'s
    figures were 4-5 s of this fixture; the truth list the test reads is made from metrics["truths"] alone)."""
    by, metrics = _same_actuator_run(tmp_path_factory.mktemp("sameact"), 0.005, 3.0)
    return by, metrics, render_html(metrics, {})


def _close(a: dict, b: dict, rel: float, what: str):
    assert a["status"] == b["status"] == "ok", what
    for key in ("seat_value", "stroke_rms_m"):
        assert a[key] == pytest.approx(b[key], rel=rel), (what, key)
    assert a["head"]["aw_mps2"] == pytest.approx(b["head"]["aw_mps2"], rel=rel), (what, "head aw")


def test_the_default_lqg_on_the_seats_own_actuator_declared_as_a_truth_adds_nothing(same_actuator_run):
    """Before the rule, the LQG went from SEAT 0.154 (ideal) to 3.165 (sameact, 20 s): the truth's lag acted in
    series with the seat's.  Now 'sameact' is the seat's own plant on the truth simulator: the same run as
    'exact' (one engine, one plant: round-off, 1e-9).  Against the ideal truth (the exact fast path) the
    bound is 3 %: a truth with only linear effects is stepped once per sample and its 2.5-period delay is
    rounded to 2 periods (run_truth's ``round(delay / h)`` with one sub-step), so 4 ms against the fast
    path's exact 5 ms (measured 0.55 % on the LQG's SEAT with the head-only cost, 2.0 % with the default
    ``seat_weight = 100``, whose loop reaches higher frequencies; the whole-period test below is 1e-9),
    far from the 20x of the series."""
    by, _, _ = same_actuator_run
    for ctrl in ("passive", "lqg"):
        _close(by[(ctrl, "sameact")], by[(ctrl, "exact")], 1e-9, ctrl)
        _close(by[(ctrl, "sameact")], by[(ctrl, "ideal")], 3e-2, ctrl)
    assert by[("lqg", "sameact")]["seat_value"] < 0.5 * by[("passive", "sameact")]["seat_value"]


def test_on_a_whole_period_delay_the_same_actuator_truth_is_the_ideal_truth_to_round_off(tmp_path):
    """With the delay a whole number of periods (4 ms at 500 Hz) the exact fast path and the truth simulator
    are one discretisation: the LQG's SEAT on 'sameact' equals the ideal truth's to 1e-9."""
    by, _ = _same_actuator_run(tmp_path, 0.004, 2.0, names=("ideal", "sameact"))
    for ctrl in ("passive", "lqg"):
        _close(by[(ctrl, "sameact")], by[(ctrl, "ideal")], 1e-9, ctrl)


def test_metrics_truths_show_the_resolved_actuator(same_actuator_run):
    _, metrics, html = same_actuator_run
    truths = metrics["truths"]
    # the truth's own lag, in place of the seat's (one entry, not two)
    assert truths["sameact"]["effects"] == [SAME_ACT] and truths["sameact"]["actuator"] == "truth"
    # a truth without a lag runs the seat's actuator: listed, and said whose it is
    assert truths["friction"]["effects"] == ["suspension-friction:force_n=40", SAME_ACT]
    assert truths["friction"]["actuator"] == "seat"
    assert truths["ideal"]["effects"] == [SAME_ACT] and truths["ideal"]["actuator"] == "seat"
    # the report's truth table lists the same, and whose actuator it is
    assert "What each truth runs (resolved effects)" in html
    assert f"<b>sameact</b>: {SAME_ACT} (in place of the seat&#x27;s actuator)" in html or \
        f"<b>sameact</b>: {SAME_ACT} (in place of the seat's actuator)" in html
    assert f"suspension-friction:force_n=40; {SAME_ACT} (the seat" in html


def test_the_export_bench_truths_keep_what_they_were():
    """benchmarks/export_acceptance.py's probe truths: friction alone (no actuator lag), the lag alone (no
    friction), each with the preset's stops, sensors and saturation, as before the rule."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import export_acceptance as acc

    truths = {t.name: t for t in acc.rig_study(1.0).truths}
    assert [e.name for e in truths["friction-20"].effects] == ["suspension-friction", "end-stop"]
    assert [e.name for e in truths["actuator-20hz"].effects] == ["actuator-lag", "end-stop"]
    assert [e.name for e in truths["realistic"].effects] == ["suspension-friction", "actuator-lag", "end-stop"]
    for t in truths.values():
        assert t.sensors.acc_bias_mps2 == 0.02 and t.force_limit_n == 1000.0


def test_an_ideal_seat_actuator_adds_nothing_to_the_resolved_effects():
    truth = TruthSpec("t", effects=(parse_effect("end-stop:travel_m=0.05"),), effect_texts=("end-stop:travel_m=0.05",))
    from workbench.seat.actuator import IdealActuator
    out = truth.to_json(IdealActuator())
    assert out["effects"] == ["end-stop:travel_m=0.05"] and "actuator" not in out


def test_effects_beside_a_preset_override_by_name_and_keep_the_others(tmp_path):
    path = _study(tmp_path, '[[truths]]\nname = "t"\npreset = "realistic"\n'
                            'effects = ["suspension-friction:force_n=80", "occupant-mass:factor=1.2"]\n')
    (t,) = load_study(path).truths
    assert [e.name for e in t.effects] == ["suspension-friction", "actuator-lag", "end-stop", "occupant-mass"]
    assert t.effects[0].parameters["force_n"] == 80.0
    assert t.effect_texts[1:3] == PRESETS["realistic"][0][1:3]   # the preset's lag and stops, as the preset spells them
    assert t.effects[3].parameters["factor"] == 1.2
    assert t.sensors.acc_noise_mps2 == 0.02 and t.force_limit_n == 1000.0 and t.source == "file"


def test_without_drops_a_preset_effect(tmp_path):
    path = _study(tmp_path, '[[truths]]\nname = "t"\npreset = "realistic"\nwithout = ["end-stop"]\n')
    (t,) = load_study(path).truths
    assert t.effect_texts == PRESETS["realistic"][0][:2] and t.without == ("end-stop",)
    assert t.to_json()["without"] == ["end-stop"]


def test_a_diagnosis_beside_a_preset_replaces_its_effect_of_that_name(tmp_path):
    doc = {"verdict": "actuator-lag", "runs_used": 5, "effects": [
        {"name": "actuator-lag", "parameters": {"bandwidth_hz": 12.5, "delay_s": 0.007}, "shrink": 0.9}]}
    (tmp_path / "diag.json").write_text(json.dumps(doc))
    path = _study(tmp_path, '[[truths]]\nname = "d"\npreset = "realistic"\ndiagnosis = "diag.json"\n'
                            'without = ["end-stop"]\n')
    (t,) = load_study(path).truths
    assert [e.name for e in t.effects] == ["suspension-friction", "actuator-lag"]
    assert t.effects[1].parameters == {"bandwidth_hz": 12.5, "delay_s": 0.007} and t.source == "diagnosis"


NAMES = ("suspension-friction", "actuator-lag", "end-stop", "occupant-mass", "backrest-contact")


@settings(max_examples=60, deadline=None)
@given(given_names=st.lists(st.sampled_from(NAMES), unique=True), drop=st.sets(st.sampled_from(NAMES[:3])))
def test_resolution_is_the_preset_overridden_by_name_less_without(given_names, drop):
    """Invariant: every name once; a given effect wins over the preset's; a preset effect not dropped and not
    given stays as the preset has it; dropped ones are gone; the preset's order first."""
    preset = tuple((parse_effect(t), t) for t in PRESETS["realistic"][0])
    drop = {n for n in drop if n not in given_names}
    given_effects = tuple((parse_effect(f"{n}"), f"{n}:given") for n in given_names)
    out = resolve_effects(preset, given_effects, tuple(drop))
    names = [e.name for e, _ in out]
    assert len(names) == len(set(names))
    assert set(names) == ({e.name for e, _ in preset} - drop) | set(given_names)
    texts = dict((e.name, t) for e, t in out)
    for e, t in preset:
        if e.name in given_names:
            assert texts[e.name] == f"{e.name}:given"
        elif e.name not in drop:
            assert texts[e.name] == t
    preset_order = [e.name for e, _ in preset if e.name in names]
    assert names[:len(preset_order)] == preset_order


@pytest.mark.parametrize("truth, words", [
    ('preset = "realistic"\nwithout = ["backrest-contact"]\n', ["'without' names 'backrest-contact'",
                                                                "no effect of preset 'realistic'", "end-stop"]),
    ('without = ["end-stop"]\n', ["'without' names 'end-stop'", "preset 'ideal'", "it has none"]),
    ('preset = "realistic"\nwithout = "end-stop"\n', ["'without' must be a list"]),
    ('preset = "realistic"\nwithout = ["end-stop", "end-stop"]\n', ["'end-stop' twice"]),
    ('preset = "realistic"\neffects = ["end-stop:travel_m=0.04"]\nwithout = ["end-stop"]\n',
     ["'without' drops 'end-stop'", "give one of the two"]),
])
def test_a_bad_without_is_one_line_exit_2_nothing_written(tmp_path, capsys, truth, words):
    path = _study(tmp_path, f'[[truths]]\nname = "t"\n{truth}')
    out = tmp_path / "out"
    assert main(["study", "run", str(path), "--out", str(out), "--workers", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and str(path) in err and "truth 't'" in err
    for w in words:
        assert w in err, (w, err)
    assert not out.exists()


def test_design_on_a_truth_with_only_nonlinear_effects_warns_it_is_the_nominal_design(tmp_path, capsys):
    extra = ('\n[[controllers]]\nname = "sky-on-rough"\nfamily = "skyhook"\ndesign_on = "rough"\n'
             '\n[[controllers]]\nname = "sky-on-lag"\nfamily = "skyhook"\ndesign_on = "lag"\n')
    truths = ('[[truths]]\nname = "rough"\neffects = ["suspension-friction:force_n=40", "end-stop:travel_m=0.05"]\n'
              f'\n[[truths]]\nname = "lag"\neffects = ["{SAME_ACT}"]\n')
    path = _study(tmp_path, truths, controllers=(), duration_s=1.5, extra=extra)
    (line,) = load_study(path).design_warnings   # the lagging truth designs on its actuator: no warning
    assert "controller 'sky-on-rough'" in line and "design_on = 'rough'" in line and "nominal design" in line
    assert str(path) in line
    out = tmp_path / "out"
    assert main(["study", "run", str(path), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert f"warning: {line}" in err.splitlines()
