"""benchmarks/shock_seeds.py: its rows are the study's own metrics, and only what a seed draws moves between seeds."""

from __future__ import annotations

import textwrap

import pytest

from workbench.study import load_study

from repo_scripts import ROOT, script_module


@pytest.fixture(scope="module")
def shock_seeds():
    return script_module("benchmarks/shock_seeds.py", "shock_seeds_under_test")


@pytest.fixture(scope="module")
def rows(shock_seeds, tmp_path_factory):
    """A 3 s study: a pulse and a ride of shocks over EM1, on the ideal and realistic truths; passive and
    skyhook; seeds 1 and 2, one worker."""
    path = tmp_path_factory.mktemp("shock_seeds") / "s.toml"
    path.write_text(textwrap.dedent("""\
        [study]
        name = "seeds"
        duration_s = 3.0
        controller_rate_hz = 500.0
        front_points = 0

        [[occupants]]
        name = "fitted"

        [seat]
        force_limit_n = 1000.0
        stroke_limit_m = 0.05

        [[inputs]]
        name = "pulse"
        kind = "shock"
        peak_mps2 = 15.0
        pulse_s = 0.05
        start_s = 0.5

        [[inputs]]
        name = "ride"
        kind = "shocks"
        background = "EM1"
        rate_per_min = 60.0
        peak_mps2 = 12.0
        peak_spread = 0.3
        pulse_s = 0.06
        polarity = "both"

        [[truths]]
        name = "ideal"

        [[truths]]
        name = "realistic"
        preset = "realistic"

        [[controllers]]
        name = "passive"

        [[controllers]]
        name = "skyhook"
        """))
    return shock_seeds.seed_rows(load_study(path), 1, 1) + shock_seeds.seed_rows(load_study(path), 2, 1)


def _row(rows, seed, inp, truth):
    (row,) = [r for r in rows if (r["seed"], r["input"], r["truth"]) == (seed, inp, truth)]
    return row


def test_one_row_per_seed_input_truth_and_active_controller(rows):
    assert sorted((r["seed"], r["input"], r["truth"], r["controller"]) for r in rows) == [
        (s, i, t, "skyhook") for s in (1, 2) for i in ("pulse", "ride") for t in ("ideal", "realistic")]


def test_marks_follow_the_ratios(rows):
    """A mark is set exactly when its number breaks the issue's rule (ratios against passive's, stop samples)."""
    for r in rows:
        assert ("VDV>P" in r["marks"]) == (r["vdv_ratio"] > 1.0)
        assert ("PK>P" in r["marks"]) == (r["peak_ratio"] > 1.0)
        limit = 0 if r["truth"] == "ideal" else r["passive_stops"]
        assert ("STOPS" in r["marks"]) == (r["stops"] > limit)
        assert ("WTP" in r["marks"]) == r["worse_than_passive"]
        assert r["vdv_ratio"] > 0 and r["peak_ratio"] > 0


def test_a_seed_moves_only_what_it_draws(rows):
    """The ideal truth has no sensor noise and the pulse no random part: its rows are equal between seeds to
    round-off (1e-12).  The ride's shocks are drawn from the seed, so its ratios differ (by far more than
    round-off: measured 1.244 against 1.186 here)."""
    a, b = _row(rows, 1, "pulse", "ideal"), _row(rows, 2, "pulse", "ideal")
    for key in ("vdv_ratio", "peak_ratio", "dz_ratio"):
        assert a[key] == pytest.approx(b[key], rel=1e-12)
    ride = [_row(rows, s, "ride", "ideal")["vdv_ratio"] for s in (1, 2)]
    assert abs(ride[0] - ride[1]) > 1e-3


def test_summary_has_the_best_controller_and_the_breach_counts(shock_seeds, rows):
    text = "\n".join(shock_seeds.summarise(rows))
    best = min(r["vdv_ratio"] for r in rows if (r["input"], r["truth"]) == ("pulse", "ideal"))
    assert f"VDV {best:.3f} / {best:.3f} / {best:.3f}" in text
    assert "skyhook     4 cases" not in text and "skyhook     8 cases" in text


def test_stroke_max_is_the_case_metric_and_inside_the_travel_without_contact(rows):
    """``stroke_max_mm`` is the case's ``stroke_max_m`` in mm: positive on a shock, and at most the 50 mm
    travel wherever the row counts no sample past it."""
    for r in rows:
        assert r["stroke_max_mm"] > 0
        if r["stops"] == 0:
            assert r["stroke_max_mm"] <= 50.0


def test_the_variety_benchmark_is_the_shipped_seat_on_other_shocks():
    """benchmarks/shock_variety.toml: the shipped shocks study's seat, occupant, truths and default force
    seats, on six shock inputs none of which the shipped study has."""
    variety = load_study(ROOT / "benchmarks" / "shock_variety.toml")
    shipped = load_study(ROOT / "studies" / "shocks.toml")
    assert [i.name for i in variety.inputs] == ["bump15", "bump10slow", "hole10", "pulse10", "pulse20",
                                                "pulse12neg"]
    assert {i.kind for i in variety.inputs} <= {"bump", "pothole", "shock"}
    assert not {i.name for i in variety.inputs} & {i.name for i in shipped.inputs}
    assert [c.name for c in variety.controllers] == ["passive", "skyhook", "lqg", "mpc"]
    assert [t.name for t in variety.truths] == [t.name for t in shipped.truths]
    assert variety.seat.stroke_limit_m == shipped.seat.stroke_limit_m == 0.05
    assert variety.seat.force_limit_n == shipped.seat.force_limit_n == 1000.0


def test_the_road_benchmark_is_the_shipped_ride_over_iso8608_roads():
    """benchmarks/shock_road.toml: the shipped ride's shocks (rate, peaks, spread, pulse, polarity) over ISO 8608
    roads B, C and D, each at its speed, designed on EM1, on the shipped seat, occupant and truths."""
    road = load_study(ROOT / "benchmarks" / "shock_road.toml")
    shipped = load_study(ROOT / "studies" / "shocks.toml")
    ride = next(i for i in shipped.inputs if i.kind == "shocks")
    shock_keys = ("rate_per_min", "peak_mps2", "peak_spread", "pulse_s", "polarity")
    assert [(i.values["background"], i.values["speed_mps"]) for i in road.inputs] == [("B", 20.0), ("C", 15.0),
                                                                                      ("D", 10.0)]
    for i in road.inputs:
        assert i.kind == "shocks" and i.design_class == "EM1"
        assert {k: i.values[k] for k in shock_keys} == {k: ride.values[k] for k in shock_keys}
    assert [c.name for c in road.controllers] == ["passive", "skyhook", "lqg", "mpc"]
    assert [t.name for t in road.truths] == [t.name for t in shipped.truths]
    assert road.duration_s == shipped.duration_s == 60.0
    assert road.seat.stroke_limit_m == shipped.seat.stroke_limit_m and road.seat.force_limit_n == shipped.seat.force_limit_n


def test_the_rides_benchmark_changes_the_shipped_ride_a_few_settings_at_a_time():
    """benchmarks/shock_rides.toml: nine shock rides, each the shipped ride with one to three of its settings
    changed: another background alone (none, EM3, EM6), EM8 with 10 m/s^2 shocks, or the shocks' rate, size,
    length or polarity over EM1, on the shipped seat, occupant and truths, 60 s; no input the shipped study has."""
    rides = load_study(ROOT / "benchmarks" / "shock_rides.toml")
    shipped = load_study(ROOT / "studies" / "shocks.toml")
    ride = next(i for i in shipped.inputs if i.kind == "shocks")
    keys = ("background", "rate_per_min", "peak_mps2", "peak_spread", "pulse_s", "polarity")
    assert len(rides.inputs) == 9 and {i.kind for i in rides.inputs} == {"shocks"}
    changed = {i.name: {k for k in keys if i.values[k] != ride.values[k]} for i in rides.inputs}
    assert all(1 <= len(c) <= 3 for c in changed.values()), changed
    assert sum(c == {"background"} for c in changed.values()) == 3
    assert {i.values["background"] for i in rides.inputs} == {"none", "EM1", "EM3", "EM6", "EM8"}
    assert {i.values["polarity"] for i in rides.inputs} == {"both", "up", "down"}
    assert all(i.design_class == "EM1" for i in rides.inputs)
    assert not {i.name for i in rides.inputs} & {i.name for i in shipped.inputs}
    assert [c.name for c in rides.controllers] == ["passive", "skyhook", "lqg", "mpc"]
    assert [t.name for t in rides.truths] == [t.name for t in shipped.truths]
    assert rides.duration_s == shipped.duration_s == 60.0
    assert rides.seat.stroke_limit_m == shipped.seat.stroke_limit_m
    assert rides.seat.force_limit_n == shipped.seat.force_limit_n
