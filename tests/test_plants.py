"""Plants: the hybrid wrapper and MuJoCo's rigid contact (state map, a short walk, falls)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from gbmpc import Biped  # noqa: E402
from gbmpc.controller import GraphController  # noqa: E402
from gbmpc.graph import GraphSpec, build_graph  # noqa: E402
from gbmpc.plants import HybridPlant, MujocoContact, MujocoFall, MujocoPlant, Plant  # noqa: E402
from gbmpc.plants.base import as_controller  # noqa: E402
from gbmpc.plants.mujoco import MUJOCO_FAILURES, _Run  # noqa: E402
from gbmpc.scenario import PaperScenario, run_paper_scenario  # noqa: E402
from gbmpc.simulate import Push, simulate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BIPED = Biped()
P = BIPED.params
WEIGHT = BIPED.total_mass * P.gravity


@pytest.fixture(scope="module")
def graph():
    return build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper.toml"), BIPED)


@pytest.fixture(scope="module")
def walk(graph):
    """Stand 0.5 s, then three steps of the slow gait (reanchor law, 1 kHz) on MuJoCo."""
    sc = PaperScenario(law="reanchor", sequence=("slow",), steps_per_phase=3, stand_time=0.5)
    return run_paper_scenario(graph, sc, biped=BIPED, plant=MujocoPlant(BIPED), t_final=3.6)


def _start(graph):
    node = int(np.flatnonzero(graph.motions == "stand")[0])
    return graph.states[node].copy(), str(graph.modes[node])


# ----------------------------------------------------------------------------- protocol
def test_both_plants_satisfy_the_protocol():
    assert isinstance(HybridPlant(), Plant)
    assert isinstance(MujocoPlant(), Plant)


def test_hybrid_plant_gives_the_trajectory_of_simulate(graph):
    x0, mode = _start(graph)
    runs = []
    for use_plant in (True, False):
        ctl = GraphController(graph, BIPED, "stand", "reanchor")
        ctl.reset(x0, mode)
        ctl.set_motion("slow")
        if use_plant:
            tr = HybridPlant(BIPED).simulate(ctl, x0, mode, 1.2)
        else:
            tr = simulate(BIPED, ctl, x0, mode, 1.2)
        runs.append(tr)
    a, b = runs
    assert a.steps == b.steps >= 1
    for name in ("t", "x", "u", "force", "cop", "hip", "stance_x"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert [e.t for e in a.events] == [e.t for e in b.events]


def test_contact_parameters_are_validated():
    with pytest.raises(ValueError, match="timeconst"):
        MujocoContact(timestep=1e-3, timeconst=1e-3)
    with pytest.raises(ValueError, match="foot_inertia"):
        MujocoContact(foot_inertia=0.0)
    with pytest.raises(ValueError, match="solimp"):
        MujocoContact(solimp=(0.9, 0.8, 1e-3, 0.5, 2.0))
    with pytest.raises(ValueError, match="tip_max"):
        MujocoFall(tip_max=0.0)
    with pytest.raises(ValueError, match="rate"):
        HybridPlant(rate=500.0)
    with pytest.raises(ValueError, match="rate"):
        MujocoPlant().simulate(lambda t, x, m: np.zeros(6), np.zeros(10), "L", 0.1, rate=None)


# ----------------------------------------------------------------------------- state map
def test_state_map_agrees_with_biped_kinematics():
    """Random MuJoCo hinge states: our x read off MuJoCo gives Biped's knees and ankles at
    MuJoCo's body positions, and the ankle velocities J(q) q̇ at MuJoCo's (hip-relative)."""
    plant = MujocoPlant(BIPED)
    rng = np.random.default_rng(7)
    ctl = as_controller(lambda t, x, m: np.zeros(6))
    run = _Run(plant, ctl, 1000.0, 0.1, "L", 0.0, np.zeros(10))
    m, d = run.m, run.d
    body = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i): i for i in range(m.nbody)}
    for _ in range(20):
        d.qpos[:] = rng.uniform(-0.8, 0.8, m.nq)
        d.qvel[:] = rng.uniform(-3.0, 3.0, m.nv)
        mujoco.mj_forward(m, d)
        x = plant.measure(run.rob, d)
        q, qd = x[:5], x[5:]
        pts = BIPED.points(q)
        hip = d.xpos[body["torso"]][[0, 2]]
        J_l, J_r = BIPED.ankle_jacobians(q)
        v_hip = d.qvel[:2]
        for s, J in (("l", J_l), ("r", J_r)):
            np.testing.assert_allclose(
                d.xpos[body[f"shank_{s}"]][[0, 2]] - hip, pts[f"knee_{s}"], atol=1e-12
            )
            np.testing.assert_allclose(
                d.xpos[body[f"foot_{s}"]][[0, 2]] - hip, pts[f"ankle_{s}"], atol=1e-12
            )
            v6 = np.zeros(6)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, body[f"foot_{s}"], v6, 0)
            np.testing.assert_allclose(v6[[3, 5]] - v_hip, J @ qd, atol=1e-10)
        # θ_body: the torso's top is at l_body (sin θ, cos θ) from the hip
        R = d.xmat[body["torso"]].reshape(3, 3)
        top = R @ np.array([0.0, 0.0, P.l_body])
        np.testing.assert_allclose(top[[0, 2]], pts["head"], atol=1e-12)


# ----------------------------------------------------------------------------- the walk
def test_short_mujoco_walk_walks(walk):
    tr = walk.trajectory
    assert not tr.fell, (tr.failure, tr.failure_detail)
    assert tr.steps >= 3
    # the slow gait's step is ~0.62 m: three steps carry the hip well over 1.5 m
    assert tr.distance > 1.5
    assert [e.kind for e in tr.events[:3]] == ["LR", "RL", "LR"]
    assert walk.summary()["plant"] == "mujoco"
    # footholds advance by a step each (the ankle does not slip under the foot)
    steps = np.diff(tr.footholds)
    assert np.all(steps > 0.5)
    assert np.max(np.abs(tr.contact.foot_tip)) < np.radians(5.0)


def test_mujoco_normal_force_and_cop_agree_with_the_model_while_the_foot_is_flat(walk):
    """Standing (0.1-0.5 s): MuJoCo carries the model's N to 2 N (0.3 % of the weight) and
    its CoP to 1 mm. Walking, flat single support from 30 ms after each touchdown (the soft
    impact takes a few ms; then the foot rocks on its 4 corner contacts at the tick rate):
    the mean of ΔN below 2 % of the weight, the RMS of ΔN below 10 % of the weight, the RMS of
    ΔCoP below 1 cm (the foot is 30 cm long)."""
    tr, ex = walk.trajectory, walk.trajectory.contact
    t = tr.t
    dN = tr.force[:, 1] - ex.force_model[:, 1]
    dc = tr.cop - ex.cop_model
    stand = (t >= 0.1) & (t < 0.5)
    assert np.max(np.abs(dN[stand])) < 2.0
    assert np.max(np.abs(dc[stand])) < 1e-3
    td = np.array([e.t for e in tr.events])
    last = np.array([td[td <= ti].max() if np.any(td <= ti) else -1.0 for ti in t])
    walking = (t >= 0.5) & (t - last >= 0.03) & ex.flat() & (ex.contacts == 4)
    assert np.count_nonzero(walking) > 1000
    assert abs(np.mean(dN[walking])) < 0.02 * WEIGHT
    assert np.sqrt(np.mean(dN[walking] ** 2)) < 0.1 * WEIGHT
    assert np.sqrt(np.mean(dc[walking] ** 2)) < 0.01


def test_a_large_push_is_a_named_fall(graph):
    x0, mode = _start(graph)
    ctl = GraphController(graph, BIPED, "stand", "reanchor")
    ctl.reset(x0, mode)
    push = Push(0.2, 80.0)  # 80 N s forward on the torso: 1.3 m/s on 60 kg
    tr = MujocoPlant(BIPED).simulate(ctl, x0, mode, 1.5, disturbances=[push])
    assert tr.fell
    assert tr.failure in MUJOCO_FAILURES
    assert tr.fail_time > push.t
    assert len(tr.pushes) == 1


def test_contact_figure_is_written_and_needs_a_mujoco_run(walk, tmp_path):
    from gbmpc import viz

    path = viz.plot_contact_comparison(walk.trajectory, tmp_path / "c.png", biped=BIPED)
    assert path.stat().st_size > 10_000
    with pytest.raises(ValueError, match="contact record"):
        viz.plot_contact_comparison(simulate(BIPED, lambda t, x, m: np.zeros(6), _Z, "L", 0.01))


def test_demo_rejects_continuous_control_on_mujoco(tmp_path):
    from gbmpc.cli import main

    assert main(["demo", "--plant", "mujoco", "--rate", "0", "--out", str(tmp_path)]) == 2


_Z = np.array([0.0, 0.1, 0.4, 0.1, 0.7, 0, 0, 0, 0, 0])


@pytest.mark.parametrize("point", ["torso_com", "hip"])
def test_a_small_push_changes_the_rates_as_the_models_impulsive_push(graph, point):
    """A 2 N s push applied by MuJoCo as a 1-ms force gives the joint-rate jump of the model's
    instantaneous push (apply_push, stance foot fixed) to 0.01 rad/s (the push lasts 1 ms:
    q̈ τ with q̈ ≲ 10 rad/s² while standing), and the ground's horizontal impulse on the stance
    foot (∫F dt − weight τ = m Δv_com − P) to 1 %."""
    from gbmpc.simulate import apply_push

    x0, mode = _start(graph)
    ctl = GraphController(graph, BIPED, "stand", "reanchor")
    ctl.reset(x0, mode)
    push = Push(0.2, 2.0, point)
    tr = MujocoPlant(BIPED).simulate(ctl, x0, mode, 0.3, disturbances=[push])
    assert not tr.fell
    ev = tr.pushes[0]
    qd_model, imp_model = apply_push(BIPED, x0[:5], ev.qd_minus, mode, push)
    np.testing.assert_allclose(ev.qd_plus - ev.qd_minus, qd_model - ev.qd_minus, atol=0.01)
    assert abs(ev.qd_plus - ev.qd_minus).max() > 0.1  # the push did something
    assert ev.stance_impulse[0] == pytest.approx(imp_model[0], rel=0.01)
