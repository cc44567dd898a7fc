"""Diagnostics of a built graph: coverage, attractors, components and switching paths.

For every motion (subgraph) the report says

* which nodes have no edge in the subgraph (no outgoing edge, or no N-step path);
* the motion's *own cycle*: the cycle reached by following the subgraph from the motion's own
  gait nodes, and which motion's nodes that cycle lies on — if that is another motion B, the
  subgraph's *attractor* is B (the gait is not the best cycle at its own γ, see model.md);
* for every node, the number of steps to reach the own cycle, and the nodes that reach
  another cycle instead (naming the motion whose cycle it is);
* the strongly connected components of the subgraph (scipy.sparse.csgraph);

and, for every ordered pair of motions (A, B), the switching path from A's cycle to B's cycle
under B's subgraph (steps and J_path cost under γ_B) or that it is impossible.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["MotionReport", "SwitchReport", "CheckReport", "GraphCheckError", "check_graph"]


class GraphCheckError(ValueError):
    """Raised by ``check(raise_on_failure=True)``; ``.report`` holds the full report."""

    def __init__(self, report: CheckReport) -> None:
        super().__init__("graph check failed:\n  " + "\n  ".join(report.failures))
        self.report = report


@dataclass(frozen=True)
class MotionReport:
    """Diagnostics of one motion's subgraph (see module docstring)."""

    name: str
    missing_nodes: np.ndarray
    cycle: np.ndarray
    cycle_owner: str | None
    attractor: str | None
    steps_to_cycle: np.ndarray
    stray_nodes: np.ndarray
    stray_targets: tuple[str, ...]
    n_scc: int
    scc_labels: np.ndarray
    gait_cycles_agree: bool

    @property
    def ok(self) -> bool:
        return (
            self.missing_nodes.size == 0
            and self.attractor is None
            and self.cycle.size > 0
            and self.stray_nodes.size == 0
            and self.gait_cycles_agree
        )

    @property
    def max_steps_to_cycle(self) -> int:
        s = self.steps_to_cycle
        return int(s.max()) if s.size and np.all(s >= 0) else -1


@dataclass(frozen=True)
class SwitchReport:
    """Switching from motion ``src``'s cycle to motion ``dst``'s cycle under dst's subgraph.

    ``starts`` are the nodes of src's cycle; ``steps``/``cost`` per start (-1 / inf where
    impossible).  ``possible`` iff every start reaches dst's cycle.
    """

    src: str
    dst: str
    starts: np.ndarray
    steps: np.ndarray
    cost: np.ndarray

    @property
    def possible(self) -> bool:
        return self.starts.size > 0 and bool(np.all(self.steps >= 0))

    @property
    def max_steps(self) -> int:
        return int(self.steps.max()) if self.possible else -1

    def describe(self) -> str:
        if not self.possible:
            return f"{self.src} -> {self.dst}: impossible"
        return (
            f"{self.src} -> {self.dst}: {int(self.steps.min())}..{int(self.steps.max())} steps, "
            f"cost {float(np.min(self.cost)):.6g}..{float(np.max(self.cost)):.6g}"
        )


@dataclass(frozen=True)
class CheckReport:
    """Result of :func:`check_graph`."""

    motions: dict[str, MotionReport]
    switches: tuple[SwitchReport, ...]
    n_scc_full: int
    failures: tuple[str, ...] = field(default=())

    @property
    def ok(self) -> bool:
        return not self.failures

    def switch(self, src: str, dst: str) -> SwitchReport:
        for s in self.switches:
            if s.src == src and s.dst == dst:
                return s
        raise KeyError((src, dst))

    def summary(self) -> str:
        lines = [f"graph check: {'OK' if self.ok else 'FAILED'}"]
        for m in self.motions.values():
            lines.append(
                f"  {m.name}: cycle {m.cycle.tolist()} (owner {m.cycle_owner}), "
                f"max steps to cycle {m.max_steps_to_cycle}, {m.n_scc} SCCs"
            )
        lines += ["  " + s.describe() for s in self.switches]
        lines += ["  FAIL " + f for f in self.failures]
        return "\n".join(lines)


def _walk(succ: np.ndarray):
    """Functional-graph analysis of ``succ`` (-1 = dead end).

    Returns ``cycle_id`` (n,) (-1 for nodes ending at a dead end), ``dist`` (n,) steps to the
    first node on the cycle, and the list of cycles (node arrays in traversal order).
    """
    n = succ.shape[0]
    cycle_id = np.full(n, -2, np.int64)  # -2 unknown
    dist = np.full(n, -1, np.int64)
    cycles: list[np.ndarray] = []
    state = np.zeros(n, np.int8)  # 0 new, 1 on stack, 2 done
    for s in range(n):
        if state[s]:
            continue
        stack = []
        x = s
        while x >= 0 and state[x] == 0:
            state[x] = 1
            stack.append(x)
            x = int(succ[x])
        if x >= 0 and state[x] == 1:  # new cycle
            k = stack.index(x)
            cyc = np.asarray(stack[k:], np.int64)
            cid = len(cycles)
            cycles.append(cyc)
            cycle_id[cyc] = cid
            dist[cyc] = 0
            state[cyc] = 2
            stack = stack[:k]
            base_id, base_d = cid, 0
        elif x < 0:
            base_id, base_d = -1, -1
        else:
            base_id, base_d = int(cycle_id[x]), int(dist[x])
        for y in reversed(stack):
            cycle_id[y] = base_id
            base_d = base_d + 1 if base_id >= 0 else -1
            dist[y] = base_d
            state[y] = 2
    return cycle_id, dist, cycles


def _owner(nodes: np.ndarray, labels: np.ndarray) -> str | None:
    lab = [str(v) for v in labels[nodes] if str(v)]
    if not lab:
        return None
    names, counts = np.unique(lab, return_counts=True)
    return str(names[int(np.argmax(counts))])


def check_graph(graph, raise_on_failure: bool = False) -> CheckReport:
    """Run the diagnostics on a :class:`~gbmpc.graph.Graph` (see module docstring)."""
    n = graph.n_nodes
    labels = np.asarray(graph.motions, dtype=str)
    E = graph.edges
    failures: list[str] = []
    reports: dict[str, MotionReport] = {}
    analysis = {}
    for name, sg in graph.subgraphs.items():
        sg = sg if sg.edges is not None else sg.with_edges(E)
        succ = sg.successor()
        missing = np.flatnonzero(sg.first_edge < 0)
        for node in missing[:20]:
            failures.append(f"{name}: node {int(node)} has no outgoing edge in the subgraph")
        if missing.size > 20:
            failures.append(f"{name}: ... {missing.size} nodes without an edge in total")
        cycle_id, dist, cycles = _walk(succ)
        own = np.flatnonzero(labels == name)
        own_ids = sorted({int(c) for c in cycle_id[own] if c >= 0})
        agree = len(own_ids) <= 1
        if not own.size:
            failures.append(f"{name}: the motion has no gait nodes labelled {name!r}")
        elif not own_ids:
            failures.append(f"{name}: its gait nodes reach no cycle (dead end)")
        if not agree:
            failures.append(f"{name}: its gait nodes reach {len(own_ids)} different cycles")
        cid = (
            int(cycle_id[own[0]])
            if own.size and cycle_id[own[0]] >= 0
            else (own_ids[0] if own_ids else -1)
        )
        cycle = cycles[cid] if cid >= 0 else np.zeros(0, np.int64)
        owner = _owner(cycle, labels) if cid >= 0 else None
        attractor = owner if (owner is not None and owner != name) else None
        if attractor is not None:
            failures.append(
                f"{name}: attractor {attractor!r} — its subgraph leads to the cycle of motion "
                f"{attractor!r}, not its own"
            )
        on_own = cycle_id == cid if cid >= 0 else np.zeros(n, bool)
        steps = np.where(on_own, dist, -1)
        stray = np.flatnonzero(~on_own & (sg.first_edge >= 0))
        targets = tuple(
            (_owner(cycles[int(cycle_id[x])], labels) or "unlabelled")
            if cycle_id[x] >= 0
            else "dead end"
            for x in stray
        )
        if stray.size:
            tgt = sorted(set(targets))
            failures.append(
                f"{name}: {stray.size} node(s) (e.g. {int(stray[0])}) do not reach its cycle "
                f"but {', '.join(repr(t) for t in tgt)}"
            )
        has = succ >= 0
        A = csr_matrix((np.ones(int(has.sum())), (np.flatnonzero(has), succ[has])), shape=(n, n))
        n_scc, scc = connected_components(A, directed=True, connection="strong")
        reports[name] = MotionReport(
            name=name,
            missing_nodes=missing,
            cycle=cycle,
            cycle_owner=owner,
            attractor=attractor,
            steps_to_cycle=steps,
            stray_nodes=stray,
            stray_targets=targets,
            n_scc=int(n_scc),
            scc_labels=scc.astype(np.int64),
            gait_cycles_agree=agree,
        )
        analysis[name] = (sg, succ, on_own & (dist == 0))
    switches = []
    for a, ra in reports.items():
        for b in reports:
            if a == b:
                continue
            sg, succ, on_b = analysis[b]
            w = sg.weights()
            starts = ra.cycle
            st = np.full(starts.shape, -1, np.int64)
            cs = np.full(starts.shape, np.inf)
            for i, x0 in enumerate(starts):
                x, k, c = int(x0), 0, 0.0
                while 0 <= x and not on_b[x] and k <= n:
                    e = int(sg.first_edge[x])
                    if e < 0:
                        break
                    c += float(w[e])
                    x, k = int(succ[x]), k + 1
                if x >= 0 and on_b[x]:
                    st[i], cs[i] = k, c
            rep = SwitchReport(a, b, starts.copy(), st, cs)
            switches.append(rep)
            if not rep.possible:
                failures.append(f"switch {a} -> {b}: impossible")
    full = csr_matrix((np.ones(len(E)), (E.src, E.dst)), shape=(n, n))
    n_full, _ = connected_components(full, directed=True, connection="strong")
    report = CheckReport(reports, tuple(switches), int(n_full), tuple(failures))
    if raise_on_failure and not report.ok:
        raise GraphCheckError(report)
    return report
