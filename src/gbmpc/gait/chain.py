"""Least-effort chains of waypoints: richer edges for the graph (beyond the paper).

One cubic per edge is the paper's transition (eq. 10): between two waypoints the trajectory is
fixed by their states and the time.  A gait's long edge (slow a → b, 0.74 s) or a start or stop
transition (rest → gait, 0.75–0.8 s) is then far costlier than the free trajectory an NMPC
plans between the same end states: the measured gap of the paper run was 54 % of ∫uᵀu.

A *chain* keeps the two end states and the total time of a path of cubic edges and inserts
interior waypoints (``splits`` per edge, at equal times; the path's own interior waypoints
become free too).  The interior states minimise the summed exact transition cost

    Σ_k ∫ u_kᵀ R u_k dt     (u by exact inverse dynamics along each cubic, Gauss–Legendre)

subject to every path constraint of the physical profile (:func:`gbmpc.constraints.path_channels`:
N, friction, CoP with the design's margin, knees, torso, heights, swing clearance over the
window, mode invariance, torques) on a grid of each cubic, by SLSQP started from the path itself
(the path sampled at the knots: the same trajectory when the path is one cubic per edge, so a
feasible start never ends worse).  The result is re-checked on a dense grid with refinement
(:func:`gbmpc.constraints.dense_margins`).

The chain's states are waypoints for a graph (``GraphSpec.extra_waypoints`` with the knot
intervals as ``extra_times``): the graph builds and checks every edge between them as between
any waypoints, and a DP that counts its horizon in steps routes through them
(``tools/refine_paper_graph.py`` writes ``configs/paper_refined.toml``).  Chains are in mode L
(stance coordinates); the mirror gives mode R.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from gbmpc import constraints as cons
from gbmpc import validation as val
from gbmpc.transition.costs import exact_cost

__all__ = ["Chain", "InfeasibleChainError", "least_effort_chain"]

#: Most interior waypoints one chain may have (SLSQP's dense Jacobian grows with the square).
MAX_KNOTS = 12


class InfeasibleChainError(RuntimeError):
    """The optimised chain violates a constraint (``violated``: ``{channel: scaled margin}``)."""

    violated: dict = {}


@dataclass(frozen=True)
class Chain:
    """A least-effort chain (mode L).

    Attributes
    ----------
    states : ndarray (K, 10)
        The interior waypoints x = (q, q̇) [rad, rad/s], in time order.
    times : ndarray (K + 2,)
        Knot times from the start [s]: 0, the K interior ones, the total time.
    cost_start, cost : float
        Summed exact transition cost of the start path and of the chain [N² m² s].
    margin : float
        Smallest scaled constraint margin of the chain on the dense re-check (>= -tol).
    margins : dict
        ``{channel: scaled minimum}`` of the dense re-check.
    iterations : int
    message : str
        SLSQP's message.
    """

    states: np.ndarray
    times: np.ndarray
    cost_start: float
    cost: float
    margin: float
    margins: dict
    iterations: int
    message: str

    def __post_init__(self) -> None:
        K = self.states.shape[0]
        if self.states.shape != (K, 10) or self.times.shape != (K + 2,):
            raise ValueError(
                f"Chain.states must be (K, 10) with times (K + 2,), got "
                f"{self.states.shape} and {self.times.shape}"
            )
        if not np.all(np.diff(self.times) > 0):
            raise ValueError("Chain.times must increase")

    @property
    def durations(self) -> np.ndarray:
        """Times of the chain's K + 1 edges [s]."""
        return np.diff(self.times)


def _knots(path, durations, splits):
    """Initial interior states (the path at the knots) and knot times."""
    times, z0, t = [0.0], [], 0.0
    for i, h in enumerate(durations):
        n = splits[i]
        for j in range(1, n + 1):
            q, qd, _ = cons.hermite(path[i], path[i + 1], h, np.array([j / (n + 1)]))
            z0.append(np.concatenate([q[0], qd[0]]))
            times.append(t + h * j / (n + 1))
        t += h
        if i < len(durations) - 1:
            z0.append(path[i + 1])
            times.append(t)
    times.append(t)
    return np.array(z0, dtype=float), np.array(times)


def least_effort_chain(
    biped,
    path,
    durations,
    splits,
    limits: cons.Limits,
    phase: tuple[float, float] = (0.0, 1.0),
    R=None,
    grid: int = 24,
    maxiter: int = 400,
    tol: float = 0.05,
    restarts: int = 3,
) -> Chain:
    """The least-effort chain through the end states of a path of mode-L cubic edges.

    Parameters
    ----------
    biped : gbmpc.model.Biped
    path : array_like (n + 1, 10)
        States of the path's waypoints; the first and last stay fixed.
    durations : array_like (n,)
        Times of the path's edges [s], each > 0.
    splits : sequence of n int
        Interior waypoints inserted in each edge (0..MAX_KNOTS in all with the path's own).
    limits : gbmpc.constraints.Limits
        The constraints (normally the gait design's, ``GaitDesign.limits()``).
    phase : (float, float)
        Swing fraction at the start and the end of the path (0 = lift-off, 1 = touchdown), for
        the clearance window and the mode-invariance channel; e.g. (0, T1/T) for a → b.
    R : array_like (6, 6), optional
        Input weight of the cost (identity).
    grid : int
        Constraint samples per edge minus one (>= 2).
    maxiter : int
        SLSQP iterations per run (>= 1).
    restarts : int
        SLSQP runs restarted from the last iterate while it is infeasible or unconverged.
    tol : float
        Largest violation of a scaled constraint accepted on the dense re-check (0.05 =
        0.5 mm, 0.05 N m, 0.05 % of the weight).

    Returns
    -------
    Chain

    Raises
    ------
    ValueError
        Naming the argument (shape, range).
    InfeasibleChainError
        When the optimised chain violates a constraint by more than ``tol``.
    """
    path = val.check_array(path, "path", (None, 10))
    n = path.shape[0] - 1
    if n < 1:
        raise ValueError(f"path must have at least 2 states, got {path.shape[0]}")
    durations = val.check_array(durations, "durations", (n,))
    if np.any(durations <= 0):
        raise ValueError(f"durations must be > 0 s, got {durations.tolist()}")
    if len(splits) != n:
        raise ValueError(f"splits must have one entry per edge ({n}), got {len(splits)}")
    splits = [val.check_int(s, f"splits[{i}]", 0, MAX_KNOTS) for i, s in enumerate(splits)]
    K = sum(splits) + n - 1
    if not 1 <= K <= MAX_KNOTS:
        raise ValueError(f"splits: the chain must have 1..{MAX_KNOTS} interior waypoints, got {K}")
    p0 = val.check_real(phase[0], "phase[0]", 0.0, 1.0)
    p1 = val.check_real(phase[1], "phase[1]", 0.0, 1.0)
    if p1 <= p0:
        raise ValueError(
            f"phase must increase (allowed: 0 <= phase[0] < phase[1] <= 1), got {phase}"
        )
    grid = val.check_int(grid, "grid", 2, 1000)
    maxiter = val.check_int(maxiter, "maxiter", 1, 100000)
    tol = val.check_real(tol, "tol", 0.0, 10.0)
    restarts = val.check_int(restarts, "restarts", 0, 100)

    z0, times = _knots(path, durations, splits)
    h = np.diff(times)
    total = times[-1]
    use = cons.active_mask(limits, cons.PATH_CHANNELS)
    s = np.linspace(0.0, 1.0, grid + 1)
    phases = [p0 + (p1 - p0) * (times[k] + s * h[k]) / total for k in range(K + 1)]

    def chain_states(z):
        return np.vstack([path[:1], z.reshape(K, 10), path[-1:]])

    def cost(z):
        X = chain_states(z)
        return float(np.sum(exact_cost(biped, X[:-1], X[1:], h, "L", R=R)))

    def margins(z):
        X = chain_states(z)
        out = []
        for k in range(K + 1):
            q, qd, v = cons.hermite(X[k], X[k + 1], h[k], s)
            G = cons.path_channels(biped, q, qd, v, phases[k], limits)[0][:, use]
            out.append(np.where(np.isfinite(G), G, 1e3).ravel())
        return np.concatenate(out)

    c0 = cost(z0.ravel())
    scale = 1.0 / max(c0, 1e-9)  # SLSQP sees an objective of order 1, like the margins
    best = (c0, z0.ravel()) if np.min(margins(z0.ravel())) >= 0.0 else (np.inf, z0.ravel())
    z, nit, message = z0.ravel(), 0, ""
    for _ in range(restarts + 1):  # restart from the last iterate while it is infeasible
        res = minimize(
            lambda x: scale * cost(x),
            z,
            method="SLSQP",
            constraints=[{"type": "ineq", "fun": margins}],
            options={"maxiter": maxiter, "ftol": 1e-10},
        )
        z, nit, message = res.x, nit + int(res.nit), str(res.message)
        fz = cost(z)
        feasible = np.min(margins(z)) >= -1e-6
        if feasible and fz < best[0]:
            best = (fz, z)
        if feasible and res.success:
            break
    if np.isfinite(best[0]):  # the best feasible point (never worse than a feasible start)
        fz, z = best
    X = chain_states(z)
    ph = p0 + (p1 - p0) * times / total  # swing fraction at the knots
    edges = [(X[k], X[k + 1], h[k], ph[k], ph[k + 1]) for k in range(K + 1)]
    dense = {k: v[0] for k, v in cons.dense_margins(biped, edges, limits, n=200).items()}
    worst = min(dense.values())
    if worst < -tol:
        err = InfeasibleChainError(
            f"least_effort_chain: the optimised chain violates "
            f"{', '.join(f'{k} ({v:.3g})' for k, v in dense.items() if v < -tol)} "
            f"(SLSQP: {message})"
        )
        err.violated = {k: v for k, v in dense.items() if v < -tol}
        raise err
    return Chain(
        states=X[1:-1].copy(),
        times=times,
        cost_start=c0,
        cost=fz,
        margin=float(worst),
        margins=dense,
        iterations=nit,
        message=message,
    )
