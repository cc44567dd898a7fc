"""Pushes: a horizontal impulse on the torso, a velocity jump with the stance foot fixed."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gbmpc.model import Biped, check_mode, check_vector
from gbmpc.simulate.falls import _real

__all__ = ["Push", "push_jacobian", "apply_push", "breakpoints"]


@dataclass(frozen=True)
class Push:
    """A horizontal impulse on the torso at time ``t``, applied as a velocity jump.

    Parameters
    ----------
    t : float
        Time [s] (>= 0; pushes at or after ``t_final`` are ignored).
    impulse_x : float
        Horizontal impulse [N s], positive forward.
    point : {"torso_com", "hip"}
        Where it acts.
    impulse_y : float
        Optional vertical impulse [N s] (0 for a push).
    """

    t: float
    impulse_x: float
    point: str = "torso_com"
    impulse_y: float = 0.0

    def __post_init__(self) -> None:
        _real(self.t, "push t", nonneg=True)
        _real(self.impulse_x, "impulse_x")
        _real(self.impulse_y, "impulse_y")
        if self.point not in ("torso_com", "hip"):
            raise ValueError(f"point must be 'torso_com' or 'hip', got {self.point!r}")

    @property
    def impulse(self) -> np.ndarray:
        return np.array([float(self.impulse_x), float(self.impulse_y)])


def push_jacobian(biped: Biped, q, mode: str, point: str = "torso_com") -> np.ndarray:
    """J_p (2, 5): Jacobian of the push point's world position with the stance ankle fixed.

    World point = hip-relative point - hip-relative stance ankle.
    """
    q = check_vector(q, "q", 5)
    mode = check_mode(mode)
    J_l, J_r = biped.ankle_jacobians(q)
    J = -(J_l if mode == "L" else J_r)
    if point == "torso_com":
        p = biped.params
        r = p.c_body * p.l_body
        J[:, 0] += r * np.array([math.cos(q[0]), -math.sin(q[0])])
    elif point != "hip":
        raise ValueError(f"point must be 'torso_com' or 'hip', got {point!r}")
    return J


def apply_push(biped: Biped, q, qd, mode: str, push: Push) -> tuple[np.ndarray, np.ndarray]:
    """Velocity jump of a push with the stance foot fixed: q̇⁺ = q̇ + M⁻¹ J_pᵀ P.

    Returns
    -------
    qd_plus : ndarray (5,)
    stance_impulse : ndarray (2,)
        Ground impulse on the stance foot, ``m Δv_com - P`` [N s].
    """
    q = check_vector(q, "q", 5)
    qd = check_vector(qd, "qd", 5)
    J = push_jacobian(biped, q, mode, push.point)
    M = biped.mass_matrix(q, mode)
    dqd = np.linalg.solve(M, J.T @ push.impulse)
    J_l, J_r = biped.ankle_jacobians(q)
    J_com = biped.com_jacobian(q) - (J_l if mode == "L" else J_r)
    stance_impulse = biped.total_mass * (J_com @ dqd) - push.impulse
    return qd + dqd, stance_impulse


def breakpoints(controller, t_final: float) -> tuple[Push, ...]:
    """Zero-impulse pushes at ``controller.breakpoint_times(t_final)`` (continuous runs).

    See :meth:`gbmpc.controller.GraphController.breakpoint_times`.
    """
    return tuple(Push(t, 0.0) for t in controller.breakpoint_times(t_final))
