"""The DP with its horizon counted in steps (impact edges): brute force, an alternating graph on
which it equals the edge-counted DP over twice the horizon, the Bellman equation, paths,
negative non-impact cycles, and the horizon through the spec and the graph file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gbmpc.graph import EdgeSet, GraphSpec, build_graph, solve_dp
from gbmpc.graph.io import Graph
from gbmpc.model import Biped

ROOT = Path(__file__).resolve().parents[1]


def stance_edges(rng, n, k, n_imp):
    """Random edges whose non-impact cycles have weight >= 0 for every γ >= 0: progress is a
    potential difference φ(dst) − φ(src) (no progress around a cycle without a touchdown),
    costs >= 0; impact edges carry no cost, progress or time (as in a built graph)."""
    phi = rng.normal(size=n)
    src = rng.integers(0, n, k)
    dst = rng.integers(0, n, k)
    imp = np.zeros(k, bool)
    imp[rng.choice(k, n_imp, replace=False)] = True
    cost = np.where(imp, 0.0, rng.random(k) * 2.0)
    prog = np.where(imp, 0.0, phi[dst] - phi[src])
    h = np.where(imp, 0.0, 0.1)
    return EdgeSet.from_arrays(
        src=src, dst=dst, h=h, cost_midpoint=cost, progress=prog, is_impact=imp
    )


def brute_force_steps(E, n, gamma, N):
    """Least weight of a path from every node that ends with its N-th impact edge.

    Within a stage (between impacts) only simple paths are enumerated: with non-impact cycles
    of weight >= 0 an optimal path needs no repeated node between two impacts."""
    w = E.weights(gamma)
    out = [[e for e in range(len(E)) if E.src[e] == x] for x in range(n)]
    best = np.full(n, np.inf)
    for x0 in range(n):
        stack = [(x0, 0, 0.0, frozenset([x0]))]
        while stack:
            x, done, c, seen = stack.pop()
            for e in out[x]:
                y, c2 = int(E.dst[e]), c + w[e]
                if E.is_impact[e]:
                    if done + 1 == N:
                        best[x0] = min(best[x0], c2)
                    else:
                        stack.append((y, done + 1, c2, frozenset([y])))
                elif y not in seen:
                    stack.append((y, done, c2, seen | {y}))
    return best


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("N", [1, 2, 3])
def test_steps_dp_equals_brute_force(seed, N):
    rng = np.random.default_rng(seed)
    n = 5
    E = stance_edges(rng, n, 13, 4)
    gamma = float(rng.uniform(0.0, 3.0))
    sg = solve_dp(E, n, gamma, N, horizon="steps")
    best = brute_force_steps(E, n, gamma, N)
    assert np.array_equal(np.isinf(sg.cost_to_go), np.isinf(best))
    fin = np.isfinite(best)
    assert fin.sum() >= 1
    np.testing.assert_allclose(sg.cost_to_go[fin], best[fin], rtol=0, atol=1e-9)
    for x in np.flatnonzero(fin):
        p = sg.path(int(x))
        assert p.nodes[0] == x and int(E.is_impact[p.edges].sum()) == N
        assert E.is_impact[p.edges[-1]]
        assert np.all(E.src[p.edges] == p.nodes[:-1]) and np.all(E.dst[p.edges] == p.nodes[1:])
        assert p.cost == pytest.approx(best[x], abs=1e-9)
        assert p.edges[0] == sg.first_edge[x]
    assert np.all(sg.first_edge[~fin] == -1)


def test_alternating_graph_steps_equal_twice_the_edges():
    """Every step is one stance edge then one impact edge (A → B stance, B → A impact): from a
    node of A the step-counted DP over N equals the edge-counted DP over 2N."""
    rng = np.random.default_rng(21)
    nA = nB = 6
    src, dst, imp = [], [], []
    for a in range(nA):
        for b in rng.choice(nB, 3, replace=False):
            src.append(a), dst.append(nA + int(b)), imp.append(False)
    for b in range(nB):
        for a in rng.choice(nA, 2, replace=False):
            src.append(nA + b), dst.append(int(a)), imp.append(True)
    imp = np.array(imp)
    k = len(src)
    E = EdgeSet.from_arrays(
        src=np.array(src),
        dst=np.array(dst),
        h=np.where(imp, 0.0, 0.3),
        cost_midpoint=np.where(imp, 0.0, rng.random(k) * 5.0),
        progress=np.where(imp, 0.0, rng.random(k)),  # no stance cycles here: any sign is fine
        is_impact=imp,
    )
    n = nA + nB
    for N in (1, 3, 7):
        steps = solve_dp(E, n, 2.5, N, horizon="steps")
        edges = solve_dp(E, n, 2.5, 2 * N)
        np.testing.assert_allclose(steps.cost_to_go[:nA], edges.cost_to_go[:nA], atol=1e-9)
        np.testing.assert_array_equal(steps.first_edge[:nA], edges.first_edge[:nA])


def test_steps_bellman_equation():
    rng = np.random.default_rng(5)
    n, N, gamma = 60, 6, 1.3
    E = stance_edges(rng, n, 600, 150)
    J_N = solve_dp(E, n, gamma, N, horizon="steps").cost_to_go
    J_M = solve_dp(E, n, gamma, N - 1, horizon="steps").cost_to_go
    w = E.weights(gamma)
    nxt = np.where(E.is_impact, J_M[E.dst], J_N[E.dst]) + w
    ref = np.array([nxt[E.src == x].min(initial=np.inf) for x in range(n)])
    np.testing.assert_allclose(J_N, ref, rtol=0, atol=1e-9)  # inf where ref is inf
    assert np.isfinite(J_N).sum() > n // 2


def test_negative_stance_cycle_is_rejected_naming_the_horizon():
    # two stance edges each way with progress +1: a cycle that gains progress without a step
    E = EdgeSet.from_arrays(
        src=np.array([0, 1, 1]),
        dst=np.array([1, 0, 0]),
        h=np.array([0.1, 0.1, 0.0]),
        cost_midpoint=np.array([0.1, 0.1, 0.0]),
        progress=np.array([1.0, 1.0, 0.0]),
        is_impact=np.array([False, False, True]),
    )
    assert solve_dp(E, 2, 0.01, 2, horizon="steps").cost_to_go[0] < np.inf  # weight >= 0: fine
    with pytest.raises(ValueError, match="horizon 'steps'.*non-impact cycle"):
        solve_dp(E, 2, 10.0, 2, horizon="steps")
    with pytest.raises(ValueError, match="horizon must be one of"):
        solve_dp(E, 2, 1.0, 2, horizon="time")


def test_horizon_through_the_spec_and_the_graph_file(tmp_path):
    """``horizon = "steps"`` in a motion table reaches its subgraph, survives save / load and
    the verification, and a bad value is rejected naming the field."""
    d = GraphSpec.from_toml(ROOT / "configs" / "paper.toml").to_dict()
    for m in d["motions"]:
        if m["name"] == "slow":
            m["horizon"] = "steps"
    spec = GraphSpec.from_dict(d, base_dir=ROOT / "configs")
    assert spec.to_dict()["motions"][1]["horizon"] == "steps"
    assert "horizon" not in spec.to_dict()["motions"][2]  # the default is not written
    g = build_graph(spec, Biped())
    assert g.subgraphs["slow"].horizon == "steps" and g.subgraphs["fast"].horizon == "edges"
    g.save(tmp_path / "g.npz")
    back = Graph.load(tmp_path / "g.npz")
    assert back.subgraphs["slow"].horizon == "steps"
    np.testing.assert_array_equal(back.subgraphs["slow"].first_edge, g.subgraphs["slow"].first_edge)
    # the paper graph has no split waypoints: counting steps keeps the slow gait's cycle
    ref = build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper.toml"), Biped())
    a = int(np.flatnonzero(g.names == "slow.a")[0])
    assert list(g.subgraphs["slow"].rollout(a, 6).nodes) == list(
        ref.subgraphs["slow"].rollout(a, 6).nodes
    )
    d["motions"][1]["horizon"] = "time"
    with pytest.raises(ValueError, match="horizon"):
        GraphSpec.from_dict(d, base_dir=ROOT / "configs")


def test_extra_times_add_edges_of_those_durations():
    """``extra_times`` joins the graph's transition times (edges of that duration appear); it
    is sorted and deduplicated, absent from the spec's dict when empty (old specs keep their
    form), and a bad value is rejected naming the field."""
    base = GraphSpec.from_toml(ROOT / "configs" / "paper.toml")
    assert "extra_times" not in base.to_dict()
    d = base.to_dict()
    d["extra_times"] = [0.35, 0.3, 0.35]
    spec = GraphSpec.from_dict(d, base_dir=ROOT / "configs")
    assert spec.extra_times == (0.3, 0.35)
    assert GraphSpec.from_dict(spec.to_dict(), base_dir=ROOT / "configs") == spec
    g = build_graph(spec, Biped())
    ref = build_graph(base, Biped())
    assert set(np.round(g.T, 12)) == set(np.round(ref.T, 12)) | {0.3, 0.35}
    reg = ~g.edges.is_impact
    assert np.any(np.isclose(g.edges.h[reg], 0.35)) and len(g.edges) > len(ref.edges)
    for bad in ([0.0], [1e3], ["x"], 0.3):
        d["extra_times"] = bad
        with pytest.raises(ValueError, match="extra_times"):
            GraphSpec.from_dict(d, base_dir=ROOT / "configs")
