"""Online-DP baseline: the same graph, the DP (18) solved online at every waypoint.

:class:`OnlineDPController` is :class:`gbmpc.controller.GraphController` with one change: its
edge policy (:class:`OnlineDPPolicy`) has no offline subgraphs. Whenever the controller needs
the active motion's first edges (at every waypoint decision, a touchdown re-entry or a reset)
it solves the N-step DP (18) over the
whole edge set for that motion's γ, N and cost, and uses the fresh table. The inter-waypoint law
(the III-F cubic + exact inverse dynamics) is the same code.

This separates the value of the offline table (decisions in O(1)) from the value of the cubic +
inverse-dynamics law: both controllers take the same decisions (the DP is deterministic), so
their closed loops are identical and only the time per decision differs.

Only the sort of the edges by source node (:class:`gbmpc.graph.SortedEdges`, a property of the
graph, not of γ) is precomputed; the DP itself (O(N |E|)) runs online.
"""

from __future__ import annotations

import time

import numpy as np

from gbmpc.controller import GraphController
from gbmpc.graph import Graph, SortedEdges, solve_dp

__all__ = ["OnlineDPController", "OnlineDPPolicy"]


class OnlineDPPolicy:
    """An :class:`gbmpc.policy.EdgePolicy` that solves the DP (18) at every decision.

    Parameters
    ----------
    graph : Graph
        The graph; its subgraphs give only (γ, N, cost) per motion — their tables are not used.

    Attributes
    ----------
    dp_times : list of float
        Wall time [s] of every online DP solve.
    """

    def __init__(self, graph: Graph) -> None:
        if not isinstance(graph, Graph):
            raise ValueError(f"graph must be a gbmpc.graph.Graph, got {type(graph).__name__}")
        self._specs = {
            name: (float(sg.gamma), int(sg.N), str(sg.cost), sg.horizon)
            for name, sg in graph.subgraphs.items()
        }
        self._sorted = SortedEdges(graph.edges, graph.n_nodes)
        self._edges = graph.edges
        self._n = graph.n_nodes
        self.dp_times: list[float] = []
        self._cache_key = None
        self._cache = None

    def subgraph(self, motion: str, tick: int):
        """The DP (18) for ``motion``, solved now (one solve per controller call ``tick``)."""
        # Several look-ups within one decision (e.g. the edge and the re-entry check) reuse the
        # solve of that call; every new deciding call of update / on_impact / reset solves again.
        key = (motion, tick)
        if key == self._cache_key:
            return self._cache
        gamma, N, cost, horizon = self._specs[motion]
        t0 = time.perf_counter()
        sg = solve_dp(
            self._edges,
            self._n,
            gamma,
            N,
            cost,
            keep_policy=False,
            sorted_edges=self._sorted,
            horizon=horizon,
        )
        self.dp_times.append(time.perf_counter() - t0)
        self._cache_key, self._cache = key, sg
        return sg

    def dp_stats(self) -> dict:
        """Median / p99 / max DP time [µs] and the number of solves."""
        a = np.array(self.dp_times) * 1e6
        if a.size == 0:
            return {"solves": 0}
        return {
            "solves": int(a.size),
            "median_us": float(np.median(a)),
            "p99_us": float(np.percentile(a, 99)),
            "max_us": float(a.max()),
        }


class OnlineDPController(GraphController):
    """GraphController with the :class:`OnlineDPPolicy` (the DP solved at every decision).

    Parameters
    ----------
    graph : Graph
    *args, **kwargs
        As :class:`GraphController` (biped, motion, law, ...), without ``policy``.
    """

    def __init__(self, graph: Graph, *args, **kwargs) -> None:
        if "policy" in kwargs:
            raise ValueError("OnlineDPController sets its own policy; pass no 'policy'")
        super().__init__(graph, *args, policy=OnlineDPPolicy(graph), **kwargs)

    @property
    def dp_times(self) -> list[float]:
        """Wall time [s] of every online DP solve."""
        return self.policy.dp_times

    def dp_stats(self) -> dict:
        """Median / p99 / max DP time [µs] and the number of solves."""
        return self.policy.dp_stats()
