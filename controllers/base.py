"""The one interface every controller implements, stated as Protocols.

A controller is sampled: at each controller instant ``t_k`` the simulator hands
it the measurement vector and holds the force it returns until ``t_{k+1}``
(zero-order hold).  What the simulator, the truths and the rig need of it is
:class:`~workbench.simulation.interface.SampledController` (``reset()``,
``step(measurement) -> float``, ``measurement_names``, ``sample_time_s``);
the engine states it there so that it never imports this package.
:class:`Controller` adds what the runner, the export and the tests rely on of a
designed controller: its :attr:`~Controller.name`, :attr:`~Controller.design`,
the figures the design predicts (:attr:`~Controller.predicted`) and its
small-signal law (:meth:`~Controller.small_signal_law`).  Subclassing
:class:`Controller` is the documented way to get there (it supplies the
defaults); any object with the same members satisfies it too
(``isinstance(obj, Controller)``).

The optional capabilities are small Protocols of their own, each checked with
``isinstance`` where it is read:

* :class:`~workbench.simulation.interface.LinearLawProvider`: ``linear_law()``,
  the exact linear law (the simulator's fast path, the linear export);
* :class:`~workbench.simulation.interface.SmallSignalProvider`:
  ``small_signal_law()`` (every :class:`Controller` has it);
* :class:`~workbench.simulation.interface.FallbackCounter`: ``fallback_count``
  (the MPCs, the semi-active MPC);
* :class:`~workbench.simulation.interface.CommandDeclarer`: ``command`` (the
  semi-active families say ``"damper_coefficient"``);
* :class:`Guarded`: ``guard``, the end-stop guard after the law
  (:mod:`controllers.endstop`), which the export writes.
"""


from __future__ import annotations

import abc
import functools
import math
import types
from dataclasses import dataclass
from typing import Callable, Mapping, Protocol, Sequence, runtime_checkable

import numpy as np

from workbench.errors import InputError
from workbench.simulation.interface import (COMMAND_FORCE, COMMANDS, STATE, CommandDeclarer, FallbackCounter,
                                            LinearLaw, LinearLawProvider, Named, SampledController,
                                            SmallSignalProvider)

__all__ = [
    "STATE",
    "OPTION_TYPES",
    "Controller",
    "SampledController",
    "LinearLawProvider",
    "SmallSignalProvider",
    "FallbackCounter",
    "CommandDeclarer",
    "Named",
    "Guarded",
    "guard_of",
    "OptionSpec",
    "declare_options",
    "validate_measurement_names",
]


#: The types an option may declare (:class:`OptionSpec`).
OPTION_TYPES = ("float", "int", "bool", "str")


@dataclass(frozen=True)
class OptionSpec:
    """The type and search range of one design option (what a tuner may vary, ``workbench study tune``).

    ``low`` and ``high`` bound the range in which the option is valid and the design meaningful (a tuner's
    ``[tune.parameters]`` must lie within it); ``scale`` is how a tuner samples it when the study does not
    say.  A ``bool`` or ``str`` option has no range and is not tuned.
    """

    type: str
    """``"float"``, ``"int"``, ``"bool"`` or ``"str"``."""
    low: float | None = None
    """Smallest value, in the option's unit (``None``: no range)."""
    high: float | None = None
    """Largest value."""
    scale: str = "linear"
    """``"linear"`` or ``"log"`` (then ``low > 0``)."""

    def __post_init__(self):
        if self.type not in OPTION_TYPES:
            raise InputError(f"option spec: type must be one of {', '.join(OPTION_TYPES)}, got {self.type!r}")
        if self.scale not in ("linear", "log"):
            raise InputError(f"option spec: scale must be 'linear' or 'log', got {self.scale!r}")
        numeric = self.type in ("float", "int")
        if not numeric and (self.low is not None or self.high is not None):
            raise InputError(f"option spec: a {self.type} option has no range")
        if numeric and (self.low is None or self.high is None or not math.isfinite(self.low)
                        or not math.isfinite(self.high) or not self.low < self.high):
            raise InputError(f"option spec: a {self.type} option needs finite low < high, "
                             f"got {self.low!r}, {self.high!r}")
        if self.scale == "log" and not (self.low or 0.0) > 0.0:
            raise InputError(f"option spec: a log-scaled option needs low > 0, got {self.low!r}")

    @property
    def numeric(self) -> bool:
        """Whether a tuner can vary it (``float`` or ``int``)."""
        return self.type in ("float", "int")


def declare_options(family: str, names: Sequence[str], *, command: str = COMMAND_FORCE,
                    default_rate_hz: float | None = None,
                    specs: Mapping[str, OptionSpec] | None = None, falls_back: bool = False) -> Callable:
    """Declare the design options a controller family's factory takes, what its controllers command, and the
    rate they are meant to run at.

    The workbench checks a study's options against ``factory.option_names``
    when it loads the study file (before any case runs); the wrapped factory
    checks them again when called directly, so a misspelt option is refused
    the same way from a notebook.

    Parameters
    ----------
    family : str
        The entry-point name, for the message.
    names : sequence of str
        Every option the factory accepts.
    command : str
        What the family's controllers return from ``step``:
        :data:`~workbench.simulation.interface.COMMAND_FORCE` (an actuator
        force, the default) or
        :data:`~workbench.simulation.interface.COMMAND_DAMPER` (a semi-active
        family: a damper coefficient).  Set as ``factory.command``, which the
        workbench reads to decide which seat a family runs on.
    default_rate_hz : float, optional
        The controller rate the family is designed for when nobody says
        otherwise, Hz (``workbench control export`` reads it as its default);
        ``None``: whatever rate the context has (500 Hz on the command line).
    specs : mapping of str to OptionSpec, optional
        The type and range of options of ``names`` (any subset); an option
        without one has no declared type, and a tuner refuses it.
    falls_back : bool, optional
        The family's controllers keep a ``fallback_count`` (an MPC whose
        solver can fail); a tune refuses ``fallback_count`` for one that does
        not (the metric is ``null`` on every case there).

    Returns
    -------
    callable
        A decorator; the factory it returns has ``option_names`` (a sorted
        tuple), ``option_specs`` (a read-only mapping name -> :class:`OptionSpec`),
        ``command`` and ``default_rate_hz``, and raises
        :class:`~workbench.errors.InputError` for any other option, listing
        the known ones, and (a force family) for a context with a semi-active
        damper.
    """
    known = tuple(sorted(set(names)))
    if command not in COMMANDS:
        raise InputError(f"controller '{family}': command must be one of {', '.join(COMMANDS)}, got {command!r}")
    specs = dict(specs or {})
    stray = sorted(set(specs) - set(known))
    if stray:
        raise InputError(f"controller '{family}': option spec(s) for undeclared option(s) {', '.join(stray)}")

    def decorate(factory):
        @functools.wraps(factory)
        def checked(context, **options):
            unknown = sorted(set(options) - set(known))
            if unknown:
                raise InputError(f"controller '{family}': unknown option(s) {', '.join(unknown)} "
                                 f"(known: {', '.join(known) or 'none'})")
            if command == COMMAND_FORCE and getattr(context, "semi_active", None) is not None:
                raise InputError(f"controller '{family}': an active controller cannot drive a semi-active damper")
            return factory(context, **options)

        checked.option_names = known
        checked.option_specs = types.MappingProxyType(specs)
        checked.command = command
        checked.default_rate_hz = None if default_rate_hz is None else float(default_rate_hz)
        checked.falls_back = bool(falls_back)
        return checked

    return decorate



def validate_measurement_names(names: Sequence[str], owner: str) -> tuple[str, ...]:
    """Check a list of measurement names and return it as a tuple.

    Parameters
    ----------
    names : sequence of str
        Plant output labels, or :data:`STATE` for the full plant state.
    owner : str
        Who the names belong to, for the error message.

    Returns
    -------
    tuple of str
        The names, unchanged, as a tuple.

    Raises
    ------
    InputError
        If ``names`` is a bare string, contains a non-string or an empty
        string, or repeats a name.
    """
    if isinstance(names, str):
        # A bare string would silently become one measurement per character.
        raise InputError(f"{owner}: measurement_names must be a sequence of names, not the string '{names}'")
    out = tuple(names)
    for name in out:
        if not isinstance(name, str) or not name:
            raise InputError(f"{owner}: measurement name {name!r} is not a non-empty string")
    seen = set()
    for name in out:
        if name in seen:
            raise InputError(f"{owner}: measurement name '{name}' is repeated")
        seen.add(name)
    return out


@runtime_checkable
class Guarded(Protocol):
    """Optional: a controller with an end-stop guard after its law (the linear families, the MPCs).

    Attributes
    ----------
    guard : controllers.endstop.EndstopGuard or None
        The guard its step applies after the law, or ``None`` (turned off).
        The C export writes it after the exported law; the version-1 JSON
        export refuses it.
    """

    guard: object | None


def guard_of(controller) -> object | None:
    """The controller's end-stop guard, or ``None`` if it has none (:class:`Guarded`).

    Parameters
    ----------
    controller : object
        Any controller.

    Returns
    -------
    controllers.endstop.EndstopGuard or None
    """
    return controller.guard if isinstance(controller, Guarded) else None


@runtime_checkable
class Controller(SampledController, SmallSignalProvider, Named, Protocol):
    """The contract of a controller: measurement vector in, actuator force (or damper coefficient) out.

    Required of every controller the runner designs, the export writes and the
    tests check: :attr:`measurement_names`, :attr:`sample_time_s`,
    :meth:`reset` and :meth:`step` (what the simulator needs,
    :class:`~workbench.simulation.interface.SampledController`), and
    :attr:`name`, :attr:`design`, :attr:`predicted`, :meth:`small_signal_law`.
    A subclass sets :attr:`measurement_names` and :attr:`sample_time_s` (in
    ``__init__``) and implements :meth:`reset` and :meth:`step`; the rest has
    defaults here.  The optional capabilities are separate Protocols (the
    module docstring).

    Attributes
    ----------
    measurement_names : tuple of str
        What the controller reads, in the order of the measurement vector:
        plant output labels (e.g. ``"stroke"``, ``"seat_acc"``) or
        :data:`STATE`, which expands to the full plant state vector.
    sample_time_s : float or None
        The controller period the controller was designed for, in seconds.
        ``None`` means "any": the simulator's controller rate is used.  When
        set, the simulator refuses to run it at a different rate.
    design : controllers.observer.ObserverDesign or None
        The design the controller was built from (the LQR gain, the Kalman
        filter, the sampled model and cost, the law, the predictions) for the
        model-based families (``lqr``, ``lqg``, the MPCs); ``None`` for a law
        written by hand (passive, skyhook, a static gain).  Given to the
        constructor, never attached afterwards.
    """

    measurement_names: tuple[str, ...] = ()
    sample_time_s: float | None = None
    design: object | None = None

    @property
    def predicted(self) -> dict | None:
        """What the design predicts of the closed loop on the design model, or ``None`` without a design.

        ``head_aw``, ``stroke`` and ``force`` r.m.s. (m/s^2, m, N) from the
        closed loop's covariance, ``stable`` and ``spectral_radius``
        (:func:`controllers.observer.closed_loop_covariance`).
        """
        return None if self.design is None else self.design.predicted

    def small_signal_law(self) -> LinearLaw | None:
        """The linear law the controller follows while no limit or constraint acts, or ``None``.

        For the Bode plots and stability checks of a controller that is not
        linear itself (:func:`workbench.simulation.interface.small_signal_law_of`);
        a :class:`~controllers.linear.LinearController` returns its linear law,
        an MPC the unconstrained law on its Kalman filter.  ``None`` here.
        """
        return None

    @property
    def name(self) -> str:
        """Name used in results and error messages (the class name by default)."""
        return type(self).__name__

    @abc.abstractmethod
    def reset(self) -> None:
        """Return to the initial internal state; called before every simulation."""

    @abc.abstractmethod
    def step(self, measurement: np.ndarray) -> float:
        """Advance one controller period.

        Parameters
        ----------
        measurement : ndarray, shape (n,)
            The measurements named by :attr:`measurement_names`, sampled at the
            current controller instant (just before the force update).  The
            array is the controller's to keep; the simulator does not reuse it.

        Returns
        -------
        float
            Actuator force command in N (positive pushes the seat frame up),
            held until the next instant.  Must be a finite real scalar.
        """
