"""Random design-model states for the MPC tests, drawn so that blocks added later do not move the others' draws."""

from __future__ import annotations

import numpy as np

#: The blocks issue 23's twenty-third pass added to the defaults' design model: the floor accelerometer's lag
#: (``floor_lead_s``) and the low-passed force (``force_hf_weight``).
NEW_BLOCKS = ("floor_sensor", "force_lowpass")


def normal_state(rng, model, skip=NEW_BLOCKS) -> np.ndarray:
    """A standard normal draw over ``model``'s states with ``skip``'s blocks 0 and not drawn: the other states get,
    in order, the draw they had before those blocks existed."""
    drawn = np.ones(model.n_states, dtype=bool)
    for name in skip:
        if name in model.blocks:
            drawn[model.blocks[name]] = False
    x = np.zeros(model.n_states)
    x[drawn] = rng.normal(size=int(drawn.sum()))
    return x
