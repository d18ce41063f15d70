"""Tests of SimulationResult: channels, units, CSV round trip, finiteness."""

from __future__ import annotations

import numpy as np
import pytest

from controllers import StateFeedback
from stand_in_plant import seat_plant
from workbench.errors import InputError
from workbench.simulation.simulator import SimulationSettings, simulate
from workbench.simulation.result import (
    NonFiniteChannelError,
    SimulationResult,
    csv_column_name,
    split_csv_column_name,
)


def _result(**kw):
    t = np.arange(5) * 1e-3
    base = dict(
        time_s=t,
        channels={"head_acc": np.sin(t), "stroke": t * 0.5, "force": -t},
        channel_units={"head_acc": "m/s^2", "stroke": "m", "force": "N"},
        controller_name="sf",
        plant_description="test plant",
        sample_time_s=1e-3,
        path="fast",
    )
    base.update(kw)
    return SimulationResult(**base)


def test_column_names_carry_units():
    res = _result()
    assert res.column_names == ("time_s", "head_acc_mps2", "stroke_m", "force_n")
    assert csv_column_name("stroke_vel", "m/s") == "stroke_vel_mps"
    assert split_csv_column_name("stroke_vel_mps") == ("stroke_vel", "m/s")
    assert split_csv_column_name("body_force_n") == ("body_force", "N")
    with pytest.raises(InputError, match="no unit suffix"):
        split_csv_column_name("stroke")


def test_channel_lookup_by_name_or_column():
    res = _result()
    assert res.channel("stroke") is res.channel("stroke_m")
    assert res.channel("time_s") is res.time_s
    with pytest.raises(KeyError, match="no channel 'seat_acc'; channels are: head_acc, stroke, force"):
        res.channel("seat_acc")


def test_result_is_immutable():
    res = _result()
    with pytest.raises(AttributeError):
        res.path = "x"
    with pytest.raises(ValueError):
        res.channel("stroke")[0] = 1.0
    with pytest.raises(TypeError):
        res.channels["new"] = np.zeros(5)


def test_csv_round_trip_is_exact(tmp_path):
    """%.17g round-trips float64 exactly: equality, not a tolerance."""
    t = np.arange(2001) * 1e-3
    w = np.random.default_rng(0).normal(size=t.size)
    res = simulate(seat_plant(), StateFeedback([400.0, 150.0, 0.0, 30.0]), t, w,
                   SimulationSettings(actuator_delay_s=0.0015))
    path = res.to_csv(tmp_path / "sub" / "run.csv")
    assert path.exists() and not list(path.parent.glob(".*.tmp"))
    back = SimulationResult.from_csv(path)
    assert np.array_equal(back.time_s, res.time_s)
    assert list(back.channels) == list(res.channels)
    assert dict(back.channel_units) == dict(res.channel_units)
    for name in res.channels:
        assert np.array_equal(back.channel(name), res.channel(name)), name
    assert (back.controller_name, back.plant_description, back.sample_time_s, back.path) == (
        res.controller_name, res.plant_description, res.sample_time_s, res.path)
    header = [line for line in path.read_text().splitlines() if not line.startswith("#")][0]
    assert header.startswith("time_s,floor_acc_mps2,seat_acc_mps2,head_acc_mps2,stroke_m,force_n,")
    assert "actuator_force_n" in header


def test_non_finite_channel_is_named_with_time():
    chans = {"head_acc": np.zeros(5), "stroke": np.array([0.0, 0.0, 0.0, np.inf, np.nan])}
    with pytest.raises(NonFiniteChannelError, match=r"channel 'stroke' is not finite \(inf\) from t = 0.003 s"):
        _result(channels={**chans, "force": np.zeros(5)})
    # The earliest bad sample wins even when another channel is listed first.
    chans = {"head_acc": np.array([0, 0, 0, np.nan, 0]), "stroke": np.array([0, np.nan, 0, 0, 0]),
             "force": np.zeros(5)}
    with pytest.raises(NonFiniteChannelError, match=r"channel 'stroke' .* t = 0.001 s"):
        _result(channels=chans)


def test_inconsistent_results_are_refused():
    with pytest.raises(InputError, match="channel 'stroke' has shape"):
        _result(channels={"head_acc": np.zeros(5), "stroke": np.zeros(4), "force": np.zeros(5)})
    with pytest.raises(InputError, match="channel 'force' has no unit"):
        _result(channel_units={"head_acc": "m/s^2", "stroke": "m"})
    with pytest.raises(InputError, match="unit 'g' is not one of"):
        _result(channel_units={"head_acc": "g", "stroke": "m", "force": "N"})


def test_from_csv_errors(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        SimulationResult.from_csv(tmp_path / "missing.csv")
    p = tmp_path / "a.csv"
    p.write_text("t,stroke_m\n0,1\n")
    with pytest.raises(InputError, match="missing column 'time_s'"):
        SimulationResult.from_csv(p)
    p.write_text("time_s,stroke\n0,1\n")
    with pytest.raises(InputError, match="column 'stroke' has no unit suffix"):
        SimulationResult.from_csv(p)
    p.write_text("time_s,stroke_m\n0,1\n0.001,nan\n")
    with pytest.raises(InputError, match="row 3, column 'stroke_m'"):
        SimulationResult.from_csv(p)


def test_metadata_is_one_line():
    res = _result(plant_description="two\nlines")
    assert res.plant_description == "two lines"
    assert "# plant_description: two lines\n" in res.to_csv_text()
