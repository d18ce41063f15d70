"""MPC built with CasADi: the condensed QP through ``conic``, and an ``nlpsol`` variant.

``mpc-casadi`` solves :mod:`controllers.mpc`'s condensed QP with a dense
solver through CasADi's ``conic`` interface (DAQP by default; ``qpoases``,
``osqp``, ``qrqp``, ``hpipm`` ... selectable).  Each step first tries the
unconstrained shortcut and a guessed active set
(:class:`controllers.mpc_active_set.ActiveSetMpc`, as ``mpc-osqp`` and the C
export do), which answer most steps exactly without a solver call; only the
rest call CasADi.  The fixed matrices are baked
into one CasADi ``Function`` as constants when the controller is built, so a
step hands CasADi only the filtered state and the last force; the linear term
and the constraint bounds are computed inside the function.  The conic's
multipliers (``lam_x``, ``lam_a``: the rows of ``ActiveSetMpc``'s ``A`` in its
order) give the next step's guess.  Measured with
``benchmarks/bench_mpc.py --skip-peers`` (100 Hz, N = 25, 2x EM1, 1200 steps,
two runs each at load average 9-15), ``_solve``'s thread CPU median / p99:
0.21 / 0.60 and 0.20 / 0.62 ms before (DAQP on every constrained step), 0.014 /
0.26 and 0.023 / 0.36 ms after; the guess answered every constrained step of
those runs.  The solver's own
success flag is read from ``stats()`` of the conic object; with
``error_on_fail`` off, a failed solve returns its iterate, which is rejected
(fallback) when the flag is false or the plan is not finite.

``mpc-casadi-nlp`` predicts with the seat's end-stops (the one end-stop law,
:func:`workbench.physics.laws.end_stop_force_n`, linear, in its smooth variant:
the penetration a softplus of width ``end_stop_smoothing_m``, so IPOPT sees no
kink at contact) and solves the single-shooting NLP with
IPOPT: for offline studies (it is ~100x slower than the QP).  The stop force
is held over each period in the prediction (first order), which is adequate
for deciding to stay off the stops, not for simulating an impact.
"""

from __future__ import annotations


import casadi as ca
import numpy as np

from workbench.errors import InputError
from workbench.physics import laws
from workbench.validation import positive_number

from .base import OptionSpec, declare_options
from .mpc import (CONIC_SOLVERS, DEFAULT_RATE_HZ, MPC_OPTION_NAMES, MPC_OPTION_SPECS, ConicQp, MpcController,
                  attach_guards, conic_options, mpc_design, stroke_forecast_terms)
from .mpc_active_set import ActiveSetMpc

__all__ = [
    "CasadiQpMpc",
    "CasadiNlpMpc",
    "design_mpc_casadi",
    "design_mpc_casadi_nlp",
]

class CasadiQpMpc(ActiveSetMpc):
    """:class:`~controllers.mpc_active_set.ActiveSetMpc` on a CasADi ``conic`` QP solver.

    Parameters
    ----------
    design, qp, options
        From :func:`controllers.mpc.mpc_design`.
    solver : str
        CasADi conic plugin (default ``"daqp"``).
    active_set_guess : bool
        Try the guessed active set before the conic (default); ``False``: the conic on every
        constrained step (the unconstrained shortcut stays).

    Attributes
    ----------
    qp_count : int
        Steps since :meth:`reset` on which the conic ran.
    """

    def __init__(self, design, qp, options, *, solver: str = "daqp", active_set_guess: bool = True,
                 name: str = "mpc-casadi"):
        if solver not in CONIC_SOLVERS or not ca.has_conic(solver):
            raise InputError(f"controller '{name}': QP solver {solver!r} is not available "
                             f"(choose one of {', '.join(s for s in CONIC_SOLVERS if ca.has_conic(s))})")
        self.solver = solver
        nz = qp.h.shape[0]
        N = nz - 1
        rows = [np.hstack([qp.g, -qp.slack_coef * np.ones((N, 1))]),
                np.hstack([-qp.g, -qp.slack_coef * np.ones((N, 1))])]
        if qp.slew_max is not None:
            rows.append(np.hstack([np.eye(N) - np.eye(N, k=-1), np.zeros((N, 1))]))
        amat = np.vstack(rows)
        h_dm, a_dm = ca.DM(qp.h), ca.DM(amat)
        self._conic = ca.conic("mpc_qp", solver, {"h": h_dm.sparsity(), "a": a_dm.sparsity()},
                               conic_options(solver))
        n = qp.fx.shape[1]
        x0 = ca.MX.sym("x0", n)
        up = ca.MX.sym("u_prev", 1)
        g = ca.mtimes(ca.DM(qp.fx), x0) + ca.DM(qp.g0)
        gx0 = ca.mtimes(ca.DM(qp.gx), x0)
        lba = [-ca.inf * ca.DM.ones(2 * N)]
        uba = [1.0 - gx0, 1.0 + gx0]
        if qp.slew_max is not None:
            first = ca.vertcat(up, ca.DM.zeros(N - 1))
            lba.append(first - qp.slew_max)
            uba.append(first + qp.slew_max)
        lbx = ca.DM([-qp.u_max] * N + [0.0])
        ubx = ca.DM([qp.u_max] * N + [ca.inf])
        lba, uba = ca.vertcat(*lba), ca.vertcat(*uba)
        sol = self._conic(h=h_dm, a=a_dm, g=g, lba=lba, uba=uba, lbx=lbx, ubx=ubx)
        # A conic called inside a Function keeps no stats, so the step also
        # returns what a KKT check needs: the duals, the linear term and the bounds.
        # One output vector: converting one DM costs a third of converting six.
        self._function = ca.Function("mpc_step", [x0, up],
                                     [ca.vertcat(sol["x"], sol["lam_a"], sol["lam_x"], g, lba, uba)])
        na = amat.shape[0]
        cuts = np.cumsum([nz, na, nz, nz, na])
        self._cuts = [(0, cuts[0])] + [(cuts[i], cuts[i + 1]) for i in range(4)] + [(cuts[4], cuts[4] + na)]
        self._h, self._amat = qp.h, amat
        self._lbx, self._ubx = np.asarray(lbx).ravel(), np.asarray(ubx).ravel()
        self._active_set_init(qp, active_set_guess)
        super().__init__(design, qp, options, name)

    def reset(self) -> None:
        """As :meth:`ActiveSetMpc.reset`; also zero ``qp_count``."""
        self.qp_count = 0
        super().reset()

    def _solve(self, x0, u_prev_kn):
        plan, _ = self._guessed(x0, u_prev_kn)
        if plan is not None:
            return True, plan
        self.qp_count += 1
        out = self._function(x0, u_prev_kn).full().ravel()
        z, lam_a, lam_x, g, lba, uba = (out[i:j] for i, j in self._cuts)
        ok = self._kkt_ok(z, lam_a, lam_x, g, lba, uba)
        if ok:  # the multipliers of [force bounds, e' >= 0] then of the rows: ActiveSetMpc's order
            self._remember(z, np.concatenate([lam_x, lam_a]))
        else:
            self._last = self._mask = None
        return ok, z[:-1]

    def conic_form(self) -> ConicQp:
        """The QP as this controller hands it to CasADi's ``conic``, with its solve function (for the C export).

        Returns
        -------
        controllers.mpc.ConicQp
        """
        return ConicQp(self.solver, self._amat, self._lbx, self._ubx, self._function)

    def _kkt_ok(self, z, lam_a, lam_x, g, lba, uba, tol: float = 1e-6, feas_tol: float = 1e-5) -> bool:
        """Stationarity (``tol``, relative) and primal feasibility (``feas_tol``) of the returned point.

        The rows are in kN and in fractions of the stroke limit, so 1e-5 is
        0.01 N and 0.5 um; DAQP's own primal tolerance acts on its internally
        scaled rows and lands a few 1e-6 outside on a stroke row now and then."""
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(lam_a)) and np.all(np.isfinite(lam_x))):
            return False
        scale = 1.0 + np.abs(g).max()
        resid = self._h @ z + g + self._amat.T @ lam_a + lam_x
        if np.abs(resid).max() > tol * scale:
            return False
        az = self._amat @ z
        return bool(np.all(az <= uba + feas_tol) and np.all(az >= lba - feas_tol)
                    and np.all(z <= self._ubx + feas_tol) and np.all(z >= self._lbx - feas_tol))


class CasadiNlpMpc(MpcController):
    """MPC whose prediction includes the end-stops; single-shooting NLP solved by IPOPT.

    Parameters
    ----------
    design, qp, options
        From :func:`controllers.mpc.mpc_design`.
    stiffness_n_per_m : float
        End-stop stiffness in the prediction.
    smoothing_m : float
        Softplus width of the stop contact.
    """

    def __init__(self, design, qp, options, *, stiffness_n_per_m: float, smoothing_m: float,
                 name: str = "mpc-casadi-nlp"):
        d = design.sampled
        model = design.model
        n, N = d.ad.shape[0], qp.h.shape[0] - 1
        s_max = model.stroke_limit_m
        crow, _ = model.row("stroke")
        ad, bd = ca.DM(d.ad), ca.DM(d.bd * 1000.0)  # force in kN
        k_es = stiffness_n_per_m / 1000.0          # kN per m
        stop_kn = laws.symbolic().end_stop_force_n
        u = ca.MX.sym("u", N)
        e = ca.MX.sym("e", 1)
        x0 = ca.MX.sym("x0", n)
        x = x0   # the stroke path's start: the whole state, or with the floor's states zeroed (stroke_forecast)
        u_path = u   # the stroke path's force: the plan, or (floor-stops-plan) less its answer to the floor's states
        mask, k_unc = stroke_forecast_terms(model, options.stroke_forecast, qp.h[:N, :N], qp.fx[:N])
        if mask is not None:
            x = ca.DM(mask) * x0
            if k_unc is not None:
                # K_unc (1 - mask) X0, kN: the unconstrained plan's answer to the floor, as condense takes it out.
                u_path = u - ca.mtimes(ca.DM(k_unc * (1.0 - mask)[None, :]), x0)
        strokes = []
        for k in range(N):
            s = ca.dot(ca.DM(crow), x)
            x = ca.mtimes(ad, x) + bd * (u_path[k] + stop_kn(s, s_max, k_es, 1.0, smoothing_m=smoothing_m))
            strokes.append(ca.dot(ca.DM(crow), x) / (options.stroke_margin * s_max))
        # Same cost as the QP on the linear part (exact for U when no stop is touched).
        z = ca.vertcat(u, e)
        cost = 0.5 * ca.dot(z, ca.mtimes(ca.DM(qp.h), z)) + ca.dot(ca.mtimes(ca.DM(qp.fx), x0) + ca.DM(qp.g0), z)
        st = ca.vertcat(*strokes)
        cons = ca.vertcat(st - qp.slack_coef * e, -st - qp.slack_coef * e)
        nlp = {"x": z, "p": x0, "f": cost, "g": cons}
        self._nlp = ca.nlpsol("mpc_nlp", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False,
                                                       "ipopt.sb": "yes", "ipopt.tol": 1e-8,
                                                       "error_on_fail": False})
        self._lbx = np.array([-qp.u_max] * N + [0.0])
        self._ubx = np.array([qp.u_max] * N + [np.inf])
        self._ubg = np.ones(2 * N)
        super().__init__(design, qp, options, name)

    def _reset_solver(self) -> None:
        self._z0 = np.zeros(self.qp.h.shape[0])

    def _solve(self, x0, u_prev_kn):
        sol = self._nlp(x0=self._z0, p=x0, lbx=self._lbx, ubx=self._ubx, lbg=-np.inf, ubg=self._ubg)
        ok = bool(self._nlp.stats().get("success", False))
        z = np.asarray(sol["x"], dtype=float).ravel()
        if ok and np.all(np.isfinite(z)):
            self._z0 = np.concatenate([z[1:-1], z[-2:-1], z[-1:]])  # shifted warm start
        return ok, z[:-1]


@declare_options("mpc-casadi", MPC_OPTION_NAMES + ("solver",), default_rate_hz=DEFAULT_RATE_HZ,
                 specs={**MPC_OPTION_SPECS, "solver": OptionSpec("str")}, falls_back=True)
def design_mpc_casadi(context, **options) -> CasadiQpMpc:
    """Factory of the ``mpc-casadi`` entry point.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
    **options
        The MPC options (see :func:`controllers.mpc.mpc_design`) and
        ``solver`` (CasADi conic plugin, default ``"daqp"``).

    Returns
    -------
    CasadiQpMpc
    """
    design, qp, mo, rest = mpc_design(context, options, "mpc-casadi", extra=("solver",))
    return attach_guards(CasadiQpMpc(design, qp, mo, solver=rest.get("solver", "daqp")), options, "mpc-casadi", context)


@declare_options("mpc-casadi-nlp", MPC_OPTION_NAMES + ("end_stop_stiffness_n_per_m", "end_stop_smoothing_m"),
                 default_rate_hz=DEFAULT_RATE_HZ,
                 specs={**MPC_OPTION_SPECS, "end_stop_stiffness_n_per_m": OptionSpec("float", 1e3, 1e8, "log"),
                        "end_stop_smoothing_m": OptionSpec("float", 1e-5, 1e-2, "log")}, falls_back=True)
def design_mpc_casadi_nlp(context, **options) -> CasadiNlpMpc:
    """Factory of the ``mpc-casadi-nlp`` entry point (offline studies).

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
    **options
        The MPC options and ``end_stop_stiffness_n_per_m`` (default 2e5 N/m),
        ``end_stop_smoothing_m`` (default 1 mm).

    Returns
    -------
    CasadiNlpMpc
    """
    design, qp, mo, rest = mpc_design(context, options, "mpc-casadi-nlp",
                                      extra=("end_stop_stiffness_n_per_m", "end_stop_smoothing_m"))
    owner = "controller 'mpc-casadi-nlp'"
    k = positive_number(owner, "end_stop_stiffness_n_per_m", rest.get("end_stop_stiffness_n_per_m", 2e5), "N/m",
                        kind="option")
    w = positive_number(owner, "end_stop_smoothing_m", rest.get("end_stop_smoothing_m", 1e-3), "m", kind="option")
    return attach_guards(CasadiNlpMpc(design, qp, mo, stiffness_n_per_m=k, smoothing_m=w), options, "mpc-casadi-nlp",
                         context)
