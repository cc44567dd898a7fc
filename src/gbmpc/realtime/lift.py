"""Lift a trailing foot that falls back after a touchdown: a PD on the swing-ankle height.

After a late backward push the robot lands with a long step and the stance ankle saturated;
the re-anchored cubics — and the contact QP's realisation of them — then let the trailing
foot come back down onto the ground behind the body, and the front foot cannot lift ("trailing
foot does not lift").  :class:`SwingLift` gives the swing knee, while the swing ankle is below
``clearance`` above the stance ankle *and moving down*, the acceleration

    θ̈_knee += (ω² (c − y) − 2 ω ẏ) / (∂y/∂θ_knee),   at most ``max_acc``,

(a critically damped PD on the height y, realised by the knee alone), only where flexing the
knee raises the ankle (``∂y/∂θ_knee ≥ min_gain``).  A foot that rises — every nominal
lift-off — is never touched.  Closed form on Python floats (the link angles of
:data:`gbmpc.model.kinematics.LINK_MAP`): ``y = s Σ_l κ_l (−cos φ_l)``, the same height as the
mode-invariance certificate's.
"""

from __future__ import annotations

import math

from gbmpc.model import Biped

__all__ = ["SwingLift"]


class SwingLift:
    """The swing-knee acceleration that lifts a falling trailing foot (module doc).

    Parameters
    ----------
    biped : Biped
    clearance : float
        Height [m] of the swing ankle over the stance ankle below which the lift acts, > 0.
    omega : float
        Natural frequency of the PD on the height [rad/s], > 0.
    max_acc : float
        Largest knee acceleration added [rad/s²], > 0.
    min_gain : float
        Least ``∂y/∂θ_knee`` [m/rad] at which the knee is used, > 0.
    """

    def __init__(
        self,
        biped: Biped,
        clearance: float,
        omega: float = 20.0,
        max_acc: float = 200.0,
        min_gain: float = 0.05,
    ) -> None:
        if not isinstance(biped, Biped):
            raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
        for name, val in (
            ("clearance", clearance),
            ("omega", omega),
            ("max_acc", max_acc),
            ("min_gain", min_gain),
        ):
            if isinstance(val, bool) or not isinstance(val, (int, float)):
                raise ValueError(f"SwingLift.{name} must be a number > 0, got {val!r}")
            if not (math.isfinite(val) and val > 0.0):
                raise ValueError(f"SwingLift.{name} must be > 0, got {val!r}")
        p = biped.params
        self._lt, self._ls = float(p.l_thigh), float(p.l_shank)
        self.clearance = float(clearance)
        self.omega = float(omega)
        self.max_acc = float(max_acc)
        self.min_gain = float(min_gain)

    @staticmethod
    def knee_index(mode: str) -> int:
        """Index of the swing knee in q (mode "L": the right knee, 4; "R": the left, 3)."""
        return 4 if mode == "L" else 3

    def height(self, mode: str, x) -> tuple[float, float, float]:
        """Swing-ankle height over the stance ankle y [m], ẏ [m/s] and ∂y/∂θ_knee [m/rad].

        ``x`` (10,) is the state (q, q̇); ``mode`` the stance foot, "L" or "R".
        """
        q0, q1, q2, q3, q4, d0, d1, d2, d3, d4 = x.tolist()
        lt, ls = self._lt, self._ls
        ptl = q1 - q0
        psl = ptl - q3
        ptr = q2 - q0
        psr = ptr - q4
        dtl = d1 - d0
        dsl = dtl - d3
        dtr = d2 - d0
        dsr = dtr - d4
        s = 1.0 if mode == "L" else -1.0
        stl, ssl, s_tr, ssr = math.sin(ptl), math.sin(psl), math.sin(ptr), math.sin(psr)
        y = s * (lt * (math.cos(ptl) - math.cos(ptr)) + ls * (math.cos(psl) - math.cos(psr)))
        yd = s * (-lt * stl * dtl - ls * ssl * dsl + lt * s_tr * dtr + ls * ssr * dsr)
        gain = -ls * (ssr if mode == "L" else ssl)  # the swing shank: φ = q_hip − q₀ − q_knee
        return y, yd, gain

    def knee_acceleration(self, mode: str, x) -> float:
        """The knee acceleration to add [rad/s²] (0.0 when the lift does not act)."""
        y, yd, gain = self.height(mode, x)
        c = self.clearance
        if y >= c or yd >= 0.0 or gain < self.min_gain:
            return 0.0
        w = self.omega
        return min((w * w * (c - y) - 2.0 * w * yd) / gain, self.max_acc)
