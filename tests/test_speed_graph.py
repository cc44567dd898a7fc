"""Speed motions in the graph: weights, the fitted cost (S1), the speed-family graph's
check, persistence, set_speed, and the speed-ramp run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gbmpc.graph import Graph, GraphSpec, build_graph, solve_dp
from gbmpc.graph.edges import EdgeSet

ROOT = Path(__file__).resolve().parents[1]


def _toy_edges():
    # three edges, numbers chosen by hand: cost, progress [m], h [s]
    return EdgeSet.from_arrays(
        src=np.array([0, 0, 1], np.int32),
        dst=np.array([1, 0, 0], np.int32),
        h=np.array([0.5, 0.25, 0.0]),
        cost_exact=np.array([10.0, 4.0, 0.0]),
        progress=np.array([0.3, 0.0, 0.0]),
        is_impact=np.array([False, False, True]),
    )


def test_speed_weights_by_hand():
    E = _toy_edges()
    # v* = 0.4: deviations 0.3 - 0.2 = 0.1, 0 - 0.1 = -0.1, impact 0
    w = E.weights(
        100.0, "exact", speed=0.4, speed_weight=1000.0, time_weight=40.0, distance_weight=50.0
    )
    expect = [
        10.0 - 100.0 * 0.3 + 40.0 * 0.5 + 1000.0 * 0.01 + 50.0 * 0.1,
        4.0 - 0.0 + 40.0 * 0.25 + 1000.0 * 0.01 + 50.0 * 0.1,
        0.0,
    ]
    np.testing.assert_allclose(w, expect, rtol=1e-12)
    # a γ motion is unchanged by the new terms' defaults (eq. 14)
    np.testing.assert_allclose(E.weights(100.0, "exact"), [10.0 - 30.0, 4.0, 0.0])


def test_speed_subgraph_uses_the_speed_weights():
    E = _toy_edges()
    sg = solve_dp(E, 2, 0.0, 3, "exact", speed=0.4, speed_weight=1000.0)
    np.testing.assert_allclose(sg.weights(), E.weights(0.0, "exact", 0.4, 1000.0))
    assert sg.speed == 0.4 and sg.speed_weight == 1000.0
    with pytest.raises(ValueError, match="Subgraph.speed_weight"):
        solve_dp(E, 2, 0.0, 3, "exact", speed=0.4, speed_weight=-1.0)
    with pytest.raises(ValueError, match="Subgraph.distance_weight"):
        solve_dp(E, 2, 0.0, 3, "exact", speed=0.0, distance_weight=-1.0)


@pytest.mark.parametrize(
    "extra, msg",
    [
        ({"gamma": -1.0}, r"gamma must be a finite number >= 0"),
        ({"speed_weight": 1.0}, r"speed_weight needs a speed"),
        ({"time_weight": 1.0}, r"time_weight needs a speed"),
        ({"distance_weight": 1.0}, r"distance_weight needs a speed"),
        ({"speed": 0.5, "speed_weight": -1.0}, r"speed_weight must be >= 0"),
        ({"speed": float("nan")}, r"speed must be a finite number"),
    ],
)
def test_motion_spec_speed_fields_are_validated(extra, msg):
    m = {"name": "m", "gamma": 0.0, "gait": "g.json", **extra}
    with pytest.raises(ValueError, match=msg):
        GraphSpec(motions=(m,))


def test_backward_speed_motion_may_have_negative_gamma():
    m = {"name": "m", "gamma": -50.0, "gait": "g.json", "speed": -0.3, "time_weight": 15.0}
    spec = GraphSpec(motions=(m,))
    assert spec.motions[0].gamma == -50.0
    assert GraphSpec.from_dict(spec.to_dict()).motions[0] == spec.motions[0]


@pytest.fixture(scope="module")
def speed_graph():
    return build_graph(GraphSpec.from_toml(ROOT / "configs" / "speeds.toml"))


def test_speed_graph_check_every_switch(speed_graph):
    rep = speed_graph.check()
    assert rep.ok, rep.failures
    names = list(speed_graph.subgraphs)
    assert len(names) == 21  # stand-still and -0.9 ... 1.1 m/s
    for a in names:
        for b in names:
            if a != b:
                s = rep.switch(a, b)
                assert s.possible, (a, b)
                assert 0 <= s.max_steps <= speed_graph.n_nodes


def test_each_speed_motion_cycles_on_its_own_gait(speed_graph):
    """Following a speed motion's subgraph from its own gait's node a returns to a after
    six edges plus two impacts... i.e. the cycle is the gait's own six waypoints."""
    rep = speed_graph.check()
    labels = np.asarray(speed_graph.motions)
    for name, m in rep.motions.items():
        assert set(labels[m.cycle]) == {name}, name
        assert m.cycle.size == (1 if name == "stand" else 6)


def test_speed_graph_round_trip_keeps_the_speeds(speed_graph, tmp_path):
    p = speed_graph.save(tmp_path / "s.npz")
    g = Graph.load(p)
    for k, sg in speed_graph.subgraphs.items():
        s2 = g.subgraphs[k]
        assert (s2.speed, s2.speed_weight, s2.time_weight, s2.distance_weight) == (
            sg.speed,
            sg.speed_weight,
            sg.time_weight,
            sg.distance_weight,
        )
        np.testing.assert_array_equal(s2.first_edge, sg.first_edge)


def test_set_speed_picks_the_nearest_motion(speed_graph):
    from gbmpc.controller import GraphController
    from gbmpc.model import Biped

    ctl = GraphController(speed_graph, Biped(), "stand", "reanchor")
    assert ctl.set_speed(0.52) == "fwd_0_50"
    assert ctl.set_speed(-0.26) == "back_0_30"
    assert ctl.set_speed(0.0) == "stand"
    assert ctl.set_speed(5.0) == "fwd_1_10"
    with pytest.raises(ValueError, match="set_speed: v must be a finite speed"):
        ctl.set_speed(float("nan"))


def test_speed_ramp_validation():
    from gbmpc.speed_ramp import SpeedRamp

    with pytest.raises(ValueError, match="SpeedRamp.steps_per_phase"):
        SpeedRamp(steps_per_phase=1)
    with pytest.raises(ValueError, match="SpeedRamp.speeds"):
        SpeedRamp(speeds=(0.5, float("inf")))


@pytest.mark.slow
def test_speed_ramp_tracks_every_command(speed_graph):
    from gbmpc.speed_ramp import SPEED_TOL_ABS, SPEED_TOL_REL, run_speed_ramp

    r = run_speed_ramp(speed_graph)
    tr = r.scenario.trajectory
    assert not tr.fell, tr.failure
    walking = [p for p in r.phases() if p["commanded_speed_mps"] not in (None, 0.0)]
    assert len(walking) >= 8
    for p in walking:
        v = p["commanded_speed_mps"]
        # achieved speed recomputed here from the trajectory: hip x between the phase's
        # first and last touchdown
        t0, t1 = p["t_start_s"], p["t_start_s"] + p["duration_s"]
        ev = [e.t for e in tr.events if t0 < e.t <= t1 + 1e-12]
        i0, i1 = np.searchsorted(tr.t, [ev[0], ev[-1]])
        ach = (tr.hip[i1, 0] - tr.hip[i0, 0]) / (tr.t[i1] - tr.t[i0])
        assert abs(ach - v) <= max(SPEED_TOL_REL * abs(v), SPEED_TOL_ABS), (p["motion"], ach)
    assert r.ok


@pytest.mark.slow
def test_demo_speed_ramp_cli(tmp_path):
    import json

    from gbmpc.cli import main

    code = main(
        [
            "demo",
            "--scenario",
            "speed-ramp",
            "--out",
            str(tmp_path / "out"),
            "--no-gif",
            "--graph",
            str(tmp_path / "speeds.npz"),
            "--config",
            str(ROOT / "configs" / "speeds.toml"),
            "--strict",
        ]
    )
    assert code == 0
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    walking = [p for p in s["phases"] if p["commanded_speed_mps"]]
    assert walking and all(p["speed_ok"] for p in walking)
    assert (tmp_path / "out" / "speed_ramp.png").stat().st_size > 0
    assert (tmp_path / "speeds.npz").exists()
