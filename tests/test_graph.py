"""EdgeSet validation, Graph checks, save/load, GraphSpec and the gait loader."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

import oracle
from gbmpc.graph import (
    EdgeSet,
    Graph,
    GraphCheckError,
    GraphSpec,
    check_impact_structure,
    load_gait_waypoints,
    solve_dp,
)
from gbmpc.graph.io import _seal
from gbmpc.model import Biped

# ---------------------------------------------------------------------------------------
# A synthetic two-motion graph: motion A = cycle 0→1→2→0, motion B = cycle 3→4→5→3,
# cross edges 0→3, 3→0, and an extra node 6 whose only edge is 6→0.
# ---------------------------------------------------------------------------------------
A_CYCLE = [(0, 1), (1, 2), (2, 0)]
B_CYCLE = [(3, 4), (4, 5), (5, 3)]


def two_cycle_edges(a_progress=1.0, drop=()):
    pairs = A_CYCLE + B_CYCLE + [(0, 3), (3, 0), (6, 0)]
    cost = [2.0] * 3 + [1.0] * 3 + [5.0, 5.0, 1.0]
    prog = [a_progress] * 3 + [0.0] * 6
    keep = [i for i in range(len(pairs)) if pairs[i] not in drop]
    return EdgeSet.from_arrays(
        src=[pairs[i][0] for i in keep],
        dst=[pairs[i][1] for i in keep],
        h=np.full(len(keep), 0.1),
        cost_midpoint=[cost[i] for i in keep],
        progress=[prog[i] for i in keep],
    )


def make_graph(edges, gammas=(("A", 10.0), ("B", 0.0)), N=6):
    n = 7
    subs = {name: solve_dp(edges, n, g, N) for name, g in gammas}
    return Graph(
        states=np.arange(n * 10, dtype=float).reshape(n, 10) / 100,
        modes=["L"] * n,
        kinds=["regular"] * n,
        motions=["A"] * 3 + ["B"] * 3 + [""],
        T=[0.1],
        edges=edges,
        subgraphs=subs,
    )


def test_check_ok_on_good_graph():
    g = make_graph(two_cycle_edges())
    rep = g.check(raise_on_failure=True)
    assert rep.ok, rep.summary()
    assert sorted(rep.motions["A"].cycle.tolist()) == [0, 1, 2]
    assert sorted(rep.motions["B"].cycle.tolist()) == [3, 4, 5]
    a = rep.motions["A"]
    assert a.attractor is None and a.steps_to_cycle[6] == 1 and a.steps_to_cycle[3] == 1
    assert a.n_scc == 5  # the cycle plus four singletons
    sw = rep.switch("A", "B")
    assert sw.possible and sw.max_steps == 3
    # from 0 the switch costs the cross edge 0→3
    assert sw.cost[list(sw.starts).index(0)] == pytest.approx(5.0)
    assert sw.steps[list(sw.starts).index(1)] == 3  # 1→2→0→3
    assert "A -> B" in rep.summary()


def test_check_names_node_without_edge():
    g = make_graph(two_cycle_edges(drop=[(6, 0)]))
    rep = g.check()
    assert not rep.ok
    assert any("node 6" in f for f in rep.failures)
    assert rep.motions["A"].missing_nodes.tolist() == [6]
    with pytest.raises(GraphCheckError, match="node 6"):
        g.check(raise_on_failure=True)


def test_check_reports_attractor():
    # no progress on A's cycle: both subgraphs lead to B's cheaper cycle
    g = make_graph(two_cycle_edges(a_progress=0.0))
    rep = g.check()
    a = rep.motions["A"]
    assert a.attractor == "B" and a.cycle_owner == "B"
    assert any("attractor 'B'" in f for f in rep.failures)
    assert rep.motions["B"].attractor is None


def test_check_reports_stray_and_impossible_switch():
    # remove the cross edges: A's subgraph cannot reach its cycle from B's nodes
    g = make_graph(two_cycle_edges(drop=[(0, 3), (3, 0)]))
    rep = g.check()
    a = rep.motions["A"]
    assert a.attractor is None
    assert sorted(a.stray_nodes.tolist()) == [3, 4, 5] and set(a.stray_targets) == {"B"}
    assert not rep.switch("A", "B").possible
    assert "impossible" in rep.switch("B", "A").describe()


# ---------------------------------------------------------------------------------------
# EdgeSet / impact structure
# ---------------------------------------------------------------------------------------
def test_edgeset_validation():
    E = two_cycle_edges()
    assert len(E) == 9 and E.src.dtype == np.int32 and not E.src.flags.writeable
    assert np.isnan(E.min_normal).all()
    base = E.arrays()
    for field, value, msg in [
        ("h", np.r_[-1.0, base["h"][1:]], r"EdgeSet\.h must be finite and >= 0"),
        ("cost_midpoint", np.r_[np.inf, base["cost_midpoint"][1:]], "cost_midpoint"),
        ("progress", np.r_[np.nan, base["progress"][1:]], "progress"),
        ("src", base["src"][:-1], "shape"),
        ("is_impact", np.r_[True, base["is_impact"][1:]], r"EdgeSet\.h must be 0 on impact"),
    ]:
        bad = dict(base)
        bad[field] = value
        with pytest.raises(ValueError, match=msg):
            EdgeSet(**bad)
    assert E == EdgeSet(**base) and E.subset(np.arange(3)) != E
    assert len(EdgeSet.concatenate([E.subset([0]), E.subset([1, 2])])) == 3


def test_contact_mask():
    E = EdgeSet.from_arrays(
        src=[0, 0, 0, 1],
        dst=[1, 1, 1, 0],
        h=[0.1, 0.1, 0.1, 0.0],
        cost_midpoint=[1.0, 1.0, 1.0, 0.0],
        progress=[0.0] * 4,
        is_impact=[False, False, False, True],
        min_normal=[10.0, -1.0, 10.0, np.nan],
        max_friction=[0.2, 0.2, np.inf, np.nan],
        cop_min=[-0.1, -0.1, -0.1, np.nan],
        cop_max=[0.1, 0.1, 0.1, np.nan],
    )
    assert E.contact_ok(0.5, 0.15, 0.15).tolist() == [True, False, False, True]


def test_impact_structure():
    E = EdgeSet.from_arrays(
        src=[0, 1, 2, 2],
        dst=[1, 2, 0, 1],
        h=[0.1, 0.0, 0.1, 0.1],
        cost_midpoint=[1.0, 0.0, 1.0, 1.0],
        progress=[0.0] * 4,
        is_impact=[False, True, False, False],
    )
    check_impact_structure(E, ["regular", "pre_impact", "post_impact"])
    bad = E.subset([0, 1, 2, 3]).arrays()
    bad["dst"] = np.array([1, 2, 0, 2])  # 2 is post-impact, entered by a regular edge
    with pytest.raises(ValueError, match="post-impact node 2"):
        check_impact_structure(EdgeSet(**bad), ["regular", "pre_impact", "post_impact"])
    with pytest.raises(ValueError, match="pre-impact node 1"):
        check_impact_structure(
            EdgeSet.concatenate(
                [
                    E,
                    EdgeSet.from_arrays(
                        src=[1], dst=[0], h=[0.1], cost_midpoint=[1.0], progress=[0.0]
                    ),
                ]
            ),
            ["regular", "pre_impact", "post_impact"],
        )


# ---------------------------------------------------------------------------------------
# save / load
# ---------------------------------------------------------------------------------------
def spec_dict(tmp_path):
    return {
        "motions": [
            {"name": "A", "gamma": 10.0, "gait": "a.json"},
            {"name": "B", "gamma": 0, "stand_still": [0, 0.1, -0.1, 0.2, 0.0]},
        ],
        "N": 6,
        "profile": "physical",
        "R": [1, 1, 2, 2, 1, 1],
    }


def test_save_load_round_trip_bit_exact(tmp_path):
    g = make_graph(two_cycle_edges())
    g = Graph(**{**g.__dict__, "spec": GraphSpec.from_dict(spec_dict(tmp_path))})
    p = g.save(tmp_path / "g.npz")
    h = Graph.load(p)
    assert h == g
    for name in g.subgraphs:
        a, b = g.subgraphs[name], h.subgraphs[name]
        assert a.gamma == b.gamma and a.N == b.N and a.cost == b.cost
        for k, v in a.arrays().items():
            assert v.tobytes() == b.arrays()[k].tobytes() and v.dtype == b.arrays()[k].dtype
    assert h.edges == g.edges and h.states.tobytes() == g.states.tobytes()
    assert h.modes.tolist() == g.modes.tolist() and h.spec == g.spec
    assert h.check().ok
    # saving again gives the same bytes
    p2 = h.save(tmp_path / "h.npz")
    assert p2.read_bytes() == p.read_bytes()
    assert Graph.load(p2) == g


@pytest.mark.parametrize("where", [0.1, 0.3, 0.5, 0.7, 0.9, 0.999])
def test_flipped_byte_refused(tmp_path, where):
    p = make_graph(two_cycle_edges()).save(tmp_path / "g.npz")
    raw = bytearray(p.read_bytes())
    i = int(where * (len(raw) - 1))
    raw[i] ^= 0x01
    p.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="graph file|corrupted"):
        Graph.load(p)


def test_truncated_refused(tmp_path):
    p = make_graph(two_cycle_edges()).save(tmp_path / "g.npz")
    raw = p.read_bytes()
    p.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ValueError, match="truncated"):
        Graph.load(p)
    p.write_bytes(b"")
    with pytest.raises(ValueError, match="truncated or not a gbmpc graph"):
        Graph.load(p)


def _rewrite(p, mutate):
    with np.load(p) as z:
        data = {k: z[k] for k in z.files}
    mutate(data)
    buf = io.BytesIO()
    np.savez_compressed(buf, **data)
    p.write_bytes(_seal(buf.getvalue()))


def test_wrong_schema_and_hash_mismatch_refused(tmp_path):
    p = make_graph(two_cycle_edges()).save(tmp_path / "g.npz")

    def schema(d):
        m = json.loads(str(d["__meta__"][()]))
        m["schema"] = "gbmpc.graph/999"
        d["__meta__"] = np.array(json.dumps(m))

    _rewrite(p, schema)
    with pytest.raises(ValueError, match="schema"):
        Graph.load(p)
    p = make_graph(two_cycle_edges()).save(tmp_path / "g2.npz")

    def tamper(d):
        d["edges.cost_midpoint"] = d["edges.cost_midpoint"] + 1e-12

    _rewrite(p, tamper)
    with pytest.raises(ValueError, match="content hash mismatch"):
        Graph.load(p)


# ---------------------------------------------------------------------------------------
# GraphSpec and gait files
# ---------------------------------------------------------------------------------------
TOML = """
N = 50
profile = "paper"
cost = "exact"
stand_still_h = 0.25
[[motions]]
name = "stand"
gamma = 0
stand_still = [0.0, 0.1, 0.1, 0.2, 0.2]
[[motions]]
name = "slow"
gamma = 6000
gait = "gaits/slow.json"
[[extra_waypoints]]
q = [0, 0, 0, 0, 0]
mode = "R"
"""


def test_spec_from_toml(tmp_path):
    p = tmp_path / "g.toml"
    p.write_text(TOML)
    s = GraphSpec.from_toml(p)
    assert s.N == 50 and s.cost == "exact" and s.stand_still_h == 0.25
    assert [m.name for m in s.motions] == ["stand", "slow"]
    assert s.gait_path(s.motions[1]) == tmp_path / "gaits" / "slow.json"
    assert s.extra_waypoints[0]["qd"] == [0.0] * 5
    assert GraphSpec.from_json(s.to_json()) == s


@pytest.mark.parametrize(
    "change, field",
    [
        ({"N": 0}, "GraphSpec.N"),
        ({"N": 2.5}, "GraphSpec.N"),
        ({"profile": "fancy"}, "GraphSpec.profile"),
        ({"cost": "cheap"}, "GraphSpec.cost"),
        ({"stand_still_h": -1.0}, "GraphSpec.stand_still_h"),
        ({"R": [1, 2, 3]}, "GraphSpec.R"),
        ({"R": [1, 1, 1, 1, 1, -1]}, "GraphSpec.R"),
        ({"motions": []}, "GraphSpec.motions"),
        ({"bogus": 1}, "bogus"),
        ({"motions": [{"name": "a", "gamma": -1, "gait": "x.json"}]}, r"motions\[0\].gamma"),
        ({"motions": [{"name": "a", "gamma": 1}]}, r"motions\[0\]: give exactly one"),
        ({"motions": [{"name": "a", "gamma": 1, "stand_still": [1, 2]}]}, "stand_still"),
        (
            {
                "motions": [
                    {"name": "a", "gamma": 1, "gait": "x"},
                    {"name": "a", "gamma": 2, "gait": "y"},
                ]
            },
            "duplicate",
        ),
        ({"extra_waypoints": [{"q": [0] * 5, "mode": "X"}]}, r"extra_waypoints\[0\].mode"),
    ],
)
def test_bad_spec_names_field(tmp_path, change, field):
    d = spec_dict(tmp_path)
    d.update(change)
    with pytest.raises(ValueError, match=field):
        GraphSpec.from_dict(d)


def write_gait(path, **over):
    wp = {
        k: {"q": [0.0, 0.1 * i, -0.1 * i, 0.2, 0.1], "qd": [0.0] * 5, "mode": m}
        for i, (k, m) in enumerate(zip("abcdef", "LLLRRR", strict=True))
    }
    data = {"schema": "gbmpc.gait/1", "waypoints": wp, "T1": 0.2, "T": 0.5}
    data.update(over)
    path.write_text(json.dumps(data))
    return path


def test_load_gait_waypoints(tmp_path):
    g = load_gait_waypoints(write_gait(tmp_path / "g.json"))
    assert g.states.shape == (6, 10) and g.modes == ("L",) * 3 + ("R",) * 3
    assert g.kinds[2] == "pre_impact" and g.kinds[3] == "post_impact"
    assert g.times == pytest.approx((0.2, 0.3))
    with pytest.raises(ValueError, match="schema"):
        load_gait_waypoints(write_gait(tmp_path / "b.json", schema="gbmpc.gait/0"))
    with pytest.raises(ValueError, match="T1"):
        load_gait_waypoints(write_gait(tmp_path / "c.json", T1=0.6))
    with pytest.raises(ValueError, match="waypoints.c"):
        bad = json.loads(write_gait(tmp_path / "d.json").read_text())
        del bad["waypoints"]["c"]
        (tmp_path / "d.json").write_text(json.dumps(bad))
        load_gait_waypoints(tmp_path / "d.json")


# ---------------------------------------------------------------------------------------
# build_edges / build_graph on the real model
# ---------------------------------------------------------------------------------------
def gait_json(biped, path):
    """A geometrically consistent (not optimised) gait: c, f on the impact surface, d, a the
    impact images, mirror symmetry (16)."""
    from gbmpc.model import mirror

    a_ = 0.3
    q_c = np.array([0.05, -a_, a_, 0.0, 0.05])  # left stance leg behind, right ahead
    # make both ankles exactly level: adjust right knee by bisection
    lo, hi = 0.0, 0.6
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        q_c[4] = mid
        pl, pr = biped.ankle_positions(q_c)
        lo, hi = (mid, hi) if pr[1] < pl[1] else (lo, mid)
    qd_c = np.array([0.0, -0.4, 0.6, 0.0, 0.2])
    d_plus = biped.impact(q_c, qd_c, "LR").qd_plus
    x_d = np.r_[q_c, d_plus]
    x_a = mirror(x_d)
    x_b = np.array([0.0, -0.05, 0.1, 0.0, 0.6, 0.0, -0.5, 1.5, 0.0, 0.0])
    x_c = np.r_[q_c, qd_c]
    xs = {"a": x_a, "b": x_b, "c": x_c, "d": x_d, "e": mirror(x_b), "f": mirror(x_c)}
    wp = {
        k: {"q": list(map(float, x[:5])), "qd": list(map(float, x[5:])), "mode": m}
        for (k, x), m in zip(xs.items(), "LLLRRR", strict=True)
    }
    path.write_text(json.dumps({"schema": "gbmpc.gait/1", "waypoints": wp, "T1": 0.2, "T": 0.45}))
    return path


@pytest.fixture(scope="module")
def biped():
    from gbmpc.model import Biped

    return Biped()


def built_spec(tmp_path, biped, profile="paper"):
    gait_json(biped, tmp_path / "walk.json")
    return GraphSpec.from_dict(
        {
            "motions": [
                {"name": "stand", "gamma": 0.0, "stand_still": [0.0, 0.15, -0.15, 0.0, 0.3]},
                {"name": "walk", "gamma": 6000.0, "gait": "walk.json"},
            ],
            "N": 8,
            "profile": profile,
            "extra_waypoints": [
                {"q": [0.0, 0.1, -0.1, 0.1, 0.4], "qd": [0.0, 0.2, -0.2, 0.0, 0.0], "mode": "L"},
                {"q": [0.0, -0.1, 0.1, 0.4, 0.1], "qd": [0.0, -0.2, 0.2, 0.0, 0.0], "mode": "R"},
            ],
        },
        base_dir=tmp_path,
    )


def test_build_graph_structure(tmp_path, biped):
    from gbmpc.graph import build_graph
    from gbmpc.transition import mode_invariance

    spec = built_spec(tmp_path, biped)
    g = build_graph(spec, biped)
    assert g.n_nodes == 1 + 6 + 2
    assert g.names[1] == "walk.a" and g.kinds[3] == "pre_impact" and g.kinds[4] == "post_impact"
    E = g.edges
    imp = np.flatnonzero(E.is_impact)
    assert sorted(zip(E.src[imp].tolist(), E.dst[imp].tolist(), strict=True)) == [(3, 4), (6, 1)]
    assert np.all(E.h[imp] == 0) and np.all(E.cost_midpoint[imp] == 0)
    forced = (E.src == 0) & (E.dst == 0) & (E.h == spec.stand_still_h)
    assert forced.sum() == 1  # the forced stand-still loop, not duplicated by a candidate
    # every evaluated edge is mode-invariant and its cost is midpoint_cost's
    ev = np.flatnonzero(~E.is_impact & ~forced)
    X, modes = g.states, g.modes
    mi = mode_invariance(
        biped,
        X[E.src[ev]],
        X[E.dst[ev]],
        E.h[ev],
        modes[E.src[ev]],
        g.kinds[E.dst[ev]] == "pre_impact",
    )
    assert mi.ok.all()
    # ... and every candidate that was dropped is not: the candidates written out here from
    # the rules (same mode, no edge out of a pre-impact node, none into a post-impact node)
    kinds = np.asarray(g.kinds)
    cand = [
        (i, j, float(h))
        for i in range(g.n_nodes)
        for j in range(g.n_nodes)
        for h in g.T
        if kinds[i] != "pre_impact"
        and kinds[j] != "post_impact"
        and modes[i] == modes[j]
        and not (i == j == 0 and h == spec.stand_still_h)  # replaced by the forced loop
    ]
    kept = set(zip(E.src[ev].tolist(), E.dst[ev].tolist(), E.h[ev].tolist(), strict=True))
    assert kept <= set(cand)
    dropped = [e for e in cand if e not in kept]
    assert dropped, "the test graph must drop some candidates"
    di, dj, dh = (np.array(v) for v in zip(*dropped, strict=True))
    mi_d = mode_invariance(biped, X[di], X[dj], dh, modes[di], kinds[dj] == "pre_impact")
    assert not mi_d.ok.any(), [dropped[k] for k in np.flatnonzero(mi_d.ok)]
    # brute force on the kept edges, with hand-written kinematics (tests/oracle.py): the swing
    # ankle stays above the stance ankle strictly inside every kept edge
    p = biped.params
    for e in ev:
        for t in np.linspace(0.0, E.h[e], 402)[1:-1]:
            q = oracle.hermite(X[E.src[e]], X[E.dst[e]], E.h[e], t)[0]
            p_l, p_r = oracle.ankle_positions(p, q)
            above = p_r[1] - p_l[1] if modes[E.src[e]] == "L" else p_l[1] - p_r[1]
            assert above > 0.0, (e, t)
    # the stored cost is eq. (8) at the frozen midpoint, by the independent oracle
    c = [oracle.midpoint_cost(p, X[E.src[e]], X[E.dst[e]], E.h[e], modes[E.src[e]]) for e in ev]
    np.testing.assert_allclose(E.cost_midpoint[ev], c, rtol=1e-9, atol=0)
    assert np.all(np.isfinite(E.min_normal[ev]))
    assert set(g.subgraphs) == {"stand", "walk"}
    rep = g.check()
    assert set(rep.motions) == {"stand", "walk"} and len(rep.switches) == 2
    p = g.save(tmp_path / "built.npz")
    assert Graph.load(p) == g


def test_build_graph_physical_profile(tmp_path, biped):
    from gbmpc.graph import build_graph

    paper = build_graph(built_spec(tmp_path, biped), biped)
    phys = build_graph(built_spec(tmp_path, biped, "physical"), biped)
    E = phys.edges
    p = biped.params
    spec = built_spec(tmp_path, biped, "physical")

    def triples(edges, mask):
        return set(
            zip(
                edges.src[mask].tolist(),
                edges.dst[mask].tolist(),
                edges.h[mask].tolist(),
                strict=True,
            )
        )

    forced = E.is_impact | ((E.src == 0) & (E.dst == 0) & (E.h == spec.stand_still_h))
    P = paper.edges
    p_forced = P.is_impact | ((P.src == 0) & (P.dst == 0) & (P.h == spec.stand_still_h))
    kept, cand = triples(E, ~forced), triples(P, ~p_forced)
    # the physical graph keeps a strict subset of the paper graph's evaluated edges, and the
    # same forced edges
    assert kept < cand
    assert triples(E, forced) == triples(P, p_forced)
    X, modes = phys.states, phys.modes

    def worst(src, dst, h):
        """Brute-force contact margins along the cubic, by the oracle (tests/oracle.py)."""
        out = []
        for t in np.linspace(0.0, h, 101):
            q, qd, v = oracle.hermite(X[src], X[dst], h, t)
            F, cop = oracle.ground_reaction(p, q, qd, v, modes[src])
            out.append((F[1], abs(F[0]) - spec.mu * F[1], -p.foot_heel - cop, cop - p.foot_toe))
        return np.max(np.array(out) * [-1, 1, 1, 1], axis=0)  # violation if any entry > 0

    for e in sorted(kept):
        assert np.all(worst(*e) <= 1e-9), e  # kept: in contact at every sample
    for e in sorted(cand - kept):
        assert np.any(worst(*e) > 0.0), e  # dropped: a sample out of contact


def random_states(biped, n, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.normal(scale=0.2, size=(n, 5))
    q[:, 3:] = np.abs(q[:, 3:])
    X = np.hstack([q, rng.normal(scale=0.5, size=(n, 5))])
    modes = [biped.mode_of(x) or "L" for x in q]
    return X, modes, ["regular"] * n


def test_build_edges_process_pool_bit_identical(biped):
    from gbmpc.graph import build_edges

    X, modes, kinds = random_states(biped, 14)
    kw = dict(chunk_size=64, costs=("midpoint", "exact"))
    serial = build_edges(biped, X, modes, kinds, [0.2, 0.35], **kw)
    assert len(serial) > 0
    pooled = build_edges(biped, X, modes, kinds, [0.2, 0.35], workers=2, **kw)
    assert pooled == serial


@pytest.mark.slow
def test_build_edges_dask_bit_identical(biped):
    import distributed  # installed by ".[all]": missing must fail, not skip

    from gbmpc.graph import build_edges

    X, modes, kinds = random_states(biped, 12, seed=1)
    serial = build_edges(biped, X, modes, kinds, [0.25], chunk_size=32)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = build_edges(biped, X, modes, kinds, [0.25], chunk_size=32, cluster=client)
    assert remote == serial


def test_plot_delegates_to_viz(tmp_path):
    import matplotlib  # part of the core install: an ImportError here is a packaging bug

    matplotlib.use("Agg")
    from matplotlib.patches import FancyArrowPatch
    from matplotlib.text import Annotation

    g = make_graph(two_cycle_edges())
    # what is drawn: the nodes at p_r - p_l (Fig. 4 projection, hand-written kinematics) and
    # one arrow per node and subgraph, from the node to the head of its first edge
    fig = g.plot()
    ax = fig.axes[0]
    p = Biped().params
    d = np.array([np.subtract(*oracle.ankle_positions(p, x[:5])[::-1]) for x in g.states])
    np.testing.assert_allclose(
        np.c_[ax.lines[0].get_xdata(), ax.lines[0].get_ydata()], d, atol=1e-12
    )
    arrows = [a for a in ax.texts if isinstance(a, Annotation)]
    heads = sorted((tuple(np.round(a.xy, 12)), tuple(np.round(a.xyann, 12))) for a in arrows)
    want = sorted(
        (tuple(np.round(d[g.edges.dst[e]], 12)), tuple(np.round(d[n], 12)))
        for sub in g.subgraphs.values()
        for n, e in enumerate(sub.first_edge)
        if e >= 0
    )
    assert heads == want and all(isinstance(a.arrow_patch, FancyArrowPatch) for a in arrows)
    # and to a file: a PNG
    out = g.plot(tmp_path / "graph.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
