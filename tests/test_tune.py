"""``[tune]`` and ``workbench study tune``: parsing and bad input, option specs, end to end, the outputs."""

from __future__ import annotations

import json
import math

import pytest

from workbench.cli.main import main
from workbench.errors import InputError
from workbench.plausibility import RANGES
from workbench.study.schema import load_study
from workbench.study.tune_spec import METRIC_PATHS, metric_value, parse_constraint

#: A tiny study: the passive seat (fast) or the LQG, one input, one occupant, the ideal truth, 2 s.
STUDY = """[study]
name = "{name}"
duration_s = 2.0
front_points = 0

[seat]
stroke_limit_m = 0.05

[[inputs]]
name = "EM1"
kind = "iso7096"
class = "EM1"

[[controllers]]
name = "passive"

[[controllers]]
name = "lqg"
options = {{ emphasis_weight = 50.0 }}

[[controllers]]
name = "mpc"
family = "mpc-osqp"

[tune]
controller = "{controller}"
aggregate = "worst"
objective = "seat_value"
constraints = ["endstop_contact_samples <= 0", "status == 'ok'"]
budget = {budget}
method = "{method}"
seed = 1
{parameters}
"""
PASSIVE_PARAMS = """[tune.parameters]
ks = { low = 5e3, high = 5e4, scale = "log" }
cs = { low = 200.0, high = 3000.0 }
"""
LQG_PARAMS = """[tune.parameters]
stroke_weight = { low = 1e-2, high = 1e2, scale = "log" }
force_weight = { low = 0.1, high = 100.0, scale = "log" }
"""


def write_study(path, *, name="tiny_tune", controller="passive", budget=3, method="tpe", parameters=PASSIVE_PARAMS,
                replace=()):
    text = STUDY.format(name=name, controller=controller, budget=budget, method=method, parameters=parameters)
    for old, new in replace:
        assert old in text, old
        text = text.replace(old, new)
    path.write_text(text)
    return path


def tune(capsys, *argv):
    status = main(["study", "tune", *map(str, argv), "--no-progress"])
    out, err = capsys.readouterr()
    return status, out, err


# --------------------------------------------------------------------------- parsing


def test_a_tune_table_is_parsed_with_its_types_and_ranges(tmp_path):
    spec = load_study(write_study(tmp_path / "s.toml", controller="lqg", parameters=LQG_PARAMS, budget=7))
    t = spec.tune
    assert (t.controller, t.family, t.aggregate, t.objective, t.budget, t.method, t.seed) == \
        ("lqg", "lqg", "worst", "seat_value", 7, "tpe", 1)
    assert [(p.name, p.low, p.high, p.scale, p.type) for p in t.parameters] == \
        [("stroke_weight", 0.01, 100.0, "log", "float"), ("force_weight", 0.1, 100.0, "log", "float")]
    assert [(c.metric, c.op, c.value) for c in t.constraints] == \
        [("endstop_contact_samples", "<=", 0.0), ("status", "==", "ok")]
    assert not t.needs_passive


def test_a_passive_tune_defaults_to_the_plausible_ranges_of_ks_and_cs(tmp_path):
    spec = load_study(write_study(tmp_path / "s.toml", parameters=""))
    got = {p.name: (p.low, p.high, p.scale) for p in spec.tune.parameters}
    assert got == {"ks": (RANGES["seat_stiffness"].low, RANGES["seat_stiffness"].high, "log"),
                   "cs": (RANGES["seat_damping"].low, RANGES["seat_damping"].high, "log")}


def test_an_integer_option_is_tuned_as_an_integer(tmp_path):
    spec = load_study(write_study(tmp_path / "s.toml", controller="mpc",
                                  parameters="[tune.parameters]\nhorizon = { low = 10, high = 40 }\n"))
    (p,) = spec.tune.parameters
    assert (p.name, p.type, p.low, p.high, p.scale) == ("horizon", "int", 10, 40, "linear")


def test_a_study_without_tune_has_none_and_a_worse_than_passive_constraint_needs_the_passive_seat(tmp_path):
    path = write_study(tmp_path / "s.toml", controller="lqg", parameters=LQG_PARAMS,
                       replace=[('"status == \'ok\'"', '"worse_than_passive == false"')])
    assert load_study(path).tune.needs_passive
    text = path.read_text()
    path.write_text(text[: text.index("[tune]")])
    assert load_study(path).tune is None


@pytest.mark.parametrize("text, metric, op, value, good, bad, amount", [
    ("stroke_rms_m <= 0.015", "stroke_rms_m", "<=", 0.015, {"stroke_rms_m": 0.015}, {"stroke_rms_m": 0.02}, 0.005),
    ("seat.vdv_mps175<1", "seat.vdv_mps175", "<", 1.0, {"seat": {"vdv_mps175": 0.5}}, {"seat": {"vdv_mps175": 1.0}},
     1e-12),
    ("endstop_contact_samples >= -2.5e0", "endstop_contact_samples", ">=", -2.5, {"endstop_contact_samples": 0},
     {"endstop_contact_samples": -3}, 0.5),
    ("status != \"failed\"", "status", "!=", "failed", {"status": "ok"}, {"status": "failed"}, 1.0),
    ("worse_than_passive == false", "worse_than_passive", "==", False, {"worse_than_passive": False},
     {"worse_than_passive": True}, 1.0),
])
def test_constraints_parse_and_measure_how_far_a_case_breaks_them(text, metric, op, value, good, bad, amount):
    c = parse_constraint(text, "s.toml: [tune] 'constraints' #1")
    assert (c.metric, c.op, c.value) == (metric, op, value)
    assert c.violation(good) == 0.0
    assert c.violation(bad) == pytest.approx(amount, rel=1e-9, abs=1e-15)
    assert c.violation({}) == 1.0  # a case without the metric (failed) breaks it


@pytest.mark.parametrize("text, words", [
    ("stroke_rms_m", "does not parse"),
    ("stroke_rms_m <= __import__('os')", "does not parse"),
    ("stroke_rms_m =< 0.01", "does not parse"),
    ("stroke_rms <= 0.01", "unknown metric 'stroke_rms'"),
    ("status <= 'ok'", "takes == or !="),
    ("status == 1", "compared with a number"),
    ("stroke_rms_m <= 'x'", "compared with a string"),
    ("stroke_rms_m <= nan", "does not parse"),
])
def test_bad_constraints_are_one_line_errors(text, words):
    with pytest.raises(InputError) as exc:
        parse_constraint(text, "s.toml: [tune] 'constraints' #2")
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("s.toml: [tune] 'constraints' #2") and words in msg


def test_a_constraint_on_named_inputs_is_asked_of_their_cases_only():
    c = parse_constraint("seat_value <= 0.25 on EM1, EM3", "s.toml: [tune] 'constraints' #1", ["EM1", "EM3", "pulse"])
    assert (c.metric, c.op, c.value, c.inputs) == ("seat_value", "<=", 0.25, ("EM1", "EM3"))
    assert c.violation({"input": "EM3", "seat_value": 0.30}) == pytest.approx(0.05, rel=1e-9)
    assert c.violation({"input": "EM1", "seat_value": 0.25}) == 0.0
    assert c.violation({"input": "pulse", "seat_value": 0.40}) == 0.0 and not c.applies({"input": "pulse"})
    assert c.violation({"input": "EM1"}) == 1.0  # a named input's case without the metric breaks it
    # a quoted literal may hold the word; without `on` every case is asked
    q = parse_constraint("status == 'on ok' on pulse", "w", ["pulse"])
    assert (q.value, q.inputs) == ("on ok", ("pulse",))
    assert parse_constraint("seat_value <= 0.25", "w", ["EM1"]).inputs == ()
    # a truth's name scopes it to that truth's cases (the inputs too when both are named)
    t = parse_constraint("seat_vdv_ratio_to_passive <= 0.9 on pulse, realistic", "w", ["EM1", "pulse"],
                         ["ideal", "realistic"])
    assert (t.inputs, t.truths) == (("pulse",), ("realistic",))
    assert t.violation({"input": "pulse", "truth": "realistic", "seat_vdv_ratio_to_passive": 1.0}) == \
        pytest.approx(0.1, rel=1e-9)
    for other in ({"input": "pulse", "truth": "ideal"}, {"input": "EM1", "truth": "realistic"}):
        assert t.violation({**other, "seat_vdv_ratio_to_passive": 1.0}) == 0.0
    for text, words in (("seat_value <= 0.25 on EM2", "'on' names no [[inputs]] or [[truths]] of the study: 'EM2'"),
                        ("seat_value <= 0.25 on EM1,", "input or truth names separated by commas"),
                        ("seat_value <= 0.25 on", "does not parse")):
        with pytest.raises(InputError) as exc:
            parse_constraint(text, "s.toml: [tune] 'constraints' #3", ["EM1"])
        assert "\n" not in str(exc.value) and str(exc.value).startswith("s.toml: [tune] 'constraints' #3")
        assert words in str(exc.value)


BAD = [
    ("unknown label", dict(replace=[('controller = "passive"', 'controller = "lqr"')]),
     ["[tune] 'controller'", "'lqr'"]),
    ("unknown option", dict(controller="lqg", parameters="[tune.parameters]\nstroke_wieght = { low = 1, high = 2 }\n"),
     ["[tune.parameters] 'stroke_wieght'", "no option of 'lqg'"]),
    ("unknown metric", dict(replace=[('objective = "seat_value"', 'objective = "seat_valu"')]),
     ["[tune] 'objective'", "'seat_valu'"]),
    ("non-numeric option", dict(controller="lqg", parameters="[tune.parameters]\nendstop_guard = { low = 0, high = 1 }\n"),
     ["[tune.parameters] 'endstop_guard'", "bool, not a number"]),
    ("low >= high", dict(parameters="[tune.parameters]\nks = { low = 5e4, high = 5e3 }\n"),
     ["[tune.parameters] 'ks'", "low = 50000 >= high = 5000"]),
    ("log with low <= 0", dict(controller="lqg",
                                parameters="[tune.parameters]\nseat_weight = { low = 0.0, high = 10.0, scale = 'log' }\n"),
     ["[tune.parameters] 'seat_weight'", "'log' needs 'low' > 0"]),
    ("constraint", dict(replace=[('"status == \'ok\'"', '"status is ok"')]),
     ["[tune] 'constraints' #2", "does not parse"]),
    ("budget", dict(budget=0), ["[tune] 'budget'", "integer >= 1"]),
    ("constraint on no input", dict(replace=[('"status == \'ok\'"', '"seat_value <= 0.3 on EM3"')]),
     ["[tune] 'constraints' #2", "'on' names no [[inputs]] or [[truths]] of the study: 'EM3'"]),
    ("objective on no input", dict(replace=[('objective = "seat_value"', 'objective = "seat_value on EM1, realistic"')]),
     ["[tune] 'objective'", "'on' names no [[inputs]] or [[truths]] of the study: 'realistic'"]),
    ("method", dict(method="ga"), ["[tune] 'method'", "'ga'"]),
    ("passive outside plausible", dict(parameters="[tune.parameters]\ncs = { low = 10.0, high = 100.0 }\n"),
     ["[tune.parameters] 'cs'", "leaves the range"]),
    ("integer with a fraction", dict(controller="mpc", parameters="[tune.parameters]\nhorizon = { low = 10.5, high = 40 }\n"),
     ["[tune.parameters] 'horizon'", "integer"]),
    ("unknown key", dict(replace=[("seed = 1\n", "seed = 1\nbudjet = 3\n")]), ["[tune] unknown key 'budjet'"]),
    # fallback_count is null on every case of a family that cannot fall back: every trial scored 1e6, "failed"
    ("fallback objective, no MPC", dict(controller="lqg", parameters=LQG_PARAMS,
                                        replace=[('objective = "seat_value"', 'objective = "fallback_count"')]),
     ["[tune] 'objective' names fallback_count, which 'lqg' (family 'lqg') does not keep"]),
    ("fallback constraint, passive", dict(replace=[('"status == \'ok\'"', '"fallback_count <= 0"')]),
     ["[tune] 'constraints' #2 names fallback_count, which 'passive' (family 'passive') does not keep"]),
]


@pytest.mark.parametrize("case, kwargs, words", BAD, ids=[b[0] for b in BAD])
def test_bad_input_is_one_line_naming_the_file_and_key_exit_2_nothing_written(tmp_path, capsys, case, kwargs, words):
    path = write_study(tmp_path / "bad.toml", **kwargs)
    status, out, err = tune(capsys, path, "--out", tmp_path / "out")
    assert status == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}"), err
    for w in words:
        assert w in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_the_families_declare_their_options_types_and_ranges():
    from workbench import plugins

    lqg = plugins.controller_factory("lqg")
    assert lqg.option_specs["stroke_weight"].numeric and lqg.option_specs["stroke_weight"].scale == "log"
    assert lqg.option_specs["endstop_guard"].type == "bool"
    assert set(lqg.option_specs) <= set(lqg.option_names)
    assert plugins.controller_factory("mpc-osqp").option_specs["horizon"].type == "int"
    assert plugins.controller_factory("skyhook").option_specs["damping_n_s_per_m"].type == "float"
    assert plugins.controller_factory("semi-skyhook").option_specs["mode"].type == "str"
    assert dict(plugins.controller_factory("passive").option_specs) == {}


def test_declare_options_refuses_a_spec_for_an_undeclared_option_and_a_bad_range():
    from controllers.base import OptionSpec, declare_options

    with pytest.raises(InputError, match="undeclared option"):
        declare_options("x", ("a",), specs={"b": OptionSpec("float", 0.0, 1.0)})
    with pytest.raises(InputError, match="low < high"):
        OptionSpec("float", 1.0, 1.0)
    with pytest.raises(InputError, match="low > 0"):
        OptionSpec("float", 0.0, 1.0, "log")
    with pytest.raises(InputError, match="no range"):
        OptionSpec("bool", 0.0, 1.0)
    # Without specs a family keeps working: names only, as before.
    assert dict(declare_options("x", ("a",))(lambda context, **o: o).option_specs) == {}


# --------------------------------------------------------------------------- end to end


def test_every_metric_a_tune_may_name_is_in_a_real_case_entry(tmp_path):
    import dataclasses

    from workbench.report.document import case_entries
    from workbench.study.runner import run_study

    spec = load_study(write_study(tmp_path / "s.toml"))
    run = run_study(dataclasses.replace(spec, controllers=spec.controllers[:2]), workers=1, progress=False)
    for entry in case_entries(run, timeseries=False):
        assert entry["status"] == "ok"
        for path, kind in METRIC_PATHS.items():
            *parents, key = path.split(".")
            holder = entry
            for part in parents:
                holder = holder[part]
            assert key in holder, path  # the key is there (a few are null on some cases: fallback_count)
            value = metric_value(entry, path)
            want = {"number": (int, float), "string": str, "bool": bool}[kind]
            assert isinstance(value, want) or (path in ("closed_loop_spectral_radius", "fallback_count")
                                               and value is None), path
    # the head against the passive seat on the same case: 20 log10 of the two 4-6 Hz maxima (computed here)
    by = {e["controller"]: e for e in case_entries(run, timeseries=False)}
    key = "head_transmissibility_4_6hz_max"
    assert by["passive"]["head_transmissibility_4_6hz_db_below_passive"] == 0.0
    assert by["lqg"]["head_transmissibility_4_6hz_db_below_passive"] == pytest.approx(
        20.0 * math.log10(by["passive"][key] / by["lqg"][key]), rel=1e-12)
    assert by["lqg"]["head_transmissibility_4_6hz_db_below_passive"] > 0.0  # the LQG damps the 4-6 Hz head
    # the seat's VDV and Dz against the passive seat's on the same case: the two seat blocks' quotient
    for metric, key in (("seat_vdv_ratio_to_passive", "vdv_mps175"), ("seat_dz_ratio_to_passive", "dz_mps2"),
                        ("seat_peak_ratio_to_passive", "peak_mps2")):
        assert by["passive"][metric] == 1.0
        assert by["lqg"][metric] == pytest.approx(by["lqg"]["seat"][key] / by["passive"]["seat"][key], rel=1e-12)
    assert 0.0 < by["lqg"]["seat_vdv_ratio_to_passive"] < 1.0  # the LQG isolates EM1 better than passive


def test_db_below_passive_is_none_without_two_positive_finite_values_and_needs_the_passive_seat(tmp_path):
    from workbench.report.metrics import db_below_passive

    key = "head_transmissibility_4_6hz_max"
    passive = {key: 0.3}
    assert db_below_passive({key: 0.03}, passive) == pytest.approx(20.0, rel=1e-12)  # a tenth: 20 dB
    assert db_below_passive({key: 0.6}, passive) == pytest.approx(-20.0 * math.log10(2.0), rel=1e-12)
    assert db_below_passive(passive, passive) == 0.0
    for bad in ({key: None}, {key: 0.0}, {key: math.inf}, {}):
        assert db_below_passive(bad, passive) is None
        assert db_below_passive({key: 0.1}, bad) is None
    assert db_below_passive({key: 0.1}, None) is None
    path = write_study(tmp_path / "s.toml", controller="lqg", parameters=LQG_PARAMS,
                       replace=[('"status == \'ok\'"', '"head_transmissibility_4_6hz_db_below_passive >= 12"')])
    assert load_study(path).tune.needs_passive


def test_an_objective_on_named_inputs_aggregates_their_cases_only(tmp_path):
    from workbench.tune.evaluate import evaluate

    two = [("[[controllers]]\nname = \"passive\"", "[[inputs]]\nname = \"EM3\"\nkind = \"iso7096\"\nclass = \"EM3\"\n\n"
            "[[controllers]]\nname = \"passive\"")]
    spec = load_study(write_study(tmp_path / "all.toml", replace=two))
    scoped = load_study(write_study(tmp_path / "em3.toml", replace=two + [
        ('objective = "seat_value"', 'objective = "seat_value on EM3, ideal"')]))
    assert (scoped.tune.objective, scoped.tune.objective_inputs, scoped.tune.objective_truths) == \
        ("seat_value", ("EM3",), ("ideal",))
    params = {"ks": 2.0e4, "cs": 800.0}
    every, em3 = evaluate(spec, params), evaluate(scoped, params)
    by = {c["input"]: c["objective"] for c in every["cases"]}
    assert every["objective"] == max(by.values()) and em3["objective"] == by["EM3"] != by["EM1"]
    assert em3["feasible"] and len(em3["cases"]) == 2  # every case still runs and is constrained


def test_ratio_to_passive_is_none_without_two_finite_values_and_a_positive_passive_one(tmp_path):
    from workbench.report.metrics import ratio_to_passive

    passive = {"seat": {"vdv_mps175": 2.0, "dz_mps2": 4.0}}
    assert ratio_to_passive({"seat": {"vdv_mps175": 0.5}}, passive, "vdv_mps175") == 0.25
    assert ratio_to_passive({"seat": {"dz_mps2": 6.0}}, passive, "dz_mps2") == 1.5
    assert ratio_to_passive({"seat": {"dz_mps2": 0.0}}, passive, "dz_mps2") == 0.0  # no spinal peak: Dz 0
    assert ratio_to_passive(passive, passive, "vdv_mps175") == 1.0
    assert ratio_to_passive({"seat": {"vdv_mps175": 0.5}}, None, "vdv_mps175") is None
    for bad in ({}, {"seat": {}}, {"seat": {"vdv_mps175": None}}, {"seat": {"vdv_mps175": math.nan}},
                {"seat": {"vdv_mps175": True}}):
        assert ratio_to_passive(bad, passive, "vdv_mps175") is None
        assert ratio_to_passive({"seat": {"vdv_mps175": 0.5}}, bad, "vdv_mps175") is None
    assert ratio_to_passive({"seat": {"vdv_mps175": 0.5}}, {"seat": {"vdv_mps175": 0.0}}, "vdv_mps175") is None
    path = write_study(tmp_path / "s.toml", controller="lqg", parameters=LQG_PARAMS,
                       replace=[('objective = "seat_value"', 'objective = "seat_vdv_ratio_to_passive"')])
    assert load_study(path).tune.needs_passive


def test_a_tiny_passive_tune_end_to_end_writes_its_outputs(tmp_path, capsys):
    path = write_study(tmp_path / "s.toml", budget=4)
    out = tmp_path / "out"
    status, stdout, err = tune(capsys, path, "--out", out)
    assert status == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["tune.db", "tune.html", "tune.json", "tune.lock", "tuned.toml"]
    doc = json.loads((out / "tune.json").read_text())
    assert set(doc) >= {"study", "tune", "best", "default", "trials", "executor"}
    assert doc["study"]["name"] == "tiny_tune" and doc["finished_trials"] == 4 == len(doc["trials"])
    assert [t["number"] for t in doc["trials"]] == [0, 1, 2, 3]
    for t in doc["trials"]:
        assert set(t) >= {"number", "params", "objective", "feasible", "duration_s"}
        assert 5e3 <= t["params"]["ks"] <= 5e4 and 200.0 <= t["params"]["cs"] <= 3000.0
    best = doc["best"]
    feasible = [t for t in doc["trials"] if t["feasible"]]
    assert best["objective"] == min(t["objective"] for t in feasible)
    (case,) = best["cases"]
    assert set(case["constraints"]) == {"endstop_contact_samples <= 0", "status == 'ok'"}
    assert case["objective"] == best["objective"]  # one case: worst = that case
    # tuned.toml is a [seat] table that a study takes, with the best ks and cs to the bit.
    import tomllib

    seat = tomllib.loads((out / "tuned.toml").read_text())["seat"]
    assert seat["ks"] == best["params"]["ks"] and seat["cs"] == best["params"]["cs"]
    html = (out / "tune.html").read_text()
    assert html.count("data:image/png;base64,") == 4
    assert f"best: trial #{best['number']}" in stdout
    # The same command again: the budget is spent, nothing runs, the same outputs.
    status, _, _ = tune(capsys, path, "--out", out)
    assert status == 0 and json.loads((out / "tune.json").read_text())["trials"] == doc["trials"]


def test_a_tiny_lqg_tune_pastes_a_controllers_entry_with_the_studys_own_options(tmp_path, capsys):
    import tomllib

    path = write_study(tmp_path / "s.toml", controller="lqg", parameters=LQG_PARAMS, budget=2)
    status, _, err = tune(capsys, path, "--out", tmp_path / "out")
    assert status == 0, err
    doc = json.loads((tmp_path / "out" / "tune.json").read_text())
    entry = tomllib.loads((tmp_path / "out" / "tuned.toml").read_text())["controllers"][0]
    assert entry["name"] == entry["family"] == "lqg"
    assert entry["options"] == {"emphasis_weight": 50.0, **doc["best"]["params"]}
    assert doc["default"]["cases"][0]["status"] == "ok"


def test_a_folder_holding_another_studys_tune_is_refused_and_left_as_it_was(tmp_path, capsys):
    out = tmp_path / "out"
    assert tune(capsys, write_study(tmp_path / "a.toml", budget=1), "--out", out)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    status, _, err = tune(capsys, write_study(tmp_path / "b.toml", name="other", budget=1), "--out", out)
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert "holds the tune of study 'tiny_tune', not 'other'" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    # The same study's name from a changed file: its trials ran another search; a larger budget continues it.
    status, _, err = tune(capsys, write_study(tmp_path / "a.toml", budget=1, method="de"), "--out", out)
    assert status == 2 and "another version" in err
    status, _, err = tune(capsys, write_study(tmp_path / "a.toml", budget=2), "--out", out)
    assert status == 0, err
    doc = json.loads((out / "tune.json").read_text())
    assert [t["number"] for t in doc["trials"]] == [0, 1] and doc["trials"][0]["params"] == \
        json.loads(before["tune.json"])["trials"][0]["params"]


def test_a_second_process_on_the_folder_is_refused_with_one_line(tmp_path, capsys):
    from workbench.tune.tuner import tune_lock

    out = tmp_path / "out"
    out.mkdir()
    path = write_study(tmp_path / "s.toml", budget=1)
    with tune_lock(out):  # another open file description: flock refuses it as it would another process
        status, _, err = tune(capsys, path, "--out", out)
    assert status == 2
    (line,) = err.strip().splitlines()
    assert "another 'workbench study tune' is running" in line
    assert sorted(p.name for p in out.iterdir()) == ["tune.lock"]
    assert tune(capsys, path, "--out", out)[0] == 0  # released


def test_study_run_runs_a_study_with_tune_as_written(tmp_path, capsys):
    path = write_study(tmp_path / "s.toml", replace=[('[[controllers]]\nname = "mpc"\nfamily = "mpc-osqp"\n', "")])
    status = main(["study", "run", str(path), "--out", str(tmp_path / "rep"), "--workers", "1", "--no-progress"])
    capsys.readouterr()
    assert status == 0
    metrics = json.loads((tmp_path / "rep" / "metrics.json").read_text())
    assert [c["controller"] for c in metrics["cases"]] == ["passive", "lqg"]
    assert metrics["cases"][1]["options"] == {"emphasis_weight": 50.0}


@pytest.mark.parametrize("method", ["cmaes", "de"])
def test_cmaes_and_de_finish_their_budget_with_penalised_values(tmp_path, capsys, method):
    from workbench.tune.evaluate import PENALTY

    out = tmp_path / "out"
    status, _, err = tune(capsys, write_study(tmp_path / "s.toml", method=method, budget=6), "--out", out)
    assert status == 0, err
    doc = json.loads((out / "tune.json").read_text())
    assert doc["finished_trials"] == 6
    for t in doc["trials"]:
        assert t["value"] == t["objective"] if t["feasible"] else t["value"] >= t["objective"] + PENALTY
        assert math.isfinite(t["value"])


def test_a_trial_runs_the_tuned_label_alone_with_its_options_and_the_passive_seat_when_needed(tmp_path):
    from workbench.tune.evaluate import trial_study

    spec = load_study(write_study(tmp_path / "p.toml"))
    t = trial_study(spec, {"ks": 12000.0, "cs": 700.0})
    assert [c.name for c in t.controllers] == ["passive"]
    assert (t.seat.seat["ks"], t.seat.seat["cs"]) == (12000.0, 700.0)
    assert (t.front_points, t.ablation) == (0, False) and spec.seat.seat.get("ks") is None
    spec = load_study(write_study(tmp_path / "l.toml", controller="lqg", parameters=LQG_PARAMS,
                                  replace=[('"status == \'ok\'"', '"worse_than_passive == false"')]))
    t = trial_study(spec, {"stroke_weight": 2.0, "force_weight": 3.0})
    assert [(c.name, c.family) for c in t.controllers] == [("lqg", "lqg"), ("passive", "passive")]
    assert t.controllers[0].options == {"emphasis_weight": 50.0, "stroke_weight": 2.0, "force_weight": 3.0}


def test_every_default_of_the_shared_options_lies_in_its_declared_range():
    from controllers.endstop import GUARD_DEFAULTS, GUARD_OPTION_SPECS, SKYHOOK_GUARD_DEFAULTS
    from controllers.options import ACTIVE_DEFAULTS, COMMON_OPTION_SPECS, DEFAULTS, IDEAL_MODEL_OPTIONS

    checked = 0
    for defaults, specs in ((DEFAULTS, COMMON_OPTION_SPECS), (ACTIVE_DEFAULTS, COMMON_OPTION_SPECS),
                            (IDEAL_MODEL_OPTIONS, COMMON_OPTION_SPECS), (GUARD_DEFAULTS, GUARD_OPTION_SPECS),
                            (SKYHOOK_GUARD_DEFAULTS, GUARD_OPTION_SPECS)):
        for name, value in defaults.items():
            spec = specs[name]
            if spec.numeric:
                assert spec.low <= value <= spec.high, (name, value, spec)
                checked += 1
            else:
                assert spec.type == "bool" and isinstance(value, bool), name
    assert checked >= 25
