"""Which stage of ``workbench`` may import which: the rule and its checker.

The stages are the subpackages of ``workbench``; the top-level modules
(``errors``, ``validation``, ``fileio``, ``provenance``, ``data_files``,
``plugins``) are the shared base every stage may use.  :data:`ALLOWED` lists,
for each stage, the stages it may import besides itself and the base.  No
module under ``workbench/`` may import ``controllers``: the controllers build
on the workbench, and the workbench reaches them only through entry points.
The checker reads ``import`` statements with :mod:`ast`, so it sees imports
inside functions too, and runs on any tree laid out the same way (the tests run
it on a fixture tree with a reversed import).
"""

from __future__ import annotations

import ast
from pathlib import Path

BASE = "base"

#: Stage -> stages it may import (besides itself and the base).
ALLOWED: dict[str, frozenset[str]] = {
    BASE: frozenset(),
    "physics": frozenset(),  # the laws and the compiled stepper: below every stage that simulates
    "iso": frozenset(),
    "human": frozenset(),
    "fitting": frozenset({"human"}),
    "seat": frozenset({"physics", "human", "iso"}),
    "simulation": frozenset({"physics", "seat", "human", "iso"}),
    "rig": frozenset({"physics", "simulation", "seat", "human", "iso", "fitting"}),
    "study": frozenset({"physics", "rig", "simulation", "seat", "human", "iso", "fitting"}),
    "report": frozenset({"physics", "study", "rig", "simulation", "seat", "human", "iso", "fitting"}),
    "tune": frozenset({"physics", "report", "study", "rig", "simulation", "seat", "human", "iso", "fitting"}),
    "cli": frozenset({"physics", "tune", "report", "study", "rig", "simulation", "seat", "human", "iso", "fitting"}),
}

FORBIDDEN_TOP = ("controllers",)


def _stage_of_module(parts: tuple[str, ...]) -> str:
    """Stage of a module given its dotted path under the package (``('seat', 'coupling')``).

    ``__main__`` (``python -m workbench``) is the console script's other door: it stands with the CLI."""
    if parts == ("__main__",):
        return "cli"
    return parts[0] if len(parts) > 1 else BASE


def _imported(tree: ast.AST, module_parts: tuple[str, ...], package: str) -> list[tuple[int, str]]:
    """Every absolute module name a module imports, with its line."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                here = [package, *module_parts[:-1]]
                base = here[: len(here) - (node.level - 1)] if node.level > 1 else here
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.append((node.lineno, name))
    return out


def import_violations(package_dir: Path) -> list[str]:
    """Every import in ``package_dir`` that breaks the stage rule.

    Parameters
    ----------
    package_dir : Path
        The ``workbench`` folder (or a fixture laid out like it).

    Returns
    -------
    list of str
        ``"FILE:LINE: STAGE imports NAME"`` for each violation; empty when the
        tree follows the rule.
    """
    package = package_dir.name
    problems = []
    for path in sorted(package_dir.rglob("*.py")):
        parts = path.relative_to(package_dir).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1] + ("__init__",)
        stage = _stage_of_module(parts)
        if stage not in ALLOWED:
            problems.append(f"{path}: stage '{stage}' is not in the layout rule")
            continue
        tree = ast.parse(path.read_text(), filename=str(path))
        for line, name in _imported(tree, parts, package):
            top = name.split(".")[0]
            where = f"{path.relative_to(package_dir.parent)}:{line}"
            if top in FORBIDDEN_TOP:
                problems.append(f"{where}: {stage} imports {name} (the workbench never imports the controllers)")
                continue
            if top != package:
                continue
            target = name.split(".")[1:]
            target_stage = target[0] if target and (package_dir / target[0]).is_dir() else BASE
            if target_stage in (stage, BASE) or target_stage in ALLOWED[stage]:
                continue
            problems.append(f"{where}: {stage} imports {name} (a stage above it)")
    return problems


def _package_files(package_dir: Path) -> dict[str, list[tuple[Path, tuple[str, ...]]]]:
    """Node name -> its files with their module path: each ``*.py`` directly in the package
    (``__init__`` left out: it only gathers the others' names), and each subpackage as one node."""
    nodes = {p.stem: [(p, (p.stem,))] for p in package_dir.glob("*.py") if p.stem != "__init__"}
    for sub in package_dir.iterdir():
        if sub.is_dir() and (sub / "__init__.py").exists():
            nodes[sub.name] = [(p, (sub.name, p.stem)) for p in sorted(sub.glob("*.py"))]
    return dict(sorted(nodes.items()))


def module_import_graph(package_dir: Path) -> dict[str, set[str]]:
    """Which modules of a package (``controllers``) import which, from the ``import`` statements.

    Parameters
    ----------
    package_dir : Path
        The package folder; every ``*.py`` directly in it is a module (``__init__`` is left out: it
        only gathers the others' names) and every subpackage (``export``) one node.

    Returns
    -------
    dict of str to set of str
        Module name (``"lqr"``) -> the package's modules it imports anywhere in its
        body, functions included.
    """
    package = package_dir.name
    nodes = _package_files(package_dir)
    graph = {}
    for name, files in nodes.items():
        deps = set()
        for path, parts_here in files:
            tree = ast.parse(path.read_text(), filename=str(path))
            for _, imported in _imported(tree, parts_here, package):
                parts = imported.split(".")
                if parts[0] == package and len(parts) > 1 and parts[1] in nodes and parts[1] != name:
                    deps.add(parts[1])
        graph[name] = deps
    return graph


def deferred_imports(package_dir: Path) -> list[str]:
    """Imports of the package's own modules made inside a function or class body.

    Such an import is how a circle is dodged: the module graph of
    :func:`module_import_graph` may then be acyclic on paper only at import time.

    Returns
    -------
    list of str
        ``"FILE:LINE: imports NAME inside FUNCTION"``; empty when every import is at the top level.
    """
    package = package_dir.name
    out = []
    for files in _package_files(package_dir).values():
        for path, parts_here in files:
            tree = ast.parse(path.read_text(), filename=str(path))
            for scope in ast.walk(tree):
                if not isinstance(scope, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    continue
                for line, name in _imported(scope, parts_here, package):
                    if name.split(".")[0] == package:
                        out.append(f"{path.relative_to(package_dir)}:{line}: imports {name} inside {scope.name}")
    return sorted(set(out))
