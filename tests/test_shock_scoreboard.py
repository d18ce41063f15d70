"""benchmarks/shock_scoreboard.py's option handling: what a probe's ``--option`` gives the study, and its refusals."""

from __future__ import annotations

import pytest

from workbench.errors import InputError
from workbench.study import load_study

from repo_scripts import ROOT, script_module


def _scoreboard():
    return script_module("benchmarks/shock_scoreboard.py")


def test_an_option_reaches_every_controller_of_that_name_and_only_those():
    sb = _scoreboard()
    options = sb.parse_options(["lqg:shock_fade=0.9", "lqg:endstop_guard=false", 'mpc:stroke_forecast="model"'])
    assert options == {"lqg": {"shock_fade": 0.9, "endstop_guard": False}, "mpc": {"stroke_forecast": "model"}}
    spec = load_study(ROOT / "studies" / "shocks.toml")
    changed = {c.name: c.options for c in sb.with_options(spec, options).controllers}
    before = {c.name: c.options for c in spec.controllers}
    assert changed["lqg"] == {**before["lqg"], "shock_fade": 0.9, "endstop_guard": False}
    assert changed["mpc"] == {**before["mpc"], "stroke_forecast": "model"}
    assert {k: v for k, v in changed.items() if k not in ("lqg", "mpc")} == \
        {k: v for k, v in before.items() if k not in ("lqg", "mpc")}
    sb.check_options([spec], options)  # known names and options: no error


@pytest.mark.parametrize("text", ["lqgshock_fade=0.9", "lqg:=0.9", "lqg:shock_fade=", ":shock_fade=1"])
def test_a_malformed_option_is_refused(text):
    with pytest.raises(ValueError, match="CONTROLLER:KEY=VALUE"):
        _scoreboard().parse_options([text])


@pytest.mark.parametrize("text, message", [("nobody:shock_fade=1", "no controller 'nobody'"),
                                           ("lqg:no_such_option=1", "unknown option 'no_such_option'")])
def test_an_unknown_controller_or_option_is_one_line(text, message):
    sb = _scoreboard()
    spec = load_study(ROOT / "studies" / "shocks.toml")
    with pytest.raises(InputError, match=message) as err:
        sb.check_options([spec], sb.parse_options([text]))
    assert "\n" not in str(err.value)


def test_the_command_refuses_bad_input_with_status_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "rows.json"
    assert _scoreboard().main(["--option", "lqg:no_such_option=1", "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and not out.exists()


def _bounds_doc(spec, entries):
    from workbench.study.bounds import BOUNDS_FORMAT
    return {"format": BOUNDS_FORMAT, "version": 1, "study": spec.name, "settings": {}, "bounds": entries}


def test_the_certified_bound_marks_the_rows_of_its_own_study_and_seed(tmp_path):
    # A bounds document's entry counts only where its fingerprint is this study's; the ratio is the certificate
    # over passive's IIR VDV, and a ratio of 1 or more marks that input's rows of the study's seed BOUND.
    import json

    from workbench.study.bounds import bound_fingerprint
    from workbench.study.occupants import resolve_occupants
    from workbench.study.setup import study_setup

    sb = _scoreboard()
    spec = load_study(ROOT / "benchmarks" / "shock_pulse_grid.toml")
    setup = study_setup(spec)
    nominal = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
    index = {inp.name: i for i, inp in enumerate(spec.inputs)}
    ideal = next(t for t in spec.truths if t.name == "ideal")

    def entry(name, cert, passive, truth=ideal):
        return {"fingerprint": bound_fingerprint(spec, setup, nominal, index[name], truth),
                "from_onset_vdv_mps175": cert, "clairvoyant_vdv_mps175": cert,
                "from_onset_certified_iir_vdv_mps175": cert, "passive_iir_vdv_mps175": passive}

    stale = dict(entry("p50a5", 2.0, 1.0), fingerprint="0" * 64)
    doc = _bounds_doc(spec, {"p100a25": {"ideal": entry("p100a25", 3.3, 3.0)},
                             "p30a5": {"ideal": entry("p30a5", 0.01, 0.25)},
                             "p50a5": {"ideal": stale},
                             "p80a5": {"ideal": dict(entry("p80a5", 0.1, 0.5),
                                                     from_onset_certified_iir_vdv_mps175=None)}})
    path = tmp_path / "b.json"
    path.write_text(json.dumps(doc))
    ratios = sb.certified_ratios(spec, path)
    assert set(ratios) == {("p100a25", "ideal"), ("p30a5", "ideal")}
    assert ratios[("p100a25", "ideal")] == pytest.approx(1.1) and ratios[("p30a5", "ideal")] == pytest.approx(0.04)
    rows = [{"seed": s, "input": i, "truth": "ideal", "marks": ["VDV>P"]}
            for s in (1, 2) for i in ("p100a25", "p30a5")]
    sb.mark_beyond_bound(rows, ratios, spec.seed)
    assert [r["marks"] for r in rows] == [["VDV>P", "BOUND"], ["VDV>P"], ["VDV>P"], ["VDV>P"]]
    table = "\n".join(sb.scoreboard({"pulse_grid": [dict(r, controller="lqg", vdv_ratio=1.2, peak_ratio=1.3, dz_ratio=1.1)
                                                     for r in rows]}, None))
    assert "VDV>P beyond the certified bound: 1" in table and "p100a25 ideal 1.100" in table


def test_every_benchmark_loads_and_the_compact_seat_is_on_request_only():
    """Each benchmark the scoreboard names is a valid study with shock inputs; the compact seat (30 mm of travel,
    the shipped seat's 50 mm otherwise) runs only with ``--only compact``, so the default tallies stay comparable."""
    sb = _scoreboard()
    names = [b[0] for b in sb.BENCHMARKS]
    assert set(sb.DEFAULT_BENCHMARKS) < set(names)
    assert "compact" not in sb.DEFAULT_BENCHMARKS and "slow_bumps" not in sb.DEFAULT_BENCHMARKS
    for name, rel, seeds in sb.BENCHMARKS:
        spec = load_study(ROOT / rel)
        assert seeds and any(i.kind in ("shocks", "bump", "pothole", "shock") for i in spec.inputs), name
        assert spec.seat.stroke_limit_m == (0.03 if name == "compact" else 0.05), name
