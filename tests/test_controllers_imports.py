"""The controllers package's own layout: its module graph is acyclic, with no import deferred to dodge a circle."""

from __future__ import annotations

import graphlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

import controllers
from import_direction import deferred_imports, module_import_graph

CONTROLLERS_DIR = Path(controllers.__file__).parent

# Run in a fresh interpreter: the package is registered without running its __init__ (which imports
# every module), then each module is imported in the given order; what each import added to
# sys.modules is printed.  Importing a module whose dependencies are already loaded must load that
# module alone, so the graph read from the source is the one Python follows.
_FRESH = r"""
import importlib, json, sys, types
pkg = types.ModuleType("controllers")
pkg.__path__ = [sys.argv[1]]
sys.modules["controllers"] = pkg
added = {}
for name in json.loads(sys.argv[2]):
    before = {m for m in sys.modules if m.startswith("controllers.")}
    module = importlib.import_module("controllers." + name)
    missing = [n for n in getattr(module, "__all__", ()) if not hasattr(module, n)]
    added[name] = {"loaded": sorted({m for m in sys.modules if m.startswith("controllers.")} - before),
                   "missing": missing}
print(json.dumps(added))
"""


def _order(graph):
    return list(graphlib.TopologicalSorter(graph).static_order())


def test_the_import_graph_of_controllers_is_acyclic_and_riccati_is_its_leaf():
    graph = module_import_graph(CONTROLLERS_DIR)
    order = _order(graph)  # raises graphlib.CycleError on a circle
    assert set(order) == set(graph)
    assert graph["riccati"] == set()
    # The families sit on top: nothing below them imports one.
    families = {"lqr", "lqg", "passive", "skyhook", "mpc_casadi", "mpc_osqp", "semi_skyhook", "semi_add",
                "semi_clipped_lqg", "semi_mpc", "cli"}
    # What consumes finished controllers (the export, the CLI over it) sits above the families.
    consumers = {"export", "cli"}
    for name, deps in graph.items():
        if name in consumers:
            continue
        assert not deps & (families - {name}), f"{name} imports the family/families {deps & families}"


def test_no_module_of_controllers_defers_an_import_of_another():
    """None but the command line: ``cli`` imports what a subcommand needs when it runs, so that ``workbench
    control --help`` imports no numerical package (issue 24).  No module imports ``cli``, so an import it
    defers cannot close a circle."""
    deferred = deferred_imports(CONTROLLERS_DIR)
    assert [d for d in deferred if not d.startswith("cli.py:")] == []
    assert {d.split(" imports ")[1].split(" inside ")[0] for d in deferred} <= {
        "controllers.front", "controllers.export", "controllers.export.c_common", "controllers.export.c_mpc_mcu",
        "controllers.export.seat_json"}
    graph = module_import_graph(CONTROLLERS_DIR)
    assert not any("cli" in deps for deps in graph.values())


def test_each_module_imports_in_a_fresh_interpreter_after_its_dependencies_alone():
    graph = module_import_graph(CONTROLLERS_DIR)
    order = _order(graph)
    run = subprocess.run([sys.executable, "-c", _FRESH, str(CONTROLLERS_DIR), json.dumps(order)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    added = json.loads(run.stdout)
    for name in order:
        # a subpackage node loads its own modules too
        own = [m for m in added[name]["loaded"] if m == f"controllers.{name}" or m.startswith(f"controllers.{name}.")]
        assert added[name]["loaded"] == own and own[0] == f"controllers.{name}", (name, added[name])
        assert added[name]["missing"] == [], f"controllers.{name}.__all__ names undefined {added[name]['missing']}"


def test_the_checks_catch_a_circle_dodged_by_a_deferred_import(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .b import g\n\ndef f():\n    return g()\n")
    (pkg / "b.py").write_text("def g():\n    from .a import f\n    return f\n")
    graph = module_import_graph(pkg)
    assert graph == {"a": {"b"}, "b": {"a"}}
    with pytest.raises(graphlib.CycleError):
        _order(graph)
    assert deferred_imports(pkg) == ["b.py:2: imports pkg.a inside g"]
