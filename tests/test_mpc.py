"""The mechanism of the contact laws (issue "Graph MPC from the measured state").

Not timings and not the benchmark's numbers: that a push which tips the old law is survived,
that the contact QP keeps the centre of pressure inside its margin where exact inverse
dynamics leaves the foot, and that the measured-state planner only proposes cubics that are
contact-valid and mode-invariant by checks independent of its own batched evaluation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gbmpc.analysis.plant import make_plant
from gbmpc.analysis.survival import Scenario, run_scenario
from gbmpc.controller import GraphController
from gbmpc.graph import GraphSpec, build_graph
from gbmpc.model import Biped
from gbmpc.realtime.contact_qp import ContactLimits
from gbmpc.replan import MeasuredStatePlanner, PlannerOptions
from gbmpc.simulate import Push
from gbmpc.transition import cubic, mode_invariance

ROOT = Path(__file__).resolve().parents[1]
BIPED = Biped()


@pytest.fixture(scope="module")
def graph():
    return build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper.toml"), BIPED)


def _pushed(graph, law, impulse, phase, steps=6, gait="slow", **controller):
    sc = Scenario(motion=gait, start=f"{gait}.a", steps=steps, push_step=1, controller=controller)
    nominal, _ = run_scenario(graph, sc, law, biped=BIPED)
    t1, t2 = nominal.events[0].t, nominal.events[1].t
    tp = t1 + phase * (t2 - t1)
    traj, ctl = run_scenario(graph, sc, law, biped=BIPED, pushes=(Push(tp, impulse),))
    return traj, ctl, tp


def test_a_push_that_tips_the_reanchor_law_is_survived_by_the_contact_laws(graph):
    """Slow gait, −10 N s on the torso at mid-step: the re-anchoring law's CoP leaves the foot;
    the contact QP, and the QP with measured-state decisions, walk 6 more steps."""
    old, _, tp = _pushed(graph, "reanchor", -10.0, 0.5)
    assert old.fell and old.failure == "CoP outside the foot"
    assert tp < old.fail_time < tp + 0.1  # within 100 ms of the push
    for law in ("qp", "mpc"):
        new, _, _ = _pushed(graph, law, -10.0, 0.5)
        assert not new.fell, (law, new.failure_detail)
        assert len(new.events) == 6
        assert new.distance > 2.5  # walking on (6 slow steps ≈ 3.7 m; not standing still)


@pytest.mark.slow
def test_hold_feedback_catches_a_push_late_in_an_edge(graph):
    """Fast gait, +10 N s on the torso at 70 % of a step, ~0.1 s before an interior waypoint:
    no re-plan is contact-valid, so re-anchoring is skipped.  Played open loop (no hold
    feedback) the kept cubic lets the push's torso rate grow: the torso pitches past 0.75 rad
    and the trailing foot does not lift at the next touchdown.  With the PD on the kept cubic
    the robot walks 6 more steps with the torso below 0.75 rad (measured 0.87 vs 0.64).  The
    swing lift is off in both runs (it alone also saves the foot at this push)."""
    runs = {}
    for hold in (False, True):
        traj, ctl, tp = _pushed(
            graph, "mpc", 10.0, 0.7, gait="fast", hold_feedback=hold, lift_clearance=0.0
        )
        assert ctl.summary()["reanchor_skips"] > 0  # the mechanism's precondition, both runs
        window = (traj.t > tp) & (traj.t < tp + 0.4)
        runs[hold] = (traj, float(traj.x[window, 0].max()))
    old, old_torso = runs[False]
    assert old.fell and old.failure == "trailing foot does not lift"
    assert old_torso > 0.75
    new, new_torso = runs[True]
    assert not new.fell, new.failure_detail
    assert len(new.events) == 6
    assert new_torso < 0.75


@pytest.mark.slow
def test_torso_hold_feedback_catches_a_backward_push_just_before_a_touchdown(graph):
    """Slow gait, −16 N s at 90 % of a step, on the edge into the touchdown: the re-anchor is
    skipped there.  With the kept cubic played open loop (``hold_torso_omega=0``) the CoP
    leaves the foot at the heel; with the torso alone fed back on that edge the robot walks 6
    more steps and every touchdown impulse pushes (Λ_y > 0)."""
    old, ctl_old, _ = _pushed(graph, "mpc", -16.0, 0.9, hold_torso_omega=0.0)
    assert ctl_old.summary()["reanchor_skips"] > 0
    assert old.fell and old.failure == "CoP outside the foot"
    new, ctl_new, _ = _pushed(graph, "mpc", -16.0, 0.9)
    assert ctl_new.summary()["reanchor_skips"] > 0
    assert not new.fell, new.failure_detail
    assert len(new.events) == 6
    assert all(e.impulse[1] > 0 for e in new.events)


def _trailing_ankle_after(traj, t_touch, t0=0.02, t1=0.25):
    """Swing-ankle heights [m] from t0 to t1 s after the touchdown at t_touch."""
    m = (traj.t > t_touch + t0) & (traj.t < t_touch + t1)
    return np.array(
        [float(BIPED.swing_ankle_height(traj.x[i, :5], traj.mode[i])) for i in np.flatnonzero(m)]
    )


@pytest.mark.slow
def test_swing_lift_keeps_the_trailing_foot_up_after_a_late_backward_push(graph):
    """Fast gait, −16 N s at 90 % of a step: the foot lands late and long.  Without the lift
    the trailing ankle rises ~1 cm and falls back onto the ground (the next touchdown comes
    from behind: "trailing foot does not lift"); with it the ankle never comes back below
    1 cm in the next 0.25 s and the robot walks 6 more steps."""
    old, _, tp = _pushed(graph, "mpc", -16.0, 0.9, gait="fast", lift_clearance=0.0)
    assert old.fell and old.failure == "trailing foot does not lift"
    t_land = next(e.t for e in old.events if e.t > tp)
    h = _trailing_ankle_after(old, t_land)
    assert h.max() > 0.01 and h[np.argmax(h) :].min() < 1e-3  # up, then back on the ground
    new, _, _ = _pushed(graph, "mpc", -16.0, 0.9, gait="fast")
    assert not new.fell, new.failure_detail
    assert len(new.events) == 6
    assert next(e.t for e in new.events if e.t > tp) == pytest.approx(t_land, abs=1e-9)
    h = _trailing_ankle_after(new, t_land)
    assert h[np.argmax(h) :].min() > 0.01


def _mujoco_pushed(graph, impulse, phase, gait, **controller):
    """A run on MuJoCo started on ``gait``.a, pushed at ``phase`` of its second step."""
    plant = make_plant("mujoco", BIPED)
    i = int(np.flatnonzero(graph.names == f"{gait}.a")[0])
    x0, m0 = graph.states[i], str(graph.modes[i])

    def run(pushes=()):
        ctl = GraphController(graph, BIPED, gait, "mpc", **controller)
        ctl.reset(x0, m0)
        tr = plant.simulate(ctl, x0, m0, 18.0, rate=1000.0, disturbances=pushes, max_impacts=6)
        return tr, ctl

    nominal, _ = run()
    t1, t2 = nominal.events[0].t, nominal.events[1].t
    tp = t1 + phase * (t2 - t1)
    return (*run((Push(tp, impulse),)), tp)


@pytest.mark.slow
def test_the_finer_arrival_grid_finds_the_replan_that_saves_a_late_forward_push(graph):
    """MuJoCo, fast gait, +13 N s at 70 % of a step: on the earlier 11-point grid of arrival
    times no re-plan after the push is contact-valid (the valid arrivals lie between its
    points), the kept edge lands long and MuJoCo's impact unloads both feet; the default
    21-point grid of re-plans inside an edge finds one, and the robot walks 5 more steps."""
    assert len(PlannerOptions().h_grid) == 11 and len(PlannerOptions().h_grid_inside) == 21
    old_grid = PlannerOptions(h_grid_inside=PlannerOptions().h_grid)  # 11 points everywhere
    old, ctl_old, tp = _mujoco_pushed(graph, 13.0, 0.7, "fast", planner=old_grid)
    assert old.fell and old.failure == "no foot on the ground"
    assert not any(d.event == "replan" and d.t > tp for d in ctl_old.log)
    new, ctl_new, _ = _mujoco_pushed(graph, 13.0, 0.7, "fast")
    assert not new.fell, new.failure_detail
    assert sum(1 for e in new.events if e.t > tp) >= 5
    assert any(d.event == "replan" and d.t > tp for d in ctl_new.log)


def test_the_qp_keeps_the_cop_inside_its_margin_at_every_tick(graph):
    """At every control tick of the pushed run (the plant's CoP for the input computed there),
    the CoP is within the QP's margin; the same push under exact inverse dynamics puts it off
    the foot."""
    lim = ContactLimits()
    p = BIPED.params
    traj, ctl, tp = _pushed(graph, "qp", -10.0, 0.5, steps=3)
    assert not traj.fell
    assert ctl.summary()["events"]["impact"] >= 3
    on_tick = np.abs(traj.t * 1000.0 - np.round(traj.t * 1000.0)) < 1e-6
    after = on_tick & (traj.t > tp)
    cop = traj.cop[after]
    assert cop.size > 500
    lo, hi = -p.foot_heel + lim.cop_margin, p.foot_toe - lim.cop_margin
    assert np.all(cop >= lo - 1e-6) and np.all(cop <= hi + 1e-6)
    # the margin is reached: the constraint did the work (the plain law leaves the foot)
    assert cop.min() <= lo + 1e-6
    N = traj.force[after, 1]
    assert np.all(N >= lim.normal_min - 1e-6)
    assert np.all(np.abs(traj.force[after, 0]) <= lim.mu * N + 1e-6)


def test_planner_choices_are_valid_by_independent_checks(graph):
    """From a pushed state the planner's cubic satisfies the contact limits on a dense grid
    (single-state ground reaction, not the batched kernels) and the full mode-invariance
    diagnostic, and its cost is no worse than the subgraph's own edge from that state."""
    planner = MeasuredStatePlanner(graph, BIPED)
    o = planner.options
    sub = graph.subgraphs["slow"]
    a = int(np.flatnonzero(graph.names == "slow.a")[0])
    x = graph.states[a].copy()
    x[5] += 0.4  # the torso rate after a forward push
    plan = planner.decide(x, "L", sub)
    assert plan.feasible and plan.valid >= 1
    p = BIPED.params
    x1 = graph.states[plan.node]
    for t in np.linspace(0.0, plan.h, 201):
        q, qd, v = cubic(x, x1, plan.h, float(t))
        gr = BIPED.ground_reaction(q, qd, v, "L")
        fx, n = gr.force
        assert n >= o.normal_min - 1e-6
        assert abs(fx) <= o.mu * n + 1e-6
        assert -p.foot_heel + o.cop_margin - 1e-3 <= gr.cop <= p.foot_toe - o.cop_margin + 1e-3
    pre = graph.kinds[plan.node] == "pre_impact"
    mi = mode_invariance(BIPED, x, x1, plan.h, "L", pre_impact_end=pre)
    assert mi.ok
    # the choice is the cheapest candidate that is contact-valid and (by the full diagnostic)
    # mode-invariant, over the whole grid
    cand = planner.candidates(sub, "L")
    nodes = np.repeat(cand, len(o.h_grid))
    hs = np.tile(np.asarray(o.h_grid), cand.size)
    J, viol = planner.evaluate(x, "L", sub, nodes, hs)
    ok = [
        bool(viol[i] == 0.0)
        and bool(
            mode_invariance(
                BIPED,
                x,
                graph.states[nodes[i]],
                hs[i],
                "L",
                pre_impact_end=bool(graph.kinds[nodes[i]] == "pre_impact"),
            ).ok
        )
        for i in range(nodes.size)
    ]
    assert plan.cost == pytest.approx(float(np.min(J[np.array(ok)])), rel=1e-12)


def test_reanchors_are_triggered_by_the_tracking_error(graph):
    """Law "mpc" re-anchors only where the measured state is off the cubic by more than
    ``reanchor_error`` (default).  Unpushed, on its own model, the robot stays on its cubics: most
    20-ms re-anchor times keep the cubic, and the motion is that of re-anchoring at every
    period to within the tolerance.  A push (−10 N s at mid-step) is re-anchored or re-planned
    at the first 20-ms grid time after it, and survived."""
    tol = GraphController(graph, BIPED, "slow", "mpc").reanchor_error  # the default
    assert tol is not None
    every, ctl_every, _ = _pushed(graph, "mpc", 0.0, 0.5, steps=4, reanchor_error=None)
    kept, ctl_kept, _ = _pushed(graph, "mpc", 0.0, 0.5, steps=4)
    s_every, s_kept = ctl_every.summary(), ctl_kept.summary()
    assert s_every["reanchors_kept"] == 0
    tried = s_kept["reanchors"] + s_kept["reanchors_kept"]
    assert tried > 0.8 * s_every["reanchors"]  # the same re-anchor times were tested
    assert s_kept["reanchors_kept"] > 0.8 * tried
    assert len(kept.events) == len(every.events) == 4
    t_every = np.array([e.t for e in every.events])
    t_kept = np.array([e.t for e in kept.events])
    assert np.max(np.abs(t_kept - t_every)) < 2e-3  # touchdowns within 2 ms
    q_kept = np.array([e.q for e in kept.events])
    q_every = np.array([e.q for e in every.events])
    assert np.abs(q_kept - q_every).max() < 0.01  # rad: landing postures, ~3 tolerances
    pushed, ctl, tp = _pushed(graph, "mpc", -10.0, 0.5)
    assert not pushed.fell, pushed.failure_detail
    new_cubics = ("reanchor", "replan")
    after = [s["t0"] for s in ctl.segments() if s["kind"] in new_cubics and s["t0"] > tp]
    assert after and after[0] <= tp + ctl.reanchor_period + 1.5e-3


def test_reanchor_error_rejects_bad_values_naming_the_field(graph):
    for bad in ((0.0, 0.1), (0.01, -1.0), (0.01,), "x", (np.nan, 0.1)):
        with pytest.raises(ValueError, match="reanchor_error"):
            GraphController(graph, BIPED, "slow", "mpc", reanchor_error=bad)
