"""Results of the model: an impact (eq. 1) and a stance-foot ground reaction."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ImpactResult", "GroundReaction"]


@dataclass(frozen=True)
class ImpactResult:
    """Outcome of a foot strike (eq. 1, H_LR / H_RL).

    Attributes
    ----------
    qd_plus : ndarray (5,)
        Post-impact joint velocity [rad/s], ``H(q) qd_minus``.
    impulse : ndarray (2,)
        Ground impulse on the landing foot (Lambda_x, Lambda_y) [N s].
    new_mode : str
        Mode after the impact ("R" after "LR", "L" after "RL").
    lifting_ankle_velocity : ndarray (2,)
        Velocity of the old stance ankle just after the impact [m/s]; a physical strike
        has a positive vertical component (the foot leaves the ground).
    H : ndarray (5, 5)
        The impact map, ``qd_plus = H @ qd_minus``.
    """

    qd_plus: np.ndarray
    impulse: np.ndarray
    new_mode: str
    lifting_ankle_velocity: np.ndarray
    H: np.ndarray


@dataclass(frozen=True)
class GroundReaction:
    """Stance-foot contact wrench (beyond the paper: contact the model assumes).

    Attributes
    ----------
    force : ndarray (2,)
        Ground force on the robot (F_x, N) [N].
    cop : float
        Centre of pressure along the sole, measured forward from the stance ankle [m].
    ankle_torque : float
        Stance ankle torque [N m].
    """

    force: np.ndarray
    cop: float
    ankle_torque: float

    @property
    def normal(self) -> float:
        """Normal force N [N]."""
        return float(self.force[1])

    @property
    def friction_ratio(self) -> float:
        """|F_x| / N (inf if N <= 0)."""
        n = self.force[1]
        return float(abs(self.force[0]) / n) if n > 0 else float("inf")
