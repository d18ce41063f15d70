"""The virtual rig: a higher-fidelity simulation that writes rig logs.

It takes a nominal rig (:class:`~workbench.rig.description.RigDescription`),
unmodelled effects (:mod:`workbench.rig.effects`) and runs (excitation class,
level, duration, controller), and records what a real rig would: the floor
acceleration, the force command, seat and head acceleration and stroke, each
with sensor noise.

Engine: the truth simulator (:mod:`workbench.rig.truth`, shared with the
studies' truths and the diagnosis): linear effects (actuator lag, occupant
mass, softening, backrest) change the linear model
(:class:`workbench.rig.model.RunModel`); nonlinear ones (friction, end-stop,
cushion hardening) add forces evaluated from the state every sub-step
(``substeps`` per sample, force held over a sub-step) on top of the exact
discretisation of the linear part.  A controller is stepped once per sample,
as on a real rig.  A passive run of a linear model is one exact vectorised
recursion.

Config file (TOML; the rig sections are those of a rig description)::

    [rig] / [seat] / [actuator]      # as in workbench.rig.description
    [virtual]
    seed = 1
    duration_s = 20.0
    substeps = 4
    force_limit_n = 1000.0           # the actuator saturates here (the delivered force is clipped)
    noise = { acc_mps2 = 0.02, stroke_m = 2e-5, force_n = 1.0 }
    effects = ["actuator-lag:bandwidth_hz=4,delay_s=0.01"]
    [[virtual.run]]
    name = "em1_l05_passive"
    excitation = "EM1"
    level = 0.5
    controller = "passive"           # a name from workbench.plugins.controller_names()

Saturation and divergence: the actuator delivers the command clipped to
``+-force_limit_n`` (the command itself is logged as ``force_cmd_n``).  A run
whose true |stroke| passes 1 m, whose command or delivered force passes 1e5 N,
or that goes non-finite (the simulator's bounds,
:data:`workbench.simulation.settings.DIVERGENCE_STROKE_M` and
``DIVERGENCE_FORCE_N``) is stopped at that sample: its record ends just
before it, and the record carries a ``"divergence"`` entry
(:class:`workbench.simulation.result.Divergence`) that :func:`write_case` writes
into the sidecar as ``"status": "unstable"``.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from workbench.errors import InputError
from workbench.fileio import OutputSet, read_text
from workbench.iso.excitation import iso7096_excitation
from workbench.naming import file_stem
from workbench.rig.description import RigDescription, description_from_document
from workbench.rig.effects import Effect, parse_effect
from workbench.rig.log import sidecar, write_run
from workbench.rig.truth import (SEAT_MEASUREMENTS, Sensors, occupant_for_run, run_truth, truth_model,
                                 unmeasured_reading)
from workbench.simulation.interface import check_command_fits, command_of, linear_law_of
from workbench.validation import Table

__all__ = [
    "Noise",
    "RunSpec",
    "VirtualRigConfig",
    "occupant_for_run",
    "truth_model",
    "as_run_logs",
    "simulate_run",
    "simulate_case",
    "write_case",
    "load_virtual_rig",
]

@dataclass(frozen=True)
class Noise:
    """Sensor noise, white and Gaussian, r.m.s. per sample."""

    acc_mps2: float = 0.02
    """On floor, seat and head acceleration, m/s^2 (a good piezo-electric accelerometer
    over 500 Hz is a few mm/s^2; 20 mm/s^2 allows for cabling and mounting)."""
    stroke_m: float = 2e-5
    """On the stroke, m (an LVDT over 500 Hz)."""
    force_n: float = 1.0
    """On the measured actuator force, N."""

    def sensors(self) -> Sensors:
        """The same noise as the truth simulator's :class:`~workbench.rig.truth.Sensors` (no bias)."""
        return Sensors(acc_noise_mps2=self.acc_mps2, stroke_noise_m=self.stroke_m, force_noise_n=self.force_n)


@dataclass(frozen=True)
class RunSpec:
    """One run of a virtual case."""

    name: str
    """Run name (file stem)."""
    excitation: str = "EM1"
    """ISO 7096 input class of the floor."""
    level: float = 1.0
    """Scale on the class's acceleration."""
    controller: object = None
    """A simulator-compatible controller, or ``None`` for a passive run."""
    controller_name: str = "passive"
    """Name recorded in the sidecar."""
    seed: int = 0
    """Seed of the floor record and the noise."""


@dataclass(frozen=True)
class VirtualRigConfig:
    """A nominal rig, its unmodelled effects and the runs to record."""

    rig: RigDescription
    """The nominal rig (what the logs' sidecars describe)."""
    effects: tuple[Effect, ...] = ()
    """Effects the nominal model does not have."""
    runs: tuple[RunSpec, ...] = ()
    """Runs to record."""
    duration_s: float = 20.0
    """Length of every run, s."""
    noise: Noise = field(default_factory=Noise)
    """Sensor noise."""
    substeps: int = 4
    """Sub-steps per sample for nonlinear effects."""
    seed: int = 0
    """Base seed (added to each run's own)."""
    force_limit_n: float = 1000.0
    """The actuator's force limit, N: the delivered force is the command clipped to +-this."""


def _is_passive(controller) -> bool:
    if controller is None:
        return True
    law = linear_law_of(controller)
    return law is not None and not np.any(law.c) and not np.any(law.d)


def simulate_run(rig: RigDescription, effects, spec: RunSpec, duration_s: float, *, noise: Noise = Noise(),
                 substeps: int = 4, seed: int = 0, force_limit_n: float = 1000.0) -> dict:
    """Record one run on the virtual rig.

    Parameters
    ----------
    force_limit_n : float
        The actuator delivers the command clipped to +-this, N.

    Returns
    -------
    dict
        The CSV columns of :data:`workbench.rig.log.CSV_COLUMNS` and
        ``force_n`` (arrays); when the run diverged, also ``"divergence"``
        (a :class:`~workbench.simulation.result.Divergence`), and the columns
        end just before it.
    """
    fs = rig.controller_rate_hz
    exc = iso7096_excitation(spec.excitation, duration_s, fs, seed=seed + spec.seed)
    w = spec.level * exc.acc_mps2
    level = float(np.sqrt(np.mean(w ** 2)))
    model = truth_model(rig, effects, level)
    nonlinear = [e for e in effects if e.is_nonlinear]
    rows = ("seat_acc", "head_acc", "stroke", "delivered_force")
    rng = np.random.default_rng([seed, spec.seed, 7096])
    n = w.size
    sensor = noise.sensors().offsets(n, rng)
    divergence = None
    if _is_passive(spec.controller) and not nonlinear:
        y = model.simulate(w, np.zeros_like(w), fs, signals=rows)
        true = {name: y[:, i] for i, name in enumerate(rows)}
        u = np.zeros_like(w)
    else:
        # The controller reads the same noisy sensors the log records, as on a real rig.
        run = run_truth(model, rig, nonlinear, spec.controller, w, fs, substeps, sensor, force_limit_n,
                        semi_active=rig.semi_active)
        true = {"seat_acc": run.seat_acc, "head_acc": run.head_acc, "stroke": run.stroke,
                "delivered_force": run.force}
        u, divergence = run.force_cmd, run.divergence
    m = u.size
    record = {
        "time_s": np.arange(m) / fs,
        "floor_acc_mps2": w[:m] + sensor["floor_acc"][:m],
        "force_cmd_n": u,
        "seat_acc_mps2": true["seat_acc"] + sensor["seat_acc"][:m],
        "head_acc_mps2": true["head_acc"] + sensor["head_acc"][:m],
        "stroke_m": true["stroke"] + sensor["stroke"][:m],
        "force_n": true["delivered_force"] + sensor["force"][:m],
    }
    if divergence is not None:
        record["divergence"] = divergence
    return record


def simulate_case(config: VirtualRigConfig) -> list[tuple[RunSpec, dict]]:
    """Record every run of a virtual case (see :func:`simulate_run`)."""
    return [(spec, simulate_run(config.rig, config.effects, spec, config.duration_s, noise=config.noise,
                                substeps=config.substeps, seed=config.seed, force_limit_n=config.force_limit_n))
            for spec in config.runs]


def write_case(out: OutputSet, directory, config: VirtualRigConfig, records=None) -> list[str]:
    """Stage a virtual case's runs as rig logs in ``directory``; returns the run names."""
    records = simulate_case(config) if records is None else records
    for spec, cols in records:
        doc = sidecar(config.rig, excitation={"kind": spec.excitation, "level": spec.level},
                      controller={"name": spec.controller_name}, n_samples=cols["time_s"].size)
        if "divergence" in cols:
            doc["status"] = "unstable"
            doc["divergence"] = cols["divergence"].to_dict()
        write_run(out, directory, spec.name, cols, doc)
    return [spec.name for spec, _ in records]


def load_virtual_rig(path: str | os.PathLike, extra_effects=(), controller_resolver=None) -> VirtualRigConfig:
    """Read a virtual-rig config (format in the module docstring).

    Parameters
    ----------
    path : path-like
    extra_effects : sequence of Effect
        Effects added to the config's own (the CLI's ``--effect``).
    controller_resolver : callable, optional
        ``resolver(name, rig, force_limit_n) -> controller`` for runs naming a controller other than
        ``passive`` (designed for ``[virtual] force_limit_n``); without one such runs are refused.

    Raises
    ------
    InputError
        Bad TOML, rig sections (see :func:`workbench.rig.description.load_rig`), an
        unknown key, effect or controller, no runs.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    rig = description_from_document(doc, path, extra_sections=("virtual",))
    virt = Table(doc.get("virtual", {}), path, "virtual",
                 keys=("duration_s", "effects", "force_limit_n", "noise", "run", "seed", "substeps"))
    seed = virt.pop_int("seed", 0)
    substeps = virt.pop_int("substeps", 4, minimum=1)
    duration = virt.pop_number("duration_s", 20.0)
    force_limit = virt.pop_number("force_limit_n", 1000.0)
    noise_tab = Table(virt.pop_table("noise"), path, "virtual.noise", keys=("acc_mps2", "stroke_m", "force_n"))
    noise = Noise(**{k: noise_tab.pop_number(k, allow_zero=True) for k in noise_tab.raw})
    effects = []
    for text in virt.pop("effects", []):
        try:
            effects.append(parse_effect(str(text)))
        except InputError as exc:
            raise InputError(f"{path}: [virtual] effects: {exc}") from None
    effects += list(extra_effects)
    names = [e.name for e in effects]
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise InputError(f"{path}: effect '{dup[0]}' given twice")
    runs = []
    tables = virt.pop("run", [])
    if not isinstance(tables, list) or not tables:
        raise InputError(f"{path}: [virtual] needs at least one [[virtual.run]]")
    for i, raw in enumerate(tables):
        tab = Table(raw, f"{path}: [[virtual.run]] {i + 1}", keys=("name", "excitation", "level", "controller", "seed"))
        name = file_stem(f"{path}: [[virtual.run]] {i + 1}", "name", str(tab.pop("name", f"run{i + 1:02d}")))
        tab.owner = f"{path}: [[virtual.run]] {name}:"
        cname = str(tab.pop("controller", "passive"))
        ctrl = None
        if cname != "passive":
            if controller_resolver is None:
                raise InputError(f"{path}: run '{name}': controller '{cname}' needs a controller resolver")
            try:
                ctrl = controller_resolver(cname, rig, force_limit)
            except InputError as exc:
                raise InputError(f"{path}: run '{name}': {exc}") from None
            check_command_fits(cname, command_of(ctrl), rig.semi_active is not None, f"{path}: run '{name}'")
            what = unmeasured_reading(getattr(ctrl, "measurement_names", ()))
            if what is not None:  # refused here, naming the file and the run (the simulation raised it unnamed)
                raise InputError(f"{path}: run '{name}': controller '{cname}' cannot run on the rig: it reads {what} "
                                 f"(the rig records {', '.join(SEAT_MEASUREMENTS)})")
        level = tab.pop_number("level", 1.0)
        exc = str(tab.pop("excitation", "EM1"))
        iso7096_excitation(exc, 1.0, 100.0)  # names an unknown class
        runs.append(RunSpec(name=name, excitation=exc, level=level, controller=ctrl, controller_name=cname,
                            seed=tab.pop_int("seed", i)))
    if len({r.name for r in runs}) != len(runs):
        raise InputError(f"{path}: two runs share a name")
    return VirtualRigConfig(rig=rig, effects=tuple(effects), runs=tuple(runs), duration_s=duration, noise=noise,
                            substeps=substeps, seed=seed, force_limit_n=force_limit)


def as_run_logs(config: VirtualRigConfig, records) -> list:
    """The records of :func:`simulate_case` as :class:`~workbench.rig.log.RunLog` objects, without files.

    The same objects :func:`workbench.rig.log.read_case` returns for the written case
    (up to the 10 significant digits of the CSV).
    """
    from workbench.rig.log import RunLog, rig_from_sidecar

    logs = []
    for spec, cols in records:
        doc = sidecar(config.rig, excitation={"kind": spec.excitation, "level": spec.level},
                      controller={"name": spec.controller_name}, n_samples=cols["time_s"].size)
        logs.append(RunLog(name=spec.name, csv_path=f"<{spec.name}.csv>", json_path=f"<{spec.name}.json>",
                           sample_rate_hz=config.rig.controller_rate_hz, time_s=cols["time_s"],
                           floor_acc_mps2=cols["floor_acc_mps2"], force_cmd_n=cols["force_cmd_n"],
                           seat_acc_mps2=cols["seat_acc_mps2"], head_acc_mps2=cols["head_acc_mps2"],
                           stroke_m=cols["stroke_m"], rig=rig_from_sidecar(doc, f"<{spec.name}.json>"),
                           sidecar=doc, force_n=cols.get("force_n")))
    return logs
