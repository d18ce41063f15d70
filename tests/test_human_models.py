"""The human models against independent computations and physical limits."""

from __future__ import annotations

from dataclasses import replace

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from conftest import extended_parameters, fore_aft_parameters, vertical_parameters
from workbench.errors import InputError
from workbench.human.fore_aft import fore_aft_matrices, fore_aft_response, fore_aft_state_space
from workbench.human.fore_aft_extended import extended_response, extended_state_space
from workbench.human.vertical import solve_matrix_form, vertical_matrices, vertical_response, vertical_state_space

FREQ = np.geomspace(0.1, 100.0, 60)


def _rel(a, b):
    return np.max(np.abs(a - b) / np.abs(b))


def test_vertical_matrices_are_eq1_as_printed(paper_file):
    p = paper_file.vertical
    M, C, K = vertical_matrices(p)
    assert np.allclose(M, np.diag([10.0, 9.2, 8.0, 20.3, 5.6]))
    # Row 4 of Eq. 1: [-c41, -c4, -c3, c3 + c4 + c41 + c5, -c5].
    assert np.allclose(C[3], [-p.c41, -p.c4, -p.c3, p.c3 + p.c4 + p.c41 + p.c5, -p.c5])
    assert np.allclose(K[0], [p.k1 + p.k2 + p.k41, -p.k2, 0, -p.k41, 0])
    assert np.allclose(K, K.T) and np.allclose(C, C.T)


@given(vertical_parameters())
def test_vertical_closed_form_equals_matrix_solve(p):
    # Two independent computations of Eq. 4; round-off of a 5x5 solve is ~1e-13.
    a, b = vertical_response(p, FREQ), solve_matrix_form(p, FREQ)
    for fn in ("stht", "dpmi", "apm"):
        assert _rel(a.function(fn), b.function(fn)) < 1e-9


@given(vertical_parameters())
def test_vertical_state_space_equals_direct(p):
    sys = vertical_state_space(p, input_form="acceleration")
    H = control.frequency_response(sys, 2 * np.pi * FREQ).complex
    direct = vertical_response(p, FREQ)
    out = sys.output_labels
    assert _rel(H[out.index("head_acc"), 0], direct.stht) < 1e-9
    assert _rel(H[out.index("body_force"), 0], direct.apm) < 1e-9


@given(fore_aft_parameters())
def test_fore_aft_state_space_equals_direct(p):
    sys = fore_aft_state_space(p, input_form="acceleration")
    H = control.frequency_response(sys, 2 * np.pi * FREQ).complex
    direct = fore_aft_response(p, FREQ)
    assert _rel(H[0, 0], direct.stht) < 1e-9
    assert _rel(H[1, 0], direct.apm) < 1e-9


@pytest.mark.parametrize("form", ["motion", "relative"])
def test_other_input_forms_give_the_same_biodynamics(paper_file, form):
    """Motion form driven by z0 = -a/w^2, z0' = a/(jw); relative form on a rigid seat."""
    w = 2 * np.pi * FREQ
    for builder, response, p in ((vertical_state_space, vertical_response, paper_file.vertical),
                                 (fore_aft_state_space, fore_aft_response, paper_file.fore_aft)):
        H = control.frequency_response(builder(p, input_form=form), w).complex
        if form == "motion":
            head = H[0, 0] * (-1 / w**2) + H[0, 1] / (1j * w)
            force = H[1, 0] * (-1 / w**2) + H[1, 1] / (1j * w)
        else:
            head, force = H[0, 2], H[1, 2]
        direct = response(p, FREQ)
        assert _rel(head, direct.stht) < 1e-9
        assert _rel(force, direct.apm) < 1e-9


@given(vertical_parameters())
def test_vertical_low_frequency_limits(p):
    # At 1e-5 Hz the first-order terms are w*c/k <= 6e-4 of the limit for these ranges.
    r = vertical_response(p, [1e-5])
    assert abs(abs(r.apm[0]) - p.total_mass_kg) / p.total_mass_kg < 2e-3
    assert abs(r.stht[0] - 1.0) < 2e-3


@given(fore_aft_parameters())
def test_fore_aft_low_frequency_limits(p):
    r = fore_aft_response(p, [1e-5])
    assert abs(abs(r.apm[0]) - p.total_mass_kg) / p.total_mass_kg < 2e-3
    assert abs(r.stht[0] - 1.0) < 2e-3


@given(vertical_parameters())
def test_vertical_dpmi_is_jw_apm_and_passive(p):
    r = vertical_response(p, FREQ)
    assert _rel(r.dpmi, 1j * 2 * np.pi * FREQ * r.apm) < 1e-12
    # A passive body absorbs power: Re(DPMI) >= 0, up to round-off.
    assert np.all(r.dpmi.real >= -1e-9 * np.abs(r.dpmi))


@given(fore_aft_parameters())
def test_fore_aft_passive(p):
    r = fore_aft_response(p, FREQ)
    assert np.all(r.dpmi.real >= -1e-9 * np.abs(r.dpmi))


@given(vertical_parameters())
def test_vertical_stable_for_positive_parameters(p):
    assert np.max(np.linalg.eigvals(vertical_state_space(p).A).real) < 0


@given(fore_aft_parameters())
def test_fore_aft_stable_when_the_head_stands(p):
    assert np.max(np.linalg.eigvals(fore_aft_state_space(p).A).real) < 0


def test_batch_of_10000_equals_single_evaluations(paper_file):
    rng = np.random.default_rng(1)
    base = paper_file.vertical.as_vector()
    batch = base * np.exp(rng.normal(0, 0.3, (10_000, base.size)))
    r = vertical_response(batch, FREQ)
    assert r.stht.shape == (10_000, FREQ.size)
    for i in (0, 4321, 9999):
        single = vertical_response(batch[i], FREQ)
        assert _rel(r.apm[i], single.apm) < 1e-13
    # Batches of any shape broadcast.
    assert vertical_response(batch.reshape(100, 100, -1), FREQ).dpmi.shape == (100, 100, FREQ.size)


def test_gravity_sign_options(paper_file):
    p = paper_file.fore_aft
    _, _, K_inv = fore_aft_matrices(p, gravity="inverted")
    _, _, K_eq6 = fore_aft_matrices(p, gravity="as_printed_eq6")
    # The two readings differ by 2 m5 g ln on the neck's stiffness.
    assert K_eq6[1, 1] - K_inv[1, 1] == pytest.approx(2 * 5.6 * 9.80665 * 0.19)


def test_extended_model_reduces_to_the_paper_model(paper_file):
    """Pelvis locked to the upper body (ku huge) and no pan contact: the 2-DOF model."""
    from workbench.human.fore_aft_extended import ExtendedForeAftParameters

    p = paper_file.fore_aft
    ext = ExtendedForeAftParameters(cp=1e-9, kp=1e-9, cu=1e-3, ku=1e12, cb=p.cb, kb=p.kb, ct=p.ct, kt=p.kt,
                                    ln=p.ln, **{m: getattr(p, m) for m in ("m1", "m2", "m3", "m4", "m5")})
    f = np.geomspace(0.5, 20, 30)
    a, b = extended_response(ext, f), fore_aft_response(p, f)
    # The residual pan and lumbar elements perturb the result by ~1e-9 relative.
    for fn in ("stht", "apm"):
        assert _rel(a.function(fn), b.function(fn)) < 1e-6
    H = control.frequency_response(extended_state_space(ext, input_form="acceleration"), 2 * np.pi * f).complex
    assert _rel(H[0, 0], a.stht) < 1e-6


@given(extended_parameters())
def test_extended_model_physics(p):
    """Low-frequency limits, DPMI = jw APM, passivity, stability, state space == direct."""
    r = extended_response(p, FREQ)
    assert _rel(r.dpmi, 1j * 2 * np.pi * FREQ * r.apm) < 1e-12
    assert np.all(r.dpmi.real >= -1e-9 * np.abs(r.dpmi))
    low = extended_response(p, [1e-5])
    assert abs(abs(low.apm[0]) - p.total_mass_kg) / p.total_mass_kg < 2e-3
    assert abs(low.stht[0] - 1.0) < 2e-3
    sys = extended_state_space(p, input_form="acceleration")
    H = control.frequency_response(sys, 2 * np.pi * FREQ).complex
    assert _rel(H[0, 0], r.stht) < 1e-9 and _rel(H[1, 0], r.apm) < 1e-9
    assert np.max(np.linalg.eigvals(extended_state_space(p).A).real) < 0


def test_wan_schimmels_model(paper_file):
    """The comparison model: its total mass at low frequency, DPMI = jw APM, passive."""
    from workbench.human.wan_schimmels import wan_schimmels_response
    from workbench.human.parameter_files import WAN_SCHIMMELS_PARAMETER_FILE, load_parameter_file

    p = load_parameter_file(WAN_SCHIMMELS_PARAMETER_FILE).require("wan_schimmels")
    assert p.total_mass_kg == pytest.approx(60.67)
    r = wan_schimmels_response(p, np.concatenate([[1e-3], FREQ]))
    assert abs(r.apm[0]) == pytest.approx(60.67, rel=1e-4)  # w c / k < 3e-4 at 1 mHz
    assert _rel(r.dpmi, 1j * 2 * np.pi * r.frequency_hz * r.apm) < 1e-12
    assert np.all(r.dpmi.real >= -1e-9 * np.abs(r.dpmi))


@pytest.mark.parametrize("frequency_hz", [[], [[1.0, 2.0]], [1.0, 0.0], [1.0, -2.0], [1.0, np.nan], [np.inf]])
@pytest.mark.parametrize("model, which", [
    ("vertical", "vertical model"),
    ("fore_aft", "fore-and-aft model"),
    ("extended", "extended fore-and-aft model"),
])
def test_bad_frequency_vectors_are_input_errors(paper_file, default_file, frequency_hz, model, which):
    """Each response refuses an empty, 2-D, non-positive or non-finite grid, naming the model."""
    call = {
        "vertical": lambda f: vertical_response(paper_file.vertical, f),
        "fore_aft": lambda f: fore_aft_response(paper_file.fore_aft, f),
        "extended": lambda f: extended_response(default_file.sets["fore_aft_extended"], f),
    }[model]
    with pytest.raises(InputError, match=f"^{which}: frequency_hz must be a 1-D array of finite positive"):
        call(frequency_hz)


@given(fore_aft_parameters(), st.floats(0.5, 2.0))
def test_fore_aft_depends_on_the_neck_only_through_two_combinations(p, a):
    """With phi = ln theta (the head's translation), Eqs. 5-6 involve kt, ct and ln only as
    kt/ln^2 - m5 g/ln and ct/ln^2: scaling ln by ``a`` with those two held gives the same
    STHT, DPMI and APM, so the fit cannot identify ln (README, fore-and-aft fit)."""
    g = 9.80665
    ln = a * p.ln
    k_head = p.kt / p.ln**2 - p.m5 * g / p.ln
    q = replace(p, ln=ln, kt=(k_head + p.m5 * g / ln) * ln**2, ct=p.ct * a**2)
    r, s = fore_aft_response(p, FREQ), fore_aft_response(q, FREQ)
    for fn in ("stht", "dpmi", "apm"):
        assert _rel(s.function(fn), r.function(fn)) < 1e-9
