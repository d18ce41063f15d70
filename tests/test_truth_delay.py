"""run_truth carries an actuator delay that is not a whole number of samples on a truth with only linear
effects at the sub-step resolution of the nonlinear path (it used to round 5 ms to 4 ms at 500 Hz): with the
default 4 sub-steps at 500 Hz, any multiple of 0.5 ms is exact.

Independent computation: python-control's exact zero-order-hold discretisation (``control.c2d``) of the
truth's continuous linear part at a grid twenty times finer than the 500 Hz samples, driven by the command
sequence shifted by the delay on that grid (a Pade-free shift: 5 ms is 50 points of 0.1 ms), and
``control.forced_response`` of it.  Both are exact for a held command, so they agree to rounding (1e-9
of the peak).
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from workbench.rig.effects import parse_effect
from workbench.rig.model import INPUT_COLUMN, SIGNAL_ROW
from workbench.rig.truth import run_truth, truth_model
from truth_reference import default_rig

RATE_HZ = 500.0
FINE = 20  # the reference's grid: 10 kHz


class Replay:
    """Plays a fixed command sequence (the measurement is not used)."""

    measurement_names = ("stroke",)
    sample_time_s = None
    name = "replay"

    def __init__(self, commands_n):
        self.commands_n = commands_n
        self.reset()

    def reset(self):
        self.k = 0

    def step(self, measurement):
        self.k += 1
        return float(self.commands_n[self.k - 1])


@pytest.fixture(scope="module")
def rig():
    return default_rig(RATE_HZ)


def _reference(model, commands_n, delay_s):
    """Stroke and seat acceleration at the 500 Hz instants from python-control, the delay as a shift."""
    col = INPUT_COLUMN["force_cmd"]
    rows = [SIGNAL_ROW["stroke"], SIGNAL_ROW["seat_acc"]]
    sys_c = control.ss(model.a, model.b[:, [col]], model.c[rows], model.d[rows][:, [col]])
    dt = 1.0 / (RATE_HZ * FINE)
    sys_d = control.c2d(sys_c, dt, "zoh")
    shift = int(round(delay_s / dt))
    assert abs(shift * dt - delay_s) < 1e-12
    held = np.repeat(commands_n, FINE)
    acting = np.concatenate([np.zeros(shift), held])[:held.size]
    resp = control.forced_response(sys_d, T=np.arange(held.size) * dt, U=acting)
    return resp.outputs[:, ::FINE]


@pytest.mark.parametrize("delay_s", [0.005, 0.0015, 0.004])
@pytest.mark.parametrize("law", ["delay-only", "lag"])
def test_linear_truth_delay_is_exact(rig, delay_s, law):
    """5 ms (2.5 samples), 1.5 ms (0.75) and 4 ms (2) of delay, with and without the 20 Hz lag: stroke and
    seat acceleration equal the shifted exact response; the 4 ms case still runs with one sub-step."""
    effect = parse_effect(f"actuator-lag:law={law},bandwidth_hz=20,delay_s={delay_s}")
    model = truth_model(rig, [effect], 1.0)
    assert model.delay_s == pytest.approx(delay_s, abs=1e-15)
    rng = np.random.default_rng(7)
    commands = 200.0 * rng.standard_normal(1000)  # 2 s
    run = run_truth(model, rig, [], Replay(commands), np.zeros(commands.size), RATE_HZ)
    ref = _reference(model, commands, delay_s)
    for got, want in ((run.stroke, ref[0]), (run.seat_acc, ref[1])):
        assert np.max(np.abs(got - want)) <= 1e-9 * np.max(np.abs(want))


def test_rounded_delay_would_be_seen(rig):
    """The check is sharp: the same run against the response to a 4 ms shift differs by far more than 1e-9."""
    effect = parse_effect("actuator-lag:law=delay-only,delay_s=0.005")
    model = truth_model(rig, [effect], 1.0)
    commands = 200.0 * np.random.default_rng(7).standard_normal(1000)
    run = run_truth(model, rig, [], Replay(commands), np.zeros(commands.size), RATE_HZ)
    wrong = _reference(model, commands, 0.004)
    assert np.max(np.abs(run.stroke - wrong[0])) > 1e-3 * np.max(np.abs(wrong[0]))


def test_linear_truth_equals_the_nonlinear_path(rig):
    """The same truth with an end-stop that is never reached added (0.5 m of travel: a nonlinear effect of
    zero force, which takes the 4-sub-step nonlinear path) gives the same channels to rounding."""
    effect = parse_effect("actuator-lag:bandwidth_hz=20,delay_s=0.005")
    model = truth_model(rig, [effect], 1.0)
    commands = 200.0 * np.random.default_rng(3).standard_normal(1000)
    w = np.random.default_rng(4).standard_normal(1000)
    lin = run_truth(model, rig, [], Replay(commands), w, RATE_HZ)
    nl = run_truth(model, rig, [parse_effect("end-stop:travel_m=0.5")], Replay(commands), w, RATE_HZ)
    for name in ("stroke", "seat_acc", "head_acc", "stroke_vel", "force"):
        a, b = getattr(lin, name), getattr(nl, name)
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b)), name
