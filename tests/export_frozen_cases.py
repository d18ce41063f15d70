"""The exports whose generated C tests/test_export_frozen.py compares with the text frozen in
tests/data/export_frozen/ (written at 5ed17b5, before the C moved into controllers/export/templates,
issue 24).

The skyhook cases pin ``cutoff_hz = 0.15``, the skyhook's default when the text was frozen: the default moved
to 1 Hz (issue 23's third shock pass, ``controllers.skyhook.CUTOFF_HZ``), a change of two coefficients, not of
the C; pinning the old corner keeps the frozen text and hashes what they were.  Likewise the guarded cases pin
the end-stop guard's margin of 5 mm (``endstop_margin_m = 0.005``; the default is 2 mm since issue 23's
second shock pass) and the skyhook's 20 Hz stroke-velocity filter (``endstop_velocity_hz = 20``; default
40 Hz): constants of the C, not its text.  The guarded MPC cases pin the QP's stroke margin 0.95 (the default
behind the guard is 1 since the eleventh shock pass, ``controllers.mpc.default_stroke_margin``): the stroke rows'
coefficients, not the C.

Rewritten at issue 23's ninth shock pass (a change of the C that is meant): the guard's C takes the floor
acceleration, ``seat_endstop(f, s, a_floor)``, every guarded export's call passes it (``0.0`` without a floor
credit), the LQG's and the MPC's guard credit it (``EG_FLOOR``), and every guard engages gradually far from the
stop (``EG_ENGAGE``, ``eg_c``; docs/controllers.md, "Shocks").

Rewritten for the skyhook-friction case at issue 23's twenty-sixth shock pass (a change of the C that is meant):
the friction compensation is added after the engagement, predicts the stroke velocity ahead by the floor's
acceleration and acts on a shock's return only (``EG_FLEAD``, ``EG_FON``, ``EG_FFULL``, ``EG_FRET``; no ``tanh``).
The other guarded cases pin ``friction_compensation_n = 0`` (the default is 40 N since that pass), so their
text is what it was.

Rewritten at issue 23's twenty-eighth shock pass (a change of the C that is meant): a guarded law with no force
limit of its own (the skyhook) is no longer clipped before its guard, as in Python (the guard clips its output;
the ``skyhook-limit`` case lost ``force_limit_n`` and its clip), and the no-limit line's comment says so.

Per case and file, three things are frozen: the text with every floating-point constant written as ``#``
(``<case>.<file>``, a list of them ``#, ...``: the C's structure, diffable, independent of the last digit a LAPACK build gives a
design), the constants themselves (``numbers.json``, compared to a relative 1e-6: a multithreaded BLAS moves a design's
last digits) and the SHA-256 of the
exact text as written (``sha256.json``, single-threaded BLAS; a record, not compared).  ``python tests/export_frozen_cases.py`` rewrites both from the current code: do it only
for a change of the C that is meant.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
from pathlib import Path

FROZEN = Path(__file__).resolve().parent / "data" / "export_frozen"
#: The files the workbench writes itself (CasADi's generated QP and DAQP's vendored sources are not frozen).
OWN_FILES = ("seat_controller.h", "seat_controller.c", "seat_arena.h", "seat_arena.c")


def _linear(family, rate_hz=500.0, **options):
    from workbench import plugins
    from workbench.seat.design_context import DesignContext

    if family == "lqg":  # the frozen text's law: no lead on the floor's path and no price on the high-passed force
        options = {"floor_lead_s": 0.0, "force_hf_weight": 0.0, **options}  # (the defaults since issue 23's 23rd pass)
    return plugins.controller_factory(family)(DesignContext(controller_rate_hz=rate_hz), **options)


def _mpc(**options):
    from controllers.mpc_osqp import design_mpc_osqp
    from workbench.seat.design_context import DesignContext

    # The frozen text's design: the stroke rows on the model's forecast, the MPCs' default until issue 23's
    # sixth pass (floor-stops-plan since; the same arrays, other numbers in the rows' state matrix).
    # And no lead on the floor's path nor price on the high-passed force (floor_lead_s, force_hf_weight: the
    # defaults since issue 23's twenty-third pass, one state more each).
    return design_mpc_osqp(DesignContext(controller_rate_hz=100.0), horizon=4, stroke_forecast="model",
                           floor_lead_s=0.0, force_hf_weight=0.0, **options)


def cases():
    """Case name -> a function returning the export's sources (file name -> text)."""
    from controllers.export import c_sources
    from controllers.export.c_mpc import mpc_c_sources
    from controllers.export.c_mpc_mcu import mcu_c_sources

    return {
        "lqg-double": lambda: c_sources(_linear("lqg", endstop_margin_m=0.005, friction_compensation_n=0.0), "double"),
        "lqg-single-noguard": lambda: c_sources(_linear("lqg", endstop_guard=False), "single"),
        "skyhook-friction": lambda: c_sources(_linear("skyhook", cutoff_hz=0.15, friction_compensation_n=40.0, endstop_margin_m=0.005, endstop_velocity_hz=20.0), "double"),
        "skyhook-unclipped": lambda: c_sources(_linear("skyhook", cutoff_hz=0.15, endstop_guard=False), "double"),
        "skyhook-limit": lambda: c_sources(_linear("skyhook", cutoff_hz=0.15, endstop_margin_m=0.005, endstop_velocity_hz=20.0, friction_compensation_n=0.0), "single", force_limit_n=800.0),
        "passive": lambda: c_sources(_linear("passive"), "double", force_limit_n=1000.0),
        "mpc-double": lambda: mpc_c_sources(_mpc(endstop_margin_m=0.005, stroke_margin=0.95, friction_compensation_n=0.0), "double"),
        "mpc-single-slew": lambda: mpc_c_sources(_mpc(endstop_guard=False, slew_limit_n_per_s=2e4), "single"),
        "mpc-qrqp": lambda: mpc_c_sources(_mpc(endstop_guard=False), "double", solver="qrqp"),
        "mcu-single": lambda: mcu_c_sources(_mpc(endstop_margin_m=0.005, stroke_margin=0.95, friction_compensation_n=0.0), "single"),
        "mcu-double-slew": lambda: mcu_c_sources(_mpc(endstop_guard=False, slew_limit_n_per_s=2e4), "double"),
    }


#: A floating-point constant as the export writes it (repr of a double, or numpy's float32 text with ``f``).
FLOAT = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d*|\.\d+|\d+(?=[eE]))(?:[eE][-+]?\d+)?f?(?![\w.])")


#: A list of two or more such constants (an array's initialiser, over lines).
RUN = re.compile(r"#(?:,\s*#)+")


def masked(text: str) -> str:
    """``text`` with every floating-point constant replaced by ``#``, and a list of them by ``#, ...``
    (the declared sizes stay)."""
    return RUN.sub("#, ...", FLOAT.sub("#", text))


def numbers(text: str) -> list[float]:
    """The floating-point constants of ``text`` in order (what :func:`masked` hides)."""
    return [float(m.rstrip("fF")) for m in FLOAT.findall(text)]


def sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def frozen_files(sources: dict) -> dict:
    """The files of ``sources`` that are frozen (:data:`OWN_FILES`)."""
    return {name: sources[name] for name in OWN_FILES if name in sources}


def write_all(folder: Path = FROZEN) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    digests, values = {}, {}
    for case, make in cases().items():
        for name, text in frozen_files(make()).items():
            (folder / f"{case}.{name}").write_text(masked(text), encoding="utf-8")
            digests[f"{case}.{name}"] = sha256(text)
            values[f"{case}.{name}"] = [repr(v) for v in numbers(text)]
    (folder / "sha256.json").write_text(json.dumps(digests, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    (folder / "numbers.json").write_text(json.dumps(values, indent=0, sort_keys=True) + "\n", encoding="utf-8")


if __name__ == "__main__":
    write_all(Path(sys.argv[1]) if len(sys.argv) > 1 else FROZEN)
