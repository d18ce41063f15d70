"""The study's occupants: parameter sets resolved from files, and Monte Carlo populations.

An occupant is a parameter set of the Gan, Hillis & Darling model for the
study's axis (``default``, ``paper`` or a file written by ``workbench fit
--out``) or the Wan & Schimmels 4-DOF vertical model (``wan_schimmels``, or a
file whose only model section is ``[wan_schimmels]``).  Controllers are
designed on Gan, Hillis & Darling occupants only (the design context takes
that model); a Wan & Schimmels occupant is run with controllers designed on
another one (``design_on``).

Body mass (one rule, :func:`scale_to_body_mass`): a person of body mass ``M``
is the base set with every mass, stiffness and damping multiplied by
``SEAT_SUPPORTED_SHARE * M / m_model`` (``m_model`` the sum of the base set's
masses).  The model's masses are the part of the body the seat carries, not
the whole body: Gan, Hillis & Darling (2013, section 3.3) take 73.6 % of the
body mass as the model's total mass for an erect seated posture with the feet
supported (73.6 % of their 75 kg body: 55.2 kg; the measurements they
synthesised are of subjects of 45-100 kg); the project's fitted set sums to
exactly that 55.2 kg.
Scaling the stiffnesses and dampings with the masses keeps the natural
frequencies and damping ratios (the apparent mass per kilogram) of the base
set.  A set's own body mass is ``m_model / SEAT_SUPPORTED_SHARE``
(:func:`body_mass_kg`; 75.0 kg for ``default``).  ``[[occupants]] mass_kg``,
the named ISO 10326-1 test persons and every Monte Carlo draw use this rule.

Monte Carlo population: the body mass is drawn uniformly in ``mass_range_kg``
and the base set scaled to it by the rule above; then each stiffness and
damping is multiplied by its own log-normal factor ``exp(N(0, scatter²))``.
Geometry (``ln``) is not scattered.  The draws are seeded and made in the
parent process, so every executor runs the same occupants.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.errors import InputError
from workbench.iso.spine import SEXES as SPINE_SEXES
from workbench.human.parameter_files import (DEFAULT_PARAMETER_FILE, PAPER_PARAMETER_FILE,
                                             WAN_SCHIMMELS_PARAMETER_FILE, load_parameter_file)
from workbench.human.parameters import MASS_SYMBOLS, ForeAftParameters, VerticalParameters
from workbench.human.wan_schimmels import WanSchimmelsParameters

__all__ = [
    "ISO10326_PERSONS",
    "OCCUPANT_NAMES",
    "SEAT_SUPPORTED_SHARE",
    "SEXES",
    "Occupant",
    "body_mass_kg",
    "draw_population",
    "model_mass_kg",
    "monte_carlo_names",
    "resolve_occupants",
    "scale_to_body_mass",
]

#: Share of the body mass the seat carries, erect posture, feet supported: the seated-human
#: model's total mass over the body mass (Gan, Hillis & Darling 2013, section 3.3: 73.6 %).
SEAT_SUPPORTED_SHARE = 0.736

_PRESETS = {"default": DEFAULT_PARAMETER_FILE, "paper": PAPER_PARAMETER_FILE,
            "wan_schimmels": WAN_SCHIMMELS_PARAMETER_FILE}

#: The ISO 10326-1 test persons: name -> (body mass range kg, the body mass the set is scaled to, kg).
#: The fitted set (``default``) scaled to the middle of the standard's range by the one rule.
ISO10326_PERSONS: dict[str, tuple[tuple[float, float], float]] = {
    "iso10326-light": ((52.0, 55.0), 53.5),
    "iso10326-heavy": ((98.0, 103.0), 100.5),
}

#: Every name ``[[occupants]] parameters`` takes besides a parameter file.
OCCUPANT_NAMES: tuple[str, ...] = tuple(_PRESETS) + tuple(ISO10326_PERSONS)

#: The values of ``[[occupants]] sex``: ISO 2631-5's (its mz, strength slope and Weibull coefficients).
SEXES: tuple[str, ...] = SPINE_SEXES


def model_mass_kg(parameters) -> float:
    """Sum of a parameter set's masses (``m1``, ``m2``, ...), kg.

    Parameters
    ----------
    parameters : VerticalParameters, ForeAftParameters or WanSchimmelsParameters

    Returns
    -------
    float
    """
    return float(sum(v for k, v in parameters.as_dict().items() if k.startswith("m") and k[1:].isdigit()))


def body_mass_kg(parameters) -> float:
    """The body mass a parameter set stands for: its model mass over :data:`SEAT_SUPPORTED_SHARE`, kg.

    Parameters
    ----------
    parameters : VerticalParameters, ForeAftParameters or WanSchimmelsParameters

    Returns
    -------
    float
        75.0 kg for the fitted ``default`` set (55.2 kg of model mass).
    """
    return model_mass_kg(parameters) / SEAT_SUPPORTED_SHARE


def scale_to_body_mass(parameters, body_mass_kg: float, scatter: np.ndarray | None = None):
    """A parameter set scaled to a person of ``body_mass_kg`` (the one rule of the module docstring).

    Parameters
    ----------
    parameters : VerticalParameters, ForeAftParameters or WanSchimmelsParameters
        The base set.
    body_mass_kg : float
        The person's body mass, kg (positive).
    scatter : ndarray, optional
        One factor per stiffness and damping (in the set's order), applied on top.

    Returns
    -------
    same type as ``parameters``
        Every mass, stiffness and damping times ``SEAT_SUPPORTED_SHARE * body_mass_kg / m_model``;
        its masses sum to ``SEAT_SUPPORTED_SHARE * body_mass_kg``.
    """
    if not (math.isfinite(body_mass_kg) and body_mass_kg > 0):
        raise InputError(f"body mass must be a positive number of kg, got {body_mass_kg!r}")
    return _scaled(parameters, SEAT_SUPPORTED_SHARE * body_mass_kg / model_mass_kg(parameters), scatter)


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
    sex: str = "male"
    """``"male"`` or ``"female"`` (``[[occupants]] sex``; ISO 2631-5 uses it)."""

    @property
    def total_mass_kg(self) -> float:
        """Sum of the model's masses (the part of the body the seat carries), kg."""
        return model_mass_kg(self.parameters)

    @property
    def body_mass_kg(self) -> float:
        """The person's body mass by the one rule (:func:`body_mass_kg`), kg."""
        return body_mass_kg(self.parameters)


def _file_of(spec: str, folder: Path) -> Path:
    if spec in _PRESETS:
        return _PRESETS[spec]
    if spec in ISO10326_PERSONS:
        return DEFAULT_PARAMETER_FILE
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
            raise InputError(f"{study_path}: occupant '{spec.name}': 'parameters' = {spec.parameters!r} is no "
                             f"named occupant ({', '.join(OCCUPANT_NAMES)}) and no parameter file "
                             f"({path} not found)")
        pf = load_parameter_file(path)
        if section in pf.sets:
            model, params = "gan", pf.sets[section]
        elif "wan_schimmels" in pf.sets and axis == "vertical":
            model, params = "wan_schimmels", pf.sets["wan_schimmels"]
        else:
            raise InputError(f"{study_path}: occupant '{spec.name}': {path} has no [{section}] section")
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        mass = spec.mass_kg
        if mass is None and spec.parameters in ISO10326_PERSONS:
            mass = ISO10326_PERSONS[spec.parameters][1]
        source = f"{spec.parameters} ({path})"
        if mass is not None:
            params = scale_to_body_mass(params, mass)
            source += f" scaled to {mass:g} kg body mass ({SEAT_SUPPORTED_SHARE * mass:.2f} kg on the seat)"
        out.append(Occupant(spec.name, model, params, spec.design_on or spec.name, source, digest,
                            sex=spec.sex))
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


def monte_carlo_names(base_name: str, count: int) -> list[str]:
    """The names of a ``[monte_carlo]`` population's draws: ``<base>-mc000`` ... (three digits at least).

    Parameters
    ----------
    base_name : str
    count : int

    Returns
    -------
    list of str
    """
    width = max(3, len(str(count - 1)))
    return [f"{base_name}-mc{i:0{width}d}" for i in range(count)]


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
    names = monte_carlo_names(base.name, spec.count)
    out = []
    for i, mass in enumerate(masses):
        params = scale_to_body_mass(base.parameters, float(mass), None if factors is None else factors[i])
        out.append(Occupant(names[i], "gan", params, base.name,
                            f"Monte Carlo draw {i} around '{base.name}' (body mass {mass:.2f} kg, "
                            f"scatter {spec.scatter:g}, seed {spec.seed})", "", nominal=False, sex=base.sex))
    return out
