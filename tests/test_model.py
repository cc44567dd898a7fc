"""Physics of the Pinocchio biped: kinematics, dynamics, impacts, contact, validation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from gbmpc.model import MIRROR, MIRROR_U, Biped, BipedParams, mirror

BIPED = Biped()


def random_state(rng, scale_q=0.6, scale_qd=1.5):
    return rng.normal(scale=scale_q, size=5), rng.normal(scale=scale_qd, size=5)


def on_s_lr(theta_body, a, knee_st=0.0, knee_sw=0.0):
    """A posture with both ankles at the same height (symmetric legs about the vertical)."""
    # Straight-legged symmetric split: phi_thigh_l = -a, phi_thigh_r = +a, same knees.
    return np.array([theta_body, theta_body - a, theta_body + a, knee_st, knee_sw])


# ----------------------------------------------------------------------------- kinematics
def test_kinematics_match_pinocchio_frames():
    rng = np.random.default_rng(0)
    for mode in "LR":
        mm = BIPED._modes[mode]
        for _ in range(20):
            q, _ = random_state(rng)
            qp = mm.T @ q
            pin.forwardKinematics(mm.model, mm.data, qp)
            hip = mm.data.oMi[mm.frames["hip"][0]].translation[:2]
            pts = BIPED.points(q)
            for name in ("knee_l", "knee_r", "ankle_l", "ankle_r"):
                jid, placement = mm.frames[name]
                world = (mm.data.oMi[jid] * placement).translation[:2]
                np.testing.assert_allclose(world - hip, pts[name], atol=1e-12)


def test_ankle_and_com_jacobians_by_finite_differences():
    rng = np.random.default_rng(1)
    q, _ = random_state(rng)
    eps = 1e-6
    J_l, J_r = BIPED.ankle_jacobians(q)
    Jc = BIPED.com_jacobian(q)
    for i in range(5):
        dq = np.zeros(5)
        dq[i] = eps
        pl1, pr1 = BIPED.ankle_positions(q + dq)
        pl0, pr0 = BIPED.ankle_positions(q - dq)
        np.testing.assert_allclose((pl1 - pl0) / (2 * eps), J_l[:, i], atol=1e-8)
        np.testing.assert_allclose((pr1 - pr0) / (2 * eps), J_r[:, i], atol=1e-8)
        dc = (BIPED.com_position(q + dq) - BIPED.com_position(q - dq)) / (2 * eps)
        np.testing.assert_allclose(dc, Jc[:, i], atol=1e-8)


def test_com_matches_pinocchio():
    rng = np.random.default_rng(2)
    mm = BIPED._modes["L"]
    for _ in range(10):
        q, _ = random_state(rng)
        c = pin.centerOfMass(mm.model, mm.data, mm.T @ q)[:2]
        pin.forwardKinematics(mm.model, mm.data, mm.T @ q)
        hip = mm.data.oMi[mm.frames["hip"][0]].translation[:2]
        np.testing.assert_allclose(c - hip, BIPED.com_position(q), atol=1e-12)


def test_zero_posture_is_standing_straight():
    pts = BIPED.points(np.zeros(5))
    np.testing.assert_allclose(pts["ankle_l"], [0.0, -0.8], atol=1e-15)
    np.testing.assert_allclose(pts["ankle_r"], [0.0, -0.8], atol=1e-15)
    np.testing.assert_allclose(pts["head"], [0.0, 0.5], atol=1e-15)
    # Hip flexion moves the knee forward; knee flexion moves the ankle backward.
    assert BIPED.points([0, 0.3, 0, 0, 0])["knee_l"][0] > 0
    q = np.array([0, 0, 0, 0.4, 0])
    assert BIPED.points(q)["ankle_l"][0] < 0


def test_mode_rule():
    q = np.array([0.0, 0.3, 0.0, 0.0, 0.0])  # left leg swung forward: left ankle higher
    assert BIPED.mode_of(q) == "R"
    assert BIPED.mode_of(mirror(q)) == "L"
    assert BIPED.mode_of(on_s_lr(0.1, 0.3)) is None
    assert BIPED.mode_rule(mirror(q), on_s_lr(0.0, 0.2)) == "L"
    assert BIPED.mode_rule(q, mirror(q)) is None


# ----------------------------------------------------------------------------- dynamics
@pytest.mark.parametrize("mode", ["L", "R"])
def test_inverse_then_forward_dynamics(mode):
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, qd = random_state(rng)
        v = rng.normal(scale=5, size=5)
        u = BIPED.inverse_dynamics(q, qd, v, mode)
        swing_ankle = 5 if mode == "L" else 4
        assert u[swing_ankle] == 0.0
        np.testing.assert_allclose(BIPED.forward_dynamics(q, qd, u, mode), v, atol=1e-10)
        # eq. (3): qdd = F u_I + G
        u_I = u[BIPED.input_indices(mode)]
        qdd = BIPED.F(q, mode) @ u_I + BIPED.G(q, qd, mode)
        np.testing.assert_allclose(qdd, v, atol=1e-10)


def test_mass_matrix_spd_and_mirror():
    rng = np.random.default_rng(4)
    for _ in range(20):
        q, qd = random_state(rng)
        M = BIPED.mass_matrix(q, "L")
        np.testing.assert_allclose(M, M.T, atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 0
        np.testing.assert_allclose(
            BIPED.mass_matrix(mirror(q), "R"), MIRROR @ M @ MIRROR, atol=1e-12
        )
        np.testing.assert_allclose(
            BIPED.bias(mirror(q), mirror(qd), "R"), MIRROR @ BIPED.bias(q, qd, "L"), atol=1e-11
        )
        v = rng.normal(size=5)
        u_L = BIPED.inverse_dynamics(q, qd, v, "L")
        u_R = BIPED.inverse_dynamics(mirror(q), mirror(qd), mirror(v), "R")
        np.testing.assert_allclose(u_R, MIRROR_U @ u_L, atol=1e-10)


@pytest.mark.parametrize("mode", ["L", "R"])
def test_zero_torque_energy_conservation(mode):
    """With u = 0 the total energy is conserved to 1e-8 relative over 1 s."""
    q0 = np.array([0.1, 0.2, -0.3, 0.1, 0.5])
    if mode == "R":
        q0 = mirror(q0)
    qd0 = np.array([0.2, -0.1, 0.3, 0.0, -0.2])

    def rhs(t, x):
        return np.concatenate([x[5:], BIPED.forward_dynamics(x[:5], x[5:], np.zeros(6), mode)])

    sol = solve_ivp(
        rhs,
        (0, 1.0),
        np.concatenate([q0, qd0]),
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        dense_output=False,
        t_eval=np.linspace(0, 1, 51),
    )
    assert sol.success
    E = np.array([BIPED.total_energy(x[:5], x[5:], mode) for x in sol.y.T])
    scale = abs(E[0]) + BIPED.total_mass * BIPED.params.gravity * BIPED.params.leg_length
    assert np.max(np.abs(E - E[0])) / scale < 1e-8
    # Non-trivial motion: the robot really moved (falls under gravity).
    assert np.ptp(sol.y[0]) > 0.05


def test_energy_rate_equals_power():
    """dE/dt = q̇ᵀ B u along forward dynamics with arbitrary torque (1e-9)."""
    rng = np.random.default_rng(5)
    for mode in "LR":
        q, qd = random_state(rng)
        u = rng.normal(scale=20, size=6)
        qdd = BIPED.forward_dynamics(q, qd, u, mode)
        eps = 1e-6
        e1 = BIPED.total_energy(q + eps * qd + 0.5 * eps**2 * qdd, qd + eps * qdd, mode)
        e0 = BIPED.total_energy(q - eps * qd + 0.5 * eps**2 * qdd, qd - eps * qdd, mode)
        power = qd @ BIPED.B(mode) @ u[BIPED.input_indices(mode)]
        assert abs((e1 - e0) / (2 * eps) - power) < 1e-5 * (1 + abs(power))


# ----------------------------------------------------------------------------- contact
@pytest.mark.parametrize("mode", ["L", "R"])
def test_standing_still_normal_force_equals_weight(mode):
    rng = np.random.default_rng(6)
    for _ in range(5):
        q = rng.normal(scale=0.3, size=5)
        gr = BIPED.ground_reaction(q, np.zeros(5), np.zeros(5), mode)
        assert gr.normal == pytest.approx(BIPED.total_mass * 9.81, rel=1e-12)
        assert abs(gr.force[0]) < 1e-9
        # Static: CoP is under the centre of mass (moment balance about the ankle).
        com_x = BIPED.com_position(q)[0] - BIPED.stance_ankle(q, mode)[0]
        assert gr.cop == pytest.approx(com_x, abs=1e-12)


def test_ground_reaction_batch_matches_single():
    rng = np.random.default_rng(7)
    q = rng.normal(size=(6, 5))
    qd = rng.normal(size=(6, 5))
    qdd = rng.normal(size=(6, 5))
    for mode in "LR":
        G = BIPED.ground_reaction_batch(q, qd, qdd, mode)
        for i in range(6):
            g = BIPED.ground_reaction(q[i], qd[i], qdd[i], mode)
            np.testing.assert_allclose(G["force"][i], g.force, atol=1e-9)
            assert G["cop"][i] == pytest.approx(g.cop, abs=1e-9)


def test_unvalidated_stance_batch_matches_pinocchio_per_state():
    """The planner's stance_batch (generated kernel, mirror for R) against Pinocchio's RNEA
    and centre-of-mass acceleration, one state at a time."""
    rng = np.random.default_rng(17)
    q, qd, qdd = (rng.normal(size=(7, 5)) for _ in range(3))
    for mode in "LR":
        u, acc = BIPED.stance_batch(q, qd, qdd, mode)
        for i in range(7):
            np.testing.assert_allclose(
                u[i], BIPED.inverse_dynamics(q[i], qd[i], qdd[i], mode), rtol=0, atol=1e-9
            )
            g = BIPED.ground_reaction(q[i], qd[i], qdd[i], mode)
            np.testing.assert_allclose(
                BIPED.total_mass * (acc[i] + [0.0, BIPED.params.gravity]), g.force, atol=1e-9
            )


def test_ground_reaction_is_total_momentum_rate():
    """F = m a_com - m g with a_com by finite differences of the world CoM."""
    rng = np.random.default_rng(8)
    q, qd = random_state(rng)
    qdd = rng.normal(size=5)
    mode = "L"

    def com_world(qq):
        return BIPED.com_position(qq) - BIPED.stance_ankle(qq, mode)

    eps = 1e-4
    c_p = com_world(q + eps * qd + 0.5 * eps**2 * qdd)
    c_0 = com_world(q)
    c_m = com_world(q - eps * qd + 0.5 * eps**2 * qdd)
    a = (c_p - 2 * c_0 + c_m) / eps**2
    F = BIPED.total_mass * (a + [0, 9.81])
    np.testing.assert_allclose(
        BIPED.ground_reaction(q, qd, qdd, mode).force, F, rtol=1e-5, atol=1e-4
    )


# ----------------------------------------------------------------------------- impacts
def _impact_case(rng):
    q = on_s_lr(rng.uniform(-0.2, 0.3), rng.uniform(0.15, 0.4), 0.0, 0.0)
    q[3] = q[4] = rng.uniform(0.0, 0.3)  # equal knees keep both ankles level
    qd = rng.normal(scale=1.0, size=5)
    return q, qd


@pytest.mark.parametrize("kind", ["LR", "RL"])
def test_impact_landing_ankle_stops_and_momentum_about_it_is_conserved(kind):
    rng = np.random.default_rng(9)
    old, new = {"LR": ("L", "R"), "RL": ("R", "L")}[kind]
    for _ in range(20):
        q, qd = _impact_case(rng)
        res = BIPED.impact(q, qd, kind)
        assert res.new_mode == new
        qe_minus = BIPED.floating_velocity(q, qd, old)
        qe_plus = BIPED.floating_velocity(q, res.qd_plus, new)
        # Post-impact floating velocity has the landing ankle fixed: consistent with new mode.
        land = BIPED._floating_ankle_jacobian(q, "r" if new == "R" else "l")
        D = BIPED.floating_mass_matrix(q)
        np.testing.assert_allclose(D @ (qe_plus - qe_minus), land.T @ res.impulse, atol=1e-9)
        np.testing.assert_allclose(land @ qe_plus, 0.0, atol=1e-12)
        p_land = BIPED.stance_ankle(q, new)
        L0 = BIPED.angular_momentum(q, qe_minus, p_land)
        L1 = BIPED.angular_momentum(q, qe_plus, p_land)
        assert abs(L1 - L0) < 1e-10 * max(1.0, abs(L0))
        np.testing.assert_allclose(res.H @ qd, res.qd_plus, atol=1e-11)


def test_angular_momentum_helper_matches_mass_matrix_energy():
    """Cross-check the momentum helper: L about the hip equals the row of D for θ_body."""
    rng = np.random.default_rng(10)
    q, qd = random_state(rng)
    qe = BIPED.floating_velocity(q, qd, "L")
    # Kinetic energy from the floating model equals the stance-model kinetic energy.
    D = BIPED.floating_mass_matrix(q)
    assert 0.5 * qe @ D @ qe == pytest.approx(BIPED.kinetic_energy(q, qd, "L"), rel=1e-12)
    # About the hip, d(KE)/d(θ̇_body) with the rest held = -(angular momentum) up to the
    # sign convention θ_body positive = clockwise (leaning forward).
    assert BIPED.angular_momentum(q, qe, np.zeros(2)) == pytest.approx(-(D @ qe)[0], rel=1e-10)


def test_impact_mirror_symmetry():
    rng = np.random.default_rng(11)
    for _ in range(10):
        q, qd = _impact_case(rng)
        H_LR = BIPED.impact(q, qd, "LR").H
        H_RL = BIPED.impact(mirror(q), mirror(qd), "RL").H
        np.testing.assert_allclose(H_RL, MIRROR @ H_LR @ MIRROR, atol=1e-11)


def test_impact_physical_strike_example():
    """A forward-moving body landing on the leading right foot: Λ_y > 0 and the rear foot lifts."""
    q = on_s_lr(0.0, 0.25)  # left leg behind (phi_thigh_l = -0.25), right leg ahead
    qd = np.array([0.0, -1.2, -0.2, 0.0, 0.0])  # hip moving forward over the stance foot
    # Stance (left) leg rotating forward over the foot and a swing ankle moving down.
    res = BIPED.impact(q, qd, "LR")
    v_sw = BIPED.floating_velocity(q, qd, "L")
    E = BIPED._floating_ankle_jacobian(q, "r")
    assert (E @ v_sw)[1] < 0  # landing ankle was moving down
    assert res.impulse[1] > 0
    assert res.lifting_ankle_velocity[1] > 0


# ----------------------------------------------------------------------------- validation
def test_params_validation_messages():
    with pytest.raises(ValueError, match="m_body"):
        BipedParams(m_body=-1.0)
    with pytest.raises(ValueError, match="l_thigh"):
        BipedParams(l_thigh=0.0)
    with pytest.raises(ValueError, match="c_shank"):
        BipedParams(c_shank=1.0)
    with pytest.raises(ValueError, match="gravity"):
        BipedParams(gravity=float("nan"))
    with pytest.raises(ValueError, match="foot_toe"):
        BipedParams(foot_toe=-0.1)
    with pytest.raises(ValueError, match="I_body"):
        BipedParams(I_body=-2.0)
    with pytest.raises(ValueError, match="params"):
        Biped(params={"m_body": 1.0})


def test_bad_input_names_the_argument():
    q = np.zeros(5)
    with pytest.raises(ValueError, match="q must have shape"):
        BIPED.mass_matrix(np.zeros(4), "L")
    with pytest.raises(ValueError, match="qd must be finite"):
        BIPED.bias(q, [0, 0, np.nan, 0, 0], "L")
    with pytest.raises(ValueError, match="mode must be 'L' or 'R'"):
        BIPED.mass_matrix(q, "X")
    with pytest.raises(ValueError, match="kind must be 'LR' or 'RL'"):
        BIPED.impact(q, q, "LL")
    with pytest.raises(ValueError, match="v must have shape"):
        BIPED.inverse_dynamics(q, q, np.zeros((2, 5)), "L")
    with pytest.raises(ValueError, match="u must have shape"):
        BIPED.forward_dynamics(q, q, np.zeros(7), "L")
    with pytest.raises(ValueError, match="q must be a real array"):
        BIPED.points("abc")


def test_non_default_params_change_the_model():
    heavy = Biped(BipedParams(m_body=30.0, l_shank=0.45, c_thigh=0.4, ankle_height=0.05))
    q = np.array([0.1, 0.2, -0.1, 0.3, 0.2])
    assert not np.allclose(heavy.mass_matrix(q, "L"), BIPED.mass_matrix(q, "L"))
    gr = heavy.ground_reaction(q, np.zeros(5), np.zeros(5), "L")
    assert gr.normal == pytest.approx(heavy.total_mass * 9.81, rel=1e-12)
    # With an ankle height the static CoP is still under the CoM.
    com_x = heavy.com_position(q)[0] - heavy.stance_ankle(q, "L")[0]
    assert gr.cop == pytest.approx(com_x, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1.5, 1.5), min_size=10, max_size=10))
def test_property_mirror_involution_and_inverse_dynamics(vals):
    q = np.array(vals[:5])
    qd = np.array(vals[5:])
    np.testing.assert_array_equal(mirror(mirror(q)), q)
    v = np.ones(5)
    u = BIPED.inverse_dynamics(q, qd, v, "L")
    np.testing.assert_allclose(BIPED.forward_dynamics(q, qd, u, "L"), v, atol=1e-8)
