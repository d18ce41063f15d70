"""Across the layers: excitation -> simulation -> ISO evaluation against the frequency domain.

The passive design computes aw and the r.m.s. stroke by integrating the floor
PSD through the plant's frequency response; here the same quantities come from
a generated ISO 7096 floor series, a time-domain simulation of the coupled
plant and the ISO 2631-1 evaluation of the recorded seat acceleration.  Two
independent computations of one number.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers import ZeroForce
from workbench.seat.coupling import coupled_vertical_plant
from workbench.iso.excitation import iso7096_excitation
from workbench.iso.evaluation import evaluate_acceleration
from workbench.seat.passive_design import DEFAULT_FREQUENCY_HZ, em_floor_psd, passive_metrics
from workbench.seat.suspension import VerticalSeatParameters
from workbench.simulation.simulator import simulate

FS_HZ = 1000.0
PERIOD_S = 60.0


@pytest.mark.parametrize("em_class", ["EM1", "EM3", "EM6"])
def test_time_domain_aw_and_stroke_match_the_frequency_domain(em_class):
    """Within 1e-3.

    The generated series is periodic (period = its duration) and its periodogram
    equals the target PSD at every bin, so the second period of a two-period run
    is the periodic steady state (the slowest mode, about 1/s, has decayed by
    e^-60) and its mean square is the PSD integral's Riemann sum at 1/60 Hz.
    What remains is the triangle hold's gain 1 - (wT)^2/12, at most 3.3e-4
    below 10 Hz where these classes carry their energy (measured: 3e-4 on EM6,
    1e-4 on EM1 and EM3).
    """
    seat = VerticalSeatParameters()
    floor = iso7096_excitation(em_class, duration_s=PERIOD_S, fs_hz=FS_HZ, seed=7)
    n = floor.acc_mps2.size
    acc = np.concatenate([floor.acc_mps2, floor.acc_mps2, floor.acc_mps2[:1]])
    res = simulate(coupled_vertical_plant("paper", seat), ZeroForce(), np.arange(acc.size) / FS_HZ, acc)
    aw_time = evaluate_acceleration(res.channel("seat_acc")[n:2 * n], FS_HZ, "Wk").aw_mps2
    stroke_time = np.sqrt(np.mean(res.channel("stroke")[n:2 * n] ** 2))
    f = DEFAULT_FREQUENCY_HZ
    aw_freq, stroke_freq = passive_metrics(seat.ks, seat.cs, f, em_floor_psd(em_class, f), human="paper", seat=seat)
    assert aw_time == pytest.approx(float(aw_freq), rel=1e-3)
    assert stroke_time == pytest.approx(float(stroke_freq), rel=1e-3)
