"""One cubic checked from the measured state, for the 1 kHz path.

Law ``"mpc"`` of :class:`gbmpc.controller.GraphController` checks *one* cubic at every
re-anchor and edge start: the cubic from the measured state to the planned waypoint must be
contact-valid and mode-invariant, else the controller re-plans.  The measured-state planner
(:class:`gbmpc.replan.MeasuredStatePlanner`) checks many candidates at once with numpy; on one
candidate its per-call overhead dominated (~0.6 ms per check warm, ~1 ms inside the control
loop).  :class:`EdgeCheck` is the same check for one cubic, in compiled kernels
(:mod:`gbmpc.realtime._compiled`, numba, ~2.5 µs per check warm):

* **contact** (:meth:`EdgeCheck.contact_violation`): the stance wrench that exact inverse
  dynamics of the cubic needs, in closed form (momentum balance about the stance ankle; a test
  holds it to Pinocchio's RNEA and centre of mass through
  :class:`~gbmpc.realtime.dynamics.StanceDynamics` at 1e-12), at the planner's samples (both
  ends and the Gauss–Legendre nodes of ``nodes`` points); the violation is the planner's:
  the largest excess of ``N_min − N``, ``|F_x| − μ N`` and the CoP rows (moments over the
  admissible foot length, :meth:`EdgeCheck.excess`) [N] over the weight, 0 when
  contact-valid;
* **mode invariance** (:meth:`EdgeCheck.invariant`): the certificate of
  :func:`gbmpc.transition.mode_invariance_ok_unchecked` — the same rules at the ends, the same
  witness samples, curvature bounds, interval tests and subdivision (into 8 pieces, up to
  ``max_depth`` levels), hence the same verdicts — on scalars, one interval at a time
  (depth first, stopping at the first witness).  A test holds both verdicts equal on random
  edges; the batched certificate stays the reference;
* :meth:`EdgeCheck.valid`: both in one compiled call; :meth:`EdgeCheck.fit_valid` the fit of
  the cubic from the measured state and both, in one call (the controller's check).

The kernels are compiled when the first check is built (a few seconds, once per process;
nothing is cached on disk).  Nothing is validated per call (construction did); buffers are
reused.
"""

from __future__ import annotations

import math

import numpy as np

from gbmpc.model import Biped
from gbmpc.model.kernels import param_vector
from gbmpc.model.kinematics import link_lengths
from gbmpc.realtime import _compiled
from gbmpc.realtime.dynamics import StanceDynamics

__all__ = ["EdgeCheck"]


class EdgeCheck:
    """Contact validity and certified mode invariance of one cubic (module doc).

    Parameters
    ----------
    dynamics : StanceDynamics
        The controller's inverse dynamics (its robot, mass and gravity).
    normal_min : float
        Least normal force [N] of a valid cubic, >= 0.
    mu : float
        Friction coefficient of a valid cubic, in (0, 2].
    cop_margin : float
        CoP margin [m] from heel and toe, in [0, 0.1).
    nodes : int
        Gauss–Legendre nodes of the contact samples (plus both ends), 1..16.
    samples : int
        Grid intervals of the invariance certificate, >= 1 (the planner uses 8).
    touch_tol : float
        Height [m] below which an end counts as touching the ground, > 0.
    max_depth : int
        Subdivision levels before an interval counts as uncertified, >= 0.
    """

    def __init__(
        self,
        dynamics: StanceDynamics,
        normal_min: float,
        mu: float,
        cop_margin: float,
        nodes: int = 4,
        samples: int = 8,
        touch_tol: float = 1e-9,
        max_depth: int = 12,
    ) -> None:
        if not isinstance(dynamics, StanceDynamics):
            raise ValueError(f"dynamics must be a StanceDynamics, got {type(dynamics).__name__}")
        for name, val, ok, rng in (
            ("normal_min", normal_min, lambda v: v >= 0.0, ">= 0"),
            ("mu", mu, lambda v: 0.0 < v <= 2.0, "in (0, 2]"),
            ("cop_margin", cop_margin, lambda v: 0.0 <= v < 0.1, "in [0, 0.1) m"),
            ("touch_tol", touch_tol, lambda v: v > 0.0, "> 0"),
        ):
            if isinstance(val, bool) or not isinstance(val, (int, float)):
                raise ValueError(f"EdgeCheck.{name} must be a number {rng}, got {val!r}")
            if not (math.isfinite(val) and ok(val)):
                raise ValueError(f"EdgeCheck.{name} must be {rng}, got {val!r}")
        for name, val, lo, hi in (
            ("nodes", nodes, 1, 16),
            ("samples", samples, 1, 1 << 20),
            ("max_depth", max_depth, 0, 64),
        ):
            if isinstance(val, bool) or not isinstance(val, int) or not lo <= val <= hi:
                raise ValueError(f"EdgeCheck.{name} must be an int in [{lo}, {hi}], got {val!r}")
        biped: Biped = dynamics.biped
        p = biped.params
        self._nmin, self._mu = float(normal_min), float(mu)
        self._toe = p.foot_toe - cop_margin
        self._heel = -p.foot_heel + cop_margin
        self._lf = self._toe - self._heel
        #: the robot's weight [N], the scale of a contact violation
        self.weight = dynamics.mass * dynamics.gravity
        # sample times as fractions of h: both ends and the Gauss-Legendre nodes (the planner's)
        xi, wq = np.polynomial.legendre.leggauss(nodes)
        c = 0.5 * (np.concatenate([[-1.0], xi, [1.0]]) + 1.0)
        self._c = np.ascontiguousarray(c)
        lt, ls = p.l_thigh, p.l_shank
        #: the kernels' parameter vector (:data:`gbmpc.realtime._compiled.PARAMS`)
        self._p = np.array(
            [
                *param_vector(p),
                p.ankle_height,
                self._nmin,
                self._mu,
                self._toe,
                self._heel,
                self.weight,
                -lt,
                -ls,
                lt,
                ls,
                *link_lengths(p),
                touch_tol,
                16.0 * float(np.finfo(float).eps) * p.leg_length,
                samples,
                max_depth,
            ],
            dtype=float,
        )
        self._scr = np.zeros(_compiled.scratch_size(samples))
        # the planner's scoring (:meth:`score`): Gauss-Legendre weights (0 at both ends), the
        # sample sequence (start, end, then the nodes) and each mode's inverse-dynamics maps
        self._wq = np.ascontiguousarray(np.concatenate([[0.0], wq, [0.0]]))
        n = c.size
        self._order = np.array([0, n - 1, *range(1, n - 1)], dtype=np.int64)
        self._maps = {md: dynamics.kernel_maps(md) for md in ("L", "R")}
        self._eye = np.eye(5)
        self._x0 = np.zeros(10)  # contiguous copy of a measured start state (one signature)
        self._stack = np.zeros((_compiled.stack_rows(samples, max_depth), 7))
        # compile the kernels now (once per process), never inside the control loop
        A0 = np.zeros((4, 5))
        A0[0] = (0.0, 0.2, -0.2, 0.3, 0.3)
        self.contact_violation(A0, 0.3, "L")
        self.invariant(A0, 0.3, "L", False)
        self.valid(A0, 0.3, "L", False, 0.0)
        self.fit_valid(self._x0, self._x0, 0.3, np.zeros((6, 5)), True, False, 0.0)
        one = np.zeros(1)
        self.score(self._x0, np.zeros((1, 10)), np.zeros(1, dtype=np.int64), one + 0.3, "L",
                   one.copy(), one.copy())  # fmt: skip

    # ------------------------------------------------------------------ contact
    def contact_violation(self, A: np.ndarray, h: float, mode: str, stop: float = math.inf):
        """Contact violation (over the weight) of the cubic ``A`` (4, 5) over [0, h] in ``mode``.

        ``A`` holds the rows a0..a3 of ``q*(τ) = a0 + a1 τ + a2 τ² + a3 τ³`` (a
        :class:`~gbmpc.realtime.cubic.CubicFitter` fit's first four rows), ``h`` > 0 [s].
        Returns the largest violation over the samples, or the first one above ``stop``
        (an early exit for a yes/no check).
        """
        return _compiled.contact_violation(self._p, A, h, mode == "L", self._c, stop, self._scr)

    def valid(self, A: np.ndarray, h: float, mode: str, pre_impact_end: bool, tol: float) -> bool:
        """``contact_violation(A, h, mode, tol) <= tol and invariant(A, h, mode, pre_impact_end)``
        in one compiled call (the controller's check at re-anchors and edge starts)."""
        return _compiled.valid(
            self._p, A, h, mode == "L", pre_impact_end, self._c, tol, self._scr, self._stack
        )

    def fit_valid(
        self,
        x0: np.ndarray,
        x1: np.ndarray,
        h: float,
        out: np.ndarray,
        stance_left: bool,
        pre_impact_end: bool,
        tol: float,
    ) -> bool:
        """Fit the cubic from ``x0`` to ``x1`` (10,) in ``h`` s into ``out`` (6, 5), the rows of
        :meth:`gbmpc.realtime.cubic.CubicFitter.fit`, and :meth:`valid` it, in one compiled
        call (the controller's check at re-anchors and edge starts; it keeps ``out`` as the
        segment's cubic).  ``x1`` and ``out`` must be writable C-contiguous float arrays (a
        read-only one is another compiled signature, compiled at its first call); ``x0`` is
        copied.  ``stance_left``: mode "L".
        """
        self._x0[:] = x0
        return _compiled.fit_valid(
            self._p, self._x0, x1, h, out, stance_left, pre_impact_end, self._c, tol, self._scr,
            self._stack,
        )  # fmt: skip

    def score(
        self,
        x: np.ndarray,
        X1: np.ndarray,
        nodes: np.ndarray,
        h: np.ndarray,
        mode: str,
        effort: np.ndarray,
        violation: np.ndarray,
    ) -> None:
        """Effort and contact violation of many cubics from ``x``, in one compiled call.

        The cubic from ``x`` (10,) to ``X1[nodes[k]]`` in ``h[k]`` s, for k < ``nodes.size``,
        at this check's samples: ``violation[k]`` = 0 and ``effort[k]`` = ``∫ uᵀu dt`` by
        Gauss–Legendre [N² m² s] when every sample is inside the limits, else ``violation[k]``
        > 0 (the excess over the weight at the first violating sample; the start is sampled
        first, then the end) and ``effort[k]`` = inf.  The 1 kHz path's inverse dynamics
        (:class:`StanceDynamics`) at every sample.  Float C-contiguous ``x``, ``X1`` (m, 10)
        and ``h`` (k,), int64 ``nodes`` (k,), outputs (k,) float; not validated.
        """
        P, T, ankle = self._maps[mode]
        _compiled.score(
            self._p, x, X1, nodes, h, mode == "L", self._c, self._wq, self._order, P, T, ankle,
            self._eye, effort, violation, self._scr,
        )  # fmt: skip

    def excess(self, fx, fn, ma) -> tuple:
        """The four limit rows of a stance wrench, > 0 where violated [N]: ``N_min − N``,
        ``|F_x| − μ N`` and the CoP rows as moments over the admissible foot length.

        ``fx``, ``fn`` [N] and ``ma`` [N m] are floats or arrays of one shape (the planner's
        batched evaluation uses the same rows); the violation is their largest positive value
        over :attr:`weight`.
        """
        lf = self._lf
        return (
            self._nmin - fn,
            abs(fx) - self._mu * fn,
            -(self._toe * fn + ma) / lf,
            (ma + self._heel * fn) / lf,
        )

    # ------------------------------------------------------------------ mode invariance
    def invariant(self, A: np.ndarray, h: float, mode: str, pre_impact_end: bool) -> bool:
        """Certified mode invariance of the cubic ``A`` (4, 5) over [0, h] in ``mode``.

        ``pre_impact_end``: the target is a pre-impact waypoint (the swing foot must touch the
        ground at h, from above); otherwise it must stay above the ground at h.  The verdict of
        :func:`gbmpc.transition.mode_invariance_ok_unchecked` with ``samples``, ``touch_tol``
        and ``max_depth`` of this check.
        """
        return _compiled.invariant(
            self._p, A, h, mode == "L", bool(pre_impact_end), self._scr, self._stack
        )
