"""State-space form of a linear mechanical system driven through its base.

Both human models are M q'' + C q' + K q = kb z0 + cb z0' with a rigid base
(the seat) of displacement z0 connected to some degrees of freedom.  This
module turns such a description into a python-control ``StateSpace`` with named
signals, so the seat and controller work can couple to it with
``control.interconnect``.
"""

from __future__ import annotations

import control
import numpy as np

__all__ = ["base_driven_state_space"]


def base_driven_state_space(
    mass,
    damping,
    stiffness,
    base_stiffness,
    base_damping,
    head_row,
    *,
    dof_names,
    input_form: str = "motion",
    translation=None,
    name: str = "human",
) -> control.StateSpace:
    """Build a named-signal state space of a base-driven mechanical system.

    Parameters
    ----------
    mass, damping, stiffness : (n, n) array_like
        M, C and K of the free body (the base terms are on the right-hand side).
    base_stiffness, base_damping : (n,) array_like
        Coupling of the base motion into each degree of freedom: the generalised
        force is ``base_stiffness * (z0 - q) + base_damping * (z0' - q')`` summed
        into the matrices above, so ``K`` and ``C`` already contain these terms.
    head_row : (n,) array_like
        Head motion as a combination of the generalised coordinates (``e5`` for the
        vertical model, ``[1, ln]`` for the fore-and-aft one).
    dof_names : sequence of str
        Names of the generalised coordinates (output and state names).
    input_form : {'motion', 'relative', 'acceleration'}
        ``'motion'``: inputs ``seat_disp`` (m) and ``seat_vel`` (m/s), absolute.
        ``'relative'``: coordinates measured from a moving reference (the vehicle
        floor): inputs ``seat_disp`` and ``seat_vel`` relative to the floor and
        ``floor_acc`` (m/s^2), which loads every mass with its inertial force
        ``-M t floor_acc``; ``head_acc`` stays absolute.  This is the form a seat
        plant driven by floor acceleration couples to, since it keeps the coupled
        system free of the floor's double integrator (so it is asymptotically
        stable and an LQR design is well posed).
        ``'acceleration'``: one input ``seat_acc`` (m/s^2), the seat displacement
        and velocity become two extra states, and the responses
        ``head_acc/seat_acc`` and ``body_force/seat_acc`` are STHT and APM.
    translation : (n,) array_like, optional
        The coordinates' response to a unit rigid translation of the base (all
        ones for the vertical model, ``[1, 0]`` for ``(x1, theta)``).  Needed by
        the relative form; ``K @ translation`` must equal ``base_stiffness``.
    name : str
        System name.

    Returns
    -------
    control.StateSpace
        States ``<dof>`` and ``<dof>_vel`` (and ``seat_disp, seat_vel`` in the
        acceleration form); outputs ``head_acc`` (m/s^2), ``body_force`` (N, the
        force the seat applies to the body) and each ``<dof>`` displacement
        (relative to the floor in the relative form).
    """
    M = np.asarray(mass, dtype=float)
    C = np.asarray(damping, dtype=float)
    K = np.asarray(stiffness, dtype=float)
    kb = np.asarray(base_stiffness, dtype=float)
    cb = np.asarray(base_damping, dtype=float)
    h = np.asarray(head_row, dtype=float)
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    # q'' = Minv (-K q - C q' + kb z0 + cb z0')
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.block([[np.zeros((n, 2))], [np.column_stack([Minv @ kb, Minv @ cb])]])
    acc_rows = A[n:, :], B[n:, :]
    # Outputs: head acceleration, body force, then the displacements.
    C_out = np.vstack([h @ acc_rows[0], np.concatenate([-kb, -cb]), np.hstack([np.eye(n), np.zeros((n, n))])])
    D_out = np.vstack([h @ acc_rows[1], [kb.sum(), cb.sum()], np.zeros((n, 2))])
    outputs = ["head_acc", "body_force", *dof_names]
    states = [*dof_names, *(f"{d}_vel" for d in dof_names)]
    if input_form == "motion":
        return control.ss(A, B, C_out, D_out, inputs=["seat_disp", "seat_vel"],
                          outputs=outputs, states=states, name=name)
    if input_form == "relative":
        if translation is None:
            raise ValueError("the relative input form needs the translation vector")
        t = np.asarray(translation, dtype=float)
        if not np.allclose(K @ t, kb) or not np.allclose(C @ t, cb):
            raise ValueError("translation is not a rigid-body mode of the free body (K t != base_stiffness)")
        b_floor = np.concatenate([np.zeros(n), -t])  # q'' gets -t * floor_acc (Minv M t = t)
        B_rel = np.column_stack([B, b_floor])
        # head_acc is absolute: relative head acceleration plus (h . t) floor_acc.
        D_rel = np.column_stack([D_out, np.zeros(C_out.shape[0])])
        D_rel[0, 2] = h @ b_floor[n:] + h @ t
        return control.ss(A, B_rel, C_out, D_rel, inputs=["seat_disp", "seat_vel", "floor_acc"],
                          outputs=outputs, states=states, name=name)
    if input_form != "acceleration":
        raise ValueError(f"input_form must be 'motion', 'relative' or 'acceleration', got {input_form!r}")
    # Append seat_disp, seat_vel as states driven by seat_acc.
    A_aug = np.block([[A, B], [np.zeros((2, 2 * n)), np.array([[0.0, 1.0], [0.0, 0.0]])]])
    B_aug = np.concatenate([np.zeros(2 * n + 1), [1.0]])[:, None]
    C_aug = np.hstack([C_out, D_out])
    D_aug = np.zeros((C_out.shape[0], 1))
    return control.ss(A_aug, B_aug, C_aug, D_aug, inputs=["seat_acc"], outputs=outputs,
                      states=[*states, "seat_disp", "seat_vel"], name=name)
