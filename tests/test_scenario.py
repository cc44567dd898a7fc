"""The paper's variable-speed run (Section IV) end to end, on the shipped graph spec."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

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


def test_summary_schema_and_regression(run):
    s = run.summary()
    assert s["schema"] == SUMMARY_SCHEMA
    assert {"motion", "steps", "duration_s", "mean_speed_mps"} <= set(s["phases"][0])
    assert {"fell", "steps", "distance_m"} <= set(s["run"])
    assert {"update_us_median", "update_us_p99"} <= set(s["controller"])
    # regression (seeded nothing: deterministic simulation); tolerances: 1 % on distance and
    # cost, exact step count
    assert s["run"]["steps"] == 10
    assert s["run"]["distance_m"] == pytest.approx(6.44, rel=0.01)
    assert s["phases"][2]["mean_speed_mps"] == pytest.approx(0.701, rel=0.01)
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
