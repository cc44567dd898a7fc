"""The III-F control law between two waypoints: realtime_input and InterWaypointController."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from gbmpc.model import MODES, Biped, check_mode, check_vector
from gbmpc.transition.hermite import cubic, hermite_coefficients

__all__ = ["realtime_input", "InterWaypointController"]


def realtime_input(biped: Biped, x_start_measured, x_target, h, tau, q, qd, mode) -> np.ndarray:
    """The III-F control law: u(t) = inverse dynamics of v*(tau) on the measured state.

    ``v*(tau; x(t_k), x_{k+1}, h)`` is the acceleration of the cubic re-anchored at the state
    measured at the start of the edge; u makes ``q̈ = v*`` exactly at the measured current
    state ``(q, qd)``.

    Parameters
    ----------
    biped : Biped
    x_start_measured : array_like (10,)
        State measured at the start of the edge, x(t_k) [rad, rad/s].
    x_target : array_like (10,)
        Target waypoint x_{k+1}.
    h : float
        Transition time of the edge [s], > 0.
    tau : float
        Time since the start of the edge [s] (``t - t_k``).
    q, qd : array_like (5,)
        Measured current posture and rate [rad, rad/s].
    mode : {"L", "R"}

    Returns
    -------
    ndarray (6,)
        Input u [N m], swing-ankle torque 0.
    """
    x0 = check_vector(x_start_measured, "x_start_measured", 10)
    x1 = check_vector(x_target, "x_target", 10)
    if np.ndim(h) != 0:
        raise ValueError(f"h must be a scalar, got shape {np.shape(h)}")
    if np.ndim(tau) != 0 or not np.isfinite(tau):
        raise ValueError(f"tau must be a finite scalar, got {tau!r}")
    check_mode(mode, "mode")
    _, _, v = cubic(x0, x1, h, float(tau))
    return biped.inverse_dynamics(q, qd, v, mode)


class InterWaypointController:
    """Real-time III-F controller: one cubic evaluation and one RNEA per call.

    ``start_edge`` computes the cubic (re-anchored at the measured state) once per edge;
    ``input`` then costs one affine evaluation of ``v*`` plus one Pinocchio RNEA on the
    measured state, with preallocated buffers (the only allocation is Pinocchio's return).

    Parameters
    ----------
    biped : Biped

    Notes
    -----
    Uses the Pinocchio stance model of ``biped`` (its coordinate map ``q_pin = T q``) with
    a private ``pinocchio.Data``, so it does not disturb other users of ``biped``. The
    result equals :func:`realtime_input` (tested at 1e-12).
    """

    def __init__(self, biped: Biped) -> None:
        if not isinstance(biped, Biped):
            raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
        self.biped = biped
        self._stance = {}
        for md in MODES:
            mm = biped.stance_model(md)
            self._stance[md] = (
                mm.model,
                mm.create_data(),
                np.ascontiguousarray(mm.T),
                np.ascontiguousarray(mm.T.T),
                np.ascontiguousarray(mm.Binv),
                np.asarray(mm.u_index),
            )
        self.mode: str | None = None
        self.h = 0.0
        self._c2 = np.zeros(5)  # v*(tau) = c2 + c3 * tau
        self._c3 = np.zeros(5)
        self._v = np.zeros(5)
        self._qp = np.zeros(5)
        self._qdp = np.zeros(5)
        self._vp = np.zeros(5)
        self._gen = np.zeros(5)
        self._uI = np.zeros(5)
        self._u = np.zeros(6)

    def start_edge(self, x_measured, x_target, h, mode) -> None:
        """Begin an edge: fit the cubic from the measured x(t_k) to the target in time h.

        Parameters
        ----------
        x_measured, x_target : array_like (10,)
            Measured state at the edge start and target waypoint [rad, rad/s].
        h : float
            Transition time [s], > 0.
        mode : {"L", "R"}
        """
        x0 = check_vector(x_measured, "x_measured", 10)
        x1 = check_vector(x_target, "x_target", 10)
        if np.ndim(h) != 0:
            raise ValueError(f"h must be a scalar, got shape {np.shape(h)}")
        self.mode = check_mode(mode, "mode")
        A = hermite_coefficients(x0, x1, h)
        self.h = float(h)
        self._c2[:] = 2.0 * A[2]
        self._c3[:] = 6.0 * A[3]

    def input(self, tau: float, q, qd, out: np.ndarray | None = None) -> np.ndarray:
        """Input u (6,) [N m] at time ``tau`` [s] into the edge for the measured (q, qd).

        ``q``, ``qd`` must be float arrays of shape (5,) (not validated: hot path).
        The result is written to ``out`` if given, else to an internal buffer that the
        next call overwrites (copy it to keep it).
        """
        if self.mode is None:
            raise RuntimeError("start_edge must be called before input")
        model, data, T, TT, Binv, ui = self._stance[self.mode]
        v = self._v
        np.multiply(self._c3, tau, out=v)
        v += self._c2
        np.dot(T, q, out=self._qp)
        np.dot(T, qd, out=self._qdp)
        np.dot(T, v, out=self._vp)
        tau_pin = pin.rnea(model, data, self._qp, self._qdp, self._vp)
        np.dot(TT, tau_pin, out=self._gen)
        np.dot(Binv, self._gen, out=self._uI)
        u = self._u if out is None else out
        u[:] = 0.0
        u[ui] = self._uI
        return u
