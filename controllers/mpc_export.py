"""What an MPC's C export needs of it, as public data (issue 24): :class:`MpcExportData`.

:meth:`controllers.mpc.MpcController.export_data` returns it; :mod:`controllers.export.c_mpc` (the pc
export) and :mod:`controllers.export.c_mpc_mcu` (the microcontroller's) read only this, never the
solvers' attributes, so a solver may change how it keeps its matrices without breaking the export as
long as this stays filled.  Units: forces in N where a name says ``_n``; the QP's variables are in kN
and its stroke rows in fractions of the stroke limit (:mod:`controllers.mpc`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mpc import CondensedQp

__all__ = [
    "ActiveSetTables",
    "ConicQp",
    "MpcExportData",
    "mpc_export_data",
]

_KN = 1000.0


@dataclass(frozen=True)
class ConicQp:
    """The condensed QP in CasADi's ``conic`` form, as ``mpc-casadi`` builds it
    (:class:`controllers.mpc_casadi.CasadiQpMpc`): ``min 0.5 z'Hz + g'z``, ``lba <= A z <= uba``,
    ``lbx <= z <= ubx``, ``z = [U (kN), e']``."""

    solver: str
    """The CasADi conic plugin of :attr:`function` (``"daqp"``, ``"qrqp"``, ...)."""
    rows: np.ndarray
    """``A``, (na, N + 1): the stroke rows' upper sides ``G U - e'/kappa`` (N), their lower sides
    ``-G U - e'/kappa`` (N), then the slew rows ``u_k - u_{k-1}`` (N, with a slew limit); no unit
    (stroke in fractions of the limit, slew in kN per step)."""
    lbx: np.ndarray
    """Lower bounds of z, (N + 1,): ``-u_max`` (kN) on U, 0 on e'."""
    ubx: np.ndarray
    """Upper bounds of z, (N + 1,): ``u_max`` (kN) on U, ``inf`` on e'."""
    function: object
    """``casadi.Function`` x0, u_prev (kN) -> ``[z, lam_a, lam_x, g, lba, uba]`` (one column): the
    solve with H, A and the state-to-vector matrices as constants (what the C code is generated from)."""


@dataclass(frozen=True)
class ActiveSetTables:
    """The reduced KKT solve on a guessed active set, as ``mpc-osqp`` sets it up once
    (:class:`controllers.mpc_osqp.OsqpMpc`, its step 2).

    Its rows are ``A z`` with ``A = [I 0; e_N'; G -c; -G -c; slew]`` (m rows); the distance of every
    row to its bounds is ``v = [u - A z; A z - l]`` (2 m entries, >= 0 when met), entry ``i`` the
    upper side of row ``i`` and entry ``m + i`` its lower side.
    """

    rows: np.ndarray
    """``A``, (m, N + 1): the force bounds (N), ``e' >= 0``, the stroke rows' upper and lower sides
    (N each), the slew rows (N, with a slew limit)."""
    z_free_0: np.ndarray
    """(N + 1,): the constant part of the unconstrained minimiser ``z* = -H^-1 q`` (zero on U)."""
    bounded: np.ndarray
    """(2 m,) bool: the entries of ``v`` whose bound is finite."""
    shift: np.ndarray
    """(2 m,) int: the entry of ``v`` each entry becomes one sample later (the active set's warm start)."""
    sign: np.ndarray
    """(2 m,): +1 on the upper sides, -1 on the lower sides."""
    v_x: np.ndarray
    """(2 m, n): ``v`` at ``z*`` is ``v_x X0 + v_0`` (plus ``u_-1`` on :attr:`slew_entries`)."""
    v_0: np.ndarray
    """(2 m,): see :attr:`v_x`."""
    gram: np.ndarray
    """(m, m): ``A H^-1 A'``."""
    hinv_at: np.ndarray
    """(N + 1, m): ``H^-1 A'``."""
    slew_entries: tuple | None
    """The two entries of ``v`` the last force ``u_-1`` (kN) moves (+ and -: the first slew row's
    sides), or ``None`` without a slew limit."""
    slack_entry: int
    """The entry of ``v`` of ``e' >= 0``."""


@dataclass(frozen=True)
class MpcExportData:
    """Everything an MPC's C export reads of the controller (:meth:`MpcController.export_data`)."""

    name: str
    """The controller's name (for the files' comments)."""
    measurement_names: tuple
    """What ``y`` holds, in order (SI: m/s^2, m)."""
    sample_time_s: float
    """The controller's period, s."""
    ad: np.ndarray
    """(n, n): the sampled design model, ``x_{k+1} = Ad x_k + Bd u_k``."""
    bd: np.ndarray
    """(n,): its force input, per N."""
    filter_gain: np.ndarray
    """(n, ny): the Kalman gain ``L`` of ``x0 = x_pred + L (y - Cm x_pred - Dm u_-1)``."""
    cm: np.ndarray
    """(ny, n): the measurements' state rows."""
    dm: np.ndarray
    """(ny,): the measurements' force column, per N."""
    qp: CondensedQp
    """The condensed QP (:func:`controllers.mpc.condense`): H, the linear term, the stroke rows, the
    predictions, the force bound and slew bound in kN, the slack."""
    force_limit_n: float
    """The command is clipped to +- this, N (``qp.u_max`` in N)."""
    slew_limit_n_per_step: float | None
    """``|u_k - u_{k-1}|`` is clipped to this, N per sample (``qp.slew_max`` in N), or ``None``."""
    guard: object
    """The end-stop guard after the first move (:class:`controllers.endstop.EndstopGuard`), or ``None``."""
    conic: ConicQp | None
    """The QP in CasADi's conic form with its solve function (``export_data(qp_solver)``), else ``None``."""
    active_set: ActiveSetTables | None
    """The guessed-active-set tables (``export_data(qp_solver)``), else ``None``."""

    @property
    def horizon(self) -> int:
        """N, steps."""
        return self.qp.h.shape[0] - 1

    @property
    def n_states(self) -> int:
        """n, the design model's states."""
        return self.ad.shape[0]


def _conic(controller, solver: str) -> ConicQp:
    from .mpc_casadi import CasadiQpMpc

    ref = CasadiQpMpc(controller.design, controller.qp, controller.options, solver=solver)
    return ConicQp(solver, ref._amat, ref._lbx, ref._ubx, ref._function)


def _active_set(controller) -> ActiveSetTables:
    from .mpc_osqp import OsqpMpc

    ref = OsqpMpc(controller.design, controller.qp, controller.options)
    return ActiveSetTables(ref._a, ref._z_0, ref._finite2, ref._shift2, ref._sign2, ref._v_x, ref._v_0, ref._gram,
                           ref._hinv_at, ref._v_slew, int(ref._slack2))


def mpc_export_data(controller, qp_solver: str | None = None) -> MpcExportData:
    """:class:`MpcExportData` of an MPC (what :meth:`controllers.mpc.MpcController.export_data` returns).

    Parameters
    ----------
    controller : controllers.mpc.MpcController
    qp_solver : str, optional
        A CasADi conic plugin: also build :attr:`MpcExportData.conic` (a ``mpc-casadi`` solve of the same
        QP on it) and :attr:`MpcExportData.active_set` (``mpc-osqp``'s tables), which the pc export
        needs.  ``None`` (the MCU export) leaves both ``None``.

    Returns
    -------
    MpcExportData
    """
    qp = controller.qp
    d = controller.design
    conic = active = None
    if qp_solver is not None:
        conic, active = _conic(controller, qp_solver), _active_set(controller)
    return MpcExportData(
        name=controller.name, measurement_names=tuple(controller.measurement_names),
        sample_time_s=float(controller.sample_time_s), ad=d.sampled.ad, bd=d.sampled.bd[:, 0],
        filter_gain=d.filter_gain, cm=d.cm, dm=d.dm[:, 0], qp=qp, force_limit_n=qp.u_max * _KN,
        slew_limit_n_per_step=None if qp.slew_max is None else qp.slew_max * _KN,
        guard=getattr(controller, "guard", None), conic=conic, active_set=active)
