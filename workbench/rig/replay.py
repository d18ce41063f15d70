"""The one replay 'controller' of the rig: a fixed list of commands played back, one per period.

The clairvoyant bounds replay their optimal commands on the truth through it
(:class:`~workbench.rig.clairvoyant.ReplayDamper`, damper coefficients;
:class:`~workbench.rig.clairvoyant_active.ReplayForce`, forces) and the
distortion checks replay a run's recorded force command
(:mod:`workbench.rig.distortion`).
"""

from __future__ import annotations

import numpy as np

from workbench.simulation.interface import COMMAND_FORCE

__all__ = ["Replay"]


class Replay:
    """A 'controller' that plays a fixed list of commands, one per period; the last one is held past the end.

    Parameters
    ----------
    commands : array_like
        The commands (N, or N*s/m for a damper), one per period.
    sample_time_s : float
        The period each is held over, s.

    Notes
    -----
    The measurement is not read (``measurement_names`` is empty).  A subclass sets ``command``
    (:data:`~workbench.simulation.interface.COMMAND_FORCE` here) and ``name``.
    """

    command = COMMAND_FORCE
    measurement_names = ()
    name = "replay"

    def __init__(self, commands, sample_time_s: float):
        self.commands = np.ascontiguousarray(np.asarray(commands, dtype=float).reshape(-1))
        self.sample_time_s = float(sample_time_s)
        self._k = 0

    def reset(self) -> None:
        """Back to the first command."""
        self._k = 0

    def step(self, measurement) -> float:
        """The next command (the measurement is not read)."""
        k = min(self._k, self.commands.size - 1)
        self._k += 1
        return float(self.commands[k])

    def truth_block(self, k, every, *driven):
        """Run the truth's driven loop from sample ``k`` with these commands, compiled.

        The truth simulator (:func:`workbench.rig.truth.run_truth`) calls it in place of one
        :meth:`step` per sample (:func:`workbench.physics.stepper.replay_block`: the same commands,
        the same :func:`~workbench.physics.stepper.driven_step`, so the same record to the bit).

        Returns
        -------
        k : int
            Where it stopped (the end, a non-finite command, a divergence).
        status : int
            :data:`~workbench.physics.stepper.STATUS_OK` or ``STATUS_DIVERGED``.
        """
        from workbench.physics.stepper import replay_block  # numba: only when a truth runs the replay

        stopped, status = replay_block(k, every, self.commands, *driven)
        self._k = -(-stopped // every)  # the instants run: the next step() plays the command after them
        return stopped, status
