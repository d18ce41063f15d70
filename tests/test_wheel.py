"""The wheel as a user installs it: data files inside the package, commands working outside the checkout.

Builds the sdist of this checkout and a wheel from it, installs the wheel (without dependencies, which the
test interpreter's package folders already provide) into a fresh venv in a
temporary folder, and runs from a folder outside the checkout.  Skipped, with
the reason, when the ``build`` package is missing.  .ci/run does the same
with a venv that installs the dependencies too.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

pytestmark = [
    pytest.mark.skipif(
        importlib.util.find_spec("build") is None,
        reason="the 'build' package is not installed: pip install build to test the wheel install"),
    # One xdist worker runs every test here (`--dist loadgroup`, pyproject): one wheel build and one venv
    # per suite run, not one per worker.
    pytest.mark.xdist_group("wheel"),
]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv python, workbench script, run folder) of a fresh venv holding only the wheel."""
    root = tmp_path_factory.mktemp("wheel")
    dist = root / "dist"
    # sdist first, then the wheel from it (build's default): no stale build/ folder of the checkout.
    # Without isolation when this interpreter already holds [build-system] requires (the test extra
    # lists them): build then makes no two fresh venvs and installs setuptools and wheel into neither,
    # which was 2/3 of the build (20.9 s -> 6.3 s wall at load 4.5; the same 204 files, byte for byte,
    # in the wheel, and the same 332 in the sdist).  With isolation otherwise.  .ci/run builds with it.
    isolation = ["--no-isolation"] if _build_requires_met() else []
    proc = subprocess.run([sys.executable, "-m", "build", *isolation, "--outdir", str(dist), str(REPO)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    wheels = list(dist.glob("*.whl"))
    assert len(wheels) == 1
    venv = root / "venv"
    # No pip in the venv (ensurepip costs seconds): the test interpreter's pip installs into it.
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    # The dependencies come from the test interpreter's own package folders (no
    # download), whatever that interpreter is: the system's, a venv's or a
    # pyenv's.  `--system-site-packages` would give the *base* interpreter's,
    # which inside a venv has none of them.  A .pth line appends a folder to
    # sys.path after the new venv's own site-packages, so the wheel's copy of
    # the package wins; .pth files inside those folders (the editable install's
    # finder) are not processed, so the checkout cannot leak in.
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    Path(site, "_test_interpreter_packages.pth").write_text("".join(f"{d}\n" for d in _package_folders()))
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
                    "--no-compile", str(wheels[0])], check=True)
    run = root / "run"
    run.mkdir()
    return py, venv / "bin" / "workbench", run


def _build_requires_met() -> bool:
    """Whether this interpreter holds every [build-system] requires of pyproject.toml, at its version."""
    import tomllib
    from importlib import metadata

    from packaging.requirements import Requirement

    for line in tomllib.loads((REPO / "pyproject.toml").read_text())["build-system"]["requires"]:
        requirement = Requirement(line)
        try:
            version = metadata.version(requirement.name)
        except metadata.PackageNotFoundError:
            return False
        if not requirement.specifier.contains(version, prereleases=True):
            return False
    return True


def _package_folders() -> list[str]:
    """The test interpreter's package folders on sys.path, the checkout excluded."""
    folders = []
    for entry in sys.path:
        path = Path(entry or ".").resolve()
        if not path.is_dir() or path == REPO or REPO in path.parents:
            continue
        if path.name in ("site-packages", "dist-packages") and str(path) not in folders:
            folders.append(str(path))
    return folders


def _env():
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("PYTHONPATH", None)
    # The first run of the wheel's python writes the bytecode of its modules (pip installs it with
    # --no-compile), the second reads it: as tests/conftest.py does for this interpreter.
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


#: Exports run from the wheel and from the checkout (every template: the linear law's, the guard's and
#: end-stop guard's, the pc MPC's with its arena, the MCU MPC's).
_WHEEL_EXPORTS = {
    "lqg": ["lqg", "--input", "EM1", "--format", "c"],
    "mpc": ["mpc-osqp", "--input", "EM1", "--controller-rate-hz", "100", "--option", "horizon=4", "--format", "c"],
    "mcu": ["mpc-osqp", "--input", "EM1", "--controller-rate-hz", "100", "--option", "horizon=4", "--format", "c",
            "--precision", "single", "--target", "mcu"],
}

#: One run of the wheel's python outside the checkout gathers every fact the tests below check (one
#: interpreter start and one import of the package instead of one per test): where the data files and
#: the export templates are loaded from, and `workbench control export` (the installed package's CLI
#: entry, ``workbench.cli.main.main``) run for each of ``_WHEEL_EXPORTS``.  The console script itself is
#: run by test_fit_with_the_paper_parameters_runs_outside_the_checkout.
_FACTS = """
import contextlib, io, json, sys
from importlib import resources
import workbench.data_files as d, workbench.human.parameter_files as p
import controllers.export.templates as t
from workbench.cli.main import main
exports, out = json.loads(sys.argv[1]), sys.argv[2]
status = {}
for case, args in exports.items():
    with contextlib.redirect_stdout(io.StringIO()):
        status[case] = main(["control", "export", *args, "--out", f"{out}/export-{case}"])
print(json.dumps({
    "data_dir": str(d.DATA_DIR),
    "data_names": sorted(f.name for f in d.DATA_DIR.iterdir() if f.name != "__pycache__"),
    "paper": str(p.PAPER_PARAMETER_FILE),
    "templates_file": t.__file__,
    "mcu_fields": sorted(t.fields("mpc_mcu.c.in")),
    "templates": sorted(f.name for f in resources.files("controllers.export.templates").iterdir()
                        if f.name.endswith(".in")),
    "export_status": status,
}))
"""


@pytest.fixture(scope="module")
def facts(installed):
    """The facts ``_FACTS`` prints, run once by the venv's python in the run folder."""
    py, _, run = installed
    proc = subprocess.run([str(py), "-c", _FACTS, json.dumps(_WHEEL_EXPORTS), str(run)],
                          capture_output=True, text=True, cwd=run, env=_env())
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_data_files_come_from_the_installed_package(installed, facts):
    py = installed[0]
    data_dir, names, paper = facts["data_dir"], facts["data_names"], facts["paper"]
    venv = str(py.parent.parent)
    assert data_dir.startswith(venv) and not data_dir.startswith(str(REPO))
    assert data_dir.endswith(os.path.join("site-packages", "workbench", "data"))
    # Every file of the checkout's data/ folder (the one copy) is in the wheel.
    expected = sorted(f.name for f in (REPO / "data").iterdir() if f.name != "__pycache__")
    assert names == expected
    assert Path(paper).read_bytes() == (REPO / "data" / "gan2013_table3.toml").read_bytes()


def test_fit_with_the_paper_parameters_runs_outside_the_checkout(installed, paper_file):
    _, workbench, run = installed
    proc = subprocess.run([str(workbench), "fit", "--axis", "vertical", "--params", "paper", "--json", "-"],
                          capture_output=True, text=True, cwd=run, env=_env())
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    # The installed copy evaluates the same Table 3 set as the checkout.
    from workbench.fitting.identification import evaluate

    expected = evaluate("vertical", paper_file.vertical).as_dict()
    assert data["gof"]["stht_mag"] == pytest.approx(expected["stht_mag"], abs=1e-12)
    assert data["parameters"]["k41"] == 128198.6


def test_export_templates_ship_in_the_wheel(installed, facts):
    """The MCU MPC's C template (controllers/export/templates, package data) renders from the wheel."""
    py = installed[0]
    path, names = facts["templates_file"], facts["mcu_fields"]
    assert path.startswith(str(py.parent.parent)) and {"NX", "ARRAYS", "GUARD"} <= set(names)


def test_every_export_template_ships_and_exports_from_the_wheel(installed, facts, tmp_path):
    """Every file of controllers/export/templates is in the wheel, and C exported by the installed
    `workbench control export` (three exports that use all of them) is the checkout's, file for file."""
    from workbench.cli.main import main

    _, workbench, run = installed
    shipped = sorted(p.name for p in (REPO / "controllers" / "export" / "templates").glob("*.in"))
    assert facts["templates"] == shipped and "linear.c.in" in shipped and "mpc.c.in" in shipped
    for case, args in _WHEEL_EXPORTS.items():
        wheel_out, here_out = run / f"export-{case}", tmp_path / case
        assert facts["export_status"][case] == 0, case
        assert main(["control", "export", *args, "--out", str(here_out)]) == 0
        names = sorted(p.name for p in here_out.iterdir())
        assert sorted(p.name for p in wheel_out.iterdir()) == names and "seat_controller.c" in names
        for name in names:
            assert (wheel_out / name).read_text() == (here_out / name).read_text(), (case, name)
