"""Running a study: designs, then cases, mapped over a ``concurrent.futures`` executor.

:func:`run_study` resolves the occupants and the seat, expands the cases
(:mod:`workbench.study.cases`), designs every controller once per occupant and
input, and runs the cases: in this process (``workers=1``), on local
processes (``workers=N``) or on a Dask cluster (``scheduler=ADDRESS``:
``dask.distributed.Client(ADDRESS).get_executor()``).  Floor records and
Monte Carlo occupants are made in this process, so every executor runs the
same numbers.  A design or case that fails is kept with its error; the others
still run.  A design whose controller cannot be sent back from a worker (an
object that does not pickle) runs all its cases in its design's task instead,
so it is still designed once.  The designs start in falling order of their
cases' estimated cost (:func:`case_cost_estimate`) and each design's cases,
longest first, as soon as it arrives, so that the pool does not end waiting
for one long case; the order changes no result.  ``run_study(pool=...)`` runs
on a caller's pool (``workbench study run``: :func:`workbench.pool.study_pool`)
and ``on_case`` is called in this process with each case as it arrives.

Each case returns its simulation (the channels of the report's CSV) and the
frequency response and spectral radius of its sampled closed loop (floor
acceleration to head, seat, stroke and force), from the controller's linear
law, from its small-signal law (``small_signal_law()``, MPC:
:func:`workbench.simulation.interface.small_signal_law_of`; a controller run
below the study rate through its held law,
:meth:`workbench.simulation.multirate.HeldController.held_small_signal_law`),
from its describing function (a semi-active seat: :func:`semi_active_equivalent`),
or, when it has none of these, ``None`` (the report then estimates the head
transmissibility from the record).  The loop is closed on the plant the case
runs on: the design model on the ideal truth, the truth's linear part
(:func:`truth_linear_plant`: occupant, actuator lag and delay, backrest) on
any other; the truth's nonlinear effects, sensor errors and saturation are
not in it.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import hashlib
import multiprocessing
import pickle
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from workbench.errors import InputError
from workbench import plugins, timing
from workbench.pool import process_pool
from workbench.simulation.frequency import SmallSignal, closed_loop_frequency_response
from workbench.simulation.interface import COMMAND_DAMPER, COMMAND_FORCE, command_of, fallback_count_of, linear_law_of
from workbench.simulation.interface import LinearLaw
from workbench.simulation.multirate import (HeldController, held_closed_loop, held_frequency_response,
                                            held_spectral_radius)
from workbench.simulation.settings import SimulationSettings, controller_grid
from workbench.simulation.result import SimulationResult
from workbench.simulation.simulator import Simulator
from workbench.study.cases import Case, Design, expand_cases
from workbench.study.inputs import FloorRecord, study_records
from workbench.study.occupants import Occupant, draw_population, resolve_occupants
from workbench.study.schema import check_controllers, controller_command
from workbench.study.truths import design_actuator, design_occupant, simulate_on_truth, truth_parts
from workbench.study.setup import StudySetup, study_setup

__all__ = [
    "CaseRun",
    "case_cost_estimate",
    "KEPT_CHANNELS",
    "RESPONSE_CHANNELS",
    "StudyRun",
    "design_controller",
    "frequency_grid_hz",
    "record_level_rms",
    "run_study",
    "semi_active_equivalent",
    "truth_linear_plant",
]

#: Channels of a case's time series (the CSV), when the plant has them: the true signals, the
#: delivered (``force``) and commanded (``force_cmd``) force, the damper's force and coefficient
#: (the semi-active damper's delivered ones; for passive and active seats the fixed damper's
#: ``-cs v`` and ``cs``), and what the controller measured.
KEPT_CHANNELS = ("floor_acc", "seat_acc", "head_acc", "stroke", "stroke_vel", "force", "force_cmd",
                 "damper_force", "damper_coefficient", "floor_acc_meas", "seat_acc_meas", "stroke_meas")
#: Channels of the closed-loop frequency responses kept for the report.
RESPONSE_CHANNELS = ("head_acc", "seat_acc", "stroke", "force")


def frequency_grid_hz(controller_rate_hz: float) -> np.ndarray:
    """Frequencies of the Bode plots: 0.5-20 Hz (log), dense in the 4-6 Hz band."""
    top = min(20.0, 0.45 * controller_rate_hz)
    f = np.unique(np.concatenate([np.geomspace(0.5, top, 200), np.linspace(4.0, 6.0, 41)]))
    return f[f <= top]


@dataclass
class CaseRun:
    """What one case produced."""

    case: Case
    """The case."""
    result: SimulationResult | None = None
    """The simulation (channels of :data:`KEPT_CHANNELS`); ``None`` if it failed."""
    response: dict | None = None
    """Channel -> complex floor-to-channel response at the study's frequency grid, or ``None``."""
    response_source: str = ""
    """``"linear law"``, ``"small-signal law"``, ``"held small-signal law"``, ``"describing function (...)"``
    (a semi-active seat: :func:`semi_active_equivalent`) or ``""`` (no linear model)."""
    spectral_radius: float | None = None
    """Largest |eigenvalue| of the sampled closed loop of that law on the case's plant (the truth's linear
    part on a truth; per sample for a held law: :func:`~workbench.simulation.multirate.held_spectral_radius`;
    >= 1: unstable), or ``None``."""
    error: str | None = None
    """Why the case failed, or ``None``."""
    design_s: float = 0.0
    """Time spent designing its controller (shared with the design's other cases), s."""
    run_s: float = 0.0
    """Time spent simulating it, s."""
    command: str = COMMAND_FORCE
    """The controller's command kind: ``"damper_coefficient"`` for a semi-active case."""

    # SimulationResult holds read-only mappings, which do not pickle; a case
    # travels between processes with its result as plain fields.
    def __getstate__(self):
        state = dict(self.__dict__)
        res = state.pop("result")
        state["_result_fields"] = None if res is None else dict(
            time_s=np.asarray(res.time_s), channels=dict(res.channels), channel_units=dict(res.channel_units),
            controller_name=res.controller_name, plant_description=res.plant_description,
            sample_time_s=res.sample_time_s, path=res.path, divergence=res.divergence,
            fallback_count=res.fallback_count)
        return state

    def __setstate__(self, state):
        fields_ = state.pop("_result_fields")
        self.__dict__.update(state)
        self.result = None if fields_ is None else SimulationResult(**fields_)


@dataclass
class StudyRun:
    """Everything a study run produced, for the report."""

    spec: object
    """The StudySpec."""
    setup: StudySetup
    """Seat, actuator, limits and rate."""
    occupants: list[Occupant]
    """Every occupant, with any Monte Carlo draws."""
    records: dict[str, FloorRecord]
    """Input name -> floor record."""
    cases: list[CaseRun]
    """One per case, in case order."""
    frequency_hz: np.ndarray
    """Frequencies of the responses."""
    fronts: dict[str, list] = field(default_factory=dict)
    """Input name -> front points (``workbench control front``)."""
    front_note: str = ""
    """Why there is no front, when there is none."""
    executor: str = "inline"
    """What ran the cases."""


def _error_text(exc: BaseException) -> str:
    if isinstance(exc, InputError):
        return str(exc)
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def _design_context(setup: StudySetup, design: Design, level_rms_mps2: float, semi: bool = False):
    """The design context: the design model, or a truth's linear part (``design_on``).

    ``semi``: a semi-active family's, on the semi-active seat (no actuator, so a
    truth's actuator lag does not enter it).
    """
    context = setup.context(design.occupant, design.input, semi=semi)
    truth = design.truth
    if truth is None:
        return context
    occupant = design_occupant(setup, design.occupant, truth, level_rms_mps2)
    sensors = truth.sensors
    actuator = context.actuator if semi else design_actuator(setup, truth)
    return dataclasses.replace(context, human=occupant.parameters, actuator=actuator,
                               sensor_noise=(("floor_acc", sensors.acc_noise_mps2),
                                             ("seat_acc", sensors.acc_noise_mps2),
                                             ("stroke", sensors.stroke_noise_m)))


def _every(setup: StudySetup, design: Design) -> int:
    """Study samples per step of the design's controller (its ``controller_rate_hz``)."""
    rate = design.controller.controller_rate_hz
    return 1 if rate is None else int(round(setup.controller_rate_hz / rate))


def design_controller(setup: StudySetup, design: Design, level_rms_mps2: float = 1.0):
    """Design one controller exactly as :func:`run_study` does, and return it with its context.

    Parameters
    ----------
    setup : StudySetup
    design : Design
    level_rms_mps2 : float
        R.m.s. of the design input's floor record (a ``design_on`` truth's
        occupant softens with it).

    Returns
    -------
    controller : object
        What the family's factory returned, at the controller's own rate (a
        study holds its force in between; that hold is not part of it).
    context : DesignContext
        The context it was designed on (``design_on`` and the rate included).

    Raises
    ------
    InputError
        An unknown family or option, a design the family refuses.
    """
    factory = plugins.controller_factory(design.controller.family)
    semi = controller_command(design.controller.family) == COMMAND_DAMPER
    context = _design_context(setup, design, level_rms_mps2, semi)
    every = _every(setup, design)
    if every > 1:
        context = dataclasses.replace(context, controller_rate_hz=setup.controller_rate_hz / every)
    return factory(context, **design.controller.options), context


def _design(setup: StudySetup, design: Design, level_rms_mps2: float = 1.0):
    """Design one controller; returns (controller or None, error or None, seconds)."""
    t0 = time.perf_counter()
    try:
        ctrl, _ = design_controller(setup, design, level_rms_mps2)
        every = _every(setup, design)
        if every > 1:  # stepped at its own rate, its force held by the drive in between
            ctrl = HeldController(ctrl, every, 1.0 / setup.controller_rate_hz)
        return ctrl, None, time.perf_counter() - t0
    except Exception as exc:  # a failing design fails its cases, not the study
        return None, f"design of '{design.controller.name}' on '{design.occupant.name}' for " \
                     f"'{design.input.name}' failed: {_error_text(exc)}", time.perf_counter() - t0


def _response(plant, controller, setup: StudySetup, frequency_hz, settings: SimulationSettings | None = None):
    """(responses, source, spectral radius) of the controller's linear, small-signal or held law on ``plant``.

    ``settings``: the rate and actuator delay of the loop (default: the study's, :meth:`StudySetup.settings`).
    """
    settings = setup.settings() if settings is None else settings
    if isinstance(controller, HeldController):
        if controller.held_small_signal_law() is None:
            return None, "", None
        # Stepped every `every` samples and held: the exact periodic loop of its held law.
        loops = held_closed_loop(plant, controller, settings)
        labels = list(plant.output_labels) + ["force", "actuator_force"]
        resp = held_frequency_response(loops, frequency_hz, settings.period_s, labels)
        return ({k: resp[k] for k in RESPONSE_CHANNELS if k in resp}, "held small-signal law",
                held_spectral_radius(loops))
    if linear_law_of(controller) is not None:
        target, source = controller, "linear law"
    else:
        target, source = SmallSignal.of(controller), "small-signal law"
        if target is None:
            return None, "", None
    resp = closed_loop_frequency_response(plant, target, frequency_hz, settings)
    # The exact discrete loop the fast path runs: its eigenvalues say whether
    # the case is stable at all (a design run on another occupant may not be).
    loop = Simulator(plant, target, settings).closed_loop()[0]
    radius = float(np.max(np.abs(np.linalg.eigvals(loop)))) if loop.size else 0.0
    return {k: resp[k] for k in RESPONSE_CHANNELS if k in resp}, source, radius


#: Plant outputs of a truth's linear part (:func:`truth_linear_plant`): what a controller on a truth may read.
TRUTH_PLANT_OUTPUTS = ("seat_acc", "head_acc", "stroke", "stroke_vel")


def truth_linear_plant(setup: StudySetup, occupant, truth, floor_acc_mps2, seat=None):
    """The linear part of a truth as a simulator plant, with its exact actuator delay.

    The truth simulator's own linear model (:func:`workbench.study.truths.truth_parts`,
    :class:`workbench.rig.model.RunModel`: the study's seat and actuator, the
    occupant with the truth's mass and softening effects at this record's level,
    its actuator lag in series and its delay, a backrest) with inputs
    ``floor_acc`` and ``force`` (the command) and outputs
    :data:`TRUTH_PLANT_OUTPUTS`.  The nonlinear effects (friction, end-stops,
    cushion hardening), the sensor errors and the force limit are not in it.

    Parameters
    ----------
    setup : StudySetup
    occupant : Occupant
    truth : TruthSpec
    floor_acc_mps2 : ndarray
        The record at the controller rate (the occupant's softening depends on its r.m.s.).
    seat : seat parameters, optional
        Replaces the study's seat (a semi-active seat's equivalent damper).

    Returns
    -------
    plant : control.StateSpace
    settings : SimulationSettings
        The study's rate and the truth's total actuator delay.
    """
    import control

    from workbench.rig.model import INPUT_COLUMN, SIGNAL_ROW

    if seat is not None:
        setup = dataclasses.replace(setup, seat=seat)
    _, model, _ = truth_parts(setup, occupant, truth, floor_acc_mps2)
    rows = [SIGNAL_ROW[s] for s in TRUTH_PLANT_OUTPUTS]
    cols = [INPUT_COLUMN["floor_acc"], INPUT_COLUMN["force_cmd"]]
    plant = control.ss(model.a, model.b[:, cols], model.c[rows], model.d[np.ix_(rows, cols)],
                       inputs=["floor_acc", "force"], outputs=list(TRUTH_PLANT_OUTPUTS),
                       states=list(model.state_labels), name=f"truth '{truth.name}' linear part")
    return plant, SimulationSettings(controller_rate_hz=setup.controller_rate_hz, actuator_delay_s=model.delay_s)


class _NoForce:
    """The passive loop of an equivalent linear seat (no force, no measurement): analysis only."""

    measurement_names = ()
    name = "equivalent linear seat"

    def __init__(self, sample_time_s: float):
        self.sample_time_s = sample_time_s

    def linear_law(self) -> LinearLaw:
        return LinearLaw(np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((1, 0)), np.zeros((1, 0)), np.zeros(0))

    def reset(self) -> None:  # pragma: no cover - analysis only
        pass

    def step(self, measurement) -> float:  # pragma: no cover - analysis only
        return 0.0


def semi_active_equivalent(setup: StudySetup, case: Case, record: FloorRecord, damper_coefficient, frequency_hz):
    """A semi-active case's describing function: (responses, source, spectral radius) of its equivalent linear seat.

    The equivalent linear seat is the study's seat with its damper fixed at
    the **mean of the delivered damper coefficient over the record**
    (``damper_coefficient`` of the case's run), the seat's other parts and the
    case's occupant and truth unchanged, and no actuator force: the
    describing function of the law for the record it ran on (the coefficient
    that dissipates, on average, as the law did, taken as one number).  Its
    loop is a passive seat's, so its radius is below 1 for any positive mean.

    Parameters
    ----------
    setup : StudySetup
    case : Case
    record : FloorRecord
    damper_coefficient : ndarray
        The delivered coefficient, N*s/m, per sample.
    frequency_hz : ndarray

    Returns
    -------
    (dict, str, float)
    """
    c_eq = float(np.mean(np.asarray(damper_coefficient, dtype=float)))
    seat = setup.seat.replace(cs=max(c_eq, 1e-9))
    truth = case.truth
    if truth is not None and not truth.is_ideal:
        _, w, _ = controller_grid(record.time_s, record.acc_mps2, setup.controller_rate_hz)
        plant, settings = truth_linear_plant(setup, case.occupant, truth, w, seat=seat)
    else:
        plain = dataclasses.replace(setup, seat=seat)
        plant, settings = plain.plant(case.occupant, case.input), plain.settings()
    resp, _, radius = _response(plant, _NoForce(settings.period_s), setup, frequency_hz, settings)
    return resp, f"describing function (mean damper coefficient {c_eq:.6g} N*s/m)", radius


def _run_case(setup: StudySetup, case: Case, record: FloorRecord, controller, frequency_hz,
              design_s: float = 0.0) -> CaseRun:
    """Simulate one case (and its closed-loop response); errors are returned, not raised."""
    out = CaseRun(case, design_s=design_s)
    t0 = time.perf_counter()
    try:
        out.command = command_of(controller)
        semi = out.command == COMMAND_DAMPER
        damper = setup.semi_active if semi else None
        truth = case.truth
        if truth is not None and not truth.is_ideal:
            if not semi and case.occupant.model == "gan":
                # The loop on the truth's linear part first, as on the ideal path.
                _, w, _ = controller_grid(record.time_s, record.acc_mps2, setup.controller_rate_hz)
                plant, settings = truth_linear_plant(setup, case.occupant, truth, w)
                out.response, out.response_source, out.spectral_radius = _response(plant, controller, setup,
                                                                                   frequency_hz, settings)
            full = simulate_on_truth(setup, case.occupant, controller, record.time_s, record.acc_mps2, truth,
                                     seed=_seed(case, setup.seed), semi_active=damper)
            channels, units = dict(full.channels), dict(full.channel_units)
        else:
            plant = setup.plant(case.occupant, case.input, semi=semi)
            # The loop's response and stability first: a simulation that diverges
            # is then reported with the spectral radius that explains it.  A semi-active
            # law is not linear (the damper clips it): the report estimates its response.
            if not semi:
                out.response, out.response_source, out.spectral_radius = _response(plant, controller, setup,
                                                                                   frequency_hz)
            full = Simulator(plant, controller, setup.settings(semi=semi),
                             semi_active=damper).run(record.time_s, record.acc_mps2)
            channels, units = _ideal_channels(full, plant)
        if "damper_force" not in channels and "stroke_vel" in channels:
            # Passive and active seats: the fixed damper's force and coefficient.
            cs = float(setup.seat.cs)
            channels["damper_force"] = -cs * np.asarray(channels["stroke_vel"])
            channels["damper_coefficient"] = np.full(channels["stroke_vel"].shape, cs)
            units.update(damper_force="N", damper_coefficient="N*s/m")
        if semi and full.divergence is None and "damper_coefficient" in channels:
            out.response, out.response_source, out.spectral_radius = semi_active_equivalent(
                setup, case, record, channels["damper_coefficient"], frequency_hz)
        keep = [c for c in KEPT_CHANNELS if c in channels]
        out.result = SimulationResult(full.time_s, {c: channels[c] for c in keep}, {c: units[c] for c in keep},
                                      controller_name=case.controller.name,
                                      plant_description=f"{full.plant_description}; occupant {case.occupant.name}",
                                      sample_time_s=full.sample_time_s, path=full.path,
                                      divergence=full.divergence,
                                      fallback_count=fallback_count_of(controller))
    except Exception as exc:
        out.result, out.response = None, None
        out.error = _error_text(exc)
        if out.spectral_radius is not None and out.spectral_radius >= 1.0:
            out.error = (f"closed loop unstable: the sampled loop's spectral radius is {out.spectral_radius:.6f} "
                         f"(controller designed on '{case.occupant.design_on}', run on '{case.occupant.name}'); "
                         f"{out.error}")
    out.run_s = time.perf_counter() - t0
    return out


def _seed(case: Case, study_seed: int) -> int:
    """Seed of a case's sensor errors: fixed by the study's seed, the input, occupant and truth, not by
    the executor (the controller does not enter: every controller meets the same sensor errors)."""
    text = f"{study_seed}\0{case.input.name}\0{case.occupant.name}\0{case.truth.name if case.truth else ''}"
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "little")


def _ideal_channels(full: SimulationResult, plant) -> tuple[dict, dict]:
    """A design-model run's channels in the study's form (delivered and commanded force, measurements).

    The sensors are exact: what the controller read is the true signal just
    before the force update, i.e. the recorded one less the force's direct
    feedthrough of the step (exact without an actuator delay of a fraction
    of a period; a lagging actuator has no feedthrough at all).
    """
    ch, units = dict(full.channels), dict(full.channel_units)
    out = {k: ch[k] for k in ("floor_acc", "seat_acc", "head_acc", "stroke", "stroke_vel", "damper_force",
                              "damper_coefficient") if k in ch}
    out_units = {k: units[k] for k in out}
    delivered = ch.get("actuator_force", ch["force"])
    out["force_cmd"], out["force"] = ch["force"], delivered
    out_units["force_cmd"] = out_units["force"] = "N"
    step = delivered - np.concatenate([[0.0], delivered[:-1]])
    rows = list(plant.output_labels)
    col = list(plant.input_labels).index("force")
    for name in ("floor_acc", "seat_acc", "stroke"):
        if name in ch:
            feed = float(np.asarray(plant.D)[rows.index(name), col]) if name in rows else 0.0
            out[f"{name}_meas"] = ch[name] - feed * step
            out_units[f"{name}_meas"] = units[name]
    return out, out_units


def record_level_rms(record: FloorRecord) -> float:
    """R.m.s. of a floor record, m/s^2 (what an occupant's softening depends on)."""
    return float(np.sqrt(np.mean(np.square(record.acc_mps2))))


def _pickles(obj) -> bool:
    """Whether ``obj`` survives pickling (a controller holding e.g. a solver's handle does not)."""
    try:
        pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
        return True
    except Exception:
        return False


def _design_task(setup, design, level_rms_mps2=1.0, cases=(), records=None, frequency_hz=None):
    """Design once; ``(controller, error, seconds)``, or, when ``cases`` are given and the controller
    does not pickle (it could not travel back), those cases run here with it: a list of :class:`CaseRun`."""
    ctrl, error, secs = _design(setup, design, level_rms_mps2)
    if error is None and cases and not _pickles(ctrl):
        return [_run_case(setup, c, records[c.input.name], ctrl, frequency_hz, secs) for c in cases]
    return ctrl, error, secs


#: Cost factors of :func:`case_cost_estimate`: a truth other than the ideal one (friction, end-stops,
#: the stepped loop) and a controller family that solves a QP each step from Python.
_TRUTH_COST, _QP_COST = 4.0, 10.0


def case_cost_estimate(case: Case, record: FloorRecord) -> float:
    """A rough estimate of a case's run time (arbitrary units), to start the longest cases first.

    The record's duration, times 4 on a truth other than the ideal one and times 10 for a controller
    family that solves a QP each step (``mpc`` in its name).  Only the order the cases start in
    depends on it, never a result.

    Parameters
    ----------
    case : Case
    record : FloorRecord
        The case's input.

    Returns
    -------
    float
    """
    t = np.asarray(record.time_s)
    cost = float(t[-1] - t[0]) if t.size > 1 else 0.0
    if case.truth is not None and not case.truth.is_ideal:
        cost *= _TRUTH_COST
    if "mpc" in case.controller.family:
        cost *= _QP_COST
    return cost


def _group_task(setup, design, cases, records, frequency_hz):
    """Design once in the worker and run all the design's cases there."""
    ctrl, error, secs = _design(setup, design, record_level_rms(records[design.input.name]))
    if error:
        return [CaseRun(c, error=error, design_s=secs) for c in cases]
    return [_run_case(setup, c, records[c.input.name], ctrl, frequency_hz, secs) for c in cases]


class _InlineExecutor(cf.Executor):
    """Runs each task at submit time, in this process (``workers=1``)."""

    def submit(self, fn, /, *args, **kwargs):
        future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # delivered through the future, as other executors do
            future.set_exception(exc)
        return future


def _executor(workers: int, scheduler: str | None, start_method: str = "spawn"):
    """(executor, closer, label)."""
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise InputError("--scheduler needs dask.distributed: pip install 'dask[distributed]'") from None
        try:
            client = Client(scheduler, timeout=20)
        except Exception as exc:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({_error_text(exc)})") from None
        return client.get_executor(pure=False), client.close, f"dask scheduler {scheduler}"
    if workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    if workers == 1:
        return _InlineExecutor(), lambda: None, "inline (1 process)"
    if start_method not in multiprocessing.get_all_start_methods():
        raise InputError(f"start method must be one of {', '.join(multiprocessing.get_all_start_methods())}, "
                         f"got {start_method!r}")
    pool, close = process_pool(workers, start_method)  # one BLAS thread per worker
    return pool, close, f"{workers} local processes"


def _fronts(spec, setup, occupants) -> tuple[dict, str]:
    if spec.front_points <= 0:
        return {}, "the study asks for no front (front_points = 0)"
    try:
        front = plugins.analysis("front")
    except InputError as exc:
        return {}, str(exc)
    nominal = {o.name: o for o in occupants}[occupants[0].design_on]
    fronts, notes = {}, []
    for inp in spec.inputs:
        if inp.kind != "iso7096":
            continue  # the front is a frequency-domain result for an ISO 7096 class
        try:
            fronts[inp.name] = [dict(p) for p in front(setup.context(nominal, inp), n_points=spec.front_points)]
        except Exception as exc:
            notes.append(f"{inp.name}: {_error_text(exc)}")
    return fronts, "; ".join(notes)


def run_study(spec, *, workers: int = 1, scheduler: str | None = None, progress: bool = True,
              start_method: str = "spawn", pool=None, on_case=None) -> StudyRun:
    """Run every case of a study.

    Parameters
    ----------
    spec : StudySpec
        A loaded study (:func:`workbench.study.schema.load_study`).
    workers : int
        Local worker processes (1: this process).
    scheduler : str, optional
        Address of a Dask distributed scheduler; overrides ``workers``.
    progress : bool
        Show a progress bar on stderr.
    start_method : {'spawn', 'forkserver', 'fork'}
        How local worker processes start.  ``"spawn"`` (default) starts clean
        interpreters with one BLAS thread each; ``"fork"`` starts faster and
        sees this process's in-memory state (e.g. factories registered at run
        time), but inherits its BLAS thread pool.
    pool : concurrent.futures.Executor, optional
        Run the cases on this executor (e.g. :func:`workbench.pool.process_pool`'s, already started),
        which the caller closes (``workbench study run`` draws the report's figures on it too);
        ``workers`` then only labels it.
    on_case : callable, optional
        ``on_case(case_run, run)``, called in this process with each :class:`CaseRun` as it arrives
        (``run``: the :class:`StudyRun` being made, its ``cases`` still empty), while the pool runs
        the others: e.g. :class:`workbench.report.document.ReportPrep`, the report's per-case work.

    Returns
    -------
    StudyRun

    Raises
    ------
    InputError
        A bad occupant, seat, rig, input or controller name (before anything
        runs); failures of single designs or cases are kept in their
        :class:`CaseRun` instead.
    """
    from tqdm import tqdm

    timing.mark("run_study")
    check_controllers(spec)  # a spec built in code, not only one loaded from a file
    setup = study_setup(spec)
    occupants = resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path)
    if spec.monte_carlo is not None:
        base = {o.name: o for o in occupants}[spec.monte_carlo.base]
        occupants = occupants + draw_population(base, spec.monte_carlo)
    records = study_records(spec)
    designs, cases = expand_cases(spec, occupants)
    freq = frequency_grid_hz(setup.controller_rate_hz)

    if pool is not None:
        executor, close, label = pool, (lambda: None), f"{workers} local processes"
    else:
        executor, close, label = _executor(workers, scheduler, start_method)
    timing.mark("pool made")
    # The bar counts cases (what a user asked for), not tasks; designs only name the phase.
    bar = tqdm(total=len(cases), desc=f"{spec.name}: designing", unit="case", file=sys.stderr,
               disable=not progress, dynamic_ncols=True)
    runs: dict[str, CaseRun] = {}
    by_key: dict[tuple, list[Case]] = {}
    for c in cases:
        by_key.setdefault(c.design_key, []).append(c)
    # Longest first (an estimate: case_cost_estimate), so that the pool does not wait for one long case
    # at the end: the designs in order of their cases' total, each design's cases as soon as it is made.
    cost = {c.case_id: case_cost_estimate(c, records[c.input.name]) for c in cases}
    group_cost = {k: sum(cost[c.case_id] for c in group) for k, group in by_key.items()}
    on_pool = not isinstance(executor, _InlineExecutor)
    try:
        # 1. designs, once each; on a pool, a design whose controller does not pickle runs its cases there
        pending: dict = {}
        for d in sorted(designs, key=lambda d: -group_cost.get(d.key, 0.0)):
            group = by_key.get(d.key, [])
            fut = executor.submit(timing.timed_call, f"design {d.controller.name}/{d.input.name}", _design_task,
                                  setup, d, record_level_rms(records[d.input.name]), group if on_pool else (),
                                  {c.input.name: records[c.input.name] for c in group}, freq)
            pending[fut] = ("design", d)
        # The front (this process's own work) while the pool designs and runs.
        fronts, note = _fronts(spec, setup, occupants)
        timing.mark("fronts done")
        current = StudyRun(spec=spec, setup=setup, occupants=occupants, records=records, cases=[],
                           frequency_hz=freq, fronts=fronts, front_note=note, executor=label)

        def arrived(results) -> None:
            for r in results:
                runs[r.case.case_id] = r
                if on_case is not None:
                    on_case(r, current)
            bar.update(len(results))

        n_designed = 0
        # 2. cases, submitted as their design arrives
        while pending:
            done, _ = cf.wait(list(pending), return_when=cf.FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: list(pending).index(f)):
                kind, what = pending.pop(fut)
                if kind == "cases":
                    try:
                        result = timing.unwrap(fut.result())
                        results = result if isinstance(result, list) else [result]
                    except Exception as exc:  # the worker itself failed (killed, unpicklable result)
                        results = [CaseRun(c, error=f"worker failed: {_error_text(exc)}") for c in what]
                    arrived(results)
                    continue
                d, group = what, by_key.get(what.key, [])
                n_designed += 1
                bar.set_postfix_str(f"{n_designed}/{len(designs)} designs", refresh=True)
                if n_designed == len(designs):
                    bar.set_postfix_str("")
                    bar.set_description(f"{spec.name}: cases")
                    timing.mark("designs done")
                try:
                    value = timing.unwrap(fut.result())
                except Exception:  # the controller did not survive the trip back: design and run in one task
                    f = executor.submit(timing.timed_call, f"group {d.controller.name}/{d.input.name}", _group_task,
                                        setup, d, group, {c.input.name: records[c.input.name] for c in group}, freq)
                    pending[f] = ("cases", group)
                    continue
                if isinstance(value, list):  # it did not pickle: its cases ran with the design
                    arrived(value)
                    continue
                ctrl, error, secs = value
                if error:
                    arrived([CaseRun(c, error=error, design_s=secs) for c in group])
                    continue
                for c in sorted(group, key=lambda c: -cost[c.case_id]):
                    f = executor.submit(timing.timed_call, f"case {c.case_id}", _run_case, setup, c,
                                        records[c.input.name], ctrl, freq, secs)
                    pending[f] = ("cases", [c])
        timing.mark("last case done")
    finally:
        bar.close()
        close()
    timing.mark("pool closed")
    return StudyRun(spec=spec, setup=setup, occupants=occupants, records=records,
                    cases=[runs[c.case_id] for c in cases], frequency_hz=freq, fronts=fronts, front_note=note,
                    executor=label)
