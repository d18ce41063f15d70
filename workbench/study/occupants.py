"""The study's occupants: parameter sets resolved from files, and Monte Carlo populations.

An occupant is a parameter set of the Gan, Hillis & Darling model for the
study's axis (``default``, ``paper`` or a file written by ``workbench fit
--out``) or the Wan & Schimmels 4-DOF vertical model (``wan_schimmels``, or a
file whose only model section is ``[wan_schimmels]``).  Controllers are
designed on Gan, Hillis & Darling occupants only (the design context takes
that model); a Wan & Schimmels occupant is run with controllers designed on
another one (``design_on``).

Monte Carlo population: the total mass is drawn uniformly in the given range;
every mass of the base set is scaled by ``M / M_base`` and so is every
stiffness and damping, which keeps the natural frequencies and damping ratios
(the apparent mass per kilogram) of the base set; then each stiffness and
damping is multiplied by its own log-normal factor ``exp(N(0, scatter²))``.
Geometry (``ln``) is not scattered.  The draws are seeded and made in the
parent process, so every executor runs the same occupants.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.errors import InputError
from workbench.human.parameter_files import (DEFAULT_PARAMETER_FILE, PAPER_PARAMETER_FILE,
                                             WAN_SCHIMMELS_PARAMETER_FILE, load_parameter_file)
from workbench.human.parameters import MASS_SYMBOLS, ForeAftParameters, VerticalParameters
from workbench.human.wan_schimmels import WanSchimmelsParameters

__all__ = [
    "Occupant",
    "draw_population",
    "resolve_occupants",
]

_PRESETS = {"default": DEFAULT_PARAMETER_FILE, "paper": PAPER_PARAMETER_FILE,
            "wan_schimmels": WAN_SCHIMMELS_PARAMETER_FILE}


@dataclass(frozen=True)
class Occupant:
    """One resolved occupant."""

    name: str
    """Label in the cases and the report."""
    model: str
    """``"gan"`` (Gan, Hillis & Darling) or ``"wan_schimmels"``."""
    parameters: object
    """``VerticalParameters``, ``ForeAftParameters`` or ``WanSchimmelsParameters``."""
    design_on: str
    """Name of the occupant the controllers are designed on (itself by default)."""
    source: str
    """Where the set came from (preset name and file, or the Monte Carlo draw)."""
    sha256: str
    """SHA-256 of the parameter file ('' for a drawn occupant)."""
    nominal: bool = True
    """False for a Monte Carlo draw (not plotted in the Bode figures)."""

    @property
    def total_mass_kg(self) -> float:
        """Sum of the model's masses, kg."""
        p = self.parameters
        return float(sum(v for k, v in p.as_dict().items() if k.startswith("m") and k[1:].isdigit()))


def _file_of(spec: str, folder: Path) -> Path:
    if spec in _PRESETS:
        return _PRESETS[spec]
    path = Path(spec)
    return path if path.is_absolute() else folder / path


def resolve_occupants(specs, axis: str, folder: Path, study_path: str) -> list[Occupant]:
    """Read every occupant's parameter file.

    Parameters
    ----------
    specs : sequence of OccupantSpec
    axis : {'vertical', 'fore-aft'}
    folder : Path
        Relative file names start here (the study file's folder).
    study_path : str
        For messages.

    Returns
    -------
    list of Occupant

    Raises
    ------
    InputError
        A missing or bad parameter file, a file without the axis's section,
        a Wan & Schimmels occupant on the fore-and-aft axis or one that the
        controllers would be designed on.
    """
    section = "vertical" if axis == "vertical" else "fore_aft"
    out = []
    for spec in specs:
        path = _file_of(spec.parameters, folder)
        if not path.is_file():
            raise InputError(f"{study_path}: occupant '{spec.name}': parameter file {path} not found")
        pf = load_parameter_file(path)
        if section in pf.sets:
            model, params = "gan", pf.sets[section]
        elif "wan_schimmels" in pf.sets and axis == "vertical":
            model, params = "wan_schimmels", pf.sets["wan_schimmels"]
        else:
            raise InputError(f"{study_path}: occupant '{spec.name}': {path} has no [{section}] section")
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        out.append(Occupant(spec.name, model, params, spec.design_on or spec.name,
                            f"{spec.parameters} ({path})", digest))
    by_name = {o.name: o for o in out}
    for o in out:
        if by_name[o.design_on].model != "gan":
            raise InputError(f"{study_path}: occupant '{o.name}': controllers cannot be designed on "
                             f"'{o.design_on}' (a Wan & Schimmels model); design on a Gan, Hillis & Darling set")
    return out


def _scaled(params, factor: float, scatter: np.ndarray | None):
    values = params.as_dict()
    out = {}
    i = 0
    for key, value in values.items():
        if key in MASS_SYMBOLS:
            out[key] = value * factor
        elif key[0] in "kc":
            out[key] = value * factor * (1.0 if scatter is None else float(scatter[i]))
            i += 1
        else:
            out[key] = value
    return type(params)(**out)


def draw_population(base: Occupant, spec) -> list[Occupant]:
    """The Monte Carlo occupants around ``base`` (method in the module docstring).

    Parameters
    ----------
    base : Occupant
        A Gan, Hillis & Darling occupant.
    spec : MonteCarloSpec

    Returns
    -------
    list of Occupant
        ``spec.count`` occupants named ``<base>-mc000`` ..., designed on ``base``.
    """
    if base.model != "gan" or not isinstance(base.parameters, (VerticalParameters, ForeAftParameters)):
        raise InputError(f"monte_carlo: base occupant '{base.name}' must be a Gan, Hillis & Darling set")
    rng = np.random.default_rng(spec.seed)
    lo, hi = spec.mass_range_kg
    masses = rng.uniform(lo, hi, spec.count)
    n_kc = sum(1 for k in base.parameters.as_dict() if k[0] in "kc")
    factors = np.exp(rng.normal(0.0, spec.scatter, (spec.count, n_kc))) if spec.scatter > 0 else None
    base_mass = base.total_mass_kg
    width = max(3, len(str(spec.count - 1)))
    out = []
    for i, mass in enumerate(masses):
        params = _scaled(base.parameters, mass / base_mass, None if factors is None else factors[i])
        out.append(Occupant(f"{base.name}-mc{i:0{width}d}", "gan", params, base.name,
                            f"Monte Carlo draw {i} around '{base.name}' (mass {mass:.2f} kg, "
                            f"scatter {spec.scatter:g}, seed {spec.seed})", "", nominal=False))
    return out
