"""A controller that runs at a whole fraction of the simulation rate, its command held in between.

A real seat's MPC may run at 100 Hz on a 500 Hz rig: it computes a force every
fifth sample and the drive holds it.  :class:`HeldController` wraps any
controller so: at the fast rate it reads the measurement every sample, steps
the wrapped controller on every ``every``-th one (the first included) and
returns the held command otherwise.  It offers no ``linear_law()`` (the loop
is periodic, not time-invariant, at the fast rate), so the simulator runs it
on its per-sample path; the truth simulator runs it as it runs any controller.

Its small-signal law is the *held* law (:meth:`HeldController.held_small_signal_law`):
two laws at the fast rate on the state ``[inner state, held command]``, one for
the samples on which the inner law steps and one for those on which the
command is held.  :func:`held_closed_loop` closes the exact discrete loop of
each with a plant (:meth:`workbench.simulation.simulator.Simulator.closed_loop`),
:func:`held_spectral_radius` gives the loop's stability (the ``every``-th root
of the spectral radius of its monodromy matrix over one period, i.e. per fast
sample, comparable with a time-invariant loop's) and
:func:`held_frequency_response` its floor-to-channel response at the input's
frequency (the fundamental of the periodic loop's harmonic response).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import InputError
from workbench.simulation.interface import (GuardedLawProvider, LinearLaw, command_of, controller_name,
                                            fallback_count_of, linear_law_of, small_signal_law_of)

__all__ = [
    "HeldController",
    "HeldLaw",
    "compiled_law_of",
    "held_closed_loop",
    "held_frequency_response",
    "held_spectral_radius",
]


@dataclass(frozen=True)
class HeldLaw:
    """The small-signal law of a :class:`HeldController`, exactly, at the fast rate.

    On the state ``[xc, u_held]`` (the inner law's state and the held command):

    * ``step`` (samples ``k = 0, every, 2 every, ...``):
      ``xc+ = a xc + b m``, ``u = c xc + d m``, ``u_held+ = u``;
    * ``hold`` (the other samples): ``xc+ = xc``, ``u_held+ = u_held``, ``u = u_held``.

    Attributes
    ----------
    inner : LinearLaw
        The wrapped controller's small-signal law, at its own period ``every * sample_time_s``.
    step, hold : LinearLaw
        The two fast-rate laws above.
    every : int
        Fast samples per step of the inner law.
    sample_time_s : float
        The fast period, s.
    """

    inner: LinearLaw
    step: LinearLaw
    hold: LinearLaw
    every: int
    sample_time_s: float

    @classmethod
    def of(cls, inner: LinearLaw, every: int, sample_time_s: float) -> "HeldLaw":
        """The held law of ``inner`` stepped every ``every`` samples of ``sample_time_s``."""
        a, b = np.atleast_2d(inner.a), np.asarray(inner.b, dtype=float).reshape(inner.a.shape[0], -1)
        c, d = np.asarray(inner.c, dtype=float).reshape(1, -1), np.asarray(inner.d, dtype=float).reshape(1, -1)
        nc, nm = a.shape[0], d.shape[1]
        a_s = np.zeros((nc + 1, nc + 1))
        a_s[:nc, :nc] = a
        a_s[nc, :nc] = c[0]
        b_s = np.vstack([b, d])
        c_s = np.hstack([c, np.zeros((1, 1))])
        step = LinearLaw(a_s, b_s, c_s, d.copy(), np.zeros(nc + 1))
        c_h = np.zeros((1, nc + 1))
        c_h[0, nc] = 1.0
        hold = LinearLaw(np.eye(nc + 1), np.zeros((nc + 1, nm)), c_h, np.zeros((1, nm)), np.zeros(nc + 1))
        return cls(inner, step, hold, int(every), float(sample_time_s))


class _Law:
    """A law seen as a controller, for :meth:`Simulator.closed_loop` (analysis only)."""

    def __init__(self, law: LinearLaw, names, sample_time_s: float, name: str):
        self._law, self.measurement_names, self.sample_time_s, self.name = law, tuple(names), sample_time_s, name

    def linear_law(self) -> LinearLaw:
        return self._law

    def reset(self) -> None:  # pragma: no cover - analysis only
        pass

    def step(self, measurement) -> float:  # pragma: no cover - analysis only
        raise RuntimeError("analysis only")


def held_closed_loop(plant, held, settings):
    """The exact discrete loops of a held controller's two laws with a plant, on one state.

    Parameters
    ----------
    plant : control.StateSpace
        As for :class:`~workbench.simulation.simulator.Simulator`.
    held : HeldController
        With a small-signal law (:meth:`HeldController.held_small_signal_law`).
    settings : SimulationSettings
        The fast rate (``1 / held.sample_time_s``) and the actuator delay.

    Returns
    -------
    list of (m, e, c_out, d_out)
        One per fast sample of a period, ``every`` in all: the step law's loop
        first, then the hold law's; each as
        :meth:`~workbench.simulation.simulator.Simulator.closed_loop` returns
        it (``z[k+1] = m z[k] + e [w[k], w[k+1]]``, channels ``c_out z + d_out [w[k], w[k+1]]``).

    Raises
    ------
    InputError
        The controller has no small-signal law, or the plant or rate do not fit it.
    """
    from workbench.simulation.simulator import Simulator

    law = held.held_small_signal_law()
    if law is None:
        raise InputError(f"held controller '{held.name}': the wrapped controller declares no small-signal law")
    loops = []
    for kind in ("step", "hold"):
        shim = _Law(getattr(law, kind), held.measurement_names, held.sample_time_s, held.name)
        m, e, c_out, d_out, _ = Simulator(plant, shim, settings).closed_loop()
        loops.append((m, e, c_out, d_out))
    return [loops[0]] + [loops[1]] * (law.every - 1)


def held_spectral_radius(loops) -> float:
    """Per-sample spectral radius of a periodic loop (:func:`held_closed_loop`): ``rho(M_{N-1} ... M_0)^(1/N)``.

    >= 1: the held loop is unstable.
    """
    phi = np.eye(loops[0][0].shape[0])
    for m, *_ in loops:
        phi = m @ phi
    if not phi.size:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(phi)))) ** (1.0 / len(loops))


def held_frequency_response(loops, frequency_hz, sample_time_s: float, labels) -> dict:
    """Floor-to-channel response of a periodic loop at the floor's own frequency.

    For ``w[k] = z^k`` (``z = exp(j 2 pi f T)``) the steady state is
    ``x[k] = z^k xi[k mod N]`` with ``z xi[j+1] = M_j xi[j] + E_j [1, z]`` and
    ``xi[N] = xi[0]``; each channel is ``z^k eta[k mod N]`` and its component
    at ``f`` (what a Bode plot shows) is the mean of ``eta`` over the period.
    The rest of the output sits at ``f + m / (N T)`` (the hold's images).
    With ``N = 1`` this is the time-invariant loop's response exactly.

    Parameters
    ----------
    loops : list
        From :func:`held_closed_loop`.
    frequency_hz : ndarray
    sample_time_s : float
        The fast period, s.
    labels : sequence of str
        Names of the channels of ``c_out`` (plant outputs, ``force``, ``actuator_force``).

    Returns
    -------
    dict of str to ndarray of complex
    """
    f = np.asarray(frequency_hz, dtype=float)
    z = np.exp(2j * np.pi * f * sample_time_s)
    nz = loops[0][0].shape[0]
    n = len(loops)
    eye = np.eye(nz)
    # xi_j = P_j xi_0 + q_j with P_j = M_{j-1} ... M_0 / z^j: the real product once, the frequency a scalar.
    prod = eye
    q = np.zeros((f.size, nz), dtype=complex)
    prods, qs, zpow = [prod], [q], [np.ones_like(z)]
    for m, e, _, _ in loops:
        fj = e[None, :, 0] + e[None, :, 1] * z[:, None]
        prod = m @ prod
        q = (q @ m.T + fj) / z[:, None]
        prods.append(prod)
        qs.append(q)
        zpow.append(zpow[-1] * z)
    xi0 = np.linalg.solve(eye[None] - prods[n][None] / zpow[n][:, None, None], qs[n][..., None])[..., 0]
    out = 0.0
    for j, (_, _, c_out, d_out) in enumerate(loops):
        xi = (xi0 @ prods[j].T) / zpow[j][:, None] + qs[j]
        out = out + xi @ c_out.T + (d_out[None, :, 0] + d_out[None, :, 1] * z[:, None])
    out = out / n
    return {name: out[:, i] for i, name in enumerate(labels)}


class HeldController:
    """``inner`` stepped every ``every`` samples of period ``sample_time_s``, its force held in between.

    Parameters
    ----------
    inner : object
        A simulator-compatible controller designed for the period
        ``every * sample_time_s``.
    every : int
        Samples per step of ``inner`` (>= 1).
    sample_time_s : float
        The fast period, s.
    """

    def __init__(self, inner, every: int, sample_time_s: float):
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise InputError(f"held controller: 'every' must be an integer >= 1, got {every!r}")
        ts = inner.sample_time_s
        if ts is not None and abs(float(ts) - every * sample_time_s) > 1e-9 * float(ts):
            raise InputError(f"held controller: the wrapped controller's period {float(ts):g} s is not "
                             f"{every} x {sample_time_s:g} s")
        self.inner = inner
        self.every = every
        self.sample_time_s = float(sample_time_s)
        self.measurement_names = tuple(inner.measurement_names)
        self.name = controller_name(inner)
        self.command = command_of(inner)  # a held coefficient is a held command too
        self._k = 0
        self._u = 0.0

    def reset(self) -> None:
        """Reset the wrapped controller and the hold."""
        self.inner.reset()
        self._k = 0
        self._u = 0.0

    def step(self, measurement) -> float:
        """The wrapped controller's force on its own instants, the held one in between."""
        if self._k % self.every == 0:
            self._u = self.inner.step(measurement)
        self._k += 1
        return self._u

    def held_small_signal_law(self) -> HeldLaw | None:
        """The held small-signal law: the wrapped controller's, stepped every ``every`` samples and held.

        Returns
        -------
        HeldLaw or None
            ``None`` when the wrapped controller has neither a small-signal nor
            a linear law (:func:`~workbench.simulation.interface.small_signal_law_of`).
            Its ``inner`` law runs at the wrapped controller's period (analyse
            it at that rate, e.g. for margins); ``step`` and ``hold`` at the fast
            one (:func:`held_closed_loop`).
        """
        inner = small_signal_law_of(self.inner)
        return None if inner is None else HeldLaw.of(inner, self.every, self.sample_time_s)

    @property
    def fallback_count(self):
        """The wrapped controller's fallback count (``None`` when it keeps none)."""
        return fallback_count_of(self.inner)


def compiled_law_of(controller, n_measurements: int):
    """What a compiled loop runs for a controller: ``(law, every, guard)``, or ``(None, 1, None)``.

    ``law`` is the controller's :class:`~workbench.simulation.interface.LinearLaw`: its
    ``linear_law()``, or the law of its ``guarded_law()`` (a linear law followed by the end-stop
    guard, as :class:`controllers.linear.LinearController` offers it), with ``guard`` that guard
    (:class:`controllers.endstop.EndstopGuard`: ``params.arguments()``, ``params.alpha``,
    ``params.sample_time_s``, ``stroke_index``, ``active_steps``) or None.  A :class:`HeldController`
    around such a controller is its law stepped every ``every`` samples, its command held.  The
    truth simulator (:func:`workbench.rig.truth.run_truth`) and the simulator's per-sample path
    (:meth:`workbench.simulation.simulator.Simulator.run`) ask this one function.

    Parameters
    ----------
    controller : object or None
        Anything the simulator accepts.
    n_measurements : int
        The length of the measurement vector the loop gives it; a law of another length is not run.

    Returns
    -------
    (LinearLaw or None, int, object or None)
    """
    if controller is None:
        return None, 1, None
    if isinstance(controller, HeldController):
        law, every, guard = compiled_law_of(controller.inner, n_measurements)
        return (law, controller.every, guard) if law is not None and every == 1 else (None, 1, None)
    guard = None
    law = linear_law_of(controller)
    if law is None and isinstance(controller, GuardedLawProvider):
        pair = controller.guarded_law()
        if pair is not None:
            law, guard = pair
    if law is None or law.n_measurements != n_measurements:
        return None, 1, None
    return law, 1, guard
