"""Edge policies: where the controller's subgraph (first edges, cost-to-go) comes from.

The paper's controller looks up a table computed offline (III-E): :class:`TablePolicy`.  The
online-DP baseline (:mod:`gbmpc.baselines.online_dp`) solves the DP (18) at every decision
instead; both are :class:`EdgePolicy` objects injected into
:class:`gbmpc.controller.GraphController`, which keeps only the decisions.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from gbmpc.graph import Graph, Subgraph

__all__ = ["EdgePolicy", "TablePolicy"]


@runtime_checkable
class EdgePolicy(Protocol):
    """A source of the active motion's subgraph.

    ``subgraph(motion, tick)`` returns the :class:`Subgraph` to decide with; ``tick`` counts the
    controller's calls that take decisions (``reset``, ``on_impact``, and the ``update`` calls
    that start an edge, re-anchor or re-plan), so that a policy may reuse one computation for
    all look-ups of one call.
    """

    def subgraph(self, motion: str, tick: int) -> Subgraph: ...


class TablePolicy:
    """The offline table of the graph (the paper's III-F): a look-up."""

    def __init__(self, graph: Graph) -> None:
        if not isinstance(graph, Graph):
            raise ValueError(f"graph must be a gbmpc.graph.Graph, got {type(graph).__name__}")
        self.graph = graph

    def subgraph(self, motion: str, tick: int) -> Subgraph:
        return self.graph.subgraphs[motion]
