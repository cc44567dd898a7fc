"""DP (18) against brute force, the Bellman equation, ties and path reconstruction."""

from __future__ import annotations

import numpy as np
import pytest

from gbmpc.graph import EdgeSet, SortedEdges, solve_dp


def random_edges(rng, n, k, integer=False, dead=()):
    src = rng.integers(0, n, k)
    dst = rng.integers(0, n, k)
    keep = ~np.isin(src, list(dead))
    src, dst = src[keep], dst[keep]
    k = len(src)
    if integer:
        cost = rng.integers(0, 5, k).astype(float)
        prog = rng.integers(-2, 3, k).astype(float)
    else:
        cost = rng.random(k) * 3
        prog = rng.normal(size=k)
    return EdgeSet.from_arrays(
        src=src, dst=dst, h=np.full(k, 0.1), cost_midpoint=cost, progress=prog
    )


def brute_force(E, n, gamma, N):
    """Optimal N-step cost from every node and the set of optimal first edges."""
    w = E.weights(gamma)
    out = [[e for e in range(len(E)) if E.src[e] == x] for x in range(n)]
    best = np.full(n, np.inf)
    first = [set() for _ in range(n)]
    for x0 in range(n):
        stack = [(x0, 0, 0.0, -1)]
        while stack:
            x, d, c, e0 = stack.pop()
            if d == N:
                if c < best[x0] - 1e-12:
                    best[x0], first[x0] = c, {e0}
                elif abs(c - best[x0]) <= 1e-12:
                    first[x0].add(e0)
                continue
            for e in out[x]:
                stack.append((int(E.dst[e]), d + 1, c + w[e], e if d == 0 else e0))
    return best, first


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("N", [1, 2, 3, 4])
def test_dp_equals_brute_force(seed, N):
    rng = np.random.default_rng(seed)
    n = 6
    dead = (0,) if seed % 2 == 0 else (0, 3)  # nodes without outgoing edges
    E = random_edges(rng, n, 14, dead=dead)
    gamma = float(rng.uniform(0, 2))
    sg = solve_dp(E, n, gamma, N)
    best, first = brute_force(E, n, gamma, N)
    assert np.array_equal(np.isinf(sg.cost_to_go), np.isinf(best))
    fin = np.isfinite(best)
    np.testing.assert_allclose(sg.cost_to_go[fin], best[fin], rtol=0, atol=1e-9)
    for d in dead:
        assert sg.cost_to_go[d] == np.inf and sg.first_edge[d] == -1
    for x in range(n):
        if not fin[x]:
            assert sg.first_edge[x] == -1
            continue
        e = int(sg.first_edge[x])
        assert E.src[e] == x
        assert e in first[x]  # the chosen first edge attains the optimum
        p = sg.path(x)
        assert p.steps == N and p.nodes[0] == x
        assert np.all(E.src[p.edges] == p.nodes[:-1]) and np.all(E.dst[p.edges] == p.nodes[1:])
        assert p.cost == pytest.approx(best[x], abs=1e-9)
        assert p.edges[0] == e


@pytest.mark.parametrize("seed", range(4))
def test_ties_lowest_edge_index(seed):
    rng = np.random.default_rng(100 + seed)
    n, N = 5, 3
    E = random_edges(rng, n, 20, integer=True)  # integer weights: exact ties are common
    sg = solve_dp(E, n, 1.0, N)
    best, first = brute_force(E, n, 1.0, N)
    for x in range(n):
        if np.isfinite(best[x]):
            assert sg.first_edge[x] == min(first[x])
    again = solve_dp(E, n, 1.0, N, keep_policy=False)
    assert np.array_equal(again.first_edge, sg.first_edge)
    assert again.cost_to_go.tobytes() == sg.cost_to_go.tobytes()


def test_bellman_equation():
    rng = np.random.default_rng(7)
    n, N, gamma = 200, 12, 0.7
    E = random_edges(rng, n, 3000, dead=(5, 17))
    J_N = solve_dp(E, n, gamma, N).cost_to_go
    J_M = solve_dp(E, n, gamma, N - 1).cost_to_go
    w = E.weights(gamma)
    for x in range(n):
        out = np.flatnonzero(E.src == x)
        rhs = np.min(w[out] + J_M[E.dst[out]]) if out.size else np.inf
        if np.isinf(rhs):
            assert np.isinf(J_N[x])
        else:
            assert abs(J_N[x] - rhs) <= 1e-9


def test_policy_rows_are_stagewise_argmins():
    rng = np.random.default_rng(3)
    n, N = 30, 5
    E = random_edges(rng, n, 200)
    sg = solve_dp(E, n, 0.3, N)
    assert sg.policy.shape == (N, n) and sg.policy.dtype == np.int32
    for m in range(1, N + 1):
        assert np.array_equal(sg.policy[m - 1], solve_dp(E, n, 0.3, m).first_edge)
    se = SortedEdges(E, n)
    again = solve_dp(E, n, 0.3, N, sorted_edges=se)
    assert np.array_equal(again.policy, sg.policy)


def test_empty_and_errors():
    E = EdgeSet.empty()
    sg = solve_dp(E, 3, 1.0, 2)
    assert np.all(sg.first_edge == -1) and np.all(np.isinf(sg.cost_to_go))
    E = random_edges(np.random.default_rng(0), 4, 10)
    with pytest.raises(ValueError, match=r"^N must be >= 1"):
        solve_dp(E, 4, 1.0, 0)
    with pytest.raises(ValueError, match="cost"):
        solve_dp(E, 4, 1.0, 2, cost="bogus")
    with pytest.raises(ValueError, match="exact"):
        solve_dp(E, 4, 1.0, 2, cost="exact")  # not computed (NaN)
    with pytest.raises(ValueError, match="range"):
        solve_dp(E, 2, 1.0, 2)


def test_self_loop_and_exact_cost():
    # 0 -> 1 -> 1 (self loop) ; exact cost differs from midpoint
    E = EdgeSet.from_arrays(
        src=[0, 1, 0],
        dst=[1, 1, 0],
        h=[0.1, 0.2, 0.3],
        cost_midpoint=[1.0, 0.5, 2.0],
        cost_exact=[1.0, 3.0, 0.1],
        progress=[0.0, 0.0, 0.0],
    )
    mid = solve_dp(E, 2, 0.0, 3)
    ex = solve_dp(E, 2, 0.0, 3, cost="exact")
    assert mid.cost_to_go.tolist() == [2.0, 1.5] and mid.first_edge.tolist() == [0, 1]
    assert ex.cost_to_go[0] == pytest.approx(0.3) and ex.first_edge[0] == 2
