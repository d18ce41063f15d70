"""Frequency response of the sampled closed loop: floor acceleration to every channel.

A controller that offers ``linear_law()`` (:mod:`workbench.simulation.interface`)
closes an exact discrete loop with the plant (:meth:`Simulator.closed_loop`,
the fast path's recursion, with the floor's triangle hold and any actuator
delay).  Its response to ``w[k] = exp(j 2 pi f k T)`` is evaluated here at
every frequency at once, so a Bode plot of an active seat comes from the same
model the time-domain simulation runs, not from a continuous approximation.
Controllers whose law is linear only while no constraint is active (MPC) are
analysed through a wrapper that returns their small-signal law
(:class:`SmallSignal`; :meth:`SmallSignal.of` takes the one the controller
declares, :func:`~workbench.simulation.interface.small_signal_law_of`).
"""

from __future__ import annotations

import numpy as np

from workbench.errors import InputError
from workbench.simulation.interface import LinearLaw, controller_name, small_signal_law_of
from workbench.simulation.settings import SimulationSettings
from workbench.simulation.simulator import Simulator
from workbench.validation import check_frequency_vector

__all__ = [
    "SmallSignal",
    "closed_loop_frequency_response",
]


class SmallSignal:
    """A controller seen through a linear law of its own choosing, for analysis only.

    Parameters
    ----------
    controller : object
        Anything the simulator accepts.
    law : LinearLaw
        The law to analyse (for an MPC: the unconstrained one, equal to the LQR
        with its Kalman filter).
    """

    def __init__(self, controller, law: LinearLaw):
        self._controller = controller
        self._law = law
        self.measurement_names = tuple(controller.measurement_names)
        self.sample_time_s = controller.sample_time_s
        self.name = controller_name(controller)

    @classmethod
    def of(cls, controller) -> "SmallSignal | None":
        """The controller seen through the small-signal law it declares.

        Parameters
        ----------
        controller : object
            Anything the simulator accepts.

        Returns
        -------
        SmallSignal or None
            ``None`` when the controller declares no small-signal law and has
            no linear law (:func:`~workbench.simulation.interface.small_signal_law_of`).
        """
        law = small_signal_law_of(controller)
        return None if law is None else cls(controller, law)

    def linear_law(self) -> LinearLaw:
        """The law given at construction."""
        return self._law

    def reset(self) -> None:  # pragma: no cover - analysis only, never simulated
        self._controller.reset()

    def step(self, measurement):  # pragma: no cover - analysis only, never simulated
        return self._controller.step(measurement)


def closed_loop_frequency_response(plant, controller, frequency_hz, settings: SimulationSettings | None = None,
                                   ) -> dict[str, np.ndarray]:
    """Complex response from floor acceleration to each channel of the sampled closed loop.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous plant with inputs ``floor_acc`` and ``force``.
    controller : object
        A controller with ``linear_law()`` returning a law (or a
        :class:`SmallSignal` wrapper).
    frequency_hz : array_like
        Frequencies, Hz, positive, below half the controller rate.
    settings : SimulationSettings, optional
        Controller rate and actuator delay, as for :class:`Simulator`.

    Returns
    -------
    dict of str to ndarray
        For each plant output, and ``force`` (the command) and
        ``actuator_force``: the response per unit floor acceleration, sampled
        at the controller instants, one complex value per frequency.

    Raises
    ------
    InputError
        If the controller has no linear law, or a frequency is at or above
        half the controller rate.
    """
    f = check_frequency_vector(frequency_hz, "closed-loop frequency response")
    sim = Simulator(plant, controller, settings)
    if sim.law is None:
        raise InputError(f"controller '{sim.controller_name}' has no linear law; analyse its small-signal "
                         "law through SmallSignal.of (or SmallSignal with the law to analyse)")
    rate = sim.settings.controller_rate_hz
    if f.max() >= rate / 2:
        raise InputError(f"closed-loop frequency response: {f.max():g} Hz is at or above half the "
                         f"controller rate ({rate:g} Hz)")
    m, e, c_out, d_out, _ = sim.closed_loop()
    z = np.exp(2j * np.pi * f * sim.settings.period_s)
    # w[k] = z^k, w[k+1] = z w[k]:  (z I - m) Z = e0 + e1 z  for every frequency at once.
    rhs = e[None, :, 0] + e[None, :, 1] * z[:, None]
    lhs = z[:, None, None] * np.eye(m.shape[0])[None] - m[None]
    state = np.linalg.solve(lhs, rhs[..., None])[..., 0]
    out = state @ c_out.T + (d_out[None, :, 0] + d_out[None, :, 1] * z[:, None])
    labels = list(sim.plant.output_labels) + ["force", "actuator_force"]
    return {name: out[:, i] for i, name in enumerate(labels)}
