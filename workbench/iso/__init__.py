"""ISO 2631-1 evaluation beside the pipeline: frequency weightings, aw, VDV, MTVV,
SEAT, comfort and exposure, the floor excitations (ISO 7096, ISO 8608, sines,
shocks) and ISO 2631-5:2018 (spinal dose, R, injury probability).  Standalone: builds on the shared modules only.
"""
from workbench.iso.weighting import WeightingParameters
from workbench.iso.weighting import WEIGHTINGS
from workbench.iso.weighting import WEIGHTING_NAMES
from workbench.iso.weighting import get_weighting
from workbench.iso.weighting import minimum_sample_rate_hz
from workbench.iso.weighting import weighting_sections
from workbench.iso.weighting import weighting_tf
from workbench.iso.weighting import weighting_ss
from workbench.iso.weighting import weighting_response
from workbench.iso.weighting import weighting_magnitude
from workbench.iso.weighting import WeightingFilter
from workbench.iso.weighting import design_weighting_filter
from workbench.iso.weighting import apply_weighting
from workbench.iso.weighting import one_third_octave_frequencies_hz
from workbench.iso.weighting import digital_weighting_error
from workbench.iso.evaluation import MTVV_RATIO_THRESHOLD
from workbench.iso.evaluation import VDV_RATIO_THRESHOLD
from workbench.iso.evaluation import CREST_FACTOR_THRESHOLD
from workbench.iso.evaluation import HEALTH_FACTORS
from workbench.iso.evaluation import EXPOSURE_ACTION_A8_MPS2
from workbench.iso.evaluation import EXPOSURE_LIMIT_A8_MPS2
from workbench.iso.evaluation import EXPOSURE_ACTION_VDV_MPS175
from workbench.iso.evaluation import EXPOSURE_LIMIT_VDV_MPS175
from workbench.iso.evaluation import COMFORT_RANGES_MPS2
from workbench.iso.evaluation import VibrationEvaluation
from workbench.iso.evaluation import SeatTransmissibility
from workbench.iso.evaluation import rms
from workbench.iso.evaluation import running_rms
from workbench.iso.evaluation import mtvv
from workbench.iso.evaluation import vibration_dose_value
from workbench.iso.evaluation import crest_factor
from workbench.iso.evaluation import health_factor
from workbench.iso.evaluation import vector_sum
from workbench.iso.evaluation import comfort_labels
from workbench.iso.evaluation import comfort_category
from workbench.iso.evaluation import daily_exposure_a8
from workbench.iso.evaluation import daily_exposure_vdv
from workbench.iso.evaluation import exposure_status
from workbench.iso.evaluation import evaluate_acceleration
from workbench.iso.evaluation import evaluate_weighted
from workbench.iso.evaluation import seat_effective_amplitude_transmissibility
from workbench.iso.excitation import Excitation
from workbench.iso.excitation import Iso7096Class
from workbench.iso.excitation import ISO7096_CLASSES
from workbench.iso.excitation import ISO8608_CLASSES_M3
from workbench.iso.excitation import QuarterCarParameters
from workbench.iso.excitation import PsdCheck
from workbench.iso.excitation import iso7096_psd
from workbench.iso.excitation import iso7096_excitation
from workbench.iso.excitation import iso8608_displacement_psd
from workbench.iso.excitation import quarter_car_acceleration_response
from workbench.iso.excitation import iso8608_acceleration_psd
from workbench.iso.excitation import iso8608_excitation
from workbench.iso.excitation import random_excitation_from_psd
from workbench.iso.excitation import sine_excitation
from workbench.iso.excitation import swept_sine_excitation
from workbench.iso.excitation import half_sine_shock
from workbench.iso.excitation import bump_excitation
from workbench.iso.excitation import pothole_excitation
from workbench.iso.excitation import ShockEvent
from workbench.iso.excitation import shock_ride_excitation
from workbench.iso.excitation import psd_check
from workbench.iso.spine import SPINE_ZERO
from workbench.iso.spine import SPINE_POLES
from workbench.iso.spine import DOSE_FACTOR
from workbench.iso.spine import SEXES
from workbench.iso.spine import MZ_MPA_PER_MPS2
from workbench.iso.spine import STRENGTH_INTERCEPT_MPA
from workbench.iso.spine import STRENGTH_AGE_SLOPE_MPA_PER_Y
from workbench.iso.spine import GRAVITY_MPS2
from workbench.iso.spine import WEIBULL_COEFFICIENTS
from workbench.iso.spine import TABLE_C2_R
from workbench.iso.spine import ShockExposure
from workbench.iso.spine import DEFAULT_SHOCK_EXPOSURE
from workbench.iso.spine import SpinalEvaluation
from workbench.iso.spine import spine_response
from workbench.iso.spine import spinal_response
from workbench.iso.spine import positive_peaks
from workbench.iso.spine import acceleration_dose
from workbench.iso.spine import daily_dose
from workbench.iso.spine import daily_compressive_stress
from workbench.iso.spine import static_stress_mpa
from workbench.iso.spine import ultimate_strength_mpa
from workbench.iso.spine import check_shock_exposure
from workbench.iso.spine import r_factor
from workbench.iso.spine import injury_probability
from workbench.iso.spine import evaluate_spine

__all__ = [
    "WeightingParameters",
    "WEIGHTINGS",
    "WEIGHTING_NAMES",
    "get_weighting",
    "minimum_sample_rate_hz",
    "weighting_sections",
    "weighting_tf",
    "weighting_ss",
    "weighting_response",
    "weighting_magnitude",
    "WeightingFilter",
    "design_weighting_filter",
    "apply_weighting",
    "one_third_octave_frequencies_hz",
    "digital_weighting_error",
    "MTVV_RATIO_THRESHOLD",
    "VDV_RATIO_THRESHOLD",
    "CREST_FACTOR_THRESHOLD",
    "HEALTH_FACTORS",
    "EXPOSURE_ACTION_A8_MPS2",
    "EXPOSURE_LIMIT_A8_MPS2",
    "EXPOSURE_ACTION_VDV_MPS175",
    "EXPOSURE_LIMIT_VDV_MPS175",
    "COMFORT_RANGES_MPS2",
    "VibrationEvaluation",
    "SeatTransmissibility",
    "rms",
    "running_rms",
    "mtvv",
    "vibration_dose_value",
    "crest_factor",
    "health_factor",
    "vector_sum",
    "comfort_labels",
    "comfort_category",
    "daily_exposure_a8",
    "daily_exposure_vdv",
    "exposure_status",
    "evaluate_acceleration",
    "evaluate_weighted",
    "seat_effective_amplitude_transmissibility",
    "Excitation",
    "Iso7096Class",
    "ISO7096_CLASSES",
    "ISO8608_CLASSES_M3",
    "QuarterCarParameters",
    "PsdCheck",
    "iso7096_psd",
    "iso7096_excitation",
    "iso8608_displacement_psd",
    "quarter_car_acceleration_response",
    "iso8608_acceleration_psd",
    "iso8608_excitation",
    "random_excitation_from_psd",
    "sine_excitation",
    "swept_sine_excitation",
    "half_sine_shock",
    "bump_excitation",
    "pothole_excitation",
    "ShockEvent",
    "shock_ride_excitation",
    "psd_check",
    "SPINE_ZERO",
    "SPINE_POLES",
    "DOSE_FACTOR",
    "SEXES",
    "MZ_MPA_PER_MPS2",
    "STRENGTH_INTERCEPT_MPA",
    "STRENGTH_AGE_SLOPE_MPA_PER_Y",
    "GRAVITY_MPS2",
    "WEIBULL_COEFFICIENTS",
    "TABLE_C2_R",
    "ShockExposure",
    "DEFAULT_SHOCK_EXPOSURE",
    "SpinalEvaluation",
    "spine_response",
    "spinal_response",
    "positive_peaks",
    "acceleration_dose",
    "daily_dose",
    "daily_compressive_stress",
    "static_stress_mpa",
    "ultimate_strength_mpa",
    "check_shock_exposure",
    "r_factor",
    "injury_probability",
    "evaluate_spine",
]
