"""The paper's graph (configs/paper.toml, shipped gaits): cycles, Bellman, switches, attractors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gbmpc import Biped
from gbmpc.graph import GraphSpec, build_graph

ROOT = Path(__file__).resolve().parents[1]
BIPED = Biped()


@pytest.fixture(scope="module")
def spec():
    return GraphSpec.from_toml(ROOT / "configs" / "paper.toml")


@pytest.fixture(scope="module")
def graph(spec):
    return build_graph(spec, BIPED)


def _cycle(graph, motion):
    rep = graph.check()
    return rep, rep.motions[motion]


@pytest.mark.parametrize("motion", ["slow", "fast"])
def test_subgraph_contains_its_gait_cycle(graph, motion):
    rep, m = _cycle(graph, motion)
    names = {str(graph.names[i]) for i in m.cycle}
    assert names == {f"{motion}.{k}" for k in "abcdef"}
    assert m.cycle_owner == motion and m.attractor is None and m.gait_cycles_agree
    # the cycle's edges are the gait's own: a -(T1)-> b -(T-T1)-> c => d ...
    gait = json.loads((ROOT / "gaits" / f"{motion}.json").read_text())
    sub = graph.subgraphs[motion]
    E = graph.edges
    a = int(np.flatnonzero(graph.names == f"{motion}.a")[0])
    e = int(sub.first_edge[a])
    assert str(graph.names[E.dst[e]]) == f"{motion}.b"
    assert E.h[e] == pytest.approx(gait["T1"], abs=1e-12)


def test_stand_still_loops_on_itself(graph):
    sub = graph.subgraphs["stand"]
    s = int(np.flatnonzero(graph.names == "stand.a")[0])
    e = int(sub.first_edge[s])
    assert graph.edges.src[e] == s and graph.edges.dst[e] == s
    # the DP sums cost per step: at gamma = 0 it takes the shortest self-loop time of T
    assert graph.edges.h[e] == pytest.approx(float(np.min(graph.T)), abs=1e-12)


def _value_iteration(src, dst, w, n, N):
    """J_N of the DP (18) by plain backward recursion over an edge list (no gbmpc code).

    J_0 = 0, J_{k+1}(x) = min over edges e = (x, y) of w_e + J_k(y); also the argmin set of
    the last stage (every edge attaining the minimum to 1e-9).
    """
    J = [0.0] * n
    for _ in range(N):
        nxt = [float("inf")] * n
        for s, d, we in zip(src, dst, w, strict=True):
            nxt[s] = min(nxt[s], we + J[d])
        prev, J = J, nxt
    best = {x: set() for x in range(n)}
    for e, (s, d, we) in enumerate(zip(src, dst, w, strict=True)):
        if abs(we + prev[d] - J[s]) <= 1e-9 * max(1.0, abs(J[s])):
            best[s].add(e)
    return np.array(J), best


def test_bellman_equation_on_the_paper_graph(graph, spec):
    """The stored cost-to-go and first edges against an independent value iteration."""
    E = graph.edges
    n = graph.n_nodes
    src, dst = E.src.tolist(), E.dst.tolist()
    for m in spec.motions:
        # w_e = c_e - γ Pr_e (eq. 14) from the stored edge columns, not from EdgeSet.weights
        c = E.cost_exact if spec.cost == "exact" else E.cost_midpoint
        w = (np.asarray(c, float) - m.gamma * np.asarray(E.progress, float)).tolist()
        J_ref, best = _value_iteration(src, dst, w, n, spec.N)
        sub = graph.subgraphs[m.name]
        np.testing.assert_allclose(sub.cost_to_go, J_ref, rtol=1e-9, atol=1e-9)
        for x in range(n):
            assert int(sub.first_edge[x]) in best[x], (m.name, x)


def test_every_switch_of_the_scenario_exists(graph):
    rep = graph.check()
    assert rep.ok, rep.summary()
    for a, b in (("stand", "slow"), ("slow", "fast"), ("fast", "slow"), ("slow", "stand")):
        sw = rep.switch(a, b)
        assert sw.possible, (a, b)
        assert sw.max_steps <= 6


def test_a_non_optimal_slow_gait_is_named_as_attractor(tmp_path):
    """Swap the labels: 'slow' (γ = 6000) gets the fast gait, 'fast' (γ = 12000) the slow one.

    At γ = 6000 the real slow gait (now labelled 'fast') is the cheaper cycle per step, so the
    'slow' subgraph leads to it, and check() must say so by name.
    """
    text = (ROOT / "configs" / "paper.toml").read_text()
    text = text.replace("../gaits/slow.json", "SLOW").replace("../gaits/fast.json", "FAST")
    text = text.replace("SLOW", str(ROOT / "gaits" / "fast.json"))
    text = text.replace("FAST", str(ROOT / "gaits" / "slow.json"))
    text = text.replace("../gaits/stand.json", str(ROOT / "gaits" / "stand.json"))
    # relabelled gaits: their recorded γ disagree with the config on purpose
    g = build_graph(GraphSpec.loads(text), BIPED, check_gaits=False)
    rep = g.check()
    assert not rep.ok
    _, m = _cycle(g, "slow")
    assert m.attractor == "fast"
    assert "fast" in rep.summary()
