"""Path cost of Graph-based MPC (paper Section III-C, eq. 14, 15).

``J_path = sum_k { c(x_k, x_k+1, h_k) - gamma Pr^x(x_k, x_k+1) }`` where c is the transition
cost of an edge (``"midpoint"``: the paper's J̃*_v; ``"exact"``: ∫ uᵀ R u along the cubic, see
:mod:`gbmpc.transition`) and ``Pr^x`` [m] the forward travel of the hip over the stance ankle.

Impact edges (mode ``"LR"`` or ``"RL"``, h = 0, the forced edge out of a pre-impact waypoint)
are allowed in :func:`edge_costs` and :func:`path_cost`: they cost nothing and make no progress
(the posture does not change during an impact).
"""

from __future__ import annotations

import numpy as np

from gbmpc.model import IMPACTS, MODES, Biped, check_vector
from gbmpc.transition import as_edges, check_weight, exact_cost, midpoint_cost

__all__ = ["COSTS", "progress", "edge_costs", "path_cost"]

#: Names of the transition costs.
COSTS = ("midpoint", "exact")


def _check_cost(cost) -> str:
    if not isinstance(cost, str) or cost not in COSTS:
        raise ValueError(f"cost must be 'midpoint' or 'exact', got {cost!r}")
    return cost


def _check_gamma(gamma) -> float:
    if isinstance(gamma, bool) or not isinstance(gamma, (int, float, np.integer, np.floating)):
        raise ValueError(f"gamma must be a real number >= 0, got {gamma!r}")
    g = float(gamma)
    if not np.isfinite(g) or g < 0.0:
        raise ValueError(f"gamma must be finite and >= 0, got {gamma!r}")
    return g


def _modes(mode, k: int, allow_impacts: bool = False) -> np.ndarray:
    allowed = MODES + (tuple(IMPACTS) if allow_impacts else ())
    m = np.asarray(mode, dtype=object)
    if m.ndim == 0:
        m = np.full(k, m.item(), dtype=object)
    if m.ndim != 1 or m.shape[0] != k:
        raise ValueError(f"mode must be a mode or an array of {k} modes, got shape {m.shape}")
    for v in m:
        if not isinstance(v, str) or v not in allowed:
            raise ValueError(f"mode entries must be one of {allowed}, got {v!r}")
    return m


def progress(biped: Biped, q0, q1, mode):
    """Forward travel of the hip over the stance ankle, Pr^x of eq. (15) [m].

    ``p_lx(q0) - p_lx(q1)`` in mode L, ``p_rx(q0) - p_rx(q1)`` in mode R (hip-relative ankle
    positions; the stance foot does not slip). Positive when the stance leg rotates forward.

    Parameters
    ----------
    biped : Biped
    q0, q1 : array_like, shape (5,) or (k, 5)
        Start and end postures [rad].
    mode : {"L", "R"} or array_like of k modes
        Stance mode per edge.

    Returns
    -------
    float or ndarray (k,)
    """
    a = check_vector(q0, "q0", 5, batch=True)
    b = check_vector(q1, "q1", 5, batch=True)
    batched = a.ndim == 2 or b.ndim == 2
    try:
        a2, b2 = np.broadcast_arrays(np.atleast_2d(a), np.atleast_2d(b))
    except ValueError as exc:
        raise ValueError(f"q0 and q1 have incompatible shapes {a.shape} and {b.shape}") from exc
    k = a2.shape[0]
    m = _modes(mode, k)
    pl0, pr0 = biped.ankle_positions(a2)
    pl1, pr1 = biped.ankle_positions(b2)
    out = np.where(m == "L", pl0[:, 0] - pl1[:, 0], pr0[:, 0] - pr1[:, 0]).astype(float)
    return out if batched else float(out[0])


def edge_costs(biped: Biped, x0, x1, h, mode, gamma, cost: str = "midpoint", R=None, nodes=8):
    """Per-edge terms of eq. (14), vectorised over edges.

    Parameters
    ----------
    biped : Biped
    x0, x1 : array_like, shape (10,) or (k, 10)
        Start and end states [rad, rad/s].
    h : float or array_like (k,)
        Transition times [s]; > 0 for mode edges, >= 0 (normally 0) for impact edges.
    mode : {"L", "R", "LR", "RL"} or array_like of k of them
        Mode of each edge; "LR"/"RL" are impact edges (zero cost, zero progress).
    gamma : float
        Weight of progress, >= 0 [cost units per m].
    cost : {"midpoint", "exact"}
        Transition cost: the paper's J̃*_v, or ∫ uᵀ R u along the cubic.
    R : array_like (6, 6), optional
        Input weight (identity by default).
    nodes : int
        Gauss--Legendre nodes of the exact cost.

    Returns
    -------
    c, pr, J : float or ndarray (k,)
        Transition cost [N^2 m^2 s], progress [m] and ``J = c - gamma * pr``.
    """
    cost = _check_cost(cost)
    gamma = _check_gamma(gamma)
    R = check_weight(R)
    a, b, hh, batched = as_edges(x0, x1, h, positive_h=False)
    k = hh.shape[0]
    m = _modes(mode, k, allow_impacts=True)
    flow = np.isin(m, np.array(MODES, dtype=object))
    if np.any(hh[flow] <= 0.0):
        raise ValueError(f"h must be > 0 on mode edges, got {hh[flow][hh[flow] <= 0][0]!r}")
    if np.any(hh[~flow] < 0.0):
        raise ValueError("h must be >= 0 on impact edges")
    c = np.zeros(k)
    pr = np.zeros(k)
    idx = np.flatnonzero(flow)
    if idx.size:
        mm = m[idx].astype("<U1")
        if cost == "midpoint":
            c[idx] = midpoint_cost(biped, a[idx], b[idx], hh[idx], mm, R=R)
        else:
            c[idx] = exact_cost(biped, a[idx], b[idx], hh[idx], mm, R=R, nodes=nodes)
        pr[idx] = progress(biped, a[idx, :5], b[idx, :5], mm)
    J = c - gamma * pr
    if not batched:
        return float(c[0]), float(pr[0]), float(J[0])
    return c, pr, J


def path_cost(biped: Biped, xs, hs, modes, gamma, cost: str = "midpoint", R=None, nodes=8):
    """J_path of eq. (14) for an N-step path (x_0, ..., x_N, h_0, ..., h_N-1).

    Parameters
    ----------
    biped : Biped
    xs : array_like (N+1, 10)
        Waypoints [rad, rad/s].
    hs : array_like (N,)
        Transition times [s] (0 on impact edges).
    modes : sequence of N modes in {"L", "R", "LR", "RL"}
        Mode of each edge.
    gamma : float
        Progress weight, >= 0.
    cost : {"midpoint", "exact"}
    R : array_like (6, 6), optional
    nodes : int

    Returns
    -------
    float
        ``sum_k c_k - gamma Pr_k``.
    """
    _check_cost(cost)
    _check_gamma(gamma)
    xs = np.asarray(check_vector(xs, "xs", 10, batch=True))
    if xs.ndim != 2 or xs.shape[0] < 2:
        raise ValueError(f"xs must have shape (N+1, 10) with N >= 1, got {xs.shape}")
    n = xs.shape[0] - 1
    try:
        hs = np.asarray(hs, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError("hs must be a real (N,) array") from exc
    if hs.shape != (n,):
        raise ValueError(f"hs must have shape ({n},) for {n + 1} waypoints, got {hs.shape}")
    m = np.asarray(modes, dtype=object)
    if m.shape != (n,):
        raise ValueError(f"modes must have {n} entries for {n + 1} waypoints, got {m.shape}")
    _, _, J = edge_costs(biped, xs[:-1], xs[1:], hs, m, gamma, cost=cost, R=R, nodes=nodes)
    return float(np.sum(J))
