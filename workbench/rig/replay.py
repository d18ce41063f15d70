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
        self.commands = np.asarray(commands, dtype=float)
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
