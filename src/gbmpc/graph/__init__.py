"""Graph construction of Graph-based MPC (paper III-E): edges, DP (18), subgraphs, checks.

Public names:

* :class:`EdgeSet` — the edge set E as arrays (costs, progress, impact flags, contact margins);
* :func:`solve_dp` → :class:`Subgraph` — the recursion (18) and the first edges of the N-step
  optimal paths;
* :class:`Graph` — nodes, times, edges and subgraphs; ``save``/``load`` (.npz, hashed);
* :class:`GraphSpec` — what to build (TOML); :func:`load_gait_waypoints` — gait JSON reader;
* ``Graph.check()`` → :class:`CheckReport`;
* :func:`build_edges` / :func:`build_graph` — evaluate candidate edges with the transition and
  cost modules (serial, process pool or dask).
"""

from gbmpc.graph.build import build_edges, build_graph, candidate_edges
from gbmpc.graph.checks import CheckReport, GraphCheckError, MotionReport, SwitchReport, check_graph
from gbmpc.graph.dp import HORIZONS, PathResult, SortedEdges, Subgraph, solve_dp
from gbmpc.graph.edges import KINDS, EdgeSet, check_impact_structure
from gbmpc.graph.io import (
    GAIT_SCHEMA,
    SCHEMA,
    GaitWaypoints,
    Graph,
    GraphSpec,
    MotionSpec,
    load_gait_waypoints,
)

__all__ = [
    "KINDS",
    "SCHEMA",
    "GAIT_SCHEMA",
    "EdgeSet",
    "check_impact_structure",
    "SortedEdges",
    "Subgraph",
    "HORIZONS",
    "PathResult",
    "solve_dp",
    "Graph",
    "GraphSpec",
    "MotionSpec",
    "GaitWaypoints",
    "load_gait_waypoints",
    "CheckReport",
    "MotionReport",
    "SwitchReport",
    "GraphCheckError",
    "check_graph",
    "build_edges",
    "build_graph",
    "candidate_edges",
]
