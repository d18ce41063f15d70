"""Semi-active seats in studies and on the virtual rig: schema, cases, outputs, power, refusals."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from workbench.fileio import read_text

import study_fakes
from semi_active_controllers import ConstantCoefficient
from workbench.cli.main import main
from workbench.simulation.result import SimulationResult
from workbench.study.schema import load_study

SEMI = "semi_active = { c_min_ns_per_m = 150.0, c_max_ns_per_m = 3000.0, time_constant_s = 0.015 }"
COEFFICIENT = 1200.0


def design_semi_const(context, **options):
    """A semi-active stand-in: a constant commanded coefficient (needs the context's damper)."""
    assert context.semi_active is not None  # designed on the semi-active seat
    return ConstantCoefficient(options.get("c_ns_per_m", COEFFICIENT), 1.0 / context.controller_rate_hz)


design_semi_const.command = "damper_coefficient"
design_semi_const.option_names = ("c_ns_per_m",)


@pytest.fixture
def fakes(monkeypatch):
    study_fakes.install(monkeypatch)
    monkeypatch.setitem(study_fakes.FACTORIES, "semi-const", design_semi_const)


# An active stand-in that delivers power: u = +150 v (negative damping, less than the seat's 424 N*s/m).
PUSHER = '\n[[controllers]]\nname = "pusher"\nfamily = "damper"\noptions = { c_ns_per_m = -150.0 }\n'


def _study(path, *, seat=SEMI, controllers=("passive", "semi-const"), truths=True, duration_s=3.0, active=True,
           front_points=5):
    extra = f"\n[seat]\n{seat}\n" if seat else ""
    if active:
        extra += PUSHER
    if truths:
        extra += '\n[[truths]]\nname = "ideal"\npreset = "ideal"\n\n[[truths]]\nname = "realistic"\npreset = "realistic"\n'
    study_fakes.write_study(path, extra=extra, controllers=controllers, duration_s=duration_s,
                            front_points=front_points)


def _run(capsys, *argv):
    status = main(["study", "run", *map(str, argv), "--workers", "1", "--no-progress"])
    out, err = capsys.readouterr()
    return status, out, err


def _refused(status, err, *words):
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for w in words:
        assert w in lines[0], lines[0]


def test_semi_active_study_runs_each_seat_and_reports_power(tmp_path, capsys, monkeypatch, fakes):
    # The cases' power, CSVs and the seats' table: the figures are built, not drawn (the report's figure code
    # does not tell a semi-active seat from another: the same kinds are drawn in test_report_figures), no front.
    study_fakes.skip_drawing(monkeypatch)
    _study(tmp_path / "s.toml", front_points=0)
    status, out, err = _run(capsys, tmp_path / "s.toml", "--out", tmp_path / "out")
    assert status == 0, err
    doc = json.loads((tmp_path / "out" / "metrics.json").read_text())
    cases = {(c["controller"], c["truth"]): c for c in doc["cases"]}
    assert len(cases) == 6 and all(c["status"] == "ok" for c in cases.values())
    for truth in ("ideal", "realistic"):
        semi, passive, active = cases["semi-const", truth], cases["passive", truth], cases["pusher", truth]
        assert (semi["seat_kind"], passive["seat_kind"], active["seat_kind"]) == ("semi-active", "passive", "active")
        assert semi["power_mean_w"] == 0.0 and semi["power_peak_w"] == 0.0
        assert passive["power_mean_w"] == 0.0 and passive["power_peak_w"] == 0.0
        assert active["power_mean_w"] > 0.0 and active["power_peak_w"] >= active["power_mean_w"]
        # The active case's power is the positive part of its CSV's force x stroke velocity.
        rec = SimulationResult.from_csv(tmp_path / "out" / active["timeseries"])
        p = np.maximum(rec.channel("force") * rec.channel("stroke_vel"), 0.0)
        assert math.isclose(active["power_mean_w"], float(np.mean(p)), rel_tol=1e-7)  # the CSV: 9 digits
        if truth == "ideal":  # an ideal actuator delivers F = 150 v: the power is 150 v^2 at every sample
            v = rec.channel("stroke_vel")
            assert math.isclose(active["power_mean_w"], 150.0 * float(np.mean(v ** 2)), rel_tol=1e-6)
        # The semi-active case: the damper's coefficient settles on the command, the damper only dissipates.
        rec = SimulationResult.from_csv(tmp_path / "out" / semi["timeseries"])
        c, f, v = (rec.channel(k) for k in ("damper_coefficient", "damper_force", "stroke_vel"))
        assert np.all((c >= 150.0) & (c <= 3000.0))
        assert np.max(f * v) <= 1e-6
        t = rec.time_s
        np.testing.assert_allclose(c[t > 0.5], COEFFICIENT, rtol=1e-12)  # exp(-0.5 / 0.015) of the lag is left
        assert np.all(rec.channel("force") == 0.0)
        # The passive seat keeps the fixed damper cs (the default seat's 424.1 N*s/m): -cs v.
        rec = SimulationResult.from_csv(tmp_path / "out" / passive["timeseries"])
        np.testing.assert_allclose(rec.channel("damper_coefficient"), 424.1, rtol=0)
        np.testing.assert_allclose(rec.channel("damper_force"), -424.1 * rec.channel("stroke_vel"), rtol=1e-8,
                                   atol=1e-12)  # both columns at the CSV's 9 digits
    header = read_text(tmp_path / "out" / cases["semi-const", "realistic"]["timeseries"]).splitlines()  # .csv.gz
    columns = next(line for line in header if line.startswith("time_s"))
    assert "damper_force_n" in columns and "damper_coefficient_ns_per_m" in columns
    html = (tmp_path / "out" / "index.html").read_text()
    assert "Passive, semi-active and active seats" in html


def test_semi_active_case_on_the_ideal_truth_is_the_linear_seat_with_that_damping(tmp_path, fakes):
    # A constant coefficient c on the semi-active seat against the passive family on a seat
    # with cs = c: after the damper's lag from c_min has gone (tau = 15 ms, 1 s of fade-in)
    # the head records agree to the sub-step integration's accuracy (3e-6 of the peak, see
    # test_semi_active_sim), here held to 1e-3 of the record's r.m.s.
    from workbench.study.runner import run_study

    _study(tmp_path / "semi.toml", controllers=("semi-const",), truths=False, active=False)
    _study(tmp_path / "fixed.toml", seat=f"cs = {COEFFICIENT}", controllers=("passive",), truths=False, active=False)
    semi = run_study(load_study(tmp_path / "semi.toml"), progress=False).cases[0].result
    fixed = run_study(load_study(tmp_path / "fixed.toml"), progress=False).cases[0].result
    late = semi.time_s > 1.0
    a, b = semi.channels["head_acc"][late], fixed.channels["head_acc"][late]
    assert np.sqrt(np.mean((a - b) ** 2)) < 1e-3 * np.sqrt(np.mean(b ** 2))


def test_semi_active_family_without_a_damper_is_refused_at_load(tmp_path, capsys, fakes):
    _study(tmp_path / "s.toml", seat="")
    status, _, err = _run(capsys, tmp_path / "s.toml", "--out", tmp_path / "out")
    _refused(status, err, "s.toml", "controller 'semi-const'", "the seat has no [seat] semi_active")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("table, words", [
    ("{ c_min_ns_per_m = 900.0, c_max_ns_per_m = 300.0 }", ("must not exceed 'c_max_ns_per_m'",)),
    ("{ c_min_ns_per_m = -1.0 }", ("c_min_ns_per_m",)),
    ("{ time_constant_s = 0.0 }", ("time_constant_s",)),
    ("{ spring = 1.0 }", ("unknown key 'spring' (expected: ",)),
])
def test_bad_damper_table_is_refused(tmp_path, capsys, fakes, table, words):
    _study(tmp_path / "s.toml", seat=f"semi_active = {table}")
    status, _, err = _run(capsys, tmp_path / "s.toml", "--out", tmp_path / "out")
    _refused(status, err, "s.toml: [seat] semi_active", *words)
    assert not (tmp_path / "out").exists()


def _semi_rig(tmp_path, controller):
    src = Path(__file__).resolve().parents[1] / "data" / "rigs" / "example_virtual_rig.toml"
    text = src.read_text().replace('stroke_limit_m = { value = 0.05, unit = "m" }\n',
                                   f'stroke_limit_m = {{ value = 0.05, unit = "m" }}\n{SEMI}\n')
    text = text.replace("duration_s = 20.0", "duration_s = 2.0")
    head, _, _ = text.partition("[[virtual.run]]")
    text = head + f'[[virtual.run]]\nname = "one"\nexcitation = "EM1"\ncontroller = "{controller}"\n'
    path = tmp_path / "rig.toml"
    path.write_text(text)
    return path


def test_rig_cli_refuses_an_active_controller_on_a_semi_active_rig(tmp_path, capsys, fakes):
    config = _semi_rig(tmp_path, "damper")  # study_fakes' active damper law
    status = main(["rig", "simulate", str(config), "--out", str(tmp_path / "case")])
    _, err = capsys.readouterr()
    _refused(status, err, "rig.toml: run 'one'", "controller 'damper' commands an actuator force")
    assert not (tmp_path / "case").exists()


def test_rig_cli_refuses_a_semi_active_controller_on_a_rig_without_damper(tmp_path, capsys, fakes):
    config = _semi_rig(tmp_path, "semi-const")
    config.write_text(config.read_text().replace(SEMI + "\n", ""))
    status = main(["rig", "simulate", str(config), "--out", str(tmp_path / "case")])
    _, err = capsys.readouterr()
    _refused(status, err, "rig.toml: run 'one'", "the seat has no [seat] semi_active")
    assert not (tmp_path / "case").exists()


def test_virtual_rig_runs_the_damper(tmp_path, capsys, fakes):
    config = _semi_rig(tmp_path, "semi-const")
    assert main(["rig", "simulate", str(config), "--out", str(tmp_path / "case")]) == 0
    capsys.readouterr()
    csv = next((tmp_path / "case").glob("one*.csv"))
    data = np.genfromtxt(csv, delimiter=",", names=True, comments="#")
    # The actuator does nothing (the damper is the seat's actuator); the run is finite and moves.
    assert np.all(data["force_cmd_n"] == 0.0)
    assert 1e-4 < np.sqrt(np.mean(data["stroke_m"] ** 2)) < 0.05


def test_shipped_study_loads():
    # Its semi-active families are semictl's: until they are installed it is refused by name.
    path = Path(__file__).resolve().parents[1] / "studies" / "passive_semi_active.toml"
    from workbench import plugins
    from workbench.errors import InputError

    names = plugins.controller_names()
    if all(f in names for f in ("semi-skyhook", "semi-add", "semi-clipped-lqg", "semi-mpc")):
        spec = load_study(path)
        assert spec.seat.semi_active is not None and spec.duration_s == 60.0
        assert {t.name for t in spec.truths} == {"ideal", "realistic"}
    else:
        with pytest.raises(InputError, match="semi-"):
            load_study(path)
