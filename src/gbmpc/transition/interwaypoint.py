"""The III-F control law between two waypoints, validated and unhurried: :func:`realtime_input`.

It is the reference the real-time core is tested against; the 1 kHz implementation (cubic on
plain vectors, one preallocated inverse dynamics) is :mod:`gbmpc.realtime`.
"""

from __future__ import annotations

import numpy as np

from gbmpc.model import Biped, check_mode, check_vector
from gbmpc.transition.hermite import cubic

__all__ = ["realtime_input"]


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
