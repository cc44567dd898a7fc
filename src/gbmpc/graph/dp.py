"""Dynamic programming over the edge set: the recursion (18) and the subgraphs of III-E.

``J*(x; 0) = 0`` and ``J*(x; n) = min_{e=(x, x1, h) ∈ E} { w_e + J*(x1; n-1) }`` with
``w_e = c_e - γ Pr_e`` (eq. 14).  A node without outgoing edges, or one from which no n-step
path exists, has ``J*(x; n) = +inf``.  The subgraph for γ keeps, for every node, the first edge
of its N-step optimal path: the minimiser at the *last* stage n = N.

Implementation: the edges are sorted by source once (a stable sort, so within a source the
original edge order is kept); every stage is then a gather ``J[dst]``, an add and one
``np.minimum.reduceat`` over the source segments — O(|E|) work, no Python loop over edges.
The argmin (only needed where it is stored) is a second ``reduceat`` over the positions that
attain the minimum, which picks the lowest edge index among exact ties.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gbmpc.graph.edges import EdgeSet

#: What the DP horizon N counts (:func:`solve_dp`).
HORIZONS = ("edges", "steps")

__all__ = ["HORIZONS", "Subgraph", "SortedEdges", "solve_dp", "PathResult"]


@dataclass(frozen=True)
class PathResult:
    """A path in the graph: ``nodes`` (steps + 1,), ``edges`` (steps,), total ``cost``."""

    nodes: np.ndarray
    edges: np.ndarray
    cost: float

    @property
    def steps(self) -> int:
        return int(self.edges.shape[0])


class SortedEdges:
    """Edges of an :class:`EdgeSet` sorted by source (CSR-like), reusable across γ.

    Attributes
    ----------
    order : int64 (k,)
        Edge indices in sorted position order (stable: ties keep edge order).
    dst : int32 (k,)
        Destinations in sorted order.
    starts : int64 (m,)
        Start position of each non-empty source segment.
    nodes : int64 (m,)
        The source node of each segment.
    """

    def __init__(self, edges: EdgeSet, n_nodes: int) -> None:
        if len(edges) and int(edges.src.max()) >= n_nodes:
            raise ValueError(f"edge source out of range for n_nodes={n_nodes}")
        if len(edges) and int(edges.dst.max()) >= n_nodes:
            raise ValueError(f"edge destination out of range for n_nodes={n_nodes}")
        self.n_nodes = int(n_nodes)
        self.order = np.argsort(edges.src, kind="stable")
        src = edges.src[self.order]
        self.dst = np.ascontiguousarray(edges.dst[self.order])
        if len(src):
            first = np.empty(len(src), bool)
            first[0] = True
            np.not_equal(src[1:], src[:-1], out=first[1:])
            self.starts = np.flatnonzero(first)
        else:
            self.starts = np.zeros(0, np.int64)
        self.nodes = src[self.starts].astype(np.int64)
        self.pos = np.arange(len(src), dtype=np.int64)


@dataclass(frozen=True, eq=False)
class Subgraph:
    """The subgraph of one cost function (γ) and horizon N.

    Attributes
    ----------
    gamma : float
    N : int
        Horizon of the DP.
    cost : str
        "midpoint" or "exact" (which transition cost the weights use).
    first_edge : int32 (n,)
        Index (into the EdgeSet) of the first edge of each node's N-step optimal path; -1 where
        the node has no outgoing edge or no N-step path exists (``cost_to_go`` = inf).
    cost_to_go : float64 (n,)
        ``J*(x; N, γ)``.
    policy : int32 (N, n) or None
        ``policy[n-1, x]`` = argmin at stage n (n steps to go), so ``policy[N-1] ==
        first_edge``.  Memory 4·N·|X| bytes (N = 100, |X| = 10⁴: 4 MB); None if the DP was
        run with ``keep_policy=False`` (then :meth:`path` is unavailable; re-solve).
    edges : EdgeSet or None
        The edge set the subgraph refers to (not part of equality).
    speed : float or None
        Commanded speed v* [m/s] of a speed motion (None: a γ motion, eq. 14).
    speed_weight : float
        Weight of the squared speed deviation ``(Pr_e - v* h_e)^2`` [1/m²] (see
        :meth:`EdgeSet.weights`).
    time_weight : float
        Price of time β: the weights gain ``β h_e``.
    distance_weight : float
        λ of the L1 tracking term ``λ |Pr_e - v* h_e|``.
    horizon : {"edges", "steps"}
        What N counts (:func:`solve_dp`): edges (the paper's recursion (18)) or steps, i.e.
        impact edges (the edges between two touchdowns do not use up the horizon).
    """

    gamma: float
    N: int
    cost: str
    first_edge: np.ndarray
    cost_to_go: np.ndarray
    policy: np.ndarray | None = None
    edges: EdgeSet | None = field(default=None, repr=False, compare=False)
    speed: float | None = None
    speed_weight: float = 0.0
    time_weight: float = 0.0
    distance_weight: float = 0.0
    horizon: str = "edges"

    def __post_init__(self) -> None:
        if self.horizon not in HORIZONS:
            raise ValueError(f"Subgraph.horizon must be one of {HORIZONS}, got {self.horizon!r}")
        fe = np.asarray(self.first_edge, dtype=np.int32)
        J = np.asarray(self.cost_to_go, dtype=np.float64)
        if fe.ndim != 1 or J.shape != fe.shape:
            raise ValueError("Subgraph.first_edge and cost_to_go must be 1-D of equal length")
        if int(self.N) < 1:
            raise ValueError(f"Subgraph.N must be >= 1, got {self.N}")
        object.__setattr__(self, "N", int(self.N))
        object.__setattr__(self, "gamma", float(self.gamma))
        if self.speed is not None:
            if not np.isfinite(self.speed):
                raise ValueError(f"Subgraph.speed must be finite or None, got {self.speed!r}")
            object.__setattr__(self, "speed", float(self.speed))
        sw = float(self.speed_weight)
        if not np.isfinite(sw) or sw < 0:
            raise ValueError(f"Subgraph.speed_weight must be finite and >= 0, got {sw!r}")
        object.__setattr__(self, "speed_weight", sw)
        tw = float(self.time_weight)
        if not np.isfinite(tw):
            raise ValueError(f"Subgraph.time_weight must be finite, got {tw!r}")
        object.__setattr__(self, "time_weight", tw)
        dw = float(self.distance_weight)
        if not np.isfinite(dw) or dw < 0:
            raise ValueError(f"Subgraph.distance_weight must be finite and >= 0, got {dw!r}")
        object.__setattr__(self, "distance_weight", dw)
        object.__setattr__(self, "first_edge", fe)
        object.__setattr__(self, "cost_to_go", J)
        if self.policy is not None:
            P = np.asarray(self.policy, dtype=np.int32)
            if P.shape != (self.N, fe.shape[0]):
                raise ValueError(f"Subgraph.policy must have shape {(self.N, fe.shape[0])}")
            if not np.array_equal(P[-1], fe):
                raise ValueError("Subgraph.policy[N-1] must equal first_edge")
            object.__setattr__(self, "policy", P)
            P.setflags(write=False)
        fe.setflags(write=False)
        J.setflags(write=False)
        if self.edges is not None and fe.size and int(fe.max()) >= len(self.edges):
            raise ValueError("Subgraph.first_edge refers to an edge outside the EdgeSet")

    @property
    def n_nodes(self) -> int:
        return int(self.first_edge.shape[0])

    @property
    def edge(self) -> np.ndarray:
        """Alias of ``first_edge`` (the subgraph's edge out of every node, -1 = none)."""
        return self.first_edge

    def with_edges(self, edges: EdgeSet) -> Subgraph:
        """The same subgraph bound to ``edges``."""
        return Subgraph(
            self.gamma,
            self.N,
            self.cost,
            self.first_edge,
            self.cost_to_go,
            self.policy,
            edges,
            self.speed,
            self.speed_weight,
            self.time_weight,
            self.distance_weight,
            self.horizon,
        )

    def _need_edges(self) -> EdgeSet:
        if self.edges is None:
            raise ValueError("this Subgraph is not bound to an EdgeSet (use with_edges)")
        return self.edges

    def successor(self) -> np.ndarray:
        """Next node of every node under the subgraph (int64 (n,), -1 = none)."""
        E = self._need_edges()
        fe = self.first_edge
        nxt = np.full(fe.shape, -1, np.int64)
        has = fe >= 0
        nxt[has] = E.dst[fe[has]]
        return nxt

    def weights(self) -> np.ndarray:
        """Edge weights (``c - γ Pr``, plus the speed term of a speed motion) of the bound
        edge set under this subgraph's cost."""
        return self._need_edges().weights(
            self.gamma,
            self.cost,
            self.speed,
            self.speed_weight,
            self.time_weight,
            self.distance_weight,
        )

    def path(self, node: int, steps: int | None = None) -> PathResult:
        """The N-step optimal path from ``node`` (its first ``steps`` edges, default N).

        Uses the stored per-stage argmin ``policy``.  Its cost (all N steps) equals
        ``cost_to_go[node]``.  With ``horizon == "steps"``, ``steps`` counts impact edges: the
        path runs to the end of its ``steps``-th impact edge.

        Raises
        ------
        ValueError
            If no policy is stored, ``steps`` is not in [0, N], or ``node`` has no N-step path.
        """
        if self.policy is None:
            raise ValueError("path() needs the per-stage policy: solve_dp(..., keep_policy=True)")
        steps = self.N if steps is None else int(steps)
        if not 0 <= steps <= self.N:
            raise ValueError(f"steps must be in [0, {self.N}], got {steps}")
        node = int(node)
        if not 0 <= node < self.n_nodes:
            raise ValueError(f"node must be in [0, {self.n_nodes}), got {node}")
        if not np.isfinite(self.cost_to_go[node]):
            raise ValueError(f"node {node} has no {self.N}-step path (cost-to-go is inf)")
        E = self._need_edges()
        w = self.weights()
        nodes = [node]
        eidx = []
        x = node
        if self.horizon == "edges":
            for s in range(steps):
                e = int(self.policy[self.N - 1 - s, x])
                eidx.append(e)
                x = int(E.dst[e])
                nodes.append(x)
        else:  # steps: the stage advances on impact edges only (at most n edges per stage)
            stage = self.N
            while stage > self.N - steps:
                if len(eidx) > (self.N + 1) * (self.n_nodes + 1):
                    raise RuntimeError("path did not reach its impacts (corrupt policy)")
                e = int(self.policy[stage - 1, x])
                eidx.append(e)
                x = int(E.dst[e])
                nodes.append(x)
                if E.is_impact[e]:
                    stage -= 1
        eidx_a = np.asarray(eidx, dtype=np.int64)
        return PathResult(np.asarray(nodes, np.int64), eidx_a, float(w[eidx_a].sum()))

    def rollout(self, node: int, steps: int) -> PathResult:
        """Follow the subgraph (receding horizon: first edges only) for ``steps`` steps.

        Stops early at a node without an edge in the subgraph.
        """
        E = self._need_edges()
        w = self.weights()
        x = int(node)
        nodes, eidx = [x], []
        for _ in range(int(steps)):
            e = int(self.first_edge[x])
            if e < 0:
                break
            eidx.append(e)
            x = int(E.dst[e])
            nodes.append(x)
        eidx_a = np.asarray(eidx, dtype=np.int64)
        return PathResult(np.asarray(nodes, np.int64), eidx_a, float(w[eidx_a].sum()))

    def arrays(self) -> dict[str, np.ndarray]:
        out = {"first_edge": self.first_edge, "cost_to_go": self.cost_to_go}
        if self.policy is not None:
            out["policy"] = self.policy
        return out


def solve_dp(
    edges: EdgeSet,
    n_nodes: int,
    gamma: float,
    N: int,
    cost: str = "midpoint",
    *,
    keep_policy: bool = True,
    sorted_edges: SortedEdges | None = None,
    progress: bool = False,
    speed: float | None = None,
    speed_weight: float = 0.0,
    time_weight: float = 0.0,
    distance_weight: float = 0.0,
    horizon: str = "edges",
) -> Subgraph:
    """Solve the DP (18) for horizon ``N`` and return the subgraph of γ.

    Parameters
    ----------
    edges : EdgeSet
    n_nodes : int
        Number of nodes |X| (nodes may have no edges).
    gamma : float
        Weight of the progress in ``w_e = c_e - γ Pr_e``.
    N : int
        Horizon (≥ 1).
    cost : {"midpoint", "exact"}
        Which transition cost to use (must be computed, i.e. not NaN, on every edge).
    keep_policy : bool
        Store the argmin of every stage (int32, N × |X|, i.e. 4·N·|X| bytes) so that
        :meth:`Subgraph.path` can reconstruct N-step optimal paths.  If False only the last
        stage's argmin is computed (faster, O(|X|) memory).
    sorted_edges : SortedEdges, optional
        Pre-sorted edges (reuse across several γ).
    progress : bool
        Show a tqdm progress bar over the stages.
    speed, speed_weight, time_weight, distance_weight : float or None, float, float, float
        A speed motion: the weights gain ``time_weight * h_e``,
        ``speed_weight * (Pr_e - speed * h_e)^2`` and ``distance_weight * |Pr_e - speed h_e|``;
        ``speed`` is also the motion's commanded speed (for ``GraphController.set_speed``).
    horizon : {"edges", "steps"}
        What N counts.  "edges" is the paper's recursion (18):
        ``J_n(x) = min_e w_e + J_{n-1}(dst e)``.  "steps" counts impact edges only:
        ``J_n(x) = min_e w_e + (J_{n-1} if e is an impact else J_n)(dst e)``, solved in each
        stage by Bellman–Ford over the non-impact edges.  With the edge count a step made of
        more (cheaper) edges earns less progress per horizon, so finer waypoints are never
        chosen; the step count removes that bias.  Needs every cycle of non-impact edges to
        have weight >= 0 (no progress is made without a touchdown), else ValueError.

    Returns
    -------
    Subgraph
        ``first_edge`` = argmin at stage N (lowest edge index among exact ties), -1 where
        ``cost_to_go`` is inf.

    Notes
    -----
    Time O(N |E|), memory O(|E|) for the sorted edges and weights plus O(|X|) per stage
    (two cost-to-go vectors), plus the optional policy table.
    """
    if cost not in ("midpoint", "exact"):
        raise ValueError(f"cost must be 'midpoint' or 'exact', got {cost!r}")
    if horizon not in HORIZONS:
        raise ValueError(f"horizon must be one of {HORIZONS}, got {horizon!r}")
    N = int(N)
    if N < 1:
        raise ValueError(f"N must be >= 1, got {N}")
    n_nodes = int(n_nodes)
    if n_nodes < 1:
        raise ValueError(f"n_nodes must be >= 1, got {n_nodes}")
    gamma = float(gamma)
    if not np.isfinite(gamma):
        raise ValueError(f"gamma must be finite, got {gamma}")
    w_all = edges.weights(gamma, cost, speed, speed_weight, time_weight, distance_weight)
    se = sorted_edges if sorted_edges is not None else SortedEdges(edges, n_nodes)
    if se.n_nodes != n_nodes or len(se.order) != len(edges):
        raise ValueError("sorted_edges does not match edges / n_nodes")
    w = np.ascontiguousarray(w_all[se.order])
    dst, starts, seg_nodes = se.dst, se.starts, se.nodes
    J = np.zeros(n_nodes)
    Jn = np.empty(n_nodes)
    vals = np.empty(len(w))
    policy = np.full((N, n_nodes), -1, np.int32) if keep_policy else None
    seg_len = np.diff(np.append(starts, len(w)))
    big = np.int64(len(w))
    stages = range(1, N + 1)
    if progress:
        from tqdm.auto import tqdm

        stages = tqdm(stages, desc=f"DP γ={gamma:g}", unit="stage")
    steps = horizon == "steps"
    if steps:
        imp = np.asarray(edges.is_impact)[se.order]
        via_impact = np.empty(len(w))
    for n in stages:
        Jn.fill(np.inf)
        if len(w) and steps:
            # J_n = min(w + J_{n-1}(dst)) over impacts, then relaxed over the non-impact edges
            # until it stops changing (no negative non-impact cycle: at most |X| rounds); the
            # impact edges' values depend on J_{n-1} only: computed once per stage
            np.take(J, dst, out=via_impact)
            via_impact += w
            for _ in range(n_nodes + 1):
                np.take(Jn, dst, out=vals)
                vals += w
                np.copyto(vals, via_impact, where=imp)
                seg_min = np.minimum.reduceat(vals, starts)
                if np.array_equal(seg_min, Jn[seg_nodes]):
                    break
                Jn[seg_nodes] = seg_min
            else:
                raise ValueError(
                    "horizon 'steps' needs every cycle of non-impact edges to have weight >= 0; "
                    f"stage {n} does not converge (a negative non-impact cycle)"
                )
        elif len(w):
            np.take(J, dst, out=vals)
            vals += w
            seg_min = np.minimum.reduceat(vals, starts)
            Jn[seg_nodes] = seg_min
        if len(w):
            if keep_policy or n == N:
                arg = _segment_argmin(vals, seg_min, seg_len, starts, se.pos, big)
                row = np.full(n_nodes, -1, np.int32)
                finite = np.isfinite(seg_min)
                row[seg_nodes[finite]] = se.order[arg[finite]]
                if policy is not None:
                    policy[n - 1] = row
                last = row
        J, Jn = Jn, J
    if not len(w):
        last = np.full(n_nodes, -1, np.int32)
    return Subgraph(
        gamma,
        N,
        cost,
        last,
        J.copy(),
        policy,
        edges,
        speed,
        speed_weight,
        time_weight,
        distance_weight,
        horizon,
    )


def _segment_argmin(vals, seg_min, seg_len, starts, pos, big):
    """Position of the first entry of each segment equal to its minimum."""
    hit = vals == np.repeat(seg_min, seg_len)
    cand = np.where(hit, pos, big)
    return np.minimum.reduceat(cand, starts)
