"""One motion per commanded speed: the cost that selects a speed, fitted to the gait family.

The paper's idea is one cost function per motion and one subgraph per cost.  A speed
motion for v* uses

    w_e = c_e - γ (Pr_e - v* h_e)                                                 (S1)

(c_e the transition cost, Pr_e the hip progress of the edge, h_e its duration; impact
edges have h = Pr = 0 and cost 0): the paper's eq. (14) with the progress measured against a
reference that moves at v*, i.e. ``gamma = γ`` and a price of time ``time_weight = γ v*``.

Why (S1) selects v*.  Over one half cycle (three edges: two transitions and the impact) a
gait j of the family pays ``E_j - γ d_j`` with ``E_j`` its effort and
``d_j = Pr_j - v* T_j`` the distance by which it runs ahead of the reference; the gait
designed for v* has ``d = 0``.  It is the cheapest half cycle of the family iff for every
other gait j ``E_j - γ d_j >= E_k``, i.e.

    max_{d_j < 0} (E_k - E_j) / (-d_j)  <=  γ  <=  min_{d_j > 0} (E_j - E_k) / d_j.

For a forward v* the slower gaits (d < 0) need less effort, so γ > 0 is a reward for being
ahead; for a backward v* the slower gaits have d > 0 and γ < 0: the sign of γ mirrors with
the direction of walking.  The interval exists when the family's effort per half cycle is
convex enough along speed; :func:`fit_speed_costs` returns the γ in the middle of it (the
geometric mean of its ends, or the finite end ×/÷ 2) and the margin, and says when it is
empty.  A linear (S1) cannot hold a stand-still (v* = 0) against walks that cost less than
standing (standing with bent knees costs 330 per 0.5 s, slow walking 10-60 per half cycle),
so the stand-still motion uses the quadratic form ``κ Pr_e²`` (``speed = 0``,
``speed_weight = κ``): any progress costs κ Pr², the stand-still self-loop nothing.

Where the family is not convex enough for (S1) alone (at 0.3 m/s: the gaits of 0.1 and
0.2 m/s are pinned at the shortest edges, h = 0.2 s, and cost as little per half cycle as
each other), the motion adds the quadratic tracking term ``κ (Pr_e - v* h_e)^2`` (the
squared distance by which an edge runs ahead of or behind the reference); κ is the
smallest of a geometric ladder for which the interval of γ is non-empty.  The quadratic
term is not zero on the own gait (its progress is not uniform within the half cycle), which
is why it is used only where needed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SpeedCost", "fit_speed_costs", "half_cycle"]


@dataclass(frozen=True)
class SpeedCost:
    """The fitted cost (S1) of one speed motion.

    Attributes
    ----------
    speed : float
        Commanded speed v* [m/s].
    gamma : float
        γ of (S1) [cost / m]; the motion's ``time_weight`` is ``gamma * speed``.
    lo, hi : float
        The admissible interval of γ (±inf where one-sided).
    margin : float
        Smallest ``E_j - γ d_j - E_k`` over the other gaits (> 0: the own gait is the
        family's cheapest half cycle under this cost).
    speed_weight : float
        κ of the quadratic tracking term (0 where (S1) alone separates the gait).
    """

    speed: float
    gamma: float
    lo: float
    hi: float
    margin: float
    speed_weight: float = 0.0

    @property
    def time_weight(self) -> float:
        return self.gamma * self.speed

    @property
    def ok(self) -> bool:
        return self.lo <= self.hi and self.margin > 0


def half_cycle(biped, gait) -> tuple[float, float, float, np.ndarray, np.ndarray]:
    """Effort E, progress Pr [m], time T [s] of one half cycle, and per edge (Pr_e, h_e)."""
    from gbmpc import cost

    xs = np.stack([gait.x("a"), gait.x("b"), gait.x("c")])
    h = np.array([gait.T1, gait.T - gait.T1])
    c, pr, _ = cost.edge_costs(biped, xs[:-1], xs[1:], h, ["L", "L"], 0.0, "exact")
    return float(np.sum(c)), float(np.sum(pr)), float(gait.T), np.asarray(pr), h


KAPPAS = (0.0,) + tuple(float(10.0 ** (k / 2)) for k in range(4, 15))


def _interval(dE, d, others):
    neg = others & (d < -1e-9)
    pos = others & (d > 1e-9)
    lo = float(np.max(-dE[neg] / -d[neg])) if neg.any() else -np.inf
    hi = float(np.min(dE[pos] / d[pos])) if pos.any() else np.inf
    if np.isfinite(lo) and np.isfinite(hi):
        if lo > 0 and hi > 0:
            gam = float(np.sqrt(lo * hi))
        elif lo < 0 and hi < 0:
            gam = -float(np.sqrt(lo * hi))
        else:
            gam = 0.5 * (lo + hi)
    elif np.isfinite(lo):
        gam = 2.0 * lo if lo > 0 else 0.5 * lo
    elif np.isfinite(hi):
        gam = 0.5 * hi if hi > 0 else 2.0 * hi
    else:
        gam = 0.0
    marg = dE - gam * d
    margin = float(np.min(marg[others])) if others.any() else np.inf
    return lo, hi, gam, margin


def fit_speed_costs(biped, gaits, kappa_min: float = 0.0) -> list[SpeedCost]:
    """γ (and κ where needed) for every gait of ``gaits`` (a speed family) against the others.

    Parameters
    ----------
    biped : Biped
    gaits : sequence of Gait
        Walking gaits, each designed for its ``metrics["target_speed"]``.
    kappa_min : float
        Smallest κ tried (the ladder :data:`KAPPAS` from there on).
    """
    hc = [half_cycle(biped, g) for g in gaits]
    E = np.array([x[0] for x in hc])
    Pr = np.array([x[1] for x in hc])
    T = np.array([x[2] for x in hc])
    speeds = np.array([float(g.metrics["target_speed"]) for g in gaits])
    out = []
    for k, v in enumerate(speeds):
        d = Pr - v * T
        Q = np.array([float(np.sum((x[3] - v * x[4]) ** 2)) for x in hc])
        others = np.arange(len(gaits)) != k
        best = None
        for kap in [kappa_min] + [x for x in KAPPAS if x > kappa_min]:
            dE = (E + kap * Q) - (E[k] + kap * Q[k])
            lo, hi, gam, margin = _interval(dE, d, others)
            best = SpeedCost(float(v), gam, lo, hi, margin, kap)
            if best.ok:
                break
        out.append(best)
    return out
