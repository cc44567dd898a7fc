"""Tests of the real-time graph controller (gbmpc.controller).

The graph is built from the shipped physical-profile gaits (gaits/slow.json, gaits/fast.json)
plus the stand-still waypoint of ``gbmpc.gait.stand_still`` (N = 100, exact cost).  All runs
are deterministic; tolerances are stated per test.  No test asserts on timings.
"""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from gbmpc.controller import (
    LAWS,
    Decision,
    GraphController,
    ResetResult,
)
from gbmpc.gait import Gait
from gbmpc.model import Biped, BipedParams
from gbmpc.simulate import FAIL_BODY, breakpoints, simulate
from gbmpc.transition import realtime_input

ROOT = Path(__file__).resolve().parents[1]
GAITS = ROOT / "gaits"
BIPED = Biped()

# gaits/slow.json and gaits/fast.json are shipped files: if they are missing the graph fixture
# fails (a packaging bug), it is not skipped


@pytest.fixture(scope="module")
def graph():
    from gbmpc.gait import stand_still
    from gbmpc.graph import GraphSpec, build_graph

    st = stand_still(BIPED)
    spec = GraphSpec.from_dict(
        {
            "motions": [
                {"name": "stand", "gamma": 0.0, "stand_still": [float(v) for v in st.x("a")[:5]]},
                {"name": "slow", "gamma": 6000.0, "gait": "slow.json"},
                {"name": "fast", "gamma": 12000.0, "gait": "fast.json"},
            ],
            "N": 100,
            "profile": "physical",
            "cost": "exact",
            "mu": 0.8,
            "stand_still_h": 0.5,
        },
        base_dir=GAITS,
    )
    return build_graph(spec, BIPED)


def node(graph, name):
    return int(np.flatnonzero(graph.names == name)[0])


def on_cycle(graph, motion, start):
    """The subgraph of ``motion`` traces its own gait cycle from ``start`` (precondition)."""
    path = graph.subgraphs[motion].rollout(node(graph, start), 6)
    return all(str(graph.motions[n]) == motion for n in path.nodes)


# ---------------------------------------------------------------------------- tracking
@pytest.mark.parametrize("law", LAWS)
def test_waypoints_hit_in_continuous_simulation(graph, law):
    """No disturbance, rate=None, rtol = atol = 1e-12: every waypoint within 1e-6 of its node.

    Two full steps of the slow cycle (a→b→c⇒d→e→f⇒a).  ``breakpoints`` makes the simulator
    call the controller exactly at the planned non-impact waypoint times.
    """
    assert on_cycle(graph, "slow", "slow.a")
    a = node(graph, "slow.a")
    ctl = GraphController(graph, BIPED, "slow", law)
    res = ctl.reset(graph.states[a], "L")
    assert res.exact and res.distance == 0.0
    plan = ctl.plan(2.2)
    t_final = plan[-1][0] + 0.01  # just after the second touchdown
    tr = simulate(
        BIPED,
        ctl,
        graph.states[a],
        "L",
        t_final,
        rate=None,
        rtol=1e-12,
        atol=1e-12,
        disturbances=breakpoints(ctl, t_final),
    )
    assert tr.status == "completed", tr.failure_detail
    assert len(tr.events) == 2
    checked = 0
    for t, n, kind in plan[1:]:
        if t > t_final:
            break
        if kind == "pre_impact":  # the touchdown: state just before the impact
            ev = min(tr.events, key=lambda e: abs(e.t - t))
            assert ev.t == pytest.approx(t, abs=1e-6)
            err = np.abs(np.r_[ev.q, ev.qd_minus] - graph.states[n]).max()
        elif kind == "post_impact":
            ev = min(tr.events, key=lambda e: abs(e.t - t))
            err = np.abs(np.r_[ev.q, ev.qd_plus] - graph.states[n]).max()
        else:
            i = np.flatnonzero(np.abs(tr.t - t) <= 1e-12)
            assert i.size, f"no sample at the waypoint time {t}"
            err = np.abs(tr.x[i[0]] - graph.states[n]).max()
        assert err < 1e-6, (law, t, str(graph.names[n]), err)
        checked += 1
    assert checked == 6  # b, c, d, e, f, a
    # the log follows the plan: edges out of a, b, d, e, a
    started = [d.node for d in ctl.log if d.event in ("start", "edge")]
    assert [str(graph.names[n]) for n in started] == [
        "slow.a",
        "slow.b",
        "slow.d",
        "slow.e",
        "slow.a",
    ]
    assert ctl.steps_per_motion()["slow"] == 2


def test_paper_law_is_the_iii_f_law(graph):
    """update == transition.realtime_input on the measured state (1e-9 N m)."""
    a = node(graph, "slow.a")
    ctl = GraphController(graph, BIPED, "slow", "paper")
    ctl.reset(graph.states[a], "L")
    rng = np.random.default_rng(3)
    x_start = graph.states[a] + 1e-3 * rng.normal(size=10)
    ctl.update(0.0, x_start)
    e = ctl.edge
    target = graph.states[graph.edges.dst[e]]
    h = graph.edges.h[e]
    for tau in (1e-4, 0.1, 0.5 * h, h - 1e-3):  # (a call at tau = 0 would re-anchor)
        x = graph.states[a] + 0.05 * rng.normal(size=10)
        u = ctl.update(tau, x).copy()
        ref = realtime_input(BIPED, x_start, target, h, tau, x[:5], x[5:], "L")
        np.testing.assert_allclose(u, ref, rtol=1e-10, atol=1e-9)


def test_pd_law_equals_paper_on_the_reference(graph):
    """On the cubic's own state the PD term vanishes: pd == paper (1e-8 N m)."""
    a = node(graph, "slow.a")
    ctls = {law: GraphController(graph, BIPED, "slow", law) for law in ("paper", "pd")}
    for c in ctls.values():
        c.reset(graph.states[a], "L")
        c.update(0.0, graph.states[a])
    for t in (0.05, 0.3, 0.7):
        q, qd, _ = ctls["pd"].reference(t)
        x = np.r_[q, qd]
        np.testing.assert_allclose(
            ctls["pd"].update(t, x).copy(), ctls["paper"].update(t, x).copy(), atol=1e-8
        )


def test_earlier_time_uses_the_segment_active_then(graph):
    """Calls back in time (continuous mode records) give the same input as before."""
    a = node(graph, "slow.a")
    ctl = GraphController(graph, BIPED, "slow", "paper")
    ctl.reset(graph.states[a], "L")
    x = graph.states[a]
    u0 = ctl.update(0.1, x).copy()
    h = graph.edges.h[ctl.edge]
    ctl.update(h + 0.01, graph.states[node(graph, "slow.b")])  # next edge starts
    assert str(graph.names[ctl.node]) == "slow.b"
    np.testing.assert_array_equal(ctl.update(0.1, x), u0)
    assert str(graph.names[ctl.node]) == "slow.b"  # the past call changed nothing


# ---------------------------------------------------------------------------- motions
def test_set_motion_takes_effect_at_the_next_waypoint(graph):
    s = node(graph, "stand.stand")
    ctl = GraphController(graph, BIPED, "stand", "paper")
    ctl.reset(graph.states[s], "L")
    x = graph.states[s]
    ctl.update(0.0, x)
    h_loop = graph.edges.h[ctl.edge]
    assert ctl.target == s and ctl.motion == "stand"
    ctl.update(0.5 * h_loop, x)
    ctl.set_motion("slow")
    assert ctl.motion == "stand" and ctl.pending_motion == "slow"
    ctl.update(h_loop - 1e-6, x)
    assert ctl.motion == "stand" and ctl.target == s  # still the stand edge
    ctl.update(h_loop, x)  # the waypoint
    assert ctl.motion == "slow" and ctl.pending_motion is None
    e = ctl.edge
    assert e == graph.subgraphs["slow"].first_edge[s]
    assert str(graph.motions[graph.edges.dst[e]]) == "slow"
    ev = [(d.event, d.motion) for d in ctl.log]
    assert ev[-2:] == [("switch", "slow"), ("edge", "slow")]
    assert ctl.log[-1].t == pytest.approx(h_loop)
    assert ctl.time_to_go == pytest.approx(graph.edges.h[e])


def test_set_motion_before_the_first_edge_is_immediate(graph):
    s = node(graph, "stand.stand")
    ctl = GraphController(graph, BIPED, "stand")
    ctl.reset(graph.states[s], "L")
    ctl.set_motion("slow")
    assert ctl.motion == "slow"
    ctl.update(0.0, graph.states[s])
    assert ctl.edge == graph.subgraphs["slow"].first_edge[s]


# ---------------------------------------------------------------------------- reset
def test_reset_snaps_to_the_exact_node(graph):
    ctl = GraphController(graph, BIPED, "slow")
    for name in ("stand.stand", "slow.a", "slow.b", "fast.d", "fast.e"):
        i = node(graph, name)
        r = ctl.reset(graph.states[i])
        assert isinstance(r, ResetResult)
        assert (r.node, r.name, r.distance, r.exact) == (i, name, 0.0, True)
        assert ctl.node == i and ctl.phase == "ready"


def test_reset_off_node_reports_the_nearest_node_and_its_distance(graph):
    ctl = GraphController(graph, BIPED, "slow", qd_weight=0.1)
    b = node(graph, "slow.b")
    rng = np.random.default_rng(0)
    dx = np.r_[0.01 * rng.normal(size=5), 0.1 * rng.normal(size=5)]
    x0 = graph.states[b] + dx
    r = ctl.reset(x0, "L")
    assert r.node == b and not r.exact
    expect = np.linalg.norm(dx[:5]) + 0.1 * np.linalg.norm(dx[5:])
    assert r.distance == pytest.approx(expect, rel=1e-12)
    assert r.dq == pytest.approx(np.linalg.norm(dx[:5]))
    # brute force over the candidates: same mode, an edge in the subgraph, not pre-impact
    sub = graph.subgraphs["slow"]
    cand = [
        i
        for i in range(graph.n_nodes)
        if graph.modes[i] == "L" and sub.first_edge[i] >= 0 and graph.kinds[i] != "pre_impact"
    ]
    d = [
        np.linalg.norm(x0[:5] - graph.states[i, :5])
        + 0.1 * np.linalg.norm(x0[5:] - graph.states[i, 5:])
        for i in cand
    ]
    assert r.node == cand[int(np.argmin(d))]
    # mode from the lower ankle when not given
    assert ctl.reset(x0).node == b


# ---------------------------------------------------------------------------- touchdowns
def test_on_impact_on_plan_moves_to_the_post_impact_node(graph):
    a, c, d = (node(graph, n) for n in ("slow.a", "slow.c", "slow.d"))
    ctl = GraphController(graph, BIPED, "slow")
    ctl.reset(graph.states[a], "L")
    ctl.update(0.0, graph.states[a])
    t_b = graph.edges.h[ctl.edge]
    ctl.update(t_b, graph.states[node(graph, "slow.b")])
    assert ctl.target == c
    t_c = t_b + graph.edges.h[ctl.edge]
    ctl.update(t_c + 0.002, graph.states[c])  # past the plan: late, cubic extrapolated
    assert ctl.phase == "late" and ctl.time_to_go < 0
    ctl.on_impact(t_c + 0.003, graph.states[d], "R")
    assert ctl.log[-2].event == "impact" and ctl.log[-2].target == d
    assert ctl.node == d and ctl.edge == graph.subgraphs["slow"].first_edge[d]


def test_early_touchdown_reenters_by_the_documented_rule(graph):
    a = node(graph, "slow.a")
    ctl = GraphController(graph, BIPED, "slow", reentry_weight=1e-4)
    ctl.reset(graph.states[a], "L")
    ctl.update(0.0, graph.states[a])
    ctl.update(0.3, graph.states[a])
    rng = np.random.default_rng(1)
    x_plus = graph.states[node(graph, "fast.d")] + 0.02 * rng.normal(size=10)
    ctl.on_impact(0.4, x_plus, "R")  # mid-edge: early
    dec = ctl.log[-2]
    assert dec.event == "reenter" and "off plan" in dec.detail
    sub = graph.subgraphs["slow"]
    cand = [
        i
        for i in range(graph.n_nodes)
        if graph.kinds[i] == "post_impact" and graph.modes[i] == "R" and sub.first_edge[i] >= 0
    ]
    dist = np.array(
        [
            np.linalg.norm(x_plus[:5] - graph.states[i, :5])
            + 0.1 * np.linalg.norm(x_plus[5:] - graph.states[i, 5:])
            for i in cand
        ]
    )
    J = sub.cost_to_go[cand]
    best = cand[int(np.argmin(dist + 1e-4 * (J - J.min())))]
    assert dec.target == best == ctl.node
    # the edge starts from the measured post-impact state at the touchdown
    seg = ctl.segments()[-1]
    assert seg["t0"] == 0.4 and seg["edge"] == sub.first_edge[best]
    q, qd, _ = ctl.reference(0.4)
    np.testing.assert_allclose(np.r_[q, qd], x_plus, atol=1e-12)


@pytest.mark.parametrize("law", LAWS)
def test_torso_mass_error_in_the_simulator_only(graph, law):
    """Torso +10 % in the simulated robot only, ZOH 1 kHz, paper profile, 3 s from slow.a.

    Must not crash; every touchdown must be physical (Λ_y > 0).  Measured: "paper" loses the
    torso (|θ_body| > 1 rad) within the first step; every law with feedback inside the edge
    ("reanchor", "pd", "qp", "mpc") walks, touching down 0.2–0.5 ms late (the late rule
    extrapolates the cubic).
    """
    a = node(graph, "slow.a")
    real = Biped(BipedParams(m_body=1.1 * BIPED.params.m_body))
    ctl = GraphController(graph, BIPED, "slow", law)
    ctl.reset(graph.states[a], "L")
    tr = simulate(real, ctl, graph.states[a], "L", 3.0, rate=1000.0, profile="paper")
    for ev in tr.events:
        assert ev.impulse[1] > 0.0
    n_decided = sum(d.event in ("impact", "reenter") for d in ctl.log)
    assert n_decided == len(tr.events)  # every touchdown taken
    if law != "paper":
        assert not tr.fell, tr.failure_detail
        assert len(tr.events) >= 3
    else:  # "paper": the torso tips over before the first touchdown (T of the slow gait)
        T_step = Gait.from_json(str(GAITS / "slow.json")).T
        assert tr.fell and tr.failure == FAIL_BODY and len(tr.events) == 0
        assert tr.fail_time < T_step
        assert abs(tr.x[-1, 0]) == pytest.approx(1.0, abs=1e-6)  # FallCriteria.body_max
    print(f"{law}: fell={tr.fell} ({tr.failure}) steps={len(tr.events)}", ctl.summary()["events"])


def test_late_touchdown_extrapolates_then_takes_the_impact(graph):
    """PD law, torso +10 %: the foot strikes after the planned arrival ('late' then 'impact')."""
    a = node(graph, "slow.a")
    real = Biped(BipedParams(m_body=1.1 * BIPED.params.m_body))
    ctl = GraphController(graph, BIPED, "slow", "pd")
    ctl.reset(graph.states[a], "L")
    tr = simulate(real, ctl, graph.states[a], "L", 1.1, rate=1000.0, profile="paper")
    ev = [d.event for d in ctl.log]
    i = ev.index("late")
    assert ev[i + 1] == "impact"
    assert len(tr.events) == 1 and tr.events[0].t > ctl.log[i].t


# ---------------------------------------------------------------------------- schedule, logs
@pytest.mark.slow
def test_schedule_and_steps_per_motion(graph):
    """stand → slow at reset, → fast after 2 steps (paper profile, PD law, ZOH 1 kHz)."""
    s = node(graph, "stand.stand")
    ctl = GraphController(graph, BIPED, "stand", "pd", schedule=[(0, "slow"), (2, "fast")])
    ctl.reset(graph.states[s], "L")
    tr = simulate(BIPED, ctl, graph.states[s], "L", 4.5, rate=1000.0, profile="paper")
    assert not tr.fell, tr.failure_detail
    spm = ctl.steps_per_motion()
    assert spm["slow"] == 2 and spm["fast"] >= 1
    assert all(isinstance(d, Decision) for d in ctl.log)
    assert ctl.summary()["steps"] == len(tr.events)


# ---------------------------------------------------------------------------- bad input
def test_bad_input_raises_value_error_naming_the_argument(graph):
    with pytest.raises(ValueError, match=r"motion must be one of \['stand', 'slow', 'fast'\]"):
        GraphController(graph, BIPED, "run")
    with pytest.raises(ValueError, match="law"):
        GraphController(graph, BIPED, "slow", law="lqr")
    with pytest.raises(ValueError, match="graph"):
        GraphController("graph")
    with pytest.raises(ValueError, match="reanchor_period"):
        GraphController(graph, BIPED, reanchor_period=0.0)
    with pytest.raises(ValueError, match="kp"):
        GraphController(graph, BIPED, kp=[1.0, 2.0])
    with pytest.raises(ValueError, match="hold_feedback must be True or False"):
        GraphController(graph, BIPED, law="mpc", hold_feedback=1)
    with pytest.raises(ValueError, match="hold_torso_omega must be finite and >= 0"):
        GraphController(graph, BIPED, law="mpc", hold_torso_omega=-1.0)
    ctl = GraphController(graph, BIPED, "slow")
    with pytest.raises(ValueError, match="motion must be one of"):
        ctl.set_motion("walk")
    with pytest.raises(ValueError, match="x0"):
        ctl.reset(np.zeros(9))
    with pytest.raises(ValueError, match="mode"):
        ctl.reset(graph.states[0], "X")
    with pytest.raises(RuntimeError, match="reset"):
        ctl.update(0.0, graph.states[0])
    ctl.reset(graph.states[node(graph, "slow.a")])
    # update() is the 1 kHz hot path: it validates nothing (reset did); see the protocol.
    ctl.update(0.0, graph.states[node(graph, "slow.a")])
    with pytest.raises(ValueError, match="new_mode"):
        ctl.on_impact(0.1, graph.states[0], "LR")
    with pytest.raises(ValueError, match="x_plus"):
        ctl.on_impact(0.1, np.zeros(3), "R")


# ---------------------------------------------------------------------------- hot path
@pytest.mark.parametrize("law", LAWS)
def test_update_allocates_nothing(graph, law):
    """Within an edge: the same output buffer every call, no net allocation (tracemalloc)."""
    a = node(graph, "slow.a")
    # no re-anchoring and no measured-state re-plan inside the traced window: those are
    # decisions (a new segment and a log entry each), not ticks
    ctl = GraphController(graph, BIPED, "slow", law, reanchor_period=10.0, replan_min=10.0)
    ctl.reset(graph.states[a], "L")
    x = graph.states[a].copy()
    u0 = ctl.update(0.0, x)
    warm = np.linspace(1e-3, 0.01, 50).tolist()
    ts = np.linspace(0.011, 0.5, 2000).tolist()
    for t in warm + ts:  # warm up (caches, Pinocchio data, the QP solver), then start again
        assert ctl.update(t, x) is u0
    ctl.reset(graph.states[a], "L")
    u0 = ctl.update(0.0, x)
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for t in ts:
            u = ctl.update(t, x)
        after, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert u is u0
    # nothing kept per call: the smallest Python object is 16 B, so anything kept per call
    # would keep >= 32 kB over these 2000 calls; one-time entries of NumPy's small caches
    # (measured 32 B) are not per call
    assert after - before <= 128, after - before
    # transient scalars and Pinocchio's return only; on ticks where the contact QP is solved
    # (laws qp, mpc) also DAQP's result (x, multipliers, info): measured 3.5 kB
    bound = 2048 if law not in ("qp", "mpc") else 4096
    assert peak - before < bound, peak - before


def test_reanchor_late_call_goes_to_the_next_edge(graph):
    """law="reanchor": a first call after the whole edge starts the next edge (no h <= 0)."""
    a = node(graph, "slow.a")
    ctl = GraphController(graph, BIPED, "slow", "reanchor", reanchor_period=0.02)
    ctl.reset(graph.states[a], "L")
    ctl.update(0.0, graph.states[a])
    h = graph.edges.h[ctl.edge]
    ctl.update(0.1, graph.states[a])
    assert ctl.reanchors == 1 and ctl.target == node(graph, "slow.b")
    ctl.update(h, graph.states[node(graph, "slow.b")])
    assert ctl.node == node(graph, "slow.b") and ctl.reanchors == 1
