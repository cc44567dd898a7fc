"""Least-effort chains (gbmpc.gait.chain) and the refined paper graph built from them."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import oracle
from gbmpc import constraints as cons
from gbmpc.gait import Gait, GaitDesign, InfeasibleChainError, least_effort_chain
from gbmpc.model import Biped, BipedParams

ROOT = Path(__file__).resolve().parents[1]
GAITS = ROOT / "gaits"


@pytest.fixture(scope="module")
def biped():
    return Biped()


@pytest.fixture(scope="module")
def slow():
    return Gait.from_json(GAITS / "slow.json")


def _limits(gait):
    return GaitDesign.from_dict(gait.design).limits()


@pytest.fixture(scope="module")
def short_chain(biped, slow):
    """slow b -> c (0.2 s, pre-impact) with one waypoint inside: a small, quick problem."""
    path = np.array([slow.x("b"), slow.x("c")])
    h = slow.T - slow.T1
    ph = slow.T1 / slow.T
    return least_effort_chain(biped, path, [h], [1], _limits(slow), phase=(ph, 1.0)), path, h


def test_chain_keeps_its_ends_and_time_and_costs_no_more(short_chain):
    ch, path, h = short_chain
    assert ch.states.shape == (1, 10)
    assert ch.times[0] == 0.0
    assert ch.times[-1] == pytest.approx(h, abs=1e-15)
    assert ch.durations.sum() == pytest.approx(h, rel=1e-14)
    # the start is the path's own cubic at its midpoint state: the same trajectory, so the
    # same cost as the one edge (a cubic restricted to a sub-interval is the Hermite cubic
    # of its end states there)
    p = BipedParams()
    one_edge = oracle.exact_cost(p, path[0], path[1], h, "L", nodes=16)
    assert ch.cost_start == pytest.approx(one_edge, rel=1e-6)
    assert ch.cost <= ch.cost_start
    assert ch.margin >= -0.05


def test_chain_cost_is_the_quadrature_of_its_inputs(short_chain):
    """The reported cost is ∫uᵀu along the chain's cubics by the independent dynamics."""
    ch, path, _ = short_chain
    p = BipedParams()
    X = np.vstack([path[:1], ch.states, path[1:]])
    total = sum(
        oracle.exact_cost(p, X[k], X[k + 1], ch.durations[k], "L", nodes=16)
        for k in range(len(X) - 1)
    )
    assert ch.cost == pytest.approx(total, rel=1e-6)


def test_chain_meets_every_constraint_on_a_dense_grid(biped, slow, short_chain):
    ch, path, h = short_chain
    lim = _limits(slow)
    X = np.vstack([path[:1], ch.states, path[1:]])
    ph0 = slow.T1 / slow.T
    t = ch.times
    edges = [
        (
            X[k],
            X[k + 1],
            ch.durations[k],
            ph0 + (1 - ph0) * t[k] / h,
            ph0 + (1 - ph0) * t[k + 1] / h,
        )
        for k in range(len(X) - 1)
    ]
    worst = min(v[0] for v in cons.dense_margins(biped, edges, lim, n=600).values())
    assert worst >= -0.05
    # the CoP by the independent dynamics stays inside the design's margin (1 mm slack)
    pp = BipedParams()
    for k in range(len(X) - 1):
        for s in np.linspace(0.0, 1.0, 41):
            q, qd, v = oracle.hermite(X[k], X[k + 1], ch.durations[k], s * ch.durations[k])
            F, cop = oracle.ground_reaction(pp, q, qd, v, "L")
            assert F[1] > 0.0
            assert (
                -pp.foot_heel + lim.cop_margin - 1e-3 <= cop <= pp.foot_toe - lim.cop_margin + 1e-3
            )


def test_a_chain_cuts_the_effort_of_a_long_edge(biped, slow):
    """slow a -> b (0.74 s): two waypoints inside cost measurably less than the one cubic."""
    path = np.array([slow.x("a"), slow.x("b")])
    ch = least_effort_chain(
        biped, path, [slow.T1], [2], _limits(slow), phase=(0.0, slow.T1 / slow.T), maxiter=200
    )
    assert ch.cost < 0.9 * ch.cost_start
    assert ch.margin >= -0.05


def test_an_impossible_limit_fails_loudly_naming_the_channel(biped, slow):
    lim = replace(_limits(slow), torque_limit=(1.0, 1.0, 1.0))
    path = np.array([slow.x("b"), slow.x("c")])
    with pytest.raises(InfeasibleChainError, match="torque"):
        least_effort_chain(biped, path, [slow.T - slow.T1], [1], lim, maxiter=20)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"durations": [0.0]}, "durations"),
        ({"splits": [1, 1]}, "splits"),
        ({"splits": [0]}, "splits"),
        ({"splits": [-1]}, "splits"),
        ({"phase": (0.8, 0.2)}, "phase"),
        ({"phase": (0.0, 1.5)}, r"phase\[1\]"),
        ({"grid": 1}, "grid"),
        ({"path": np.zeros((1, 10))}, "path"),
        ({"path": np.full((2, 10), np.nan)}, "path"),
    ],
)
def test_bad_input_names_the_field(biped, slow, kw, field):
    args = {
        "path": np.array([slow.x("b"), slow.x("c")]),
        "durations": [slow.T - slow.T1],
        "splits": [1],
        "phase": (0.0, 1.0),
        "grid": 24,
    }
    args.update(kw)
    with pytest.raises(ValueError, match=field):
        least_effort_chain(
            biped,
            args["path"],
            args["durations"],
            args["splits"],
            _limits(slow),
            phase=args["phase"],
            grid=args["grid"],
            maxiter=1,
        )


# ---------------------------------------------------------------- the shipped refined graph
REFINED = ROOT / "configs" / "paper_refined.toml"


def _refined_waypoints():
    from gbmpc.graph import GraphSpec

    spec = GraphSpec.from_toml(REFINED)
    X = [np.concatenate([w["q"], w["qd"]]) for w in spec.extra_waypoints]
    return X, [w["mode"] for w in spec.extra_waypoints]


def test_shipped_gait_chains_are_mirror_pairs_and_physical_by_the_oracle(biped, slow):
    """The shipped slow chain (tools/refine_paper_graph.py: a, two waypoints, b', one, c, the
    mode-R mirror after each) keeps N > 0 and the CoP inside the design's margin along all its
    cubics, by the independent dynamics, and costs less than the gait's own a -> b -> c."""
    from gbmpc.model import mirror

    X, modes = _refined_waypoints()
    assert modes[:8] == ["L", "R"] * 4
    for k in range(0, 8, 2):
        np.testing.assert_array_equal(X[k + 1], mirror(X[k]))
    lim = _limits(slow)
    pp = BipedParams()
    chain = [slow.x("a"), X[0], X[2], X[4], X[6], slow.x("c")]
    hs = [slow.T1 / 3] * 3 + [(slow.T - slow.T1) / 2] * 2
    total = 0.0
    for k in range(5):
        total += oracle.exact_cost(pp, chain[k], chain[k + 1], hs[k], "L", nodes=16)
        for s in np.linspace(0.0, 1.0, 41):
            q, qd, v = oracle.hermite(chain[k], chain[k + 1], hs[k], s * hs[k])
            F, cop = oracle.ground_reaction(pp, q, qd, v, "L")
            assert F[1] >= lim.normal_min * biped.total_mass * pp.gravity * (1 - 1e-3)
            assert abs(F[0]) <= lim.mu * F[1]
            assert (
                -pp.foot_heel + lim.cop_margin - 1e-3 <= cop <= pp.foot_toe - lim.cop_margin + 1e-3
            )
    own = oracle.exact_cost(pp, slow.x("a"), slow.x("b"), slow.T1, "L", nodes=16)
    own += oracle.exact_cost(pp, slow.x("b"), slow.x("c"), slow.T - slow.T1, "L", nodes=16)
    assert total < 0.9 * own


@pytest.mark.slow
def test_the_refined_graph_cuts_the_paper_runs_effort(biped):
    """Same scenario, same law (mpc), same plant: the chains lower ∫uᵀu by at least a fifth
    and the run still completes (10 steps, the same distance to 1 cm)."""
    from gbmpc.graph import GraphSpec, build_graph
    from gbmpc.scenario import PaperScenario, run_paper_scenario

    runs = {}
    for name in ("paper.toml", "paper_refined.toml"):
        g = build_graph(GraphSpec.from_toml(ROOT / "configs" / name), biped)
        assert g.check().ok
        r = run_paper_scenario(g, PaperScenario(law="mpc"), biped=biped, t_final=13.8)
        runs[name] = r.trajectory
    base, refined = runs["paper.toml"], runs["paper_refined.toml"]
    assert not base.fell and not refined.fell
    assert base.steps == refined.steps == 10
    assert refined.distance == pytest.approx(base.distance, abs=0.01)
    assert refined.cost() < 0.8 * base.cost()


def test_the_shipped_refined_config_is_not_stale():
    """Its recorded sources (the paper's config and the gaits) are the files it is read with:
    after a change to any of them, tools/refine_paper_graph.py must be re-run."""
    import re

    from gbmpc.fileio import sha256_file
    from gbmpc.graph import GraphSpec

    lines = re.findall(r"^# source (\S+) sha256 ([0-9a-f]{64})$", REFINED.read_text(), re.M)
    spec = GraphSpec.from_toml(REFINED)
    gaits = {Path(spec.gait_path(m)).resolve() for m in spec.motions if m.gait}
    recorded = {(REFINED.parent / rel).resolve(): h for rel, h in lines}
    assert (ROOT / "configs" / "paper.toml").resolve() in recorded
    assert gaits <= set(recorded)
    for path, h in recorded.items():
        assert sha256_file(path) == h, f"stale: {path} changed; run tools/refine_paper_graph.py"
