"""An MPC's export contract (issue 24): MpcController.export_data() (controllers.mpc.MpcExportData) is the
controller's own design, CasadiQpMpc.conic_form() and OsqpMpc.active_set_tables() satisfy their
documented definitions (checked against independent computations), and the export modules read nothing
private of another object."""

from __future__ import annotations

import ast
import dataclasses
import inspect
from pathlib import Path

import numpy as np
import pytest

from controllers.mpc import ActiveSetTables, ConicQp, MpcExportData
from controllers.mpc_casadi import CasadiQpMpc
from controllers.mpc_osqp import design_mpc_osqp
from workbench.seat.design_context import DesignContext

EXPORT = Path(__file__).resolve().parent.parent / "controllers" / "export"


@pytest.fixture(scope="module")
def mpc():
    # 100 Hz, N = 6, a slew limit (so the slew rows and u_-1 entries exist), with the end-stop guard.
    return design_mpc_osqp(DesignContext(controller_rate_hz=100.0), horizon=6, slew_limit_n_per_s=2e4)


@pytest.fixture(scope="module")
def data(mpc):
    return mpc.export_data()


def test_is_the_controllers_design(mpc, data):
    d = mpc.design
    assert data.name == mpc.name and data.measurement_names == tuple(mpc.measurement_names)
    assert data.sample_time_s == mpc.sample_time_s == 0.01
    assert data.qp is mpc.qp and data.guard is mpc.guard and data.guard is not None
    np.testing.assert_array_equal(data.ad, d.sampled.ad)
    np.testing.assert_array_equal(data.bd, d.sampled.bd[:, 0])
    np.testing.assert_array_equal(data.filter_gain, d.filter_gain)
    np.testing.assert_array_equal(data.cm, d.cm)
    np.testing.assert_array_equal(data.dm, d.dm[:, 0])
    # The limits in N: the context's 1 kN, and 2e4 N/s over one 0.01 s sample.
    assert data.force_limit_n == pytest.approx(1000.0, rel=1e-15)
    assert data.slew_limit_n_per_step == pytest.approx(200.0, rel=1e-12)
    assert data.horizon == 6 and data.n_states == d.sampled.ad.shape[0]
    # The filter step as the Python MPC runs it, from the data alone.
    y = np.array([0.3, -0.2, 0.004])
    x0 = np.zeros(data.n_states) + data.filter_gain @ (y - data.dm * 0.0)
    np.testing.assert_allclose(mpc.estimate(y), x0, rtol=1e-14, atol=1e-300)


def test_is_frozen(data):
    with pytest.raises(dataclasses.FrozenInstanceError):
        data.name = "x"


def test_conic_form_and_active_set_tables_meet_their_definitions(mpc, data):
    qp, t = data.qp, mpc.active_set_tables()
    c = CasadiQpMpc(mpc.design, mpc.qp, mpc.options, solver="daqp").conic_form()
    N, nz = data.horizon, data.horizon + 1
    assert c.solver == "daqp" and c.rows.shape == (3 * N, nz) and t.rows.shape == (4 * N + 1, nz)
    # The stroke and slew rows are the same rows in both forms (osqp's after its force bounds and e' >= 0).
    np.testing.assert_array_equal(t.rows[N + 1:], c.rows)
    np.testing.assert_array_equal(c.lbx, [-qp.u_max] * N + [0.0])
    np.testing.assert_array_equal(c.ubx, [qp.u_max] * N + [np.inf])
    hinv = np.linalg.inv(qp.h)
    np.testing.assert_allclose(t.hinv_at, hinv @ t.rows.T, rtol=1e-9, atol=1e-12 * np.abs(t.hinv_at).max())
    np.testing.assert_allclose(t.gram, t.rows @ hinv @ t.rows.T, rtol=1e-9, atol=1e-12 * np.abs(t.gram).max())
    # v = [u - A z*; A z* - l] at the unconstrained z* = -H^-1 (Fx X0 + g0), from the QP's own bounds.
    rng = np.random.default_rng(4)
    x0, u_prev = rng.normal(scale=1e-3, size=data.n_states), 0.07
    zs = -hinv @ (qp.fx @ x0 + qp.g0)
    gx0 = qp.gx @ x0
    first = np.eye(N)[0] * u_prev
    hi = np.concatenate([np.full(N, qp.u_max), [np.inf], 1 - gx0, 1 + gx0, qp.slew_max + first])
    lo = np.concatenate([np.full(N, -qp.u_max), [0.0], np.full(2 * N, -np.inf), -qp.slew_max + first])
    az = t.rows @ zs
    v_ref = np.concatenate([hi - az, az - lo])
    v = t.v_x @ x0 + t.v_0
    v[list(t.slew_entries)] += [u_prev, -u_prev]
    assert np.array_equal(t.bounded, np.isfinite(v_ref))
    np.testing.assert_allclose(v[t.bounded], v_ref[t.bounded], rtol=0, atol=1e-12)
    np.testing.assert_allclose(t.z_free_0, -hinv @ qp.g0, rtol=1e-12, atol=1e-15)
    assert t.slack_entry == t.rows.shape[0] + N and t.sign[t.slack_entry] == -1.0
    # The conic function solves the QP: at a state near rest nothing binds, and z is the free optimum.
    out = np.asarray(c.function(x0 * 1e-3, 0.0)).ravel()
    np.testing.assert_allclose(out[:N], -np.linalg.solve(qp.h[:N, :N], qp.fx[:N] @ (x0 * 1e-3)), rtol=1e-6,
                               atol=1e-9)


@pytest.mark.parametrize("cls", [MpcExportData, ConicQp, ActiveSetTables])
def test_every_field_has_a_docstring(cls):
    tree = ast.parse(inspect.getsource(cls))
    body = tree.body[0].body
    documented = {stmt.target.id for stmt, nxt in zip(body, body[1:]) if isinstance(stmt, ast.AnnAssign)
                  and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                  and isinstance(nxt.value.value, str) and nxt.value.value.strip()}
    assert documented == {f.name for f in dataclasses.fields(cls)}


def _private_reads(path: Path) -> list[str]:
    """``obj._name`` reads in a module whose chain does not start at ``self`` (dunders allowed)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            root = node.value
            while isinstance(root, ast.Attribute):
                root = root.value
            if not (isinstance(root, ast.Name) and root.id == "self"):
                out.append(f"{path.name}:{node.lineno}: .{node.attr}")
    return out


def test_the_export_reads_no_private_attribute(tmp_path):
    found = [hit for path in sorted(EXPORT.glob("*.py")) for hit in _private_reads(path)]
    assert found == []
    # The check sees a read through another object (and not one through self).
    probe = tmp_path / "probe.py"
    probe.write_text("def f(ref, self):\n    return ref._gram, self._lib._name, ref.__class__\n")
    assert _private_reads(probe) == ["probe.py:2: ._gram"]
