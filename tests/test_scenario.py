"""The paper's variable-speed run (Section IV) end to end, on the shipped graph spec."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import oracle
from gbmpc import Biped
from gbmpc.graph import GraphSpec, build_graph
from gbmpc.scenario import SUMMARY_SCHEMA, PaperScenario, run_paper_scenario

ROOT = Path(__file__).resolve().parents[1]
BIPED = Biped()


@pytest.fixture(scope="module")
def graph():
    return build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper.toml"), BIPED)


@pytest.fixture(scope="module")
def run(graph):
    """stand → slow → fast → slow → stand, three steps each, 1 kHz, re-anchoring law."""
    return run_paper_scenario(graph, PaperScenario(law="reanchor", rate=1000.0), biped=BIPED)


def test_paper_graph_checks_pass(graph):
    rep = graph.check()
    assert rep.ok, rep.summary()
    for a in ("stand", "slow", "fast"):
        for b in ("stand", "slow", "fast"):
            if a != b:
                assert rep.switch(a, b).possible, (a, b)


def test_scenario_walks_without_falling(run):
    tr = run.trajectory
    assert not tr.fell, (tr.failure, tr.failure_detail)
    # every touchdown impulse is physical: pushes up and stays in the friction cone
    for ev in tr.events:
        assert ev.impulse[1] > 0
        assert abs(ev.impulse[0]) <= 0.8 * ev.impulse[1]
    # contact held over the whole run (the simulator's physical profile also checks this)
    assert np.nanmin(tr.force[:, 1]) > 0
    assert np.nanmin(tr.cop) >= -BIPED.params.foot_heel
    assert np.nanmax(tr.cop) <= BIPED.params.foot_toe


def test_scenario_makes_the_commanded_steps(run):
    phases = run.phases()
    names = [p["motion"] for p in phases]
    assert names == ["stand", "slow", "fast", "slow", "stand"]
    assert [p["steps"] for p in phases[1:4]] == [3, 3, 3]
    # the stand-still subgraph brings the robot to rest: it ends on the stand-still node
    assert run.controller.motion == "stand"
    assert str(run.graph.names[run.controller.node]).startswith("stand")
    assert np.abs(run.trajectory.x[-1, 5:]).max() < 1e-6


def test_speeds_order_stand_slow_fast(run):
    ph = run.phases()
    v = {i: p["mean_speed_mps"] for i, p in enumerate(ph)}
    assert v[0] == pytest.approx(0.0, abs=1e-9)
    assert v[1] < v[2] and v[3] < v[2]
    assert v[1] > 0.3


def _hip_x(q, mode, stance_x):
    """World x of the hip: the stance ankle's world x minus its hip-relative x (oracle)."""
    p_l, p_r = oracle.ankle_positions(BIPED.params, q)
    return stance_x - (p_l if mode == "L" else p_r)[0]


def test_summary_schema_and_regression(run):
    s = run.summary()
    tr = run.trajectory
    assert s["schema"] == SUMMARY_SCHEMA
    assert {"motion", "steps", "duration_s", "mean_speed_mps"} <= set(s["phases"][0])
    assert {"fell", "steps", "distance_m"} <= set(s["run"])
    assert {"update_us_median", "update_us_p99"} <= set(s["controller"])
    # footholds, re-derived: each touchdown moves the stance foot by the hip-relative ankle
    # offset (landing - stance) of the pre-impact posture (hand-written kinematics)
    foot = float(tr.stance_x[0])
    for ev in tr.events:
        p_l, p_r = oracle.ankle_positions(BIPED.params, ev.q)
        foot += (p_r - p_l)[0] if ev.kind == "LR" else (p_l - p_r)[0]
        assert ev.foothold_x == pytest.approx(foot, abs=1e-9)
    # distance = hip travel = sum of the steps + the change of the hip over its stance foot
    hip0 = _hip_x(tr.x[0, :5], tr.mode[0], tr.stance_x[0])
    hip1 = _hip_x(tr.x[-1, :5], tr.mode[-1], foot)
    assert s["run"]["distance_m"] == pytest.approx(hip1 - hip0, abs=1e-9)
    # per phase: speed = the same derivation over the phase / its duration; steps add up
    lab = np.asarray(run.motion)
    edges = np.flatnonzero(lab[1:] != lab[:-1]) + 1
    bounds = list(zip(np.r_[0, edges], np.r_[edges, len(lab)], strict=True))
    assert len(bounds) == len(s["phases"])
    for (i0, i1), ph in zip(bounds, s["phases"], strict=True):
        d = _hip_x(tr.x[i1 - 1, :5], tr.mode[i1 - 1], tr.stance_x[i1 - 1]) - _hip_x(
            tr.x[i0, :5], tr.mode[i0], tr.stance_x[i0]
        )
        dur = tr.t[i1 - 1] - tr.t[i0]
        assert ph["duration_s"] == pytest.approx(dur, abs=1e-12)
        assert ph["mean_speed_mps"] == pytest.approx(d / dur if dur > 0 else 0.0, abs=1e-9)
        assert ph["steps"] == sum(tr.t[i0] < e.t <= tr.t[i1 - 1] for e in tr.events)
    assert s["run"]["steps"] == len(tr.events) == sum(ph["steps"] for ph in s["phases"])
    # the commanded steps (3 per walking phase) plus the steps the stand-still subgraph takes
    assert s["run"]["steps"] == 9 + s["phases"][-1]["steps"]
    assert s["controller"]["update_us_median"] <= s["controller"]["update_us_p99"]
    # the figures the README states for this run (behaviour must not change): 10 steps, 6.44 m
    assert s["run"]["steps"] == 10
    assert round(s["run"]["distance_m"], 2) == 6.44
    assert s["run"]["max_deviation_rad"] < 0.05


@pytest.mark.slow
def test_paper_law_at_1khz_falls_and_at_5khz_walks(graph):
    """The III-F law alone needs a fast sampling rate on these gaits (documented in README)."""
    r1 = run_paper_scenario(graph, PaperScenario(law="paper", rate=1000.0), biped=BIPED)
    assert r1.trajectory.fell and r1.trajectory.failure == "CoP outside the foot"
    r5 = run_paper_scenario(graph, PaperScenario(law="paper", rate=5000.0), biped=BIPED)
    assert not r5.trajectory.fell
    assert r5.trajectory.steps == 10


@pytest.mark.slow
@pytest.mark.parametrize(
    "law, disturbance",
    [
        ("reanchor", "offset"),  # 0.005 rad on every joint at the start (0.01 rad falls)
        ("reanchor", "push"),  # +5 N s on the torso at t = 2.3 s, in the slow phase
        ("reanchor", "mass-10%"),  # torso 18 kg in the simulated robot only
        ("pd", "mass+10%"),  # torso 22 kg in the simulated robot only
    ],
)
def test_scenario_survives_the_stated_disturbances(graph, law, disturbance):
    """The disturbances the README states the run survives (README, 'Disturbances')."""
    from gbmpc import BipedParams
    from gbmpc.simulate import Push

    kw = {}
    if disturbance == "offset":
        s = int(np.flatnonzero(graph.names == "stand.a")[0])
        x0 = graph.states[s].copy()
        x0[:5] += 0.005 * np.array([1.0, -1.0, 1.0, 1.0, -1.0])
        kw["x0"] = x0
    elif disturbance == "push":
        kw["pushes"] = [Push(2.3, 5.0)]
    else:
        m_body = 18.0 if disturbance == "mass-10%" else 22.0
        kw["sim_biped"] = Biped(BipedParams(m_body=m_body))
    r = run_paper_scenario(graph, PaperScenario(law=law, rate=1000.0), biped=BIPED, **kw)
    tr = r.trajectory
    assert not tr.fell, (tr.failure, tr.failure_detail)
    assert tr.steps == 10
    assert all(ev.impulse[1] > 0 for ev in tr.events)


@pytest.mark.slow
def test_dense_graph_keeps_the_paper_run_and_catches_a_push_the_paper_graph_does_not(graph):
    """configs/paper_dense.toml (the paper's graph plus the forward speed-family gaits): the
    paper's run is the same (touchdowns to 1e-9 s, law mpc), and a 16 N s forward push at 70 %
    of a slow step, which the paper graph's mpc without hold feedback does not survive (the
    trailing foot does not lift at the next touchdown), is survived with the extra waypoints to
    land on.  (With hold feedback, or with the swing lift, the paper graph survives it too: the
    levers are measured on/off separately, those two in tests/test_mpc.py; both are off here,
    with the 11-point arrival grid and the re-anchor at every period the claim was measured
    with.  On the paper graph without those levers 14, 16 and 18 N s fail; 13 N s is survived
    since the stand-still posture of least effort — survival is not monotone.)"""
    from gbmpc.analysis.plant import make_plant
    from gbmpc.analysis.robustness import RobustnessConfig, law_factory, push_map
    from gbmpc.replan import MeasuredStatePlanner, PlannerOptions

    dense = build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper_dense.toml"), BIPED)
    assert dense.check().ok
    assert set(graph.subgraphs) < set(dense.subgraphs)
    n_paper = MeasuredStatePlanner(graph, BIPED).candidates(graph.subgraphs["slow"], "L").size
    n_dense = MeasuredStatePlanner(dense, BIPED).candidates(dense.subgraphs["slow"], "L").size
    assert n_dense >= 2 * n_paper
    sc = PaperScenario(law="mpc", rate=1000.0)
    a = run_paper_scenario(graph, sc, biped=BIPED).trajectory
    b = run_paper_scenario(dense, sc, biped=BIPED).trajectory
    assert not a.fell and not b.fell and a.steps == b.steps == 10
    np.testing.assert_allclose([e.t for e in b.events], [e.t for e in a.events], atol=1e-9)
    cfg = RobustnessConfig(gaits=("slow",), phases=(0.7,), grid_step=16.0, grid_cap=16.0)
    plant = make_plant("sim", BIPED)
    grid = PlannerOptions(h_grid_inside=PlannerOptions().h_grid)
    off = {"hold_feedback": False, "lift_clearance": 0.0, "planner": grid, "reanchor_error": None}
    res = {
        name: push_map(g, law_factory(g, BIPED, "mpc", **off), plant, cfg, 16.0)
        for name, g in (("paper", graph), ("dense", dense))
    }
    assert res["paper"]["push"]["slow"]["70"]["fwd"] == 0.0
    assert res["paper"]["push_trials"]["slow"]["70"]["fwd"][0][3] == "trailing foot does not lift"
    assert res["dense"]["push"]["slow"]["70"]["fwd"] == 16.0
