"""Issue 23's scoreboard: every shock benchmark on its seeds and the default study's EM1, the issue's numbers in one table.

Usage::

    python3 benchmarks/shock_scoreboard.py [--option CONTROLLER:KEY=VALUE ...] [--only NAME ...]
                                           [--no-em1] [--workers 2] [--json PATH]

Runs, as ``workbench study run`` does (no report written):

* ``studies/shocks.toml`` on seeds 1-6 and ``benchmarks/shock_variety.toml`` on seeds 1-2 (the 72 shock cases
  per controller of the closing notes), ``benchmarks/shock_road.toml``, ``benchmarks/shock_pulse_map.toml``
  and ``benchmarks/shock_rides.toml`` (nine rides beside the shipped one) on seeds 1-2 (``--only shocks variety
  road pulse_map rides`` picks some; each row is
  :func:`shock_seeds.seed_rows`'s);
* on request only (``--only pulse_grid``), ``benchmarks/shock_pulse_grid.toml`` on seed 1: sixty half-sine
  pulses of 30-120 ms at 5-30 m/s^2, up and down.  Its ``benchmarks/shock_pulse_grid_bounds.json`` holds the
  from-onset bound's certificate on the ideal truth; a case on an input where that certificate is at or above
  passive's VDV is marked ``BOUND``: no force within the seat's limits keeps the stroke within the travel and
  is at or below passive there (:func:`certified_ratios`);
* on request only (``--only compact``), ``benchmarks/shock_compact_seat.toml`` on seeds 1-2: the shipped
  study's inputs and an 8 cm bump on a seat with 30 mm of travel each way (docs/controllers.md, "Shocks",
  "What is left");
* on request only (``--only slow_bumps``), ``benchmarks/shock_slow_bumps.toml`` on seed 1: bumps and potholes
  of 8 and 12 cm over 1 m at 3 and 6 m/s and of 12 cm over 0.3 m at 3 m/s (docs/controllers.md, "Shocks",
  "What is left");
* ``studies/passive_vs_active.toml`` cut to its EM1 input, the ideal and realistic truths (no ablation, no
  front), for the random-vibration bound (``--no-em1`` skips it).

and prints, per benchmark and active controller, the cases above passive's seat VDV and peak, with more
end-stop contact than passive (``STOPS``), flagged ``worse_than_passive`` and the worst ratios; per shock input
on the realistic truth, the best active controller's seat VDV and Dz over passive's on its worst seed against
0.70 and 0.80; the MPC's worst VDV over the LQG's; and the EM1 SEAT of each active controller.

``--option lqg:shock_fade=0.9`` sets an option of every controller of that name in every study (repeat it for
several; the value is read as TOML, so ``true``, ``0.5`` and ``"model"`` are a bool, a float and a string): the
probes of docs/controllers.md, "Shocks", are this command with their options.  A controller name no study has,
an option its family does not declare or a malformed ``--option`` is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: (name, study file relative to the checkout, seeds).
BENCHMARKS = (("shocks", "studies/shocks.toml", (1, 2, 3, 4, 5, 6)),
              ("variety", "benchmarks/shock_variety.toml", (1, 2)),
              ("road", "benchmarks/shock_road.toml", (1, 2)),
              ("pulse_map", "benchmarks/shock_pulse_map.toml", (1, 2)),
              ("rides", "benchmarks/shock_rides.toml", (1, 2)),
              ("pulse_grid", "benchmarks/shock_pulse_grid.toml", (1,)),
              ("compact", "benchmarks/shock_compact_seat.toml", (1, 2)),
              ("slow_bumps", "benchmarks/shock_slow_bumps.toml", (1,)))
#: Run without ``--only`` (the pulse grid's 400 cases, the compact seat and the slow bumps only on request:
#: ``--only pulse_grid``, ``--only compact``, ``--only slow_bumps``).
DEFAULT_BENCHMARKS = ("shocks", "variety", "road", "pulse_map", "rides")
#: Bounds documents (``workbench study bounds``) of a benchmark, relative to the checkout.
BOUNDS = {"pulse_grid": "benchmarks/shock_pulse_grid_bounds.json"}
DEFAULT_STUDY = "studies/passive_vs_active.toml"
#: Issue 23's bounds on the realistic truth's best active controller.
VDV_TARGET, DZ_TARGET = 0.70, 0.80


def _shock_seeds():
    """benchmarks/shock_seeds.py as a module (the benchmarks are scripts, not a package)."""
    spec = importlib.util.spec_from_file_location("shock_seeds", Path(__file__).with_name("shock_seeds.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


#: Its row runner, best-active reduction and active families (it imports nothing heavy at load).
SEEDS = _shock_seeds()


def parse_options(texts) -> dict[str, dict]:
    """``["lqg:shock_fade=0.9", ...]`` -> ``{"lqg": {"shock_fade": 0.9}}`` (values read as TOML).

    Raises
    ------
    ValueError
        A text without ``CONTROLLER:KEY=VALUE``'s shape.
    """
    out: dict[str, dict] = {}
    for text in texts or ():
        head, sep, value = text.partition("=")
        name, colon, key = head.partition(":")
        if not (sep and colon and name.strip() and key.strip() and value.strip()):
            raise ValueError(f"--option {text!r}: expected CONTROLLER:KEY=VALUE (lqg:shock_fade=0.9)")
        try:
            parsed = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            parsed = value.strip()
        out.setdefault(name.strip(), {})[key.strip()] = parsed
    return out


def with_options(spec, options: dict[str, dict]):
    """``spec`` with ``options[name]`` over the options of each of its controllers called ``name``."""
    controllers = tuple(dataclasses.replace(c, options={**c.options, **options[c.name]}) if c.name in options else c
                        for c in spec.controllers)
    return dataclasses.replace(spec, controllers=controllers)


def check_options(specs, options: dict[str, dict]) -> None:
    """Refuse a controller name no study has and an option its family does not declare (InputError)."""
    from workbench.errors import InputError
    from workbench.plugins import check_controller_options

    names = {c.name: c.family for s in specs for c in s.controllers}
    for name, opts in options.items():
        if name not in names:
            raise InputError(f"--option: no controller '{name}' in the benchmarks (they have: "
                             f"{', '.join(sorted(names))})")
        check_controller_options(names[name], opts, f"--option: controller '{name}'")


def certified_ratios(spec, path: Path) -> dict:
    """``{(input, truth): certificate over passive}`` from a bounds document, where its fingerprint is the study's.

    The certificate (``from_onset_certified_iir_vdv_mps175``, a linear truth's only) is a seat VDV no force
    within the seat's limits, zero before the onset and the stroke within the limit, can go below; over
    passive's whole-record VDV in the same causal IIR weighting (``passive_iir_vdv_mps175``), a ratio of 1 or
    more says no such force is at or below passive on that input: issue 23's first number out of reach there.
    The fingerprint carries the study's seed, so the entries apply to the rows of that seed.
    """
    from workbench.study.bounds import bound_entries, load_shock_bounds
    from workbench.study.occupants import resolve_occupants
    from workbench.study.setup import study_setup

    stored = load_shock_bounds(path, f"{path}")
    nominal = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
    out = {}
    for name, tname, entry, status in bound_entries(stored, spec, study_setup(spec), nominal):
        cert, passive = entry.get("from_onset_certified_iir_vdv_mps175"), entry.get("passive_iir_vdv_mps175")
        if status == "ok" and cert is not None and passive:
            out[(name, tname)] = float(cert) / float(passive)
    return out


def mark_beyond_bound(rows: list[dict], ratios: dict, seed: int) -> None:
    """Add ``BOUND`` to the marks of each row of ``seed`` whose input's certificate is at or above passive."""
    for r in rows:
        if r["seed"] == seed and ratios.get((r["input"], r["truth"]), 0.0) >= 1.0:
            r["marks"].append("BOUND")
            r["certified_ratio"] = ratios[(r["input"], r["truth"])]


def em1_spec(spec):
    """The default study cut to its EM1 input, no ablation, no front."""
    inputs = tuple(i for i in spec.inputs if i.name == "EM1")
    return dataclasses.replace(spec, inputs=inputs, ablation=False, front_points=0)


def em1_seat(spec, workers: int) -> dict:
    """``{(controller, truth): SEAT}`` of the EM1 cases."""
    from workbench.report import report_metrics
    from workbench.study import run_study

    cases = report_metrics(run_study(spec, workers=workers, progress=False))["cases"]
    return {(c["controller"], c["truth"]): float(c["seat_value"]) for c in cases}


def scoreboard(rows: dict[str, list[dict]], em1: dict | None) -> list[str]:
    """The printed tables from each benchmark's rows and the EM1 SEATs."""
    out = ["cases above passive's seat VDV / peak, with more stop contact, flagged worse_than_passive; worst ratios"]
    for bench, mine in rows.items():
        for ctl in sorted({r["controller"] for r in mine}):
            rs = [r for r in mine if r["controller"] == ctl]
            n = {m: sum(m in r["marks"] for r in rs) for m in ("VDV>P", "PK>P", "STOPS", "WTP")}
            beyond = sum("BOUND" in r["marks"] and "VDV>P" in r["marks"] for r in rs)
            out.append(f"  {bench:10s} {ctl:12s} {len(rs):3d} cases  VDV>P {n['VDV>P']:3d}  PK>P {n['PK>P']:3d}  "
                       f"STOPS {n['STOPS']:3d}  WTP {n['WTP']:3d}  worst VDV {max(r['vdv_ratio'] for r in rs):.3f}"
                       f"  worst peak {max(r['peak_ratio'] for r in rs):.3f}"
                       + (f"  (VDV>P beyond the certified bound: {beyond})" if any("BOUND" in r["marks"]
                                                                                  for r in mine) else ""))
    bounded = sorted({(r["input"], r["truth"], r["certified_ratio"]) for mine in rows.values() for r in mine
                      if "BOUND" in r["marks"]})
    if bounded:
        out.append("  certified from-onset bound at or above passive's VDV (no force within the limits is at or below "
                   "passive): " + ", ".join(f"{i} {t} {c:.3f}" for i, t, c in bounded))
    out.append("")
    out.append(f"realistic truth, best active controller ({', '.join(SEEDS.ACTIVE)}) on each input's worst seed: "
               f"VDV (<= {VDV_TARGET:.2f}) and Dz (<= {DZ_TARGET:.2f}) over passive's")
    met = total = 0
    for bench, mine in rows.items():
        for (inp, truth), per_seed in SEEDS.best_active(mine).items():
            if truth != "realistic":
                continue
            worst_v, worst_d = max(v for _, v, _ in per_seed), max(d for _, _, d in per_seed)
            ok = worst_v <= VDV_TARGET and worst_d <= DZ_TARGET
            met, total = met + ok, total + 1
            out.append(f"  {bench:10s} {inp:14s} VDV {worst_v:.3f}  Dz {worst_d:.3f}  {'met' if ok else 'MISSED'}")
    out.append(f"  met on {met} of {total} inputs")
    pairs = [(r, q) for mine in rows.values() for r in mine if r["controller"] == "mpc"
             for q in mine if q["controller"] == "lqg" and (q["seed"], q["input"], q["truth"]) ==
             (r["seed"], r["input"], r["truth"])]
    if pairs:
        worst = max(pairs, key=lambda p: p[0]["vdv_ratio"] / p[1]["vdv_ratio"])
        out.append("")
        out.append(f"MPC over LQG seat VDV (<= 1.05), worst: {worst[0]['vdv_ratio'] / worst[1]['vdv_ratio']:.3f} "
                   f"({worst[0]['input']}, {worst[0]['truth']}, seed {worst[0]['seed']})")
    if em1:
        out.append("")
        out.append("default study EM1 SEAT (realistic <= 0.30 for the best active controller, <= 0.33 for the MPC)")
        for ctl in sorted({c for c, _ in em1}):
            out.append(f"  {ctl:12s} ideal {em1.get((ctl, 'ideal'), float('nan')):.4f}  "
                       f"realistic {em1.get((ctl, 'realistic'), float('nan')):.4f}")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--option", action="append", default=[], metavar="CONTROLLER:KEY=VALUE",
                        help="an option for every controller of that name (repeatable)")
    parser.add_argument("--only", nargs="+", choices=[b[0] for b in BENCHMARKS],
                        help=f"these benchmarks only (default: {' '.join(DEFAULT_BENCHMARKS)})")
    parser.add_argument("--no-em1", action="store_true", help="skip the default study's EM1")
    parser.add_argument("--workers", type=int, default=2, help="local worker processes per run")
    parser.add_argument("--json", type=Path, help="write every row and the EM1 SEATs here")
    args = parser.parse_args(argv)

    from workbench.errors import InputError
    from workbench.study import load_study

    chosen = [b for b in BENCHMARKS if (b[0] in args.only if args.only else b[0] in DEFAULT_BENCHMARKS)]
    try:
        options = parse_options(args.option)
        specs = {name: load_study(ROOT / path) for name, path, _ in chosen}
        certified = {name: certified_ratios(specs[name], ROOT / BOUNDS[name]) for name, _, _ in chosen
                     if name in BOUNDS and (ROOT / BOUNDS[name]).is_file()}
        default = None if args.no_em1 else load_study(ROOT / DEFAULT_STUDY)
        check_options([*specs.values(), *([default] if default else [])], options)
    except (InputError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json is not None and not args.json.parent.is_dir():
        print(f"error: --json {args.json}: no such folder {args.json.parent}", file=sys.stderr)
        return 2
    rows: dict[str, list[dict]] = {}
    for name, _, seed_list in chosen:
        spec = with_options(specs[name], options)
        t0 = time.perf_counter()
        rows[name] = [r for seed in seed_list for r in SEEDS.seed_rows(spec, seed, args.workers)]
        if name in certified:
            mark_beyond_bound(rows[name], certified[name], specs[name].seed)
        print(f"{name}: {len(seed_list)} seeds in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    em1 = None
    if default is not None:
        t0 = time.perf_counter()
        em1 = em1_seat(with_options(em1_spec(default), options), args.workers)
        print(f"EM1: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    print("\n".join(scoreboard(rows, em1)))
    if args.json is not None:
        args.json.write_text(json.dumps({"options": options, "rows": rows,
                                         "em1_seat": [{"controller": c, "truth": t, "seat": v}
                                                      for (c, t), v in (em1 or {}).items()]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
