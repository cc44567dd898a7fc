"""Tests of the baselines: the NMPC model and NLP, jit = no jit, a short closed loop; online DP."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gbmpc.baselines.nmpc import (
    Motion,
    NMPCController,
    NMPCOptions,
    NMPCProblem,
    _stance,
    load_motion,
    symbolic_model,
)
from gbmpc.constraints import DEFAULT_LIMITS
from gbmpc.gait import stand_still
from gbmpc.model import MIRROR, Biped

ROOT = Path(__file__).resolve().parents[1]
SLOW = ROOT / "gaits" / "slow.json"


@pytest.fixture(scope="module")
def biped():
    return Biped()


@pytest.fixture(scope="module")
def slow():
    # a shipped file: missing is a packaging bug and must fail, not skip
    return load_motion(SLOW)


@pytest.fixture(scope="module")
def stand(biped):
    g = stand_still(biped)
    return _stance(g.x("a"), g.waypoints["a"].mode)


def test_symbolic_model_matches_pinocchio(biped):
    sm = symbolic_model(biped)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, qd, qdd = rng.normal(size=(3, 5)) * [[0.5], [1.0], [1.0]]
        for mode in ("L", "R"):
            M, h = biped.mass_matrix(q, mode), biped.bias(q, qd, mode)
            if mode == "L":
                r = np.array(sm.inv_dyn(q, qd, qdd)).ravel()
            else:  # mode R by the mirror
                r = MIRROR @ np.array(sm.inv_dyn(MIRROR @ q, MIRROR @ qd, MIRROR @ qdd)).ravel()
            np.testing.assert_allclose(r, M @ qdd + h, atol=1e-9)
        gr = biped.ground_reaction(q, qd, qdd, "L")
        np.testing.assert_allclose(np.array(sm.grf(q, qd, qdd)).ravel(), gr.force, atol=1e-9)
        imp = biped.impact(q, qd, "LR")
        res, lam, lift = (np.array(v).ravel() for v in sm.impact(q, qd, imp.qd_plus))
        np.testing.assert_allclose(res, 0.0, atol=1e-9)
        np.testing.assert_allclose(lam, imp.impulse, atol=1e-9)
        np.testing.assert_allclose(lift, imp.lifting_ankle_velocity, atol=1e-9)


def test_options_validation():
    with pytest.raises(ValueError, match="intervals"):
        NMPCOptions(intervals=0)
    with pytest.raises(ValueError, match="solver"):
        NMPCOptions(solver="snopt")
    with pytest.raises(ValueError, match="apply"):
        NMPCOptions(apply="pd")
    with pytest.raises(ValueError, match="clearance_window"):
        NMPCOptions(clearance_window=(0.8, 0.2))


def test_first_horizon_from_stand_still(biped, slow, stand):
    """The NMPC solves the first horizon from the stand-still waypoint; dynamics hold."""
    pr = NMPCProblem(biped, 2, NMPCOptions())
    N = pr.options.intervals
    dts = [slow.T / N] * 2
    res, raw = pr.solve(stand, dts, slow.gamma, slow.x_c, w0=pr.guess(slow, stand, dts))
    assert res.success, res.status
    assert res.dyn_residual < 1e-5
    assert res.u.shape == (N, 5) and np.all(np.abs(res.u) <= 200.0 + 1e-6)
    # the plan walks: both touchdowns on the ground, forward progress
    p = np.concatenate([stand, dts, np.zeros(2), [slow.gamma], np.tile(slow.x_c, 2), np.ones(2)])
    assert float(pr.progress_fn(res.x, p)) > 0.5
    for ph in range(2):
        z_end = res.x[pr._z_index[ph]][-1, -1]
        assert abs(float(biped.swing_ankle_height(z_end[:5], "L"))) < 1e-6
    # the gaits' swing clearance (constraints.Limits): toe and heel -- on a level sole, at the
    # ankle's height -- at least `clearance` up inside the window of the step, by the model's
    # own kinematics at every collocation point (step fraction (k + tau_j) / N)
    lo, hi = DEFAULT_LIMITS.clearance_window
    checked = 0
    for ph in range(2):
        Z = res.x[pr._z_index[ph]]  # (N, d, 10)
        for k in range(N):
            for j in range(Z.shape[1]):
                frac = (k + pr.tau[j + 1]) / N
                height = float(biped.swing_ankle_height(Z[k, j, :5], "L"))
                need = DEFAULT_LIMITS.clearance if lo <= frac <= hi else 0.0
                assert height >= need - 1e-6, (ph, k, j, frac, height)
                checked += lo <= frac <= hi
    assert checked >= 8
    # warm start from the solution: converges at once
    res2, _ = pr.solve(
        stand, dts, slow.gamma, slow.x_c, w0=raw["x"], lam_x0=raw["lam_x"], lam_g0=raw["lam_g"]
    )
    assert res2.success and res2.iterations <= 5
    assert abs(res2.cost - res.cost) <= 1e-6 * abs(res.cost)
    np.testing.assert_allclose(res2.x, res.x, atol=1e-2)


def test_jit_equals_no_jit(biped, tmp_path, monkeypatch):
    """The compiled NLP gives the same solution as CasADi's virtual machine (small problem)."""
    import shutil

    if shutil.which("gcc") is None:
        pytest.skip("no gcc")
    monkeypatch.setenv("GBMPC_CACHE", str(tmp_path))
    opt = dict(intervals=3, degree=1, steps_ahead=0)
    m = Motion("rest", "stand", 0.0, 0.3, np.zeros(10))
    g = stand_still(biped)
    z0 = _stance(g.x("a"), g.waypoints["a"].mode)
    target = z0.copy()
    sols = []
    for jit in (False, True):
        pr = NMPCProblem(biped, 1, NMPCOptions(jit=jit, **opt))
        m.x_c = target
        w0 = np.tile(np.r_[np.zeros(5), z0], 3)  # (U, X) per interval
        w0[pr._u_index[0]] = 0.0
        w0[pr._z_index[0]] = z0
        res, _ = pr.solve(z0, [0.1], 0.0, target, touchdown_at_end=False, w0=w0, s0=[1.0])
        assert res.success, res.status
        sols.append(res.x)
        if jit:
            assert pr.compiled is not None and Path(pr.compiled).exists()
            assert Path(pr.compiled).parent == tmp_path / "nmpc"
    np.testing.assert_allclose(sols[0], sols[1], atol=1e-6)


@pytest.mark.slow
def test_closed_loop_first_step(biped, slow, stand):
    """A short closed loop from stand-still: the first step lands without a fall."""
    from gbmpc.simulate import simulate

    motions = {"slow": slow, "stand": Motion("stand", "stand", 0.0, 0.8, stand)}
    ctl = NMPCController(biped, motions, "slow", NMPCOptions(), mode0="L", standing=True)
    tr = simulate(biped, ctl, stand, "L", 1.4, rate=1000.0, max_impacts=1)
    assert not tr.fell, (tr.failure, tr.failure_detail)
    assert tr.steps == 1
    assert tr.distance > 0.2
    st = ctl.solve_stats()
    assert st["solves"] > 5
    # the touchdown lands on schedule (it must not recede with every re-solve near it)
    assert abs(tr.events[0].t - slow.T) < 0.03, (tr.events[0].t, slow.T)


def test_online_dp_matches_graph_controller():
    """Same graph, same decisions: online DP = offline subgraph table (tiny synthetic graph)."""
    from gbmpc.baselines.online_dp import OnlineDPController
    from gbmpc.graph import EdgeSet, Graph, solve_dp

    b = Biped()
    g = stand_still(b)
    x = g.x("a")
    # two regular nodes of mode L with a self-loop each and edges between them
    X = np.stack([x, x + np.r_[0.0, 0.01, 0.0, 0.0, 0.0, np.zeros(5)]])
    edges = EdgeSet.from_arrays(
        src=[0, 0, 1, 1],
        dst=[0, 1, 0, 1],
        h=[0.5, 0.5, 0.5, 0.5],
        cost_midpoint=[5.0, 1.0, 1.0, 3.0],
        progress=[0.0, 0.0, 0.0, 0.0],
    )
    sg = solve_dp(edges, 2, 0.0, 4)
    graph = Graph(
        states=X,
        modes=["L", "L"],
        kinds=["regular", "regular"],
        motions=["stand", "stand"],
        T=[0.5],
        edges=edges,
        subgraphs={"stand": sg},
    )
    ctl = OnlineDPController(graph, b, "stand")
    ctl.reset(X[0], "L")
    assert ctl.dp_times, "the DP must run online at the reset"
    online = ctl.graph.subgraphs["stand"]
    # by hand, N = 4, γ = 0: alternating 0 → 1 → 0 → ... costs 1 per step (4 in all); any
    # path using the 0 → 0 (5) or 1 → 1 (3) loop costs more.  First edges: 0 → 1 (index 1)
    # from node 0, 1 → 0 (index 2) from node 1.
    np.testing.assert_array_equal(online.first_edge, [1, 2])
    np.testing.assert_allclose(online.cost_to_go, [4.0, 4.0], rtol=0, atol=1e-12)
    nodes = []
    for k in range(1200):
        ctl.update(k * 1e-3, X[0])
        nodes.append(ctl.node)
    # the controller follows 0 -(0.5 s)-> 1 -(0.5 s)-> 0: waypoints reached at 0.5 s and 1.0 s
    assert [k for k in range(1, 1200) if nodes[k] != nodes[k - 1]] == [500, 1000]
    assert [d.edge for d in ctl.log if d.event in ("start", "edge")] == [1, 2, 1]
    # one DP at the reset and one at each of the three decisions (start, 0.5 s, 1.0 s)
    assert len(ctl.dp_times) == 4 and ctl.dp_stats()["solves"] == 4
