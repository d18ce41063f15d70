"""A recorded command replayed on the truth runs compiled (Replay.truth_block) and gives the Python-stepped record.

The Python reference is the same Replay with its block hidden (truth_reference.stepped_in_python), so every
sample takes :meth:`Replay.step` and one ``driven_step`` from Python: both paths call the same compiled
sample, so the records must be equal to the bit, at every rate ratio, past the record's end, at a
non-finite command and at a divergence.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import InputError
from workbench.iso.excitation import iso7096_excitation
from workbench.rig.effects import parse_effect
from workbench.rig.replay import Replay
from workbench.rig.truth import run_truth, truth_model

sys.path.insert(0, str(Path(__file__).resolve().parent))
from truth_reference import CHANNELS, REALISTIC  # noqa: E402
from truth_reference import default_rig, stepped_in_python  # noqa: E402

RATE_HZ = 500.0


@pytest.fixture(scope="module")
def rig():
    return default_rig(RATE_HZ)


@pytest.fixture(scope="module")
def floor():
    return iso7096_excitation("EM1", 1.0, RATE_HZ, seed=2).acc_mps2


def _run(rig, floor, controller, force_limit_n=1000.0):
    effs = [parse_effect(e) for e in REALISTIC]
    model = truth_model(rig, effs, float(np.sqrt(np.mean(floor ** 2))))
    return run_truth(model, rig, [e for e in effs if e.is_nonlinear], controller, floor, RATE_HZ, 4, None,
                     force_limit_n)


def _replay(commands, every):
    """The replay at 1/every of the truth's rate (run_truth holds its command between its instants)."""
    return Replay(commands, every / RATE_HZ)


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**16), every=st.sampled_from([1, 2, 5]), short=st.booleans())
def test_the_compiled_replay_equals_the_python_stepped_one(rig, floor, seed, every, short):
    n = -(-floor.size // every)
    commands = np.random.default_rng(seed).normal(0.0, 300.0, n // 3 if short else n)  # short: the last is held
    fast = _run(rig, floor, _replay(commands, every))
    ref = _run(rig, floor, stepped_in_python(_replay(commands, every)))
    assert fast.samples == ref.samples == floor.size
    for name in CHANNELS:
        np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name), err_msg=name)
    # what it played: the command of each sample's instant, the last one held past the end
    expected = commands[np.minimum(np.arange(floor.size) // every, commands.size - 1)]
    np.testing.assert_array_equal(fast.force_cmd, expected)


def test_a_non_finite_command_is_refused_at_its_sample_as_from_python(rig, floor):
    commands = np.full(floor.size, 10.0)
    commands[37] = math.nan
    for ctrl in (Replay(commands, 1 / RATE_HZ), stepped_in_python(Replay(commands, 1 / RATE_HZ))):
        with pytest.raises(InputError, match=r"truth simulator: controller returned nan at sample 37$"):
            _run(rig, floor, ctrl)


def test_a_divergence_stops_both_at_the_same_sample(rig, floor):
    """A 1e7 N command from sample 100 on (no force limit) crosses the truth's divergence bound."""
    commands = np.zeros(floor.size)
    commands[100:] = 1e7
    fast = _run(rig, floor, Replay(commands, 1 / RATE_HZ), math.inf)
    ref = _run(rig, floor, stepped_in_python(Replay(commands, 1 / RATE_HZ)), math.inf)
    assert ref.divergence is not None and 0 < ref.samples < floor.size
    assert (fast.samples, fast.divergence.sample, fast.divergence.quantity) == (
        ref.samples, ref.divergence.sample, ref.divergence.quantity)
    for name in CHANNELS:
        np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name), err_msg=name)
