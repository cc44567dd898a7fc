"""Contact-constrained tracking: inverse dynamics as a small QP.

Exact inverse dynamics realises any commanded acceleration ``v`` whatever the stance-ankle
torque it takes; after a push that torque puts the centre of pressure off the foot and the
foot tips.  :class:`ContactQP` instead solves, for the acceleration change ``δ = q̈ − v``,

    min  ½ δᵀ W δ
    s.t. N(δ) ≥ N_min,   |F_x(δ)| ≤ μ N(δ),
         (−heel + margin) N(δ) ≤ −m_a(δ) ≤ (toe − margin) N(δ)

(the centre of pressure ``−m_a / N`` inside the foot with a margin), all five rows affine in δ
(:meth:`StanceDynamics.wrench_map`), and returns ``u = ID(v + δ)``.  The map δ → (F_x, N, m_a)
has full row rank (five inputs including the stance ankle), so the QP is always feasible.
When ``δ = 0`` satisfies the constraints (most ticks) no QP is solved: the one
inverse-dynamics pass, which gives the wrench too, decides it.  The QP is solved by DAQP (dual
active set, exact; chosen by measurement: ~5 µs per 5×5 solve from Python against ~14 µs for
quadprog and ~44 µs for proxsuite on this machine, see ``benchmarks/bench_qp.py``).
"""

from __future__ import annotations

import math
from ctypes import c_int
from dataclasses import dataclass

import daqp
import numpy as np

from gbmpc.realtime.dynamics import StanceDynamics

__all__ = ["ContactLimits", "ContactQP"]


@dataclass(frozen=True)
class ContactLimits:
    """Limits the contact QP keeps the stance-foot wrench inside.

    Attributes
    ----------
    normal_min : float
        Least normal force N [N], > 0.
    mu : float
        Friction coefficient the controller assumes, in (0, 2].
    cop_margin : float
        Margin [m] of the centre of pressure from heel and toe, >= 0 and less than half the
        foot length.
    weights : tuple of 5 floats
        Diagonal of W on (θ_body, θ_hip_stance, θ_hip_swing, θ_knee_stance, θ_knee_swing):
        larger = tracked more tightly; > 0.
    """

    normal_min: float = 30.0
    mu: float = 0.7
    cop_margin: float = 0.015
    weights: tuple[float, float, float, float, float] = (10.0, 10.0, 1.0, 10.0, 1.0)

    def __post_init__(self) -> None:
        for name, lo, hi in (("normal_min", 0.0, math.inf), ("mu", 0.0, 2.0)):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val) and lo < val <= hi):
                raise ValueError(f"ContactLimits.{name} must be in ({lo}, {hi}], got {val!r}")
        if not (isinstance(self.cop_margin, (int, float)) and 0.0 <= self.cop_margin < 0.15):
            raise ValueError(
                f"ContactLimits.cop_margin must be in [0, 0.15) m, got {self.cop_margin!r}"
            )
        w = self.weights
        if len(w) != 5 or not all(isinstance(x, (int, float)) and 0 < x < math.inf for x in w):
            raise ValueError(f"ContactLimits.weights must be 5 finite numbers > 0, got {w!r}")


class ContactQP:
    """Inverse dynamics with the stance wrench kept inside :class:`ContactLimits`.

    Parameters
    ----------
    dynamics : StanceDynamics
        The controller's stance dynamics (shared: one inverse-dynamics implementation).
    limits : ContactLimits

    Attributes
    ----------
    counts : ndarray (3,) of int
        Calls of :meth:`input`, ticks on which the QP was solved (the plain inverse dynamics
        violated a limit), and solver failures (none expected: the QP is always feasible);
        a new array per access (the counters themselves are plain ints).
    active : bool
        Whether the last call solved the QP.
    """

    def __init__(self, dynamics: StanceDynamics, limits: ContactLimits | None = None) -> None:
        if not isinstance(dynamics, StanceDynamics):
            raise ValueError(f"dynamics must be a StanceDynamics, got {type(dynamics).__name__}")
        limits = ContactLimits() if limits is None else limits
        if not isinstance(limits, ContactLimits):
            raise ValueError(f"limits must be a ContactLimits, got {type(limits).__name__}")
        self.dyn = dynamics
        self.limits = limits
        p = dynamics.biped.params
        self._toe = float(p.foot_toe) - limits.cop_margin
        self._heel = -float(p.foot_heel) + limits.cop_margin
        if self._heel >= self._toe:
            raise ValueError(
                f"ContactLimits.cop_margin = {limits.cop_margin} leaves no room on the foot "
                f"(heel {p.foot_heel} m, toe {p.foot_toe} m)"
            )
        self._mu = float(limits.mu)
        self._nmin = float(limits.normal_min)
        self._W = {
            "L": np.diag(self._perm(limits.weights, "L")),
            "R": np.diag(self._perm(limits.weights, "R")),
        }
        self._f = np.zeros(5)
        self._A = np.zeros((5, 5))
        self._b = np.zeros(5)
        self._bl = np.full(5, -1e30)
        self._sense = np.zeros(5, dtype=c_int)
        self._calls = self._solves = self._failures = 0
        self.active = False

    @staticmethod
    def _perm(w, mode: str) -> np.ndarray:
        body, hip_st, hip_sw, knee_st, knee_sw = w
        if mode == "L":
            return np.array([body, hip_st, hip_sw, knee_st, knee_sw], dtype=float)
        return np.array([body, hip_sw, hip_st, knee_sw, knee_st], dtype=float)

    @property
    def counts(self) -> np.ndarray:
        """(calls, solves, failures), see the class attributes."""
        return np.array([self._calls, self._solves, self._failures])

    @property
    def calls(self) -> int:
        """Calls of :meth:`input`."""
        return self._calls

    @property
    def solves(self) -> int:
        """Ticks on which the QP was solved."""
        return self._solves

    @property
    def failures(self) -> int:
        """Solver failures (the exact inverse dynamics was kept)."""
        return self._failures

    def margins(self, w: np.ndarray) -> tuple[float, float, float, float, float]:
        """Constraint values ≥ 0 when satisfied, for a wrench w = (F_x, N, m_a)."""
        fx, n, ma = w
        return (
            n - self._nmin,
            self._mu * n - fx,
            self._mu * n + fx,
            self._toe * n + ma,
            -ma - self._heel * n,
        )

    def input(self, mode: str, q, qd, v) -> np.ndarray:
        """u (6,) [N m]: inverse dynamics of v, or of the nearest admissible acceleration."""
        return self._limit(mode, self.dyn.inverse_dynamics(mode, q, qd, v, wrench=True))

    def input_pin(self, mode: str, x: np.ndarray) -> np.ndarray:
        """:meth:`input` for the state ``x`` (10,) and the acceleration already in
        ``dyn.v_pin`` (Pinocchio coordinates, :meth:`StanceDynamics.inverse_dynamics_pin`)."""
        return self._limit(mode, self.dyn.inverse_dynamics_pin(mode, x, wrench=True))

    def _limit(self, mode: str, u: np.ndarray) -> np.ndarray:
        """u itself if its wrench is admissible, else the input of the QP's acceleration."""
        dyn = self.dyn
        self._calls += 1
        fx, n, ma = dyn.fx, dyn.fn, dyn.ma  # floats: wrench_map reuses no buffer of these
        mu, toe, heel = self._mu, self._toe, self._heel
        if n >= self._nmin and abs(fx) <= mu * n and toe * n + ma >= 0.0 and -ma - heel * n >= 0.0:
            self.active = False
            return u
        self.active = True
        self._solves += 1
        G = dyn.wrench_map(mode)  # at the configuration of this inverse dynamics
        A, b = self._A, self._b
        # rows: -N <= N0 - Nmin ; F_x - mu N <= -(F0 - mu N0) ; -F_x - mu N <= F0 + mu N0 ;
        #       -m_a - toe N <= m0 + toe N0 ; m_a + heel N <= -(m0 + heel N0)
        np.multiply(G[1], -1.0, out=A[0])
        b[0] = n - self._nmin
        np.multiply(G[1], -mu, out=A[1])
        A[1] += G[0]
        b[1] = mu * n - fx
        np.multiply(G[1], -mu, out=A[2])
        A[2] -= G[0]
        b[2] = mu * n + fx
        np.multiply(G[1], -toe, out=A[3])
        A[3] -= G[2]
        b[3] = ma + toe * n
        np.multiply(G[1], heel, out=A[4])
        A[4] += G[2]
        b[4] = -ma - heel * n
        x, _, exitflag, _ = daqp.solve(self._W[mode], self._f, A, b, self._bl, self._sense)
        if exitflag < 1:  # cannot happen for a full-rank map; keep the exact input
            self._failures += 1
            return u
        return dyn.shift(mode, x)  # u(v + δ) = u(v) + P M T δ (affine, exact)
