"""Gaits for a target speed (gbmpc.gait.speed), the shipped speed family, and the
reproducibility of the shipped gaits from their configs.

The family files (gaits/speeds/*.json) are checked against the model's own functions
(ankle positions, ground reaction, inverse dynamics, impact, the hybrid simulator), not
against the constraint code that designed them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gbmpc.gait import (
    CycleController,
    Gait,
    GaitDesign,
    continuation_path,
    gait_for_speed,
    read_config,
    run_design,
    speed_base,
)
from gbmpc.gait.speed import ANCHOR_BACKWARD, ANCHOR_FORWARD, STEP
from gbmpc.model import Biped
from gbmpc.transition import cubic

ROOT = Path(__file__).resolve().parents[1]
FAMILY = ROOT / "gaits" / "speeds"


@pytest.fixture(scope="module")
def biped():
    return Biped()


def _family():
    index = json.loads((FAMILY / "index.json").read_text())
    return index


def _gait(v):
    return Gait.from_json(str(FAMILY / f"v{v:+.2f}.json"))


# ---------------------------------------------------------------------------- design / config
def test_speed_design_validation():
    with pytest.raises(ValueError, match="GaitDesign.speed"):
        GaitDesign(speed=0.0)
    with pytest.raises(ValueError, match="GaitDesign.speed"):
        GaitDesign(speed=7.0)
    with pytest.raises(ValueError, match="GaitDesign.speed_tol"):
        GaitDesign(speed=0.5, speed_tol=0.0)
    with pytest.raises(ValueError, match="speed must be a finite number"):
        gait_for_speed(None, 0.0)


def test_read_config_resolves_warm_start_relative_to_the_file(tmp_path):
    sub = tmp_path / "cfg"
    sub.mkdir()
    (tmp_path / "g.json").write_text((ROOT / "gaits" / "slow.json").read_text())
    (sub / "d.toml").write_text(
        '[gait]\ngamma = 6000.0\n[start]\nwarm_start = "../g.json"\ninclude_guess = false\n'
    )
    d, st = read_config(sub / "d.toml")
    assert d.gamma == 6000.0
    assert st.warm_start == (str((tmp_path / "g.json").resolve()),)
    assert st.include_guess is False
    assert st.initial()[0].T == pytest.approx(Gait.from_json(str(tmp_path / "g.json")).T)
    (sub / "bad.toml").write_text('[gait]\n[start]\nwarm_start = "../nope.json"\n')
    with pytest.raises(ValueError, match="warm_start file"):
        read_config(sub / "bad.toml")
    (sub / "bad2.toml").write_text("[gait]\n[start]\nwarm = 1\n")
    with pytest.raises(ValueError, match=r"unknown \[start\] settings"):
        read_config(sub / "bad2.toml")
    (sub / "bad3.toml").write_text("[gait]\n[start]\ninclude_guess = false\n")
    with pytest.raises(ValueError, match="include_guess = false needs"):
        read_config(sub / "bad3.toml")


@pytest.mark.parametrize("v", [1.0, 0.3, 0.55, -0.1, -0.6, 0.5, -0.3])
def test_continuation_path(v):
    p = continuation_path(v)
    a = ANCHOR_FORWARD if v > 0 else ANCHOR_BACKWARD
    assert p[0] == pytest.approx(a)
    assert p[-1] == pytest.approx(v)
    d = np.diff(p)
    assert np.all(np.abs(d) <= STEP + 1e-9)
    assert np.all(np.sign(d) == np.sign(v - a))


def test_speed_base_has_the_physical_margins():
    d = speed_base()
    assert d.profile == "physical" and d.cop_margin == 0.03
    assert d.h_min == 0.2 and d.T1_bounds[0] == 0.2
    # the same margins as the shipped paper gaits' config
    ref, _ = read_config(ROOT / "configs" / "gait_slow.toml")
    for k in ("clearance", "mu", "normal_min", "knee_min", "body_max_deg", "torque_limit"):
        assert getattr(d, k) == getattr(ref, k), k


# ---------------------------------------------------------------------------- the family
def test_family_covers_the_range():
    idx = _family()
    speeds = {round(r["speed_target"], 2) for r in idx["rows"] if r["feasible"]}
    want = {round(v, 2) for v in np.arange(-0.3, 1.0001, 0.1) if abs(v) > 1e-9}
    assert want <= speeds, sorted(want - speeds)


def _brute_force_physical(biped, g):
    """Both edges sampled at 20001 points by the model's own functions."""
    W = biped.total_mass * biped.params.gravity
    p = biped.params
    assert g.T1 >= 0.2 - 1e-9 and g.T - g.T1 >= 0.2 - 1e-9
    for a, b, h, mode in g.edges()[:2]:
        t = np.linspace(0.0, h, 20001)
        q, qd, v = cubic(g.x(a), g.x(b), h, t)
        gr = biped.ground_reaction_batch(q, qd, v, mode)
        N, Fx, cop = gr["force"][:, 1], gr["force"][:, 0], gr["cop"]
        assert N.min() >= 0.05 * W - 1e-6
        assert np.all(np.abs(Fx) <= 0.8 * N + 1e-6)
        # CoP 3 cm inside heel (0.05 m behind the ankle) and toe (0.15 m ahead)
        assert cop.min() >= -(p.foot_heel - 0.03) - 1e-6
        assert cop.max() <= p.foot_toe - 0.03 + 1e-6
        assert q[:, 3].min() >= -1e-9 and q[:, 4].min() >= -1e-9
        u = biped.inverse_dynamics_batch(q, qd, v, mode)
        assert np.abs(u).max() <= 200.0 + 1e-6
        pts = biped.points(q)
        sw = pts["ankle_r"][:, 1] - pts["ankle_l"][:, 1]
        assert sw[1:-1].min() > 0.0
    imp = biped.impact(g.waypoints["c"].q, g.waypoints["c"].qd, "LR")
    assert imp.impulse[1] > 0 and abs(imp.impulse[0]) <= 0.8 * imp.impulse[1]
    assert imp.lifting_ankle_velocity[1] > 0


def _speed_by_kinematics(biped, g):
    """Hip progress over the half cycle from the ankle positions at a and c, over T."""
    pa, _ = biped.ankle_positions(g.waypoints["a"].q)
    pc, _ = biped.ankle_positions(g.waypoints["c"].q)
    return (pa[0] - pc[0]) / g.T


def _closes(biped, g):
    from gbmpc.simulate import simulate

    traj = simulate(
        biped,
        CycleController(biped, g),
        g.x("a"),
        "L",
        2.0 * g.T + 0.25 * g.T1,
        rate=None,
        rtol=1e-12,
        atol=1e-12,
        max_impacts=2,
    )
    assert len(traj.events) == 2, traj.status
    e1, e2 = traj.events
    assert e1.t == pytest.approx(g.T, abs=1e-6)
    assert e2.t == pytest.approx(2 * g.T, abs=1e-6)
    np.testing.assert_allclose(np.concatenate([e2.q, e2.qd_plus]), g.x("a"), atol=1e-6)


FEW = [-0.3, 0.3, 1.0]


def _all_speeds():
    return [round(r["speed_target"], 2) for r in _family()["rows"] if r["feasible"]]


@pytest.mark.parametrize("v", FEW)
def test_family_gait_walks_at_its_speed_with_the_margins(biped, v):
    g = _gait(v)
    assert _speed_by_kinematics(biped, g) == pytest.approx(v, abs=1e-4)
    assert np.sign(g.step_length) == np.sign(v)
    _brute_force_physical(biped, g)


@pytest.mark.parametrize("v", FEW)
def test_family_gait_closes_in_hybrid_simulation(biped, v):
    _closes(biped, _gait(v))


@pytest.mark.slow
@pytest.mark.parametrize("v", _all_speeds() if (FAMILY / "index.json").exists() else [])
def test_every_family_gait(biped, v):
    g = _gait(v)
    assert _speed_by_kinematics(biped, g) == pytest.approx(v, abs=1e-4)
    _brute_force_physical(biped, g)
    _closes(biped, g)


def test_froude_and_cost_of_transport_reported():
    for r in _family()["rows"]:
        if r["feasible"]:
            v = r["speed"]
            assert r["froude"] == pytest.approx(v * v / (9.81 * 0.8), rel=1e-9)
            assert r["cost_of_transport"] > 0


# ---------------------------------------------------------------------------- reproducibility
@pytest.mark.slow
@pytest.mark.parametrize("v", [0.3, 1.0, -0.3])
def test_speed_command_reproduces_the_family_file(tmp_path, v):
    g = run_design(speed=v, out=tmp_path / "g.json", progress=False)
    ref = _gait(v)
    e, e_ref = (x.metrics["effort_per_distance_exact"] for x in (g, ref))
    assert e == pytest.approx(e_ref, rel=1e-3)
    assert g.metrics["feasible"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["slow", "fast"])
def test_config_reproduces_the_shipped_gait(tmp_path, name):
    g = run_design(
        config=ROOT / "configs" / f"gait_{name}.toml", out=tmp_path / "g.json", progress=False
    )
    ref = Gait.from_json(str(ROOT / "gaits" / f"{name}.json"))
    assert g.metrics["feasible"]
    assert g.metrics["J_cycle_exact"] == pytest.approx(ref.metrics["J_cycle_exact"], rel=1e-3)
    assert Gait.from_json(str(tmp_path / "g.json")).T == pytest.approx(g.T)
