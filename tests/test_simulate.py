"""Tests of the hybrid simulator (gbmpc.simulate).

Tolerances are stated per test; all runs are deterministic (random postures are seeded).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

import oracle
from gbmpc.model import Biped, BipedParams, mirror
from gbmpc.simulate import (
    FAIL_BODY,
    FAIL_COP,
    FAIL_HIP,
    FAIL_NOLIFT,
    FAILURES,
    FallCriteria,
    Push,
    Trajectory,
    apply_push,
    push_jacobian,
    simulate,
)

BIPED = Biped()
Q_SWING_UP = np.array([0.05, 0.3, -0.1, 0.1, 0.9])  # left stance, right foot ~0.19 m up
Q_BAL = np.array([0.0, 0.05, 0.2, 0.1, 1.0])  # right foot 0.13 m up, CoM over the left ankle


def zero(t, x, mode):
    return np.zeros(6)


def angular_momentum_about(biped, q, qd, mode, point):
    """Angular momentum about a hip-relative point, stance foot of ``mode`` fixed."""
    return biped.angular_momentum(q, biped.floating_velocity(q, qd, mode), point)


def random_swing_posture(rng):
    """A left-stance posture with the right ankle well above the ground."""
    while True:
        q = Q_SWING_UP + rng.uniform(-0.1, 0.1, 5)
        if BIPED.swing_ankle_height(q, "L") > 0.12:
            return q


# ---------------------------------------------------------------------- energy and ZOH
def test_zero_torque_conserves_energy_and_zoh_matches_continuous():
    rng = np.random.default_rng(1)
    q0 = random_swing_posture(rng)
    x0 = np.concatenate([q0, rng.uniform(-0.2, 0.2, 5)])
    cont = simulate(BIPED, zero, x0, "L", 1.0, rate=None, events=False, fall=None)
    assert cont.status == "completed" and not cont.fell and cont.steps == 0
    assert cont.t[-1] == pytest.approx(1.0, abs=1e-12)
    assert np.all(cont.mode == "L")
    # energy: relative drift below 1e-8 over 1 s
    e = cont.energy
    assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1e-8
    # recorded energy equals Biped.total_energy
    for i in (0, 500, len(e) - 1):
        assert e[i] == pytest.approx(BIPED.total_energy(cont.q[i], cont.qd[i], "L"), abs=1e-9)
    zoh = simulate(BIPED, zero, x0, "L", 1.0, rate=1000.0, events=False, fall=None)
    assert len(zoh) == 1001 and len(cont) == 1001
    np.testing.assert_allclose(zoh.t, cont.t, atol=1e-12)
    # same trajectory to 1e-6 (integrator tolerance 1e-10, amplified by the collapse)
    np.testing.assert_allclose(zoh.x, cont.x, atol=1e-6)
    assert np.max(np.abs(zoh.energy - e[0])) / abs(e[0]) < 1e-8


# ---------------------------------------------------------------------- impacts
Q_A = np.array([0.0, -0.15, 0.3, 0.0, 0.4])
Q_C = np.array([0.0, -0.25, 0.25, 0.0, 0.0])
T_REF = 0.3


def descend_controller(t, x, mode):
    """Inverse dynamics of a linear-in-time reference that brings the right foot down."""
    if mode != "L":
        return np.zeros(6)
    return BIPED.inverse_dynamics(x[:5], x[5:], np.zeros(5), "L")


def descend_x0():
    return np.concatenate([Q_A, (Q_C - Q_A) / T_REF])


def test_impact_detected_at_crossing_and_conserves_angular_momentum():
    x0 = descend_x0()
    tr = simulate(BIPED, descend_controller, x0, "L", 0.4, rate=None, fall=None)
    assert tr.steps >= 1
    ev = tr.events[0]
    assert ev.kind == "LR" and ev.new_mode == "R"
    # the swing ankle is on the ground at the event
    assert abs(BIPED.swing_ankle_height(ev.q, "L")) < 1e-9
    # ... and that is where the smooth mode-L motion crosses 0: compare with a run
    # without touchdown events (identical up to the crossing)
    free = simulate(BIPED, descend_controller, x0, "L", 0.4, rate=None, fall=None, events=False)
    h = np.array([BIPED.swing_ankle_height(q, "L") for q in free.q])
    i = int(np.nonzero((h[:-1] > 0) & (h[1:] <= 0))[0][0])
    t_cross = free.t[i] + (free.t[i + 1] - free.t[i]) * h[i] / (h[i] - h[i + 1])
    assert ev.t == pytest.approx(t_cross, abs=1e-6)
    j = free.index(free.t[i])
    assert np.all(h[: j + 1] > 0)
    # angular momentum about the landing ankle is unchanged (1e-9 relative)
    p_l, p_r = BIPED.ankle_positions(ev.q)
    L_minus = angular_momentum_about(BIPED, ev.q, ev.qd_minus, "L", p_r)
    L_plus = angular_momentum_about(BIPED, ev.q, ev.qd_plus, "R", p_r)
    assert L_plus == pytest.approx(L_minus, rel=1e-9, abs=1e-9)
    # the landing ankle is at rest after: qe+ with the right ankle fixed satisfies the
    # floating impulse balance D_e (qe+ - qe-) = E_r^T Lambda (1e-9)
    qe_minus = BIPED.floating_velocity(ev.q, ev.qd_minus, "L")
    qe_plus = BIPED.floating_velocity(ev.q, ev.qd_plus, "R")
    D = BIPED.floating_mass_matrix(ev.q)
    E_r = np.hstack([BIPED.ankle_jacobians(ev.q)[1], np.eye(2)])
    np.testing.assert_allclose(D @ (qe_plus - qe_minus), E_r.T @ ev.impulse, atol=1e-9)
    np.testing.assert_allclose(E_r @ qe_plus, 0.0, atol=1e-12)
    # the record: pre-impact sample (mode L) then post-impact sample (mode R) at ev.t
    k = int(np.nonzero(tr.t == ev.t)[0][0])
    assert tr.mode[k] == "L" and tr.mode[k + 1] == "R" and tr.t[k + 1] == ev.t
    np.testing.assert_allclose(tr.x[k + 1, 5:], ev.qd_plus, atol=0)
    # the world stance ankle moves to the landing foot, the hip does not jump
    assert tr.stance_x[k + 1] == pytest.approx(p_r[0] - p_l[0], abs=1e-12)
    assert tr.footholds[1] == pytest.approx(ev.foothold_x, abs=0)
    np.testing.assert_allclose(tr.hip[k + 1], tr.hip[k], atol=1e-12)
    # energy is lost, never gained
    assert tr.energy[k + 1] < tr.energy[k]


def test_mirror_run_is_the_mirror():
    x0 = descend_x0()
    a = simulate(BIPED, descend_controller, x0, "L", 0.2, rate=1000.0, fall=None)

    def mirrored(t, x, mode):
        m = {"L": "R", "R": "L"}[mode]
        u = descend_controller(t, mirror(x), m)
        return u.reshape(3, 2)[:, ::-1].reshape(6)

    b = simulate(BIPED, mirrored, mirror(x0), "R", 0.2, rate=1000.0, fall=None)
    assert [e.kind for e in b.events] == ["RL" for _ in a.events] and a.steps >= 1
    np.testing.assert_allclose(b.x, mirror(a.x), atol=1e-9)
    np.testing.assert_allclose(b.hip, a.hip, atol=1e-9)
    assert list(b.mode) == [{"L": "R", "R": "L"}[m] for m in a.mode]


class LiftingController:
    """After touchdown: flex the new swing knee and hold the rest (inverse dynamics)."""

    def __init__(self):
        self.mode = "L"
        self.calls: list[float] = []
        self.impacts: list[tuple[float, str]] = []

    def update(self, t, x):
        self.calls.append(t)
        if self.mode == "L":
            return BIPED.inverse_dynamics(x[:5], x[5:], np.zeros(5), "L")
        v = -20.0 * x[5:]
        v[3] += 60.0  # left knee flexes: the trailing (left) ankle rises
        return BIPED.inverse_dynamics(x[:5], x[5:], v, "R")

    def on_impact(self, t, x_plus, new_mode):
        self.mode = new_mode
        self.impacts.append((t, new_mode))


def test_controller_protocol_zoh_and_lift_guard():
    ctl = LiftingController()
    tr = simulate(BIPED, ctl, descend_x0(), "L", 0.25, rate=500.0, fall=None)
    assert tr.status == "completed" and tr.steps == 1
    assert ctl.impacts == [(tr.events[0].t, "R")]
    # sampled exactly at k / rate (0 <= k < 125), never at the touchdown
    np.testing.assert_allclose(ctl.calls, np.arange(125) / 500.0, atol=0)
    # torque held between samples: recorded u is constant between hold instants
    k = int(np.nonzero(tr.t == tr.events[0].t)[0][0])
    np.testing.assert_array_equal(tr.u[k], tr.u[k - 1])
    # the trailing foot lifted (armed again) and stays up
    assert BIPED.swing_ankle_height(tr.x[-1, :5], "R") > 1e-3
    # cost: trapezoid of |u|^2
    w = np.sum(tr.u**2, axis=1)
    assert tr.cost() == pytest.approx(np.trapezoid(w, tr.t), rel=1e-12)
    assert tr.cost(2.0) == pytest.approx(2 * tr.cost(), rel=1e-12)
    s = tr.at(0.1013)
    # the sample at or after 0.1013 s on the 500 Hz grid is 0.102 s; the touchdown is later,
    # so the robot is still in its first mode there
    assert tr.events[0].t > 0.102
    assert s.t == pytest.approx(0.102) and s.mode == "L"
    assert tr.at(tr.events[0].t + 1e-3).mode == "R"


def test_trailing_foot_that_does_not_lift_is_a_failure():
    # zero torque after touchdown: the passive trailing leg is dragged back to the ground
    tr = simulate(BIPED, descend_controller, descend_x0(), "L", 0.4, rate=None, fall=None)
    assert tr.fell and tr.failure == FAIL_NOLIFT
    assert tr.fail_time > tr.events[0].t
    assert tr.events[-1].lifting_ankle_velocity[1] > 0  # it moved up, then came back


# ---------------------------------------------------------------------- tracking
def reference(t):
    A = np.array([0.05, 0.1, 0.1, 0.1, 0.1])
    w = 2 * np.pi * np.array([1.0, 1.3, 0.7, 1.1, 0.9])
    q = Q_SWING_UP + A * np.sin(w * t)
    qd = A * w * np.cos(w * t)
    qdd = -A * w**2 * np.sin(w * t)
    return q, qd, qdd


def tracking_controller(kp, kd):
    def f(t, x, mode):
        q, qd, v = reference(t)
        v = v + kp * (q - x[:5]) + kd * (qd - x[5:])
        return BIPED.inverse_dynamics(x[:5], x[5:], v, mode)

    return f


def test_inverse_dynamics_reference_is_tracked_exactly():
    ts = np.linspace(0, 0.5, 51)
    assert min(BIPED.swing_ankle_height(reference(t)[0], "L") for t in ts) > 0.05
    x0 = np.concatenate(reference(0.0)[:2])
    tr = simulate(BIPED, tracking_controller(0.0, 0.0), x0, "L", 0.5, rate=None, fall=None)
    assert tr.steps == 0 and tr.status == "completed"
    ref = np.array([np.concatenate(reference(t)[:2]) for t in tr.t])
    assert np.max(np.abs(tr.x - ref)) < 1e-7
    # with feedback under ZOH at 1 kHz, started off the reference: it converges
    x1 = x0 + np.r_[0.02, -0.02, 0.02, 0.0, 0.02, np.zeros(5)]
    tr = simulate(BIPED, tracking_controller(400.0, 40.0), x1, "L", 0.5, fall=None)
    ref = np.array([np.concatenate(reference(t)[:2]) for t in tr.t])
    assert np.max(np.abs(tr.x[-1, :5] - ref[-1, :5])) < 1e-3


# ---------------------------------------------------------------------- pushes
def gravity_comp(t, x, mode):
    return BIPED.inverse_dynamics(x[:5], x[5:], -5.0 * x[5:], mode)


@pytest.mark.parametrize("point", ["torso_com", "hip"])
def test_push_velocity_jump(point):
    x0 = np.concatenate([Q_SWING_UP, np.zeros(5)])
    P = np.array([8.0, 0.0])
    tr = simulate(
        BIPED, gravity_comp, x0, "L", 0.03, disturbances=[Push(0.0105, 8.0, point)], fall=None
    )
    assert len(tr.pushes) == 1
    pe = tr.pushes[0]
    k = int(np.nonzero(tr.t == 0.0105)[0][0])
    assert tr.t[k + 1] == 0.0105
    q = tr.x[k, :5]
    np.testing.assert_array_equal(tr.x[k, 5:], pe.qd_minus)
    np.testing.assert_array_equal(tr.x[k + 1, 5:], pe.qd_plus)
    dqd = pe.qd_plus - pe.qd_minus
    # impulsive dynamics of the fixed-stance model, M Δq̇ = J_pᵀ P, with M and the push
    # point's Jacobian J_p from the independent oracle (tests/oracle.py), all five joints
    segs = oracle.bodies(BIPED.params, "L")[2][2]  # ankle -> torso CoM
    if point == "hip":
        segs = segs[:-1]  # ankle -> knee -> hip
    _, J_o, _ = oracle.point_kinematics(segs, q, np.zeros(5))
    M_o, _ = oracle.dynamics(BIPED.params, q, np.zeros(5), "L")
    np.testing.assert_allclose(dqd, np.linalg.solve(M_o, J_o.T @ P), atol=1e-11)
    J = push_jacobian(BIPED, q, "L", point)
    np.testing.assert_allclose(J, J_o, atol=1e-12)
    # independent check on the floating model: D_e dqe = E^T Lambda + J_pe^T P, E dqe = 0
    D = BIPED.floating_mass_matrix(q)
    E = np.hstack([BIPED.ankle_jacobians(q)[0], np.eye(2)])
    Jpe = np.hstack([J + BIPED.ankle_jacobians(q)[0], np.eye(2)])  # hip-relative point + hip
    K = np.block([[D, -E.T], [E, np.zeros((2, 2))]])
    sol = np.linalg.solve(K, np.concatenate([Jpe.T @ P, np.zeros(2)]))
    np.testing.assert_allclose(dqd, sol[:5], atol=1e-10)
    np.testing.assert_allclose(pe.stance_impulse, sol[7:], atol=1e-9)
    # whole-robot momentum change = push + stance-foot impulse
    J_com = BIPED.com_jacobian(q) - BIPED.ankle_jacobians(q)[0]
    np.testing.assert_allclose(BIPED.total_mass * J_com @ dqd, P + pe.stance_impulse, atol=1e-10)
    # the same through the public helper
    qd_plus, _ = apply_push(BIPED, q, pe.qd_minus, "L", Push(0.0, 8.0, point))
    np.testing.assert_allclose(qd_plus, pe.qd_plus, atol=0)


# ---------------------------------------------------------------------- falls
def test_fall_from_standing_with_lean_is_reported():
    lean = 0.05
    x0 = np.concatenate([[lean, lean, lean + 0.3, 0.0, 0.6], np.zeros(5)])
    tr = simulate(BIPED, zero, x0, "L", 2.0)
    assert tr.fell and tr.status == "fell"
    # zero torque: the leaning robot falls onto its swing foot; the passive trailing leg lifts
    # (upward ankle velocity just after the strike) and is dragged back to the ground
    assert tr.failure == FAIL_NOLIFT and tr.failure in FAILURES and tr.steps >= 1
    assert tr.events[-1].lifting_ankle_velocity[1] > 0.0
    assert abs(BIPED.swing_ankle_height(tr.x[-1, :5], tr.mode[-1])) <= 1e-6
    assert tr.mode[-1] == tr.events[-1].new_mode
    assert 0 < tr.fail_time < 2.0 and tr.t[-1] == pytest.approx(tr.fail_time)
    # the hip criterion alone (no touchdowns): stops where the hip crosses hip_min
    only_hip = FallCriteria(hip_min=0.5, body_max=None, knees=False, swing_foot=False)
    tr = simulate(BIPED, zero, x0, "L", 2.0, events=False, fall=only_hip)
    assert tr.failure == FAIL_HIP and tr.t[-1] == tr.fail_time
    assert tr.hip[-1, 1] == pytest.approx(0.5, abs=1e-8)
    assert np.all(tr.hip[:-1, 1] > 0.5)
    # the torso-angle criterion
    only_body = FallCriteria(hip_min=None, body_max=0.3, knees=False, swing_foot=False)
    tr = simulate(BIPED, zero, x0, "L", 2.0, events=False, fall=only_body, rate=None)
    assert tr.failure == FAIL_BODY
    assert abs(tr.x[-1, 0]) == pytest.approx(0.3, abs=1e-8)


def test_contact_criteria_physical_vs_paper():
    x0 = np.concatenate([Q_BAL, np.zeros(5)])

    def big_ankle(t, x, mode):
        u = BIPED.inverse_dynamics(x[:5], x[5:], np.zeros(5), mode)
        u[4] += 150.0 * t / 0.05  # ramps the stance ankle torque: the CoP leaves the foot
        return u

    tr = simulate(BIPED, big_ankle, x0, "L", 0.05, rate=None)
    assert tr.failure == FAIL_COP and 0 < tr.fail_time < 0.05
    cop_lim = (-BIPED.params.foot_heel, BIPED.params.foot_toe)
    assert np.min(np.abs(tr.cop[-1] - np.array(cop_lim))) < 1e-8
    tr = simulate(BIPED, big_ankle, x0, "L", 0.05, rate=None, profile="paper")
    assert not tr.fell and tr.status == "completed"
    assert tr.cop.min() < -BIPED.params.foot_heel or tr.cop.max() > BIPED.params.foot_toe


def test_model_error_biped_differs():
    # the controller's model is the nominal biped, the simulated robot is heavier
    heavy = Biped(BipedParams(m_body=22.0))
    x0 = np.concatenate([Q_SWING_UP, np.zeros(5)])
    ok = simulate(BIPED, gravity_comp, x0, "L", 0.2, fall=None)
    bad = simulate(heavy, gravity_comp, x0, "L", 0.2, fall=None)
    assert np.max(np.abs(ok.x[-1] - x0)) < 1e-9  # the nominal robot stays put
    assert np.max(np.abs(bad.x[-1] - x0)) > 1e-3  # the heavy one sags


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"x0": np.zeros(9)}, "x0"),
        ({"x0": np.r_[np.full(9, 0.1), np.nan]}, "x0"),
        ({"mode0": "X"}, "mode0"),
        ({"mode0": "LR"}, "mode0"),
        ({"rate": 0.0}, "rate"),
        ({"rate": -10.0}, "rate"),
        ({"t_final": 0.0}, "t_final"),
        ({"t_final": -1.0}, "t_final"),
        ({"t_final": float("nan")}, "t_final"),
        ({"profile": "other"}, "profile"),
        ({"disturbances": [1.0]}, "disturbances"),
        ({"fall": "yes"}, "fall"),
        ({"controller": 3}, "controller"),
        ({"x0": np.r_[[0.0, 0.0, 0.0, 0.5, 0.0], np.zeros(5)]}, "x0"),  # swing foot below
    ],
)
def test_bad_input_raises_value_error_naming_argument(kwargs, name):
    args = {
        "biped": BIPED,
        "controller": zero,
        "x0": np.concatenate([Q_SWING_UP, np.zeros(5)]),
        "mode0": "L",
        "t_final": 0.1,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        simulate(**args)


def test_fall_criteria_and_push_validation():
    with pytest.raises(ValueError, match="mu"):
        FallCriteria(mu=-1.0)
    with pytest.raises(ValueError, match="body_max"):
        FallCriteria(body_max=0.0)
    with pytest.raises(ValueError, match="point"):
        Push(0.1, 1.0, point="head")
    with pytest.raises(ValueError, match="impulse_x"):
        Push(0.1, float("inf"))
    d = FallCriteria.disabled()
    assert d.hip_min is None and not d.contact and not d.impact


def test_trajectory_is_read_only():
    x0 = np.concatenate([Q_BAL, np.zeros(5)])
    tr = simulate(BIPED, gravity_comp, x0, "L", 0.01)
    assert isinstance(tr, Trajectory)
    with pytest.raises(ValueError, match="read-only"):
        tr.x[0, 0] = 1.0
    with pytest.raises(AttributeError):
        tr.fell = True
    assert tr.distance == pytest.approx(0.0, abs=1e-9) and tr.steps == 0
    assert tr.summary()["status"] == "completed"


# ---------------------------------------------------------------------- speed
@pytest.mark.slow
def test_real_time_factor_zoh_1khz():
    x0 = np.concatenate(reference(0.0)[:2])
    t0 = time.perf_counter()
    tr = simulate(BIPED, tracking_controller(400.0, 40.0), x0, "L", 2.0, fall=None)
    wall = time.perf_counter() - t0
    assert tr.status == "completed"
    print(f"real-time factor at 1 kHz ZOH: {2.0 / wall:.2f} (wall {wall:.2f} s for 2 s)")
    assert wall < 20.0


def test_internal_fast_paths_match_the_public_model():
    from gbmpc.simulate import _forward_dynamics_fn, _geometry

    rng = np.random.default_rng(7)
    for mode in ("L", "R"):
        fd = _forward_dynamics_fn(BIPED, mode)
        for _ in range(5):
            q, qd, u = rng.normal(size=5), rng.normal(size=5), rng.normal(size=6) * 20
            ref = BIPED.forward_dynamics(q, qd, u, mode)
            np.testing.assert_allclose(fd(q, qd, u), ref, rtol=1e-12, atol=1e-10)
            g = _geometry(BIPED.params, q, mode)
            w = BIPED.world_points(q, mode)
            assert g[0] == pytest.approx(BIPED.swing_ankle_height(q, mode), abs=1e-14)
            assert g[1] == pytest.approx(w["hip"][1], abs=1e-14)
            assert g[2] == pytest.approx(w["knee_l"][1], abs=1e-14)
            assert g[3] == pytest.approx(w["knee_r"][1], abs=1e-14)
            assert g[4] == abs(q[0])


def test_resample_on_impact_and_max_impacts():
    ctl = LiftingController()
    tr = simulate(
        BIPED, ctl, descend_x0(), "L", 0.25, rate=500.0, fall=None, resample_on_impact=True
    )
    te = tr.events[0].t
    assert te in ctl.calls and len(ctl.calls) == 126
    k = int(np.nonzero(tr.t == te)[0][-1])
    assert tr.mode[k] == "R" and not np.array_equal(tr.u[k], tr.u[k - 1])
    tr = simulate(
        BIPED, LiftingController(), descend_x0(), "L", 0.25, rate=500.0, fall=None, max_impacts=0
    )
    assert tr.status == "max_impacts" and tr.steps == 0 and not tr.fell
    assert tr.t[-1] == pytest.approx(te, abs=1e-9)
    assert abs(BIPED.swing_ankle_height(tr.x[-1, :5], "L")) < 1e-9


def test_push_continuous_equals_zoh_with_zero_torque():
    x0 = np.concatenate([Q_BAL, np.zeros(5)])
    pushes = [Push(0.0105, 5.0), Push(0.02, -3.0, "hip")]
    a = simulate(BIPED, zero, x0, "L", 0.03, disturbances=pushes, fall=None)
    b = simulate(BIPED, zero, x0, "L", 0.03, disturbances=pushes, fall=None, rate=None)
    assert len(a.pushes) == len(b.pushes) == 2
    for pa, pb in zip(a.pushes, b.pushes, strict=True):
        np.testing.assert_allclose(pa.qd_plus, pb.qd_plus, atol=1e-9)
    np.testing.assert_allclose(a.x[-1], b.x[-1], atol=1e-9)
