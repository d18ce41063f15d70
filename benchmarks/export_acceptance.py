"""The exported controllers on a realistic rig: what issue 16 asks of them (stable, no stop contact, SEAT <= 0.35 on EM1).

Usage::

    python3 benchmarks/export_acceptance.py [--duration 60] [--truths realistic,friction-20,friction-40,actuator-20hz]
        [--no-reference] [--out DIR] [--json PATH]
    python3 benchmarks/export_acceptance.py --wiring [--json PATH]

``--wiring`` runs issue 22's checks of the C exports as wired instead (see
:func:`wiring_rows`): the default ``lqg`` and ``mpc-osqp`` C exports at rest with
+9.81 m/s^2 on both accelerometers and +20 mm on the stroke, before and after
``seat_ctrl_calibrate``; 10 samples of NaN against a never-faulted twin; the
calibration's refusals; code size, static data and operations per step.

What runs, and how:

* **Export** through the command line's own functions (``workbench control
  export``, :func:`controllers.cli.run_export`) at its defaults: ``lqg`` as
  JSON and as C, ``mpc-osqp`` as C at its default rate (250 Hz,
  ``controllers.mpc.DEFAULT_RATE_HZ``: N = 63), ``skyhook`` as JSON; each is
  designed as the command line designs it (the default seat, the fitted
  occupant, +-1 kN, EM1).
* **Load** the JSON files with the reader ``docs/export.md`` prints ("A
  reader", executed from the document's text, so it is the rig's copy) and
  the C with the system compiler into a shared library driven through
  ``ctypes`` (:class:`controllers.export.c_common.CompiledController`,
  :class:`controllers.export.c_mpc.CompiledMpc`).  Nothing of the Python
  controllers runs in the loop.
* **Run** each on a truth as a study runs a truth case
  (:func:`workbench.study.truths.simulate_on_truth`, i.e.
  :func:`workbench.rig.truth.run_truth`): the default study's seat and
  fitted occupant at 500 Hz (the MPC stepped every 2nd sample, its force
  held), friction and end-stops every one of 4 sub-steps, the delivered force
  clipped to +-1 kN; the floor is the study's EM1 record (seed 1, 250 Hz,
  1 s fade-in, ``--duration`` s); sensor errors drawn with seed 1.
* **Truths** (each built by :func:`workbench.study.truths.parse_truths` from
  the ``realistic`` preset, so with its sensors (noise 0.02 m/s^2, bias
  +-0.02 m/s^2 on floor/frame, stroke noise 0.1 mm), end-stops at +-50 mm and
  saturation):

  - ``realistic``: the preset itself, 40 N friction + 20 Hz / 5 ms actuator;
  - ``friction-20``, ``friction-40``: 20 N or 40 N friction alone (ideal actuator);
  - ``actuator-20hz``: the 20 Hz / 5 ms actuator alone (no friction);

  the last three are issue 15's probe rows (friction 20 N, friction 40 N,
  actuator 20 Hz + 5 ms), with the realistic truth's stops and sensors.

Figures per run, as the study's metrics compute them
(:mod:`workbench.report.metrics`): SEAT (Wk aw of the true frame acceleration
over Wk aw of the floor, whole record), head aw (Wk), stroke max against the
seat's stroke limit, end-stop contact samples (|stroke| beyond the stops'
travel), status (``ok`` or where it diverged), MPC fallbacks, and, against the
Python controller that was exported run on the same truth (``--no-reference``
skips it), the largest force difference in N and relative to the Python
force's r.m.s.  ``[PASS]``/``[FAIL]`` lines judge the issue's bound for each
exported controller on each truth.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from workbench.cli.main import build_parser
from workbench.iso.evaluation import evaluate_acceleration
from workbench.study.inputs import floor_record
from workbench.study.occupants import resolve_occupants
from workbench.study.schema import InputSpec, StudySpec
from workbench.study.setup import study_setup
from workbench.study.truths import PRESETS, endstop_travel_m, parse_truths, simulate_on_truth

DOCS = Path(__file__).resolve().parents[1] / "docs" / "export.md"
#: The issue's bound on EM1.
SEAT_BOUND = 0.35
#: (label, family, format): what is exported and how it is loaded.
EXPORTS = (("lqg-json", "lqg", "json"), ("lqg-c", "lqg", "c"), ("mpc-osqp-c", "mpc-osqp", "c"),
           ("skyhook-json", "skyhook", "json"))
_REALISTIC = PRESETS["realistic"][0]
_STOPS = next(e for e in _REALISTIC if e.startswith("end-stop"))
_LAG = next(e for e in _REALISTIC if e.startswith("actuator-lag"))
#: Truth name -> its effects (sensors, saturation: the realistic preset's).
TRUTHS = {
    "realistic": list(_REALISTIC),
    "friction-20": ["suspension-friction:force_n=20", _STOPS],
    "friction-40": ["suspension-friction:force_n=40", _STOPS],
    "actuator-20hz": [_LAG, _STOPS],
}


def truth_table(name: str) -> dict:
    """The ``[[truths]]`` entry of truth ``name``: the realistic preset, its effects replaced by name by
    :data:`TRUTHS`' and the preset's effects that :data:`TRUTHS` leaves out dropped (``without``)."""
    given = {text.split(":")[0] for text in TRUTHS[name]}
    without = [text.split(":")[0] for text in _REALISTIC if text.split(":")[0] not in given]
    return {"name": name, "preset": "realistic", "effects": TRUTHS[name], **({"without": without} if without else {})}


def docs_reader():
    """The ``SeatController`` class of docs/export.md's "A reader", executed from the document's text."""
    text = DOCS.read_text(encoding="utf-8")
    block = re.search(r"### A reader\n.*?```python\n(.*?)```", text, re.S)
    if block is None:
        raise RuntimeError(f"{DOCS}: no '### A reader' python block")
    namespace: dict = {}
    exec(compile(block.group(1), str(DOCS), "exec"), namespace)  # noqa: S102 - the project's own document

    class Reader(namespace["SeatController"]):
        """The docs' reader as the truth simulator sees a controller (it asks for ``measurement_names``)."""

        @property
        def measurement_names(self):
            return tuple(self.measurements)

    return Reader


def rig_study(duration_s: float, truths=tuple(TRUTHS)) -> StudySpec:
    """The study the rig runs: the command line's default study (500 Hz, default seat, fitted occupant), EM1,
    with the named truths."""
    spec = StudySpec(name="export-acceptance", path="<export acceptance>", text="", sha256="",
                     duration_s=float(duration_s), inputs=(InputSpec("EM1", "iso7096", {"class": "EM1"}, "EM1"),))
    raw = [truth_table(name) for name in truths]
    return dataclasses.replace(spec, truths=parse_truths(Path(spec.path), raw, spec.axis, spec.seat.force_limit_n,
                                                             spec.seat.stroke_limit_m))


def export(family: str, fmt: str, out: Path):
    """``workbench control export FAMILY --format FMT --out OUT`` at the defaults (a JSON export with
    ``endstop_guard = false``); returns the Python controller
    it was written from (designed again by :func:`controllers.cli.design_export`: the same design)."""
    from controllers.cli import design_export

    # the version-1 JSON cannot carry the end-stop guard (on by default since issue 23): off for a JSON export
    guard = ["--option", "endstop_guard=false"] if fmt == "json" else []
    argv = ["control", "export", family, "--input", "EM1", *guard, "--format", fmt, "--out", str(out)]
    args = build_parser().parse_args(argv)
    if args.run(args) != 0:
        raise RuntimeError(f"workbench {' '.join(argv)} failed")
    return design_export(args)[0]


def load(fmt: str, out: Path, build: Path, name: str):
    """The exported file(s) as a controller: the docs' reader (JSON) or the compiled library (C, via ctypes)."""
    if fmt == "json":
        return docs_reader()(out)
    from controllers.export.c_common import CompiledController, compile_shared

    sources = {p.name: p.read_text(encoding="utf-8") for p in sorted(out.iterdir()) if p.is_file()}
    if "seat_mpc_qp.c" in sources:
        from controllers.export.c_mpc import CompiledMpc, compile_mpc
        return CompiledMpc(compile_mpc(sources, build), name=name)
    return CompiledController(compile_shared(sources, build), name)


def exported_controllers(folder: Path, labels=None) -> dict:
    """Export and load every entry of :data:`EXPORTS` (or ``labels``): label -> (exported, family, Python
    controller)."""
    out = {}
    for label, family, fmt in EXPORTS:
        if labels is not None and label not in labels:
            continue
        target = folder / (f"{label}.json" if fmt == "json" else label)
        python = export(family, fmt, target)
        out[label] = (load(fmt, target, folder / f"{label}-build", label), family, python)
    return out


def run_on_truth(spec: StudySpec, truth, controller) -> dict:
    """One EM1 record of ``spec`` on ``truth`` with ``controller``; the figures of the module docstring."""
    setup = study_setup(spec)
    occupant = resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path)[0]
    rec = floor_record(spec.inputs[0], 0, duration_s=spec.duration_s, fs_hz=spec.floor_rate_hz, seed=spec.seed,
                       folder=spec.folder, fade_in_s=spec.fade_in_s)
    t0 = time.perf_counter()
    res = simulate_on_truth(setup, occupant, controller, rec.time_s, rec.acc_mps2, truth, seed=spec.seed)
    wall = time.perf_counter() - t0
    ch = res.channels
    stroke = np.asarray(ch["stroke"])
    travel = endstop_travel_m(truth, setup.stroke_limit_m)
    out = {"truth": truth.name, "samples": int(stroke.size), "wall_s": wall,
           "force_cmd_n": np.asarray(ch["force_cmd"]),
           "stroke_max_m": float(np.max(np.abs(stroke))) if stroke.size else math.nan,
           "stroke_limit_m": float(setup.stroke_limit_m),
           "stop_contact_samples": int(np.count_nonzero(np.abs(stroke) > travel)),
           "fallbacks": getattr(controller, "fallback_count", None),
           "status": "ok" if res.divergence is None else f"unstable ({res.divergence.describe()})"}
    if res.divergence is not None:
        out.update(seat=math.nan, head_aw_mps2=math.nan)
        return out
    fs = 1.0 / res.sample_time_s
    weighting, axis = setup.weighting()
    aw = {k: evaluate_acceleration(ch[k], fs, weighting, axis).aw_mps2 for k in ("seat_acc", "head_acc", "floor_acc")}
    out.update(seat=float(aw["seat_acc"] / aw["floor_acc"]), head_aw_mps2=float(aw["head_acc"]))
    return out


def agreement(exported: dict, python: dict) -> dict:
    """Largest commanded-force difference, N, and relative to the Python force's r.m.s."""
    a, b = exported["force_cmd_n"], python["force_cmd_n"]
    if a.size != b.size:
        return {"force_diff_max_n": math.nan, "force_diff_rel": math.nan}
    diff = float(np.max(np.abs(a - b))) if a.size else 0.0
    rms = float(np.sqrt(np.mean(b ** 2))) if b.size else 0.0
    return {"force_diff_max_n": diff, "force_diff_rel": diff / rms if rms > 0 else math.nan}


def passes(row: dict) -> bool:
    """The issue's bound: stable, no stop contact, SEAT <= 0.35."""
    return row["status"] == "ok" and row["stop_contact_samples"] == 0 and row["seat"] <= SEAT_BOUND


#: Issue 22's bounds for the exports as wired.
REST_BOUND_N = 5.0
NAN_BOUND_REL = 0.10
WIRING_OFFSETS = {"floor_acc": 9.81, "seat_acc": 9.81, "stroke": 0.02}


def wiring_rows(folder: Path) -> list[dict]:
    """Issue 22's wiring checks on the default ``lqg`` and ``mpc-osqp`` C exports (:mod:`controllers.export.wiring`).

    * at rest (:func:`~controllers.export.wiring.rest_command`): :data:`WIRING_OFFSETS` plus the
      realistic preset's sensor noise, the command before calibration and after calibrating on 2 s
      at rest (then 4 s at rest, seed 11);
    * the NaN guard (:func:`~controllers.export.wiring.nan_recovery`): the measurements of the Python
      controller's own closed loop on the design model (8 s of EM1, seed 3, at its rate), fed open loop
      clean and with every channel NaN on 10 samples from t = 2 s; the window is 2 s long, 2 s after the
      fault's first sample;
    * :func:`~controllers.export.wiring.calibrate_refusals` and :func:`controllers.export.export_figures`.
    """
    from workbench.iso.excitation import iso7096_excitation
    from workbench.seat.design_context import DesignContext
    from workbench.simulation import SimulationSettings, Simulator

    from controllers.export import export_figures
    from controllers.export.wiring import calibrate_refusals, nan_recovery, rest_command

    rows = []
    for label, family in (("lqg-c", "lqg"), ("mpc-osqp-c", "mpc-osqp")):
        src = folder / f"{label}-wiring"
        python = export(family, "c", src)
        c = load("c", src, folder / f"{label}-wiring-build", label)
        sources = {p.name: p.read_text(encoding="utf-8") for p in sorted(src.iterdir()) if p.is_file()}
        rate = 1.0 / c.sample_time_s
        rest = rest_command(c, WIRING_OFFSETS, calibrate_s=2.0, run_s=4.0, seed=11)
        ctx = DesignContext(controller_rate_hz=rate)
        ex = iso7096_excitation("EM1", duration_s=8.0, fs_hz=rate, seed=3)
        res = Simulator(ctx.plant(pade=False), python, SimulationSettings(controller_rate_hz=rate)).run(
            ex.time_s, ex.acc_mps2)
        meas = np.column_stack([np.asarray(res.channels[k]) for k in c.measurement_names])
        c.set_offsets(np.zeros(len(c.measurement_names)))
        nan = nan_recovery(c, meas, fault_at=round(2.0 * rate), n_fault=10)
        refusals = calibrate_refusals(c, WIRING_OFFSETS)
        figures = export_figures(sources)
        rows.append({"export": label, "rate_hz": rate, **{f"rest_{k}": v for k, v in rest.items()},
                     **{f"nan_{k}": v for k, v in nan.items() if k != "during_fault_n"},
                     "calibrate_codes": refusals["codes"], "calibrate_expected": refusals["expected"],
                     "offsets_unchanged": refusals["offsets_unchanged"],
                     **{k: figures[k] for k in ("code_bytes", "ram_bytes", "ops_per_step", "measured", "method")}})
    return rows


def print_wiring(rows: list[dict]) -> None:
    """The wiring rows as lines, then ``[PASS]``/``[FAIL]`` against the issue's bounds."""
    for r in rows:
        print(f"{r['export']:11s} {r['rate_hz']:g} Hz  at rest (+9.81, +9.81 m/s^2, +20 mm): uncalibrated "
              f"{r['rest_uncalibrated_rms_n']:.1f} N r.m.s. (last {r['rest_uncalibrated_last_n']:.1f} N), calibrated "
              f"{r['rest_command_rms_n']:.2f} N r.m.s. (max {r['rest_command_max_n']:.2f} N)")
        print(f"{'':11s} 10 NaN samples: finite {r['nan_all_finite']}, fault count {r['nan_fault_count']}, "
              f"window r.m.s. difference {100 * r['nan_window_rel_rms']:.2f} % of the twin's "
              f"{r['nan_twin_window_rms_n']:.1f} N; calibrate codes {r['calibrate_codes']}, offsets unchanged "
              f"{r['offsets_unchanged']}")
        print(f"{'':11s} code {r['code_bytes']} B, static data {r['ram_bytes']} B "
              f"({'measured: ' + r['method'] if r['measured'] else r['method']}), worst case "
              f"{r['ops_per_step']} operations per step")
    for r in rows:
        checks = [(r["rest_command_rms_n"] <= REST_BOUND_N, f"rest {r['rest_command_rms_n']:.2f} <= {REST_BOUND_N} N"),
                  (r["nan_all_finite"] and r["nan_fault_count"] == 10, f"finite, count {r['nan_fault_count']} = 10"),
                  (r["nan_window_rel_rms"] <= NAN_BOUND_REL,
                   f"recovery {100 * r['nan_window_rel_rms']:.2f} % <= {100 * NAN_BOUND_REL:g} %"),
                  (r["calibrate_codes"] == r["calibrate_expected"] and r["offsets_unchanged"],
                   "calibrate refuses n < 1 and non-finite rows, offsets unchanged")]
        for ok, what in checks:
            print(f"[{'PASS' if ok else 'FAIL'}] {r['export']}: {what}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=60.0, help="EM1 record length, s (default 60)")
    p.add_argument("--truths", default=",".join(TRUTHS), help=f"comma-separated, of {', '.join(TRUTHS)}")
    p.add_argument("--no-reference", action="store_true",
                   help="skip the Python controllers' runs (no force agreement figures)")
    p.add_argument("--out", default=None, help="folder for the exported files (default: a temporary one)")
    p.add_argument("--json", default=None, help="write the rows here")
    p.add_argument("--wiring", action="store_true",
                   help="run issue 22's wiring checks (offsets, calibration, NaN guard, board figures) instead")
    args = p.parse_args(argv)
    if args.wiring:
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(args.out or tmp)
            folder.mkdir(parents=True, exist_ok=True)
            rows = wiring_rows(folder)
        print_wiring(rows)
        if args.json:
            with open(args.json, "w", encoding="utf-8") as fh:
                json.dump(rows, fh, indent=1)
        return 0
    names = [t for t in args.truths.split(",") if t]
    unknown = [t for t in names if t not in TRUTHS]
    if unknown:
        p.error(f"unknown truth {unknown[0]!r} (known: {', '.join(TRUTHS)})")
    spec = rig_study(args.duration, names)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.out or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        controllers = exported_controllers(folder)
        print(f"# EM1 {args.duration:g} s, rig at {spec.controller_rate_hz:g} Hz; exported: "
              + ", ".join(f"{k} ({1.0 / c.sample_time_s:g} Hz)" for k, (c, _, _) in controllers.items()), flush=True)
        rows = []
        for truth in spec.truths:
            refs = {}  # one Python run per family (the JSON and the C of the LQG share it)
            for label, (exported, family, python) in controllers.items():
                row = run_on_truth(spec, truth, exported)
                if not args.no_reference:
                    if family not in refs:
                        refs[family] = run_on_truth(spec, truth, python)
                    row.update(agreement(row, refs[family]))
                row["export"] = label
                rows.append(row)
                agree = ("" if args.no_reference else
                         f"  |dF| max {row['force_diff_max_n']:.2e} N ({row['force_diff_rel']:.1e} of r.m.s.)")
                fb = "" if row["fallbacks"] is None else f"  fallbacks {row['fallbacks']}"
                print(f"{truth.name:14s} {label:13s} SEAT {row['seat']:6.3f}  head aw {row['head_aw_mps2']:6.3f} m/s^2  "
                      f"stroke max {1e3 * row['stroke_max_m']:5.1f} / {1e3 * row['stroke_limit_m']:.0f} mm  "
                      f"contacts {row['stop_contact_samples']:4d}  {row['status']}{fb}{agree}  "
                      f"({row['wall_s']:.1f} s)", flush=True)
        for row in rows:
            ok = passes(row)
            print(f"[{'PASS' if ok else 'FAIL'}] {row['truth']} {row['export']}: {row['status']}, "
                  f"contacts {row['stop_contact_samples']} = 0, SEAT {row['seat']:.3f} <= {SEAT_BOUND}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump([{k: v for k, v in r.items() if k != "force_cmd_n"} for r in rows], fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
