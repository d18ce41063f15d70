"""The shared-prefix bound (workbench.rig.causal_bound): one law's forces on records that begin alike.

Checks, on the ideal truth (convex, so the optimiser's values are the optima up to its tolerance) and a
15 m/s^2, 50 ms pulse at 0.3 s with a 30 mm stroke limit the passive seat exceeds:
- the records' first difference and the periods shared are where the floor first differs;
- a family that branches twice (a pulse, a bump that begins as it does, and the bump cut short) shares each
  prefix with the records alike up to it, its optimum is no lower than the problem without the third
  record's sharing, and no causal forces on it that keep the travel are below its certificate;
- the forces are identical on the shared periods and zero before the onset;
- identical records share every period and give the from-onset bound of the one record;
- all the weight on one record gives that record's from-onset bound (the other's tail is free);
- sharing only raises the weighted optimum above the separate records' optima;
- the bound's forces replayed through run_truth keep the stroke limit and give its IIR VDV;
- each weight's m(w)^(1/4) is at most the largest ratio of the same forces (the bound is a bound);
- bad input is refused with one line.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import InputError
from workbench.iso.evaluation import evaluate_acceleration
from workbench.rig.causal_bound import (divergence_sample, minimax_shared_prefix_bound, shared_prefix_bound,
                                       sharing_index)
from workbench.rig.clairvoyant_active import active_bound

from test_clairvoyant_active import FS, LIMIT_N, RATE, SUBSTEPS, _pulse, _replay, _setup

STROKE_M = 0.03
ONSET_S = 0.3
KW = dict(substeps=SUBSTEPS, max_iter=150, rounds=6)


@pytest.fixture(scope="module")
def pair():
    # The pulse, and a bump-like record equal to it up to the end of its lobe (0.35 s) that then
    # reverses (the same lobe, negative): the floor's velocity comes back to zero.
    rig, model, nonlinear = _setup(())
    p = _pulse(1.0, ONSET_S)
    lag = int(round(0.05 * FS))
    b = p.copy()
    b[lag:] -= p[:-lag]
    return rig, model, nonlinear, p, b


@pytest.fixture(scope="module")
def alone(pair):
    rig, model, nonlinear, p, b = pair
    return [active_bound(model, nonlinear, r, FS, RATE, LIMIT_N, STROKE_M, onsets_s=[ONSET_S], **KW) for r in (p, b)]


@pytest.fixture(scope="module")
def joint(pair):
    rig, model, nonlinear, p, b = pair
    return shared_prefix_bound(model, nonlinear, [p, b], FS, RATE, LIMIT_N, STROKE_M, ONSET_S, weights=[0.5, 0.5], **KW)


def test_the_records_share_the_periods_before_they_differ(pair, joint):
    *_, p, b = pair
    k = divergence_sample([p, b])
    assert k == np.flatnonzero(p != b)[0]
    assert divergence_sample([p, p]) == p.size
    assert joint.divergence_s == pytest.approx(k / FS)
    every = int(FS / RATE)
    assert joint.shared_periods == -(-k // every)
    f_p, f_b = joint.force_n
    n = joint.shared_periods
    assert np.array_equal(f_p[:n], f_b[:n])
    assert np.all(f_p[np.arange(f_p.size) / RATE < ONSET_S - 1e-12] == 0.0)
    assert np.any(f_p[n:] != f_b[n:])           # free, and used, once they differ


def test_identical_records_give_the_from_onset_bound(pair, alone):
    rig, model, nonlinear, p, b = pair
    same = shared_prefix_bound(model, nonlinear, [p, p], FS, RATE, LIMIT_N, STROKE_M, ONSET_S, **KW)
    assert same.shared_periods == same.force_n[0].size
    assert np.array_equal(same.force_n[0], same.force_n[1])
    # the same optimum reached by another path (two copies of the cost): 1 % of the VDV
    assert same.vdv_iir_mps175[0] == pytest.approx(alone[0].vdv_iir_mps175, rel=1e-2)


def test_all_the_weight_on_one_record_gives_its_from_onset_bound(pair, alone):
    rig, model, nonlinear, p, b = pair
    one = shared_prefix_bound(model, nonlinear, [p, b], FS, RATE, LIMIT_N, STROKE_M, ONSET_S, weights=[1, 0], **KW)
    # The pulse's optimum on the shared periods keeps the bump's stroke within the limit too, so the
    # constraint on the second record does not bind: the pulse's own bound, to the optimiser's 1 %.
    assert one.vdv_iir_mps175[0] == pytest.approx(alone[0].vdv_iir_mps175, rel=1e-2)
    assert one.weighted_ratio4 == pytest.approx(one.ratio[0] ** 4, rel=1e-9)


def test_sharing_only_raises_the_optimum(pair, alone, joint):
    # Without the shared prefix the weighted problem separates: its optimum is the mean of the records'
    # own optima (the from-onset bounds' r^4).  Sharing is a constraint more: no lower (0.5 % slack for
    # the optimiser).
    separate = 0.5 * sum((a.vdv_iir_mps175 / r) ** 4 for a, r in zip(alone, joint.passive_vdv_iir_mps175))
    assert joint.weighted_ratio4 >= separate * (1 - 5e-3)
    # and it binds here: the bump alone is held nearly still (ratio ~0.02), which the pulse's prefix forbids
    assert joint.ratio[1] > 10 * alone[1].vdv_iir_mps175 / joint.passive_vdv_iir_mps175[1]


def test_the_forces_replay_on_the_truth_simulator(pair, joint):
    rig, model, nonlinear, p, b = pair
    passive = [_replay(rig, model, nonlinear, np.zeros(1), r) for r in (p, b)]
    assert np.max(np.abs(passive[0].stroke)) > STROKE_M          # the limit binds on the pulse
    for i, r in enumerate((p, b)):
        run = _replay(rig, model, nonlinear, joint.force_n[i], r)
        assert np.max(np.abs(run.force)) <= LIMIT_N * (1 + 1e-12)
        assert np.max(np.abs(run.stroke)) <= STROKE_M
        assert np.max(np.abs(run.stroke)) == pytest.approx(joint.stroke_max_m[i], rel=1e-9)
        iir = evaluate_acceleration(run.seat_acc, FS, "Wk", method="iir").vdv_mps175
        assert iir == pytest.approx(joint.vdv_iir_mps175[i], rel=1e-9)
        p_iir = evaluate_acceleration(passive[i].seat_acc, FS, "Wk", method="iir").vdv_mps175
        assert p_iir == pytest.approx(joint.passive_vdv_iir_mps175[i], rel=1e-9)


def test_the_minimax_bound_is_below_what_its_forces_reach(pair):
    rig, model, nonlinear, p, b = pair
    best, reached, history = minimax_shared_prefix_bound(model, nonlinear, [p, b], FS, RATE, LIMIT_N, STROKE_M,
                                                         ONSET_S, iterations=3, **KW)
    assert len(history) == 3
    for h in history:
        # a weighted mean of r^4 is at most the largest r^4
        assert h.worst_ratio_lower <= h.worst_ratio_reached * (1 + 1e-12)
        assert np.sum(h.weights) == pytest.approx(1.0)
    assert best.worst_ratio_lower == max(h.worst_ratio_lower for h in history)
    assert reached == min(h.worst_ratio_reached for h in history)
    # the weights move toward the record with the larger ratio (the pulse), so the bound rises
    assert history[-1].weights[0] > 0.5 and history[-1].worst_ratio_lower > history[0].worst_ratio_lower


@pytest.mark.parametrize("floors, kwargs, match", [
    (lambda p: [p, p[:-1]], {}, "one length"),
    (lambda p: [p, np.full(p.size, np.nan)], {}, "finite"),
    (lambda p: [np.roll(p, -int(0.2 * FS)), p], {}, "still"),
    (lambda p: [p, p], {"weights": [1.0]}, "weights"),
    (lambda p: [p, p], {"weights": [-1.0, 2.0]}, "weights"),
    (lambda p: [p, p], {"weights": [0.0, 0.0]}, "weights"),
])
def test_bad_input_is_refused(pair, floors, kwargs, match):
    rig, model, nonlinear, p, b = pair
    with pytest.raises(InputError, match=match):
        shared_prefix_bound(model, nonlinear, floors(p), FS, RATE, LIMIT_N, STROKE_M, ONSET_S, **kwargs)


def _benchmark(name="shared_prefix_bound"):
    from repo_scripts import script_module

    return script_module(f"benchmarks/{name}.py")


def test_the_benchmark_cuts_a_bump_after_its_first_lobe():
    # A still floor, then one period of a sine from 0.1 s: the first lobe ends at the half period's
    # sign change (sample 10 + 25 at 500 Hz for 20 Hz), whichever sign it starts with.
    bench = _benchmark()
    t = np.arange(200) / FS
    a = np.where(t >= 0.1, np.sin(2 * np.pi * 10.0 * (t - 0.1)), 0.0)
    a[t >= 0.2] = 0.0
    assert bench.first_lobe_end(a, 50) == 50 + 25 + 1      # 0.1 s + 50 ms: the first negative sample
    assert bench.first_lobe_end(-a, 50) == 50 + 25 + 1
    assert bench.first_lobe_end(np.zeros(10)) == 10


@pytest.mark.parametrize("name, argv, match", [
    ("shared_prefix_bound", ["--inputs", "pulse10"], "no bump or pothole input 'pulse10'"),
    ("shared_prefix_bound", ["--truths", "rig"], "no truth 'rig'"),
    ("shared_prefix_bound", ["--study", "/nonexistent/study.toml"], "study.toml"),
    ("push_family_bound", ["--holds", "0,0.05,0.05"], "a time twice"),
    ("push_family_bound", ["--cuts", "0"], "> 0 s"),
    ("push_family_bound", ["--holds", "0,-0.1"], ">= 0"),
    ("push_family_bound", ["--holds", "x"], "comma-separated"),
    ("push_family_bound", ["--peak", "0"], "--peak"),
    ("push_family_bound", ["--rise", "-1"], "--rise"),
    ("push_family_bound", ["--holds", "0,3.5"], "shorter than the longest record"),
    ("push_family_bound", ["--truths", "rig"], "no truth 'rig'"),
    ("push_family_bound", ["--json", "/nonexistent/folder/b.json"], "does not exist"),
    ("push_family_bound", ["--study", "/nonexistent/study.toml"], "study.toml")])
def test_the_benchmarks_refuse_bad_input_with_one_line(name, argv, match, capsys):
    assert _benchmark(name).main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and match in err and "\n" not in err


def test_the_force_is_zero_until_a_floor_moves(pair):
    # A pulse whose onset falls on a period's start (0.304 s = sample 152 = period 38 at 4 samples a period):
    # the floor is still zero at that sample, so a law at rest applies zero over that period too; the first
    # free period is the one after the first sample that moves.
    rig, model, nonlinear, *_ = pair
    p = _pulse(0.6, 0.304)
    first = np.flatnonzero(p)[0]
    assert first == 153
    found = shared_prefix_bound(model, nonlinear, [p], FS, RATE, LIMIT_N, STROKE_M, 0.304, substeps=SUBSTEPS,
                                max_iter=20, rounds=2)
    every = int(FS / RATE)
    starts = np.arange(found.force_n[0].size) * every
    assert np.all(found.force_n[0][starts < first] == 0.0)
    assert np.any(found.force_n[0][starts >= first] != 0.0)


def test_the_certificate_is_below_the_weighted_optimum_and_near_it(joint):
    # Weak duality on the convex ideal-truth problem: the certified m(w) is at most the optimiser's (which is a
    # feasible point's), and at these settings (150 iterations x 6 rounds) within a few per cent of it.
    assert joint.certified_ratio4 is not None
    assert joint.certified_ratio4 <= joint.weighted_ratio4 * (1 + 1e-9)
    assert joint.worst_ratio_certified >= 0.95 * joint.worst_ratio_lower
    assert joint.worst_ratio_certified <= joint.worst_ratio_reached * (1 + 1e-9)


@pytest.fixture(scope="module")
def branching(pair):
    # Three records: the pulse, the bump that begins as it does, and the bump cut short halfway through its
    # reversal (a still floor after): p and b differ from the end of the pulse's lobe, b and c 25 ms later.
    rig, model, nonlinear, p, b = pair
    k_pb = divergence_sample([p, b])
    k_bc = k_pb + int(round(0.025 * FS))
    c = b.copy()
    c[k_bc:] = 0.0
    assert divergence_sample([b, c]) == k_bc and divergence_sample([p, c]) == k_pb
    return p, b, c, k_pb, k_bc


def test_the_sharing_index_splits_the_records_where_they_differ(branching):
    p, b, c, k_pb, k_bc = branching
    every = int(FS / RATE)
    periods = -(-p.size // every)
    index = sharing_index([p, b, c], every, periods)
    starts = np.arange(periods) * every
    assert index.shape == (3, periods)
    for q, k in enumerate(starts):
        if k < k_pb:      # all alike up to this period's start
            assert index[0, q] == index[1, q] == index[2, q]
        elif k < k_bc:    # the pulse on its own, the bump and its cut alike
            assert index[0, q] != index[1, q] == index[2, q]
        else:
            assert len({index[0, q], index[1, q], index[2, q]}) == 3
    # numbered in order, one variable per period and class
    classes = [len(set(index[:, q])) for q in range(periods)]
    assert index.max() + 1 == sum(classes)
    assert np.all(np.diff(index.min(axis=0)) > 0)
    # two records: the periods before they first differ, as divergence_sample says
    two = sharing_index([p, b], every, periods)
    assert np.sum(two[0] == two[1]) == -(-k_pb // every)


@pytest.fixture(scope="module")
def tree(pair, branching):
    rig, model, nonlinear, *_ = pair
    p, b, c, *_ = branching
    return shared_prefix_bound(model, nonlinear, [p, b, c], FS, RATE, LIMIT_N, STROKE_M, ONSET_S,
                               weights=np.full(3, 1 / 3), **KW)


def test_a_family_that_branches_twice_shares_each_prefix(pair, alone, branching, tree):
    rig, model, nonlinear, *_ = pair
    p, b, c, k_pb, k_bc = branching
    every = int(FS / RATE)
    starts = np.arange(tree.force_n[0].size) * every
    f_p, f_b, f_c = tree.force_n
    early, middle = starts < k_pb, (starts >= k_pb) & (starts < k_bc)
    assert np.array_equal(f_p[early], f_b[early]) and np.array_equal(f_b[early], f_c[early])
    assert np.array_equal(f_b[middle], f_c[middle])
    assert np.any(f_p[middle] != f_b[middle])
    assert np.any(f_b[starts >= k_bc] != f_c[starts >= k_bc])
    assert tree.shared_periods == int(np.sum(early))
    # Dropping the cut bump's sharing relaxes the problem into the pair (p, b) at 1/3 each and c alone;
    # the family's optimum is no lower (0.5 % slack for the optimiser).
    pair_opt = shared_prefix_bound(model, nonlinear, [p, b], FS, RATE, LIMIT_N, STROKE_M, ONSET_S,
                                   weights=[0.5, 0.5], **KW)
    c_alone = active_bound(model, nonlinear, c, FS, RATE, LIMIT_N, STROKE_M, onsets_s=[ONSET_S], **KW)
    relaxed = (2 / 3) * pair_opt.weighted_ratio4 + (1 / 3) * (c_alone.vdv_iir_mps175 / tree.passive_vdv_iir_mps175[2]) ** 4
    assert tree.weighted_ratio4 >= relaxed * (1 - 5e-3)
    # and the certificate still bounds it from below
    assert tree.certified_ratio4 <= tree.weighted_ratio4 * (1 + 1e-9)


def test_the_push_family_rises_alike_and_branches_at_each_fall():
    from workbench.iso.excitation import half_sine_shock

    bench = _benchmark("push_family_bound")
    fs, rise, peak = 500.0, 0.025, 10.0
    t = np.arange(int(2.0 * fs)) / fs
    fam = bench.family(t, peak, rise, [0.0, 0.05, 0.1], kerb=True, cuts_s=[0.01])
    assert list(fam) == ["c10", "h0", "kerb", "h50", "h100"]
    # the cut: the rise up to 10 ms, then a still floor
    k_on = int(bench.ONSET_S * fs)
    np.testing.assert_array_equal(fam["c10"][:k_on + 5], fam["h100"][:k_on + 5])
    assert np.all(fam["c10"][k_on + 5:] == 0.0) and fam["h100"][k_on + 5] > 0
    # no hold: the study's half-sine pulse of twice the rise, at the onset
    pulse = np.asarray(half_sine_shock(peak, 2 * rise, 2.0, fs, start_s=bench.ONSET_S).acc_mps2)
    np.testing.assert_allclose(fam["h0"], pulse, atol=1e-9)
    # velocity change peak (4 rise / pi + hold); the kerb gives it back (sums, 0.5 %)
    for name, hold in (("h0", 0.0), ("h50", 0.05), ("h100", 0.1)):
        assert np.sum(fam[name]) / fs == pytest.approx(peak * (4 * rise / np.pi + hold), rel=5e-3)
    assert abs(np.sum(fam["kerb"]) / fs) < 1e-9
    # alike up to the shorter push's fall (the kerb up to the pulse's end), then each its own

    def within_a_sample_after(k, seconds):
        return 0 <= k / fs - (bench.ONSET_S + seconds) <= 1 / fs + 1e-12

    assert within_a_sample_after(divergence_sample([fam["h50"], fam["h100"]]), rise + 0.05)
    assert within_a_sample_after(divergence_sample([fam["h0"], fam["h50"]]), rise)
    assert within_a_sample_after(divergence_sample([fam["h0"], fam["kerb"]]), 2 * rise)
    index = sharing_index(list(fam.values()), 1, t.size)
    assert [len(set(index[:, k_on + k])) for k in (4, 5, 30, 40)] == [1, 2, 4, 5]   # 8, 10, 60 and 80 ms in


@settings(max_examples=5, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), size=st.floats(0.01, 0.3))
def test_no_causal_forces_on_the_branching_family_are_below_its_certificate(pair, branching, tree, seed, size):
    # Any forces a causal law could apply to the three records (equal where sharing_index says, zero until a
    # floor moves, within the force limit) that keep every record's stroke within the limit on run_truth give
    # a weighted sum of ratio^4 at or above the certificate: the optimum perturbed at random in the shared
    # variables (shrunk toward the optimum until the strokes are within the limit) is such a set.
    rig, model, nonlinear, *_ = pair
    records = branching[:3]
    every = int(FS / RATE)
    periods = tree.force_n[0].size
    index = sharing_index(list(records), every, periods)
    first = min(int(np.flatnonzero(r)[0]) for r in records)
    free = np.arange(periods) * every >= first
    noise = np.random.default_rng(seed).standard_normal(int(index.max()) + 1)
    forces = [np.clip(f + size * LIMIT_N * noise[index[i]], -LIMIT_N, LIMIT_N) * free
              for i, f in enumerate(tree.force_n)]
    for _ in range(40):
        runs = [_replay(rig, model, nonlinear, f, r) for f, r in zip(forces, records)]
        if all(np.max(np.abs(run.stroke)) <= STROKE_M for run in runs):
            break
        forces = [0.5 * (f + o) for f, o in zip(forces, tree.force_n)]   # toward the optimum, within the limit
    else:
        pytest.skip("no perturbation within the stroke limit")
    for i in range(3):   # still a causal law's: equal where the records are alike
        for j in range(3):
            same = index[i] == index[j]
            np.testing.assert_array_equal(forces[i][same], forces[j][same])
    ratio = np.array([evaluate_acceleration(run.seat_acc, FS, "Wk", method="iir").vdv_mps175 for run in runs])
    ratio = ratio / tree.passive_vdv_iir_mps175
    assert np.dot(tree.weights, ratio ** 4) >= tree.certified_ratio4 * (1 - 1e-9)
