"""One cubic checked from the measured state, for the 1 kHz path.

Law ``"mpc"`` of :class:`gbmpc.controller.GraphController` checks *one* cubic at every
re-anchor and edge start: the cubic from the measured state to the planned waypoint must be
contact-valid and mode-invariant, else the controller re-plans.  The measured-state planner
(:class:`gbmpc.replan.MeasuredStatePlanner`) checks many candidates at once with numpy; on one
candidate its per-call overhead dominated (~0.6 ms per check warm, ~1 ms inside the control
loop).  :class:`EdgeCheck` is the same check for one cubic:

* **contact** (:meth:`EdgeCheck.contact_violation`): the stance wrench that exact inverse
  dynamics of the cubic needs, from :class:`~gbmpc.realtime.dynamics.StanceDynamics` (the one
  inverse-dynamics implementation of the real-time core), at the planner's samples (both ends
  and the Gauss–Legendre nodes of ``nodes`` points); the violation is the planner's:
  the largest excess of ``N_min − N``, ``|F_x| − μ N`` and the CoP rows (moments over the
  admissible foot length) [N] over the weight, 0 when contact-valid;
* **mode invariance** (:meth:`EdgeCheck.invariant`): the certificate of
  :func:`gbmpc.transition.mode_invariance_ok_unchecked` — the same rules at the ends, the same
  witness samples, curvature bounds, interval tests and subdivision (into 8 pieces, up to
  ``max_depth`` levels), hence the same verdicts — on Python floats, one interval at a time
  (depth first, stopping at the first witness).  A test holds both verdicts equal on random
  edges; the batched certificate stays the reference.

Nothing is validated per call (construction did); buffers are reused.
"""

from __future__ import annotations

import math

import numpy as np

from gbmpc.model import Biped
from gbmpc.model.kinematics import link_lengths
from gbmpc.realtime.dynamics import StanceDynamics

__all__ = ["EdgeCheck"]

_SPLIT = 8  # pieces an uncertified interval is split into (as the batched certificate)


class EdgeCheck:
    """Contact validity and certified mode invariance of one cubic (module doc).

    Parameters
    ----------
    dynamics : StanceDynamics
        The controller's inverse dynamics (its buffers are used: do not interleave calls).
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
        self.dyn = dynamics
        self._nmin, self._mu = float(normal_min), float(mu)
        self._toe = p.foot_toe - cop_margin
        self._heel = -p.foot_heel + cop_margin
        self._lf = self._toe - self._heel
        #: the robot's weight [N], the scale of a contact violation
        self.weight = dynamics.mass * dynamics.gravity
        # sample times as fractions of h: both ends and the Gauss-Legendre nodes (the planner's)
        xi, _ = np.polynomial.legendre.leggauss(nodes)
        c = 0.5 * (np.concatenate([[-1.0], xi, [1.0]]) + 1.0)
        n = c.size
        self._n = n
        # rows (q | q̇ h | v h²) of the samples from the h-scaled coefficients a_k h^k
        C = np.zeros((3 * n, 4))
        C[:n] = c[:, None] ** np.arange(4)
        C[n : 2 * n, 1:] = np.arange(1, 4) * c[:, None] ** np.arange(3)
        C[2 * n :, 2] = 2.0
        C[2 * n :, 3] = 6.0 * c
        self._C = C
        self._hp = np.ones((4, 1))
        self._Ah = np.empty((4, 5))
        self._S = np.empty((3 * n, 5))
        # mode invariance
        self._samples = int(samples)
        self._tt = float(touch_tol)
        self._depth = int(max_depth)
        self._len = tuple(float(v) for v in link_lengths(p))
        lt, ls = self._len[0], self._len[1]
        self._kappa = (-lt, -ls, lt, ls)
        self._eps_g = 16.0 * float(np.finfo(float).eps) * p.leg_length
        self._frac = tuple((np.arange(1, _SPLIT) / _SPLIT).tolist())

    # ------------------------------------------------------------------ contact
    def contact_violation(self, A: np.ndarray, h: float, mode: str, stop: float = math.inf):
        """Contact violation (over the weight) of the cubic ``A`` (4, 5) over [0, h] in ``mode``.

        ``A`` holds the rows a0..a3 of ``q*(τ) = a0 + a1 τ + a2 τ² + a3 τ³`` (a
        :class:`~gbmpc.realtime.cubic.CubicFitter` fit's first four rows), ``h`` > 0 [s].
        Returns the largest violation over the samples, or the first one above ``stop``
        (an early exit for a yes/no check).
        """
        hp = self._hp
        hp[1, 0] = h
        hp[2, 0] = h * h
        hp[3, 0] = h * h * h
        np.multiply(A, hp, out=self._Ah)
        S = np.dot(self._C, self._Ah, out=self._S)
        n = self._n
        S[n : 2 * n] *= 1.0 / h
        S[2 * n :] *= 1.0 / (h * h)
        dyn = self.dyn
        excess = self.excess
        worst = 0.0
        for i in range(n):
            dyn.inverse_dynamics(mode, S[i], S[n + i], S[2 * n + i], wrench=True)
            v = max(excess(dyn.fx, dyn.fn, dyn.ma))
            if v > worst:
                worst = v
                if worst / self.weight > stop:
                    break
        return worst / self.weight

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
        a = A.tolist()
        # link-angle cubics (thigh l, shank l, thigh r, shank r), coefficients t^0..t^3
        P = []
        for ln in range(4):
            cf = []
            for r in a:
                th = r[1] - r[0] if ln < 2 else r[2] - r[0]
                cf.append(th - r[3] if ln == 1 else th - r[4] if ln == 3 else th)
            P.append(cf)
        sgn = 1.0 if mode == "L" else -1.0
        kap = self._kappa

        def height(t, order):
            g = g1 = g2 = 0.0
            for ln in range(4):
                a0, a1, a2, a3 = P[ln]
                k = kap[ln]
                phi = ((a3 * t + a2) * t + a1) * t + a0
                cs = math.cos(phi)
                g = g + cs * -k if ln else cs * -k
                if order >= 1:
                    sn = math.sin(phi)
                    d = (3.0 * a3 * t + 2.0 * a2) * t + a1
                    term = sn * d * k
                    g1 = g1 + term if ln else term
                    if order >= 2:
                        dd = ((6.0 * a3) * t + 2.0 * a2) * sn
                        t2 = (d * d * cs + dd) * k
                        g2 = g2 + t2 if ln else t2
            return g * sgn, g1 * sgn, g2 * sgn

        def bounds(lo, hi):
            L2 = L3 = 0.0
            for ln in range(4):
                _, c1, c2, c3 = P[ln]
                p1, p2 = 2.0 * c2, 3.0 * c3
                d1 = max(abs(c1 + lo * (p1 + lo * p2)), abs(c1 + hi * (p1 + hi * p2)))
                tv = -p1 / (2.0 * p2) if p2 != 0.0 else lo
                tv = min(max(tv, lo), hi)
                d1 = max(d1, abs(c1 + tv * (p1 + tv * p2)))
                s3 = 6.0 * c3
                d2 = max(abs(p1 + s3 * lo), abs(p1 + s3 * hi))
                lk = self._len[ln]
                t2 = lk * (d1**2 + d2)
                t3 = lk * (d1**3 + 3.0 * d1 * d2 + abs(s3))
                L2 = L2 + t2 if ln else t2
                L3 = L3 + t3 if ln else t3
            return L2, L3

        tt = self._tt
        gs, ds, g2s = height(0.0, 2)
        ge, de, g2e = height(h, 2)
        st = abs(gs) <= tt
        pre = bool(pre_impact_end)
        et = pre and abs(ge) <= tt
        if (
            gs < -tt
            or (st and ds < 0.0)
            or (pre and abs(ge) > tt)
            or (et and de >= 0.0)
            or (not pre and ge <= tt)
        ):
            return False
        c = min(0.0, min(gs if st else 0.0, ge if et else 0.0))
        ceps = c + self._eps_g

        def certify(ia, ib, ga, gb, g1a, g1b, L2, L3):
            d = ib - ia
            q2 = L2 * d**2
            if min(ga, gb) - q2 / 8.0 > ceps:
                return True
            if min(ga, ga + g1a * d - 0.5 * q2) > ceps:
                return True
            if min(gb, gb - g1b * d - 0.5 * q2) > ceps:
                return True
            if st or et:
                q3 = L3 * d**2 / 6.0
                if st and ia == 0.0 and ga >= c and g1a >= 0.0 and g1a + 0.5 * g2s * d - q3 > 0:
                    return True
                if et and ib == h and gb >= c and g1b <= 0.0 and -g1b + 0.5 * g2e * d - q3 > 0:
                    return True
            return False

        n = self._samples
        if n >= 8:  # the cheap rejection samples of the batched certificate
            for m in range(n // 4, n, n // 4):
                if height((m / n) * h, 0)[0] <= ceps:
                    return False
        tg = [(m / n) * h for m in range(n)] + [h]
        G = [gs]
        for t in tg[1:-1]:
            g = height(t, 0)[0]
            if g <= ceps:
                return False
            G.append(g)
        G.append(ge)
        L2g, L3g = bounds(0.0, h)
        stack = []  # uncertified intervals (a, b, g(a), g(b), g'(a), g'(b)) for subdivision
        for j in range(n):
            ia, ib, ga, gb = tg[j], tg[j + 1], G[j], G[j + 1]
            if min(ga, gb) - L2g * (ib - ia) ** 2 / 8.0 > ceps:  # chord bound, g alone
                continue
            g1a = height(ia, 1)[1]
            g1b = height(ib, 1)[1]
            if certify(ia, ib, ga, gb, g1a, g1b, L2g, L3g):
                continue
            L2, L3 = bounds(ia, ib)  # second chance with local bounds
            if certify(ia, ib, ga, gb, g1a, g1b, L2, L3):
                continue
            stack.append((ia, ib, ga, gb, g1a, g1b, 0))
        frac = self._frac
        while stack:
            ia, ib, ga, gb, g1a, g1b, depth = stack.pop()
            if depth == self._depth:
                return False  # uncertified at the deepest level
            T, Gs, G1 = [ia], [ga], [g1a]
            for f in frac:
                t = ia + (ib - ia) * f
                g, g1, _ = height(t, 1)
                if g <= ceps:
                    return False  # witness
                T.append(t)
                Gs.append(g)
                G1.append(g1)
            T.append(ib)
            Gs.append(gb)
            G1.append(g1b)
            for j in range(_SPLIT):
                a_, b_ = T[j], T[j + 1]
                L2, L3 = bounds(a_, b_)
                if not certify(a_, b_, Gs[j], Gs[j + 1], G1[j], G1[j + 1], L2, L3):
                    stack.append((a_, b_, Gs[j], Gs[j + 1], G1[j], G1[j + 1], depth + 1))
        return True
