"""What the simulator asks of a controller, stated where both sides can read it.

A controller is anything with ``reset()``, ``step(measurement) -> float``,
``measurement_names`` and ``sample_time_s``.  A controller whose law is linear
and time-invariant may also offer ``linear_law()``, returning a
:class:`LinearLaw`; the simulator then folds it into the discretised plant and
runs the closed loop without a Python loop per sample (the fast path).  A
controller that can fail to compute a force and fall back on something else
(an MPC whose solver fails) may also offer ``fallback_count``: a non-negative
integer, the steps since ``reset()`` on which it fell back; the simulator
carries it into :attr:`~workbench.simulation.result.SimulationResult.fallback_count`
(``None`` for a controller without one).  A controller whose law is linear
only for small signals (an MPC while no constraint is active) may offer
``small_signal_law()``, returning that :class:`LinearLaw`: the study's Bode
plots and stability check analyse it through
:class:`~workbench.simulation.frequency.SmallSignal`; it is never simulated.
Each of these is stated as a :class:`typing.Protocol` below
(:class:`SampledController` the required part; :class:`LinearLawProvider`,
:class:`SmallSignalProvider`, :class:`FallbackCounter`, :class:`CommandDeclarer`
and :class:`Named` the optional capabilities, checked with ``isinstance``); read
them through :func:`linear_law_of`, :func:`fallback_count_of`,
:func:`small_signal_law_of`, :func:`command_of` and :func:`controller_name`.  A controller's ``command`` says what
its step returns: :data:`COMMAND_FORCE` (the default when the attribute is
absent: an actuator force, N) or :data:`COMMAND_DAMPER` (a semi-active
controller: the coefficient it asks of a controllable damper, N*s/m; see
:mod:`workbench.seat.semi_active`); :func:`command_of` reads it.  The engine
recognises that protocol, not a class, so it never imports the controllers
package.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Sequence, runtime_checkable

from workbench.errors import InputError

import numpy as np

__all__ = [
    "COMMAND_DAMPER",
    "COMMAND_FORCE",
    "COMMANDS",
    "STATE",
    "LinearLaw",
    "SampledController",
    "LinearLawProvider",
    "GuardedLawProvider",
    "SmallSignalProvider",
    "FallbackCounter",
    "CommandDeclarer",
    "Named",
    "controller_name",
    "fallback_count_of",
    "command_of",
    "check_command_fits",
    "law_saturates",
    "linear_law_of",
    "small_signal_law_of",
]

#: Special measurement name: the full plant state vector, in the plant's
#: ``state_labels`` order.
STATE = "state"

#: ``controller.command`` of an active controller: its step returns a force, N.
COMMAND_FORCE = "force"
#: ``controller.command`` of a semi-active controller: its step returns a damper coefficient, N*s/m.
COMMAND_DAMPER = "damper_coefficient"
#: Every command kind.
COMMANDS = (COMMAND_FORCE, COMMAND_DAMPER)


@dataclass(frozen=True)
class LinearLaw:
    """A discrete linear controller ``xc[k+1] = a xc[k] + b m[k]``, ``u[k] = c xc[k] + d m[k]``.

    With a finite ``force_limit_n`` the controller's command is
    ``cmd[k] = clip(u[k], -force_limit_n, force_limit_n)`` and its state
    ``xc[k+1] = a xc[k] + b m[k] + antiwindup (cmd[k] - u[k])`` (anti-windup:
    an observer-based law is told the force it delivered).  While
    ``|u| <= force_limit_n`` that is the linear law above, so the fast path is
    exact exactly when :func:`law_saturates` is false on its commands.

    Attributes
    ----------
    a : ndarray, shape (nc, nc)
        Controller state matrix.
    b : ndarray, shape (nc, nm)
        Measurement to controller state.
    c : ndarray, shape (1, nc)
        Controller state to force command (N).
    d : ndarray, shape (1, nm)
        Measurement feedthrough to force command (N).
    initial_state : ndarray, shape (nc,)
        Controller state after ``reset()``.
    force_limit_n : float
        The command is clipped to +-this, N (infinite: never).
    antiwindup : ndarray, shape (nc,) or None
        Gain ``E`` of ``cmd - u`` into the state update (None: zero).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    initial_state: np.ndarray
    force_limit_n: float = math.inf
    antiwindup: np.ndarray | None = None

    @property
    def n_states(self) -> int:
        """Number of controller states ``nc``."""
        return self.a.shape[0]

    @property
    def n_measurements(self) -> int:
        """Length ``nm`` of the measurement vector."""
        return self.d.shape[1]


@runtime_checkable
class SampledController(Protocol):
    """What every controller the simulator, the truths and the rig run must have.

    Attributes
    ----------
    measurement_names : sequence of str
        What :meth:`step` reads, in the order of its measurement vector: plant
        output labels or :data:`STATE` (the full plant state).
    sample_time_s : float or None
        The controller period it was designed for, s; ``None``: any (the
        simulator's controller rate is used).
    """

    measurement_names: Sequence[str]
    sample_time_s: float | None

    def reset(self) -> None:
        """Return to the initial internal state; called before every run."""

    def step(self, measurement: np.ndarray) -> float:
        """One controller period: the measurement vector in, the command (held until the next step) out.

        Parameters
        ----------
        measurement : ndarray, shape (len(measurement_names),)
            The measurements, sampled at the current controller instant.

        Returns
        -------
        float
            The command: a force in N (:data:`COMMAND_FORCE`) or a damper
            coefficient in N*s/m (:data:`COMMAND_DAMPER`).
        """


@runtime_checkable
class LinearLawProvider(Protocol):
    """Optional: a controller that can state its exact linear law (the simulator's fast path)."""

    def linear_law(self) -> "LinearLaw | None":
        """The law :meth:`SampledController.step` follows exactly, or ``None`` when it has none now.

        Returns
        -------
        LinearLaw or None
        """


@runtime_checkable
class GuardedLawProvider(Protocol):
    """Optional: a controller whose step is a linear law followed by the end-stop guard.

    The truth stepper then runs both compiled (:func:`workbench.rig.truth.run_truth`).
    """

    def guarded_law(self):
        """``(LinearLaw, EndstopGuard)`` (:class:`controllers.endstop.EndstopGuard`), or ``None``.

        Returns
        -------
        tuple or None
        """


@runtime_checkable
class SmallSignalProvider(Protocol):
    """Optional: a controller that is linear for small signals only (an MPC, a guarded law)."""

    def small_signal_law(self) -> "LinearLaw | None":
        """The law the controller follows while no limit or constraint acts, or ``None``.

        Analysed (Bode plots, margins), never simulated.

        Returns
        -------
        LinearLaw or None
        """


@runtime_checkable
class FallbackCounter(Protocol):
    """Optional: a controller that can fail to compute its command and fall back on another.

    Attributes
    ----------
    fallback_count : int or None
        Steps since ``reset()`` on which it fell back (a non-negative integer);
        ``None``: it keeps no count.
    """

    fallback_count: int | None


@runtime_checkable
class CommandDeclarer(Protocol):
    """Optional: a controller that says what its step returns.

    Attributes
    ----------
    command : str
        :data:`COMMAND_FORCE` or :data:`COMMAND_DAMPER`; a controller without
        it is an active one (:data:`COMMAND_FORCE`).
    """

    command: str


@runtime_checkable
class Named(Protocol):
    """Optional: a controller with a name for results and messages.

    Attributes
    ----------
    name : str
        The name; without it (or when empty) the class name is used.
    """

    name: str


def controller_name(controller, default: str | None = None) -> str:
    """The name results and messages give a controller.

    Parameters
    ----------
    controller : object
        Anything the simulator accepts.
    default : str, optional
        What a controller without a :class:`Named` name (or with an empty or
        non-string one) is called; ``None``: its class name.

    Returns
    -------
    str
    """
    name = controller.name if isinstance(controller, Named) else None
    if isinstance(name, str) and name:
        return name
    return type(controller).__name__ if default is None else default


def law_saturates(law: LinearLaw, commands) -> bool:
    """True when a command of the linear law passes its force limit (the fast path is then not the law).

    Parameters
    ----------
    law : LinearLaw
    commands : array_like
        The unclipped commands ``u`` the linear recursion produced, N.
    """
    return bool(np.any(np.abs(np.asarray(commands, dtype=float)) > law.force_limit_n))


def linear_law_of(controller) -> LinearLaw | None:
    """The controller's exact linear law, or ``None`` if it has none.

    Parameters
    ----------
    controller : object
        Anything the simulator accepts.

    Returns
    -------
    LinearLaw or None
        What ``controller.linear_law()`` returns when the method exists;
        ``None`` means "run me sample by sample".
    """
    return controller.linear_law() if isinstance(controller, LinearLawProvider) else None


def fallback_count_of(controller) -> int | None:
    """The controller's fallback count since its last ``reset()``, or ``None`` if it keeps none.

    Parameters
    ----------
    controller : object
        Anything the simulator accepts.

    Returns
    -------
    int or None
        ``controller.fallback_count`` when the attribute exists; ``None`` means
        the controller cannot fall back (a linear law, a passive seat).

    Raises
    ------
    InputError
        If the attribute exists but is not a non-negative integer.
    """
    count = controller.fallback_count if isinstance(controller, FallbackCounter) else None
    if count is None:
        return None
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
        name = controller_name(controller)
        raise InputError(f"controller '{name}': fallback_count must be a non-negative integer, got {count!r}")
    return int(count)


def command_of(controller) -> str:
    """What the controller's ``step`` returns: :data:`COMMAND_FORCE` or :data:`COMMAND_DAMPER`.

    Parameters
    ----------
    controller : object
        Anything the simulator accepts; without a ``command`` attribute it is an
        active controller.

    Returns
    -------
    str

    Raises
    ------
    InputError
        If ``command`` is set to something else.
    """
    command = controller.command if isinstance(controller, CommandDeclarer) else COMMAND_FORCE
    if not isinstance(command, str) or command not in COMMANDS:
        name = controller_name(controller)
        raise InputError(f"controller '{name}': command must be one of {', '.join(COMMANDS)}, got {command!r}")
    return command


def check_command_fits(name: str, command: str, has_damper: bool, where: str = "") -> None:
    """Refuse a controller whose command the seat cannot take (one rule for simulator, truths, studies, rig).

    Parameters
    ----------
    name : str
        The controller (or family) name, for the message.
    command : str
        Its command kind: :data:`COMMAND_FORCE` or :data:`COMMAND_DAMPER`.
    has_damper : bool
        Whether the seat has a controllable damper (``[seat] semi_active``).
    where : str
        Prefix of the message (a file and key), empty for none.

    Raises
    ------
    InputError
        A semi-active controller on a seat without a damper, or an active
        controller asked to drive one.
    """
    prefix = f"{where}: " if where else ""
    if command == COMMAND_DAMPER and not has_damper:
        raise InputError(f"{prefix}controller '{name}' commands a damper coefficient, but the seat has no "
                         f"[seat] semi_active (a controllable damper)")
    if command != COMMAND_DAMPER and has_damper:
        raise InputError(f"{prefix}controller '{name}' commands an actuator force: it cannot drive the "
                         f"semi-active damper ([seat] semi_active); use a semi-active controller")


def small_signal_law_of(controller) -> LinearLaw | None:
    """The law the controller follows for small signals, or ``None`` if it declares none.

    Parameters
    ----------
    controller : object
        Anything the simulator accepts.

    Returns
    -------
    LinearLaw or None
        What ``controller.small_signal_law()`` returns when the method exists;
        otherwise the exact linear law (:func:`linear_law_of`), which is its own
        small-signal law; ``None`` when it has neither.

    Raises
    ------
    InputError
        If ``small_signal_law()`` returns something other than a :class:`LinearLaw` or ``None``.
    """
    if not isinstance(controller, SmallSignalProvider):
        return linear_law_of(controller)
    law = controller.small_signal_law()
    if law is not None and not isinstance(law, LinearLaw):
        name = controller_name(controller)
        raise InputError(f"controller '{name}': small_signal_law() must return a LinearLaw or None, "
                         f"got {type(law).__name__}")
    return law
