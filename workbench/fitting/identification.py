"""The identification pipeline: targets + model + fit, per axis.

This ties the paper's data, the models and :mod:`workbench.fitting.fit` together
so the CLI and the studies make one call: :func:`identify` fits an axis with
the project's default settings, :func:`evaluate` scores a given parameter set,
and :func:`comparison_rows` lists the published models beside it.
"""

from __future__ import annotations

from dataclasses import replace

from workbench.human.biodynamics import BiodynamicResponse
from workbench.errors import InputError
from workbench.fitting.fit import (
    FitResult,
    FitSettings,
    fit,
    fore_aft_extended_problem,
    fore_aft_problem,
    vertical_problem,
)
from workbench.fitting.goodness_of_fit import CURVES, GoodnessOfFit, goodness_of_fit
from workbench.human.fore_aft import fore_aft_response
from workbench.human.fore_aft_extended import extended_response
from workbench.human.vertical import vertical_response
from workbench.human.wan_schimmels import wan_schimmels_response
from workbench.human.parameter_files import (
    DEFAULT_PARAMETER_FILE,
    WAN_SCHIMMELS_PARAMETER_FILE,
    ParameterFile,
    load_parameter_file,
    resolve_parameter_file,
)
from workbench.human.parameters import MASS_SYMBOLS
from workbench.fitting.targets import BiodynamicTargets, paper_targets

__all__ = [
    "AXES",
    "SECTION_OF_AXIS",
    "PAPER_REPORTED_GOF",
    "FORE_AFT_FLOOR_GAIN",
    "default_settings",
    "model_response",
    "evaluate",
    "identify",
    "shared_masses",
    "comparison_rows",
]

#: Axes the CLI and the fit know, with the target table each is fitted to.
AXES: dict[str, str] = {"vertical": "vertical", "fore-aft": "fore-aft", "fore-aft-extended": "fore-aft"}

#: Parameter-file section of each axis's model.
SECTION_OF_AXIS: dict[str, str] = {
    "vertical": "vertical",
    "fore-aft": "fore_aft",
    "fore-aft-extended": "fore_aft_extended",
}

#: GOF figures the paper reports in its section 6 (fractions).  It reports no
#: fore-and-aft STHT or DPMI figure.
PAPER_REPORTED_GOF: dict[str, dict[str, float]] = {
    "vertical": {"stht_mag": 0.9084, "stht_phase": 0.8271, "dpmi_mag": 0.8133,
                 "dpmi_phase": 0.7833, "apm_mag": 0.8780, "apm_phase": 0.8685},
    "fore-aft": {"apm_mag": 0.9199, "apm_phase": 0.8133},
}

#: Points the default vertical fit aims above each reported figure.
VERTICAL_MARGIN = 0.03

#: Share of Table 3's error ``1 - GOF`` that the default fore-and-aft fit must
#: remove on every curve (the floors of ``FitSettings.floor_reference``): the
#: fit maximises the mean, and this keeps it from buying the mean with a curve
#: barely above Table 3's (on Table 2 the DPMI phase, whose data contradict the
#: APM phase; see ``workbench.fitting.limits``).  5 % keeps every curve of the
#: paper's Table 2 fit above the previous default's worst, 0.5814.
FORE_AFT_FLOOR_GAIN = 0.05


def _check_axis(axis: str) -> str:
    if axis not in AXES:
        raise InputError(f"unknown axis '{axis}' (expected one of {', '.join(AXES)})")
    return axis


def model_response(axis: str, params, frequency_hz) -> BiodynamicResponse:
    """STHT, DPMI and APM of the axis's model for ``params``."""
    _check_axis(axis)
    if axis == "vertical":
        return vertical_response(params, frequency_hz)
    if axis == "fore-aft":
        return fore_aft_response(params, frequency_hz)
    return extended_response(params, frequency_hz)


def evaluate(axis: str, params, targets: BiodynamicTargets | None = None) -> GoodnessOfFit:
    """GOF of ``params`` on the axis's targets (the paper's table by default)."""
    targets = targets or paper_targets(AXES[_check_axis(axis)])
    return goodness_of_fit(model_response(axis, params, targets.frequency_hz), targets)


def default_settings(axis: str) -> FitSettings:
    """The project's default fit settings for an axis, and why.

    - vertical: the p = 16 norm, each curve's error measured against the paper's
      reported figure plus 3 points, so the fit lifts whichever curve is furthest
      behind that mark;
    - fore-aft: the mean of the six GOFs (p = 1), with every curve held above
      the GOF of the paper's own Table 3 model on the fitted targets (the
      paper's reported fore-and-aft figures are not reproducible), by
      :data:`FORE_AFT_FLOOR_GAIN` of Table 3's error.  Measuring each curve's
      error against Table 3's instead (the previous default, p = 8) maximises
      the smallest improvement over Table 3; Table 3's STHT is so poor (43 %)
      that its errors came cheap, and that fit gave away 26 points of STHT
      magnitude for a few on the APM;
    - fore-aft-extended: the plain sum of squares (p = 2).  Table 2's DPMI and APM
      phases contradict each other (a model has DPMI = jw APM, the data do not),
      so the two phase curves cannot both be lifted; the mean of the six GOFs is
      what the extended model is judged by (see ``workbench.fitting.limits``).
    """
    _check_axis(axis)
    if axis == "vertical":
        reported = PAPER_REPORTED_GOF["vertical"]
        return FitSettings(norm_order=16.0, n_candidates=6000, n_starts=24, n_refine=6,
                           reference_gof={c: reported[c] + VERTICAL_MARGIN for c in CURVES})
    if axis == "fore-aft":
        table3 = resolve_parameter_file("paper").fore_aft
        return FitSettings(norm_order=1.0, floor_reference=table3, floor_gain=FORE_AFT_FLOOR_GAIN)
    return FitSettings(norm_order=2.0, n_candidates=6000, n_starts=16)


def shared_masses(source: ParameterFile | None = None) -> list[float]:
    """The masses m1..m5 the fore-and-aft fits use: the vertical set's.

    By default they are the project's fitted vertical masses (the paper also
    shares its vertical masses with its fore-and-aft model).
    """
    source = source or load_parameter_file(DEFAULT_PARAMETER_FILE)
    vertical = source.require("vertical")
    return [getattr(vertical, m) for m in MASS_SYMBOLS]


def identify(axis: str, *, settings: FitSettings | None = None, masses_kg=None,
             targets: BiodynamicTargets | None = None, progress: bool = True) -> FitResult:
    """Fit the axis's model with the default (or given) settings.

    Parameters
    ----------
    axis : {'vertical', 'fore-aft', 'fore-aft-extended'}
    settings : FitSettings, optional
        Defaults to :func:`default_settings`.
    masses_kg : sequence of 5 floats, optional
        Fore-and-aft models only; defaults to :func:`shared_masses`.
    targets : BiodynamicTargets, optional
        Defaults to the paper's table for the axis.
    progress : bool
        Progress bar over the multi-start.
    """
    _check_axis(axis)
    targets = targets or paper_targets(AXES[axis])
    settings = replace(settings or default_settings(axis), progress=progress)
    if axis == "vertical":
        return fit(vertical_problem(targets), settings)
    masses = shared_masses() if masses_kg is None else list(masses_kg)
    if axis == "fore-aft":
        return fit(fore_aft_problem(targets, masses), settings)
    return fit(fore_aft_extended_problem(targets, masses), settings)


def comparison_rows(axis: str, targets: BiodynamicTargets | None = None
                    ) -> dict[str, GoodnessOfFit | dict[str, float]]:
    """Published models on the axis's targets: label -> GOF (or reported figures).

    Rows: the paper's reported figures (only on the paper's own tables), the
    paper's Table 3 evaluated here, and for the vertical axis Wan & Schimmels'
    4-DOF model.
    """
    _check_axis(axis)
    rows: dict[str, GoodnessOfFit | dict[str, float]] = {}
    reported = PAPER_REPORTED_GOF.get(AXES[axis])
    if reported and axis != "fore-aft-extended" and targets is None:
        rows["paper (reported)"] = reported
    targets = targets or paper_targets(AXES[axis])
    paper = resolve_parameter_file("paper")
    table3 = paper.vertical if axis == "vertical" else paper.fore_aft
    rows["paper Table 3"] = evaluate("vertical" if axis == "vertical" else "fore-aft", table3, targets)
    if axis == "vertical":
        ws = load_parameter_file(WAN_SCHIMMELS_PARAMETER_FILE).require("wan_schimmels")
        rows["Wan & Schimmels 4-DOF"] = goodness_of_fit(wan_schimmels_response(ws, targets.frequency_hz), targets)
    return rows

