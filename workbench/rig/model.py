"""A run's linear model in the form the virtual rig and the diagnosis need.

The nominal plant of a rig (:meth:`workbench.rig.description.RigDescription.nominal_plant`,
``pade=False``) has inputs ``floor_acc`` and ``force`` (the command, through
the actuator's rational part).  The sim-to-real work also needs forces that
the linear model does not have: a force on the seat frame (friction, bump
stops) and force pairs between the frame and a body segment (the
seat-buttock interface ``k1`` for cushion hardening, the upper torso for a
backrest).  :class:`RunModel` adds those input columns by state label, with
the outputs the rig records (``seat_acc``, ``head_acc``, ``stroke``) and the
internal signals the effects read (``stroke_vel``, the interface compression
``stroke - z1``, the backrest compression ``stroke - z4``).

Conventions (the same as :mod:`workbench.simulation`): the floor is a triangle
hold between samples, the command a zero-order hold delayed exactly by the
actuator's ``delay_s``, extra forces a zero-order hold; outputs at ``t_k`` are
taken just after the force update.  :meth:`RunModel.simulate` runs the
exact discretisation with :func:`workbench.simulation.discretisation.propagate`
(no Python loop per sample).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.signal

from workbench.errors import InputError
from workbench.physics.laws import lag_rate_per_s
from workbench.rig.description import RigDescription
from workbench.seat.actuator import DelayedActuator, FirstOrderActuator
from workbench.simulation.discretisation import discretise_held, hold_integral, propagate

__all__ = [
    "OUTPUTS",
    "SIGNALS",
    "EXTRA_INPUTS",
    "INPUTS",
    "INPUT_COLUMN",
    "SIGNAL_ROW",
    "RunModel",
]

#: Recorded outputs, in the order of :meth:`workbench.rig.log.RunLog.outputs`.
OUTPUTS = ("seat_acc", "head_acc", "stroke")
#: Every signal :meth:`RunModel.simulate` returns.
SIGNALS = OUTPUTS + ("stroke_vel", "cushion_compression", "backrest_compression", "backrest_compression_vel",
                     "delivered_force")
#: Extra force inputs: on the frame (up), and pairs frame-down / segment-up.
EXTRA_INPUTS = ("frame_force", "cushion_force", "backrest_force")
#: Every input of :class:`RunModel`, in the order of its ``b`` and ``d`` columns.
INPUTS = ("floor_acc", "force_cmd") + EXTRA_INPUTS
#: Column of each input in :attr:`RunModel.b` and :attr:`RunModel.d`.
INPUT_COLUMN = {name: i for i, name in enumerate(INPUTS)}
#: Row of each signal in :attr:`RunModel.c` and :attr:`RunModel.d`.
SIGNAL_ROW = {name: i for i, name in enumerate(SIGNALS)}


@functools.lru_cache(maxsize=64)
def _base_matrices(rig: RigDescription):
    """A, the floor and force input columns and the state labels of the rig's plant without the Padé delay (cached)."""
    plant = rig.nominal_plant(pade=False)
    b = np.asarray(plant.B, dtype=float)
    ins = list(plant.input_labels)
    return (np.asarray(plant.A, dtype=float), b[:, ins.index("floor_acc")], b[:, ins.index("force")],
            tuple(plant.state_labels))


def _occupant_entries(labels, human, frame_mass_kg: float) -> np.ndarray:
    """The entries of A that hold the occupant's parameters (the rest zero).

    In floor-relative coordinates ``M z'' + C z' + K z = (k1 s + c1 s') e1 - M 1 w``
    with ``s`` the stroke, and the frame carries ``-(k1 (s - z1) + c1 (s' - z1'))``.
    """
    from workbench.human.vertical import vertical_matrices

    ix = {name: i for i, name in enumerate(labels)}
    z = [ix[f"human_z{i}"] for i in range(1, 6)]
    zv = [ix[f"human_z{i}_vel"] for i in range(1, 6)]
    fd, fv = ix["seat_frame_disp"], ix["seat_frame_vel"]
    M, C, K = vertical_matrices(human)
    minv = 1.0 / np.diag(M)
    out = np.zeros((len(labels), len(labels)))
    out[np.ix_(zv, z)] = -minv[:, None] * K
    out[np.ix_(zv, zv)] = -minv[:, None] * C
    out[zv[0], fd] = human.k1 / human.m1
    out[zv[0], fv] = human.c1 / human.m1
    out[fv, z[0]] = human.k1 / frame_mass_kg
    out[fv, zv[0]] = human.c1 / frame_mass_kg
    out[fv, fd] = -human.k1 / frame_mass_kg
    out[fv, fv] = -human.c1 / frame_mass_kg
    return out


# Above this condition number of the eigenvector matrix the modal recursion
# could lose digits; the block recursion of workbench.simulation is used instead.
_MODAL_COND = 1e6


def _run_recursion(phi: np.ndarray, e: np.ndarray, v: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``c z[k]`` for ``z[k+1] = phi z[k] + e v[k]``, ``z[0] = 0``, for k = 0..K.

    In modal coordinates each mode is a first-order recursion, which
    ``scipy.signal.lfilter`` runs in compiled code: several times faster than
    the block recursion for the long, few-output records of a rig.
    """
    lam, vec = np.linalg.eig(phi)
    if np.linalg.cond(vec) > _MODAL_COND:
        return propagate(phi, e, v, np.zeros(phi.shape[0]), c=c)
    em = np.linalg.solve(vec, e)                          # modal input matrix (nz, nv)
    # Real matrix products (a real-by-complex product is several times slower).
    pt = np.ascontiguousarray(em.real @ v.T) + 1j * (em.imag @ v.T)   # (nz, K) modal inputs
    q = np.stack([scipy.signal.lfilter(np.ones(1, dtype=complex), np.array([1.0, -li]), pt[i])
                  for i, li in enumerate(lam)])
    g = c @ vec                                           # (ny, nz)
    out = np.zeros((v.shape[0] + 1, c.shape[0]))
    out[1:] = (g.real @ q.real - g.imag @ q.imag).T
    return out


@dataclass
class RunModel:
    """Continuous linear model of one run: ``x' = A x + B [floor_acc, force_cmd, extras]``.

    Build with :meth:`from_rig`.
    """

    a: np.ndarray
    """State matrix."""
    b: np.ndarray
    """Input columns, :data:`INPUTS` (floor_acc, force command, then :data:`EXTRA_INPUTS`; :data:`INPUT_COLUMN`)."""
    c: np.ndarray
    """Rows of :data:`SIGNALS` over the state (:data:`SIGNAL_ROW`)."""
    d: np.ndarray
    """Rows of :data:`SIGNALS` over :data:`INPUTS` (the force column is the force acting)."""
    delay_s: float
    """Exact delay of the command, s."""
    state_labels: tuple[str, ...]
    """State names."""
    frame_mass_kg: float
    """Seat frame mass (the delivered force is read back through it), kg."""

    @classmethod
    def from_rig(cls, rig: RigDescription, *, human=None, extra_lag_hz: float | None = None,
                 extra_delay_s: float = 0.0, backrest: tuple[float, float] = (0.0, 0.0)) -> "RunModel":
        """The rig's nominal model, optionally with a changed occupant, a slower actuator, a backrest.

        Parameters
        ----------
        rig : RigDescription
            Vertical, suspended seat, no cushion.
        human : VerticalParameters, optional
            Occupant replacing the rig's.
        extra_lag_hz : float, optional
            Bandwidth of a first-order lag in series with the rig's actuator, Hz.
        extra_delay_s : float
            Delay added to the actuator's, s.
        backrest : (stiffness_n_per_m, damping_ns_per_m)
            Spring and damper between the upper torso (z4) and the seat frame.
        """
        if rig.axis != "vertical" or isinstance(rig.seat, str) or rig.cushion is not None:
            raise InputError(f"{rig.source}: the sim-to-real model needs a vertical suspended seat without cushion")
        from dataclasses import replace

        if rig.semi_active is not None:
            # The truth's linear part of a semi-active seat: its damper at c_min; the
            # controllable part is the damper's extra force (workbench.rig.truth.run_truth).
            rig = replace(rig, seat=rig.semi_active.linear_seat(rig.seat))
        actuator = rig.actuator
        delay = float(getattr(actuator, "delay_s", 0.0)) + float(extra_delay_s)
        if isinstance(actuator, DelayedActuator):
            actuator = FirstOrderActuator(bandwidth_hz=actuator.bandwidth_hz)
        a, b_floor, b_force, labels = _base_matrices(replace(rig, actuator=actuator))
        a, b_floor, b_force, labels = a.copy(), b_floor.copy(), b_force.copy(), list(labels)
        if human is not None and human != rig.human:
            # Another occupant changes only the occupant's entries: an exact update,
            # checked against the interconnected plant in the tests.
            a += _occupant_entries(labels, human, rig.seat.ms) - _occupant_entries(labels, rig.human, rig.seat.ms)
        if extra_lag_hz is not None:
            # x_l' = wb (u - x_l); the old command column is now driven by x_l.
            wb = lag_rate_per_s(float(extra_lag_hz))
            n = a.shape[0]
            a2 = np.zeros((n + 1, n + 1))
            a2[:n, :n] = a
            a2[:n, n] = b_force
            a2[n, n] = -wb
            b_floor = np.concatenate([b_floor, [0.0]])
            b_force = np.zeros(n + 1)
            b_force[n] = wb
            a = a2
            labels.append("extra_lag")
        n = a.shape[0]
        ix = {name: i for i, name in enumerate(labels)}
        fd, fv = ix["seat_frame_disp"], ix["seat_frame_vel"]
        z1, z4, z4v, z5v = ix["human_z1"], ix["human_z4"], ix["human_z4_vel"], ix["human_z5_vel"]
        z1v = ix["human_z1_vel"]
        h = rig.human if human is None else human
        ms = rig.seat.ms
        frame = np.zeros(n)
        frame[fv] = 1.0 / ms
        cushion = -frame.copy()
        cushion[z1v] += 1.0 / h.m1
        back = -frame.copy()
        back[z4v] += 1.0 / h.m4
        kb, cb = backrest
        if kb or cb:
            rel = np.zeros(n)
            rel[fd], rel[z4] = kb, -kb
            rel[fv] += cb
            rel[z4v] -= cb
            a = a + np.outer(back, rel)
        columns = {"floor_acc": b_floor, "force_cmd": b_force, "frame_force": frame, "cushion_force": cushion,
                   "backrest_force": back}
        B = np.column_stack([columns[name] for name in INPUTS])
        # Signals: accelerations from the state equation's rows (absolute = relative + floor).
        c = np.zeros((len(SIGNALS), n))
        d = np.zeros((len(SIGNALS), len(INPUTS)))
        row, floor, force = SIGNAL_ROW, INPUT_COLUMN["floor_acc"], INPUT_COLUMN["force_cmd"]
        for name, vel in (("seat_acc", fv), ("head_acc", z5v)):
            c[row[name]], d[row[name]] = a[vel], B[vel]
            d[row[name], floor] += 1.0
        c[row["stroke"], fd] = 1.0
        c[row["stroke_vel"], fv] = 1.0
        c[row["cushion_compression"], fd], c[row["cushion_compression"], z1] = 1.0, -1.0
        c[row["backrest_compression"], fd], c[row["backrest_compression"], z4] = 1.0, -1.0
        c[row["backrest_compression_vel"], fv], c[row["backrest_compression_vel"], z4v] = 1.0, -1.0
        # Delivered actuator force: what the command adds to the frame's acceleration, times its mass.
        # (the actuator's own states and an extra lag in series: with an ideal actuator the lag
        # state alone drives the frame.)
        act_cols = [i for i, name in enumerate(labels) if name.startswith("actuator_") or name == "extra_lag"]
        c[row["delivered_force"], act_cols] = ms * a[fv, act_cols]
        d[row["delivered_force"], force] = ms * B[fv, force]
        return cls(a=a, b=B, c=c, d=d, delay_s=delay, state_labels=tuple(labels), frame_mass_kg=ms)

    def simulate(self, floor_acc_mps2, force_cmd_n, sample_rate_hz: float, extras: dict | None = None,
                 signals: tuple[str, ...] = OUTPUTS) -> np.ndarray:
        """Outputs for a recorded floor acceleration and force command, from rest.

        Parameters
        ----------
        floor_acc_mps2, force_cmd_n : ndarray, shape (N,)
        sample_rate_hz : float
        extras : dict of str to ndarray, optional
            Extra forces (:data:`EXTRA_INPUTS`), N, held over each sample.
        signals : tuple of str
            Which of :data:`SIGNALS` to return.

        Returns
        -------
        ndarray, shape (N, len(signals))
        """
        held, extra_g, names = self._discrete(sample_rate_hz, extras)
        w = np.asarray(floor_acc_mps2, dtype=float)
        u = np.asarray(force_cmd_n, dtype=float)
        N = w.size
        n = held.delay_periods
        upad = np.concatenate([np.zeros(n + 1), u])       # u[k] at upad[k + n + 1]
        cols, e_cols = [], []
        if np.any(w):
            cols += [w[:-1], w[1:]]
            e_cols += [held.floor_now, held.floor_next]
        if np.any(u):
            cols += [upad[:N - 1], upad[1:N]]
            e_cols += [held.force_early, held.force_late]
        ext = [np.asarray(extras[k], dtype=float) for k in names]
        cols += [x[:-1] for x in ext]
        e_cols += [extra_g[:, i] for i in range(len(names))]
        rows = [SIGNAL_ROW[s] for s in signals]
        c = self.c[rows]
        if cols:
            y = _run_recursion(held.phi, np.column_stack(e_cols), np.column_stack(cols), c)
        else:
            y = np.zeros((N, len(rows)))
        acting = upad[:N] if held.delay_fraction > 0 else upad[1:N + 1]
        d = self.d[rows]
        y += np.outer(w, d[:, INPUT_COLUMN["floor_acc"]]) + np.outer(acting, d[:, INPUT_COLUMN["force_cmd"]])
        for i, k in enumerate(names):
            y += np.outer(ext[i], d[:, INPUT_COLUMN[k]])
        return y

    def _discrete(self, sample_rate_hz: float, extras):
        names = tuple(k for k in EXTRA_INPUTS if extras and k in extras)
        unknown = set(extras or ()) - set(EXTRA_INPUTS)
        if unknown:
            raise InputError(f"run model: unknown extra input '{sorted(unknown)[0]}'")
        key = (float(sample_rate_hz), names)
        cache = self.__dict__.setdefault("_discrete_cache", {})
        if key not in cache:
            T = 1.0 / float(sample_rate_hz)
            held = discretise_held(self.a, self.b[:, INPUT_COLUMN["floor_acc"]], self.b[:, INPUT_COLUMN["force_cmd"]],
                                   T, self.delay_s)
            cols = [INPUT_COLUMN[k] for k in names]
            if cols:
                _, g = hold_integral(self.a, self.b[:, cols], T)
            else:
                g = np.zeros((self.a.shape[0], 0))
            cache[key] = (held, g)
        held, g = cache[key]
        return held, g, names
