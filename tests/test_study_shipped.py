"""The shipped studies run, shortened, with whatever controller families are installed.

Each study runs only when every family it names is installed (the real
controllers come from the controllers package); otherwise it is skipped with
the missing names.  Records are cut to 2 s and populations to 3 occupants:
this checks the wiring (designs, plants, report) and that every active design
actually works: it ran, and its SEAT is below the passive seat's on the same
input and occupant by the margin the shortened run shows (the figures of full
runs are in docs/studies.md).
"""

from __future__ import annotations

import dataclasses
from importlib import metadata

import pytest

from workbench import plugins
from workbench.report import report_metrics
from workbench.study import load_study, run_study, shipped_studies

#: Largest active / passive SEAT (same input, occupant and truth) a shortened run may show, per study,
#: optionally per input.  Measured on these 2 s runs (commit after 67b1aed, the realism-robust defaults):
#: passive_vs_active EM1 0.47 (skyhook on the realistic truth), bump 1.11 (the LQG, whose robust
#: defaults barely beat the passive seat on the bump: see the README) and, separately, the 100 Hz MPC on
#: the bump 3.11 (a known defect: it chatters there); closing_the_loop 0.25 (the nominal LQG on the
#: diagnosed truth); robustness_map 0.68 of SEAT 1 (it has no passive seat: MPC, 55 kg, 80 N, 10 Hz +
#: 10 ms); occupant_variation 0.165; controller_comparison 0.61 (lqr on EM6); fit_to_control 0.33
#: (skyhook); weight_sweep 0.68 (lqr at stroke_weight 1000, nearly passive by design).  Each bound is the
#: measured worst times 4/3: an active SEAT a third above what it is now fails.
SEAT_RATIO_BOUND = {"passive_vs_active": {"EM1": 0.63, "bump": 1.48}, "closing_the_loop": 0.33,
                    "robustness_map": 0.91, "occupant_variation": 0.22, "controller_comparison": 0.82,
                    "fit_to_control": 0.45, "weight_sweep": 0.91,
                    # the on-off skyhook is worse than the best passive seat on these 2 s records
                    # (measured worst 1.27, EM3 realistic, x 4/3); every other semi-active law is below 0.98
                    "passive_semi_active": 1.69,
                    # shocks (issue 23): the 2 s records hold no shock of the ride (its first is later), so
                    # its bound is the EM1 background's; measured worst per input x 4/3: shock-ride 0.851
                    # (semi-mpc, realistic), bigbump 1.554 (LQG, realistic), pothole 1.381 (LQG, ideal),
                    # pulse 1.039 (LQG, realistic): the controllers are worse than passive on shocks today
                    # (issue 23, item 4)
                    "shocks": {"shock-ride": 1.14, "bigbump": 2.08, "pothole": 1.85, "pulse": 1.39},
                    # the tune studies (issue 25) run as written: the default LQG, measured 0.263 (EM1) and
                    # 0.305 (EM3) x 4/3; tune_passive has the passive seat alone (no active case to bound)
                    "tune_lqg_realistic": {"EM1": 0.35, "EM3": 0.41}, "tune_passive": 1.0,
                    # the shocks tune (issue 23, the guard's search of the eighteenth pass) as written: the
                    # default LQG, measured worst per input x 4/3 (2 s: the ride's background only):
                    # shock-ride 0.248, bigbump 0.731, pothole 0.723, EM1 0.319, bump15 0.800 (realistic),
                    # pulse 0.709, pulse10 0.809, p150a5 0.960 (ideal)
                    "tune_lqg_shocks": {"shock-ride": 0.33, "bigbump": 0.97, "pothole": 0.96, "pulse": 0.95,
                                        "EM1": 0.43, "pulse10": 1.08, "bump15": 1.07, "p150a5": 1.28},
                    # ... and the skyhook's: shock-ride 0.475, bigbump 0.871, pothole 0.910, EM1 0.559, EM3
                    # 0.551 (realistic), pulse 0.843 (ideal)
                    "tune_skyhook_shocks": {"shock-ride": 0.63, "bigbump": 1.16, "pothole": 1.21, "pulse": 1.12,
                                            "EM1": 0.74, "EM3": 0.73}}
#: (study, controller, input) -> bound, for known defects kept under watch rather than hidden.
SEAT_RATIO_DEFECTS = {("passive_vs_active", "mpc", "bump"): 4.15,
                      # the OSQP MPC chatters on shocks (issue 23, item 4): measured 6.28, 3.85, 4.14 x 4/3
                      ("shocks", "mpc", "bigbump"): 8.38, ("shocks", "mpc", "pothole"): 5.14,
                      ("shocks", "mpc", "pulse"): 5.53}
#: Share of a study's cases that may be unstable (none on an ideal truth, ever).
UNSTABLE_SHARE = {"robustness_map": 0.05}


@pytest.mark.parametrize("name", sorted(shipped_studies()))
def test_shipped_study_runs_shortened(name):
    spec = load_study(shipped_studies()[name])
    missing = sorted({c.family for c in spec.controllers} - set(plugins.controller_names()))
    if missing:
        pytest.skip(f"controller families not installed: {', '.join(missing)}")
    inputs = tuple(dataclasses.replace(i, duration_s=None) for i in spec.inputs)
    mc = spec.monte_carlo and dataclasses.replace(spec.monte_carlo, count=3)
    spec = dataclasses.replace(spec, duration_s=2.0, inputs=inputs, monte_carlo=mc, front_points=3)
    metrics = report_metrics(run_study(spec, progress=False))
    assert metrics["cases"]
    failed = {c["case_id"]: c["error"] for c in metrics["cases"] if c["status"] == "failed"}
    assert not failed, failed
    ideal = {n for n, t in metrics["truths"].items() if not t["effects"] and t["force_limit_n"] is None
             and not any(t["sensors"].values())}
    redesigned = {c.name for c in spec.controllers if c.design_on is not None}
    unstable = {c["case_id"]: (c["truth"], c["unstable"]["reason"]) for c in metrics["cases"]
                if c["status"] == "unstable" and c["controller"] not in redesigned}
    # On the design model every design is stable; on a realistic truth the default controllers must
    # hold too (the realism issue), in all but UNSTABLE_SHARE of a robustness map's cells.  A
    # controller redesigned for a truth (design_on) is judged there, not on the others.
    assert not {k: v for k, v in unstable.items() if v[0] in ideal}, unstable
    assert len(unstable) <= UNSTABLE_SHARE.get(name, 0.0) * len(metrics["cases"]), unstable
    if name not in SEAT_RATIO_BOUND:
        pytest.fail(f"shipped study '{name}' has no SEAT_RATIO_BOUND: measure its worst active / passive SEAT")
    bounds = SEAT_RATIO_BOUND[name]
    passive = {(c["input"], c["occupant"], c["truth"]): c["seat_value"] for c in metrics["cases"]
               if c["family"] == "passive"}
    active = [c for c in metrics["cases"] if c["family"] != "passive" and c["status"] == "ok"
              and (c["controller"] not in redesigned or c["truth"] == next(
                  x.design_on for x in spec.controllers if x.name == c["controller"]))]
    if all(c.family == "passive" for c in spec.controllers):
        return  # a passive seat's tune study (tune_passive): nothing active to compare
    assert active
    for case in active:
        ref = passive.get((case["input"], case["occupant"], case["truth"]))
        if ref is None:  # a study without a passive seat (the robustness map): bounded by SEAT 1
            ref = 1.0
        bound = SEAT_RATIO_DEFECTS.get((name, case["controller"], case["input"]),
                                       bounds[case["input"]] if isinstance(bounds, dict) else bounds)
        assert isinstance(case["seat_value"], float) and 0.0 < case["seat_value"] < bound * ref, \
            (case["case_id"], case["seat_value"], ref, bound)
    if "front" in {ep.name for ep in metadata.entry_points(group=plugins.ANALYSES_GROUP)}:
        for points in metrics["fronts"].values():
            strokes = [p["stroke_rms_m"] for p in points]
            assert strokes == sorted(strokes) and len(points) == 3


def test_a_wan_schimmels_occupant_gets_its_loop_margins_in_the_report(tmp_path):
    """studies/fit_to_control.toml runs a law designed on a Gan, Hillis & Darling occupant (``design_on``) on
    the 4-DOF Wan & Schimmels model, which has no design context: its report's margins are those of the loop
    on the plant the case runs on (the report failed on it until issue 23's twelfth shock pass: "vertical human:
    expected VerticalParameters ... got WanSchimmelsParameters").  Each such case has finite margins and is
    stable, as its closed-loop spectral radius on the same plant (computed apart, by the run) says."""
    from workbench.report import write_report

    spec = load_study(shipped_studies()["fit_to_control"])
    controllers = tuple(c for c in spec.controllers if c.name in ("passive", "lqg"))
    spec = dataclasses.replace(spec, duration_s=2.0, controllers=controllers, front_points=0)
    metrics, _ = write_report(run_study(spec, progress=False), tmp_path / "report")
    ws = [c for c in metrics["cases"] if c["occupant"].startswith("wan-schimmels") and c["controller"] == "lqg"]
    assert len(ws) == 2
    for case in ws:
        m = case["margins"]
        assert m["stable"] is True and case["closed_loop_spectral_radius"] < 1.0
        assert 0.0 < m["phase_margin_deg"] <= 180.0 and 0.0 < m["delay_margin_s"] < 1.0
        assert 1.0 <= m["sensitivity_peak"] < 6.0
