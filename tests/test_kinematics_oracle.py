"""Pinocchio kinematics of the model against an independent closed form (the oracle).

The simulator's geometry (swing-sole, hip and knee heights, used by every touchdown event and
fall check) comes from Pinocchio's forward kinematics of the stance model
(:meth:`gbmpc.model.Biped.stance_heights`).  The closed form below is derived by hand from the
conventions (docs/model.md: absolute link angles from the downward vertical,
``phi_thigh = theta_hip - theta_body``, ``phi_shank = phi_thigh - theta_knee``; the stance
ankle ``ankle_height`` above the ground, flat soles) and is not used by the library.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gbmpc.model import Biped, BipedParams
from gbmpc.simulate import _geometry

BIPED = Biped()
# a robot far from Table I (unequal links, a tall ankle) so that no term can hide
ODD = Biped(BipedParams(l_thigh=0.31, l_shank=0.47, ankle_height=0.09, l_body=0.55))


def closed_form_heights(p: BipedParams, q, mode: str) -> np.ndarray:
    """(swing sole, hip, knee_l, knee_r) heights above the ground [m], by hand."""
    tb = q[0]
    pt_l, pt_r = q[1] - tb, q[2] - tb
    ps_l, ps_r = pt_l - q[3], pt_r - q[4]
    # hip-relative heights: each link hangs at its absolute angle from the downward vertical
    knee_l = -p.l_thigh * math.cos(pt_l)
    knee_r = -p.l_thigh * math.cos(pt_r)
    ankle_l = knee_l - p.l_shank * math.cos(ps_l)
    ankle_r = knee_r - p.l_shank * math.cos(ps_r)
    stance, swing = (ankle_l, ankle_r) if mode == "L" else (ankle_r, ankle_l)
    ground = stance - p.ankle_height  # hip-relative height of the ground
    return np.array([swing - stance, -ground, knee_l - ground, knee_r - ground])


angles = st.floats(-math.pi, math.pi, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(q=st.tuples(*[angles] * 5), mode=st.sampled_from("LR"), odd=st.booleans())
def test_stance_heights_match_the_closed_form(q, mode, odd):
    b = ODD if odd else BIPED
    q = np.array(q)
    got = b.stance_heights(q, mode)
    np.testing.assert_allclose(got, closed_form_heights(b.params, q, mode), rtol=0, atol=1e-12)


def test_stance_heights_by_hand_at_two_postures():
    p = BIPED.params
    # standing straight: knees l_shank + ankle_height above the ground, hip one leg higher
    h = BIPED.stance_heights(np.zeros(5), "L")
    leg = p.l_thigh + p.l_shank
    np.testing.assert_allclose(
        h, [0.0, leg + p.ankle_height, p.l_shank + p.ankle_height, p.l_shank + p.ankle_height]
    )
    # right leg swung 90 degrees forward at the hip, straight: its ankle at hip height
    q = np.array([0.0, 0.0, math.pi / 2, 0.0, 0.0])
    h = BIPED.stance_heights(q, "L")
    assert h[0] == pytest.approx(leg, abs=1e-12)  # swing ankle above the stance ankle
    assert h[3] == pytest.approx(leg + p.ankle_height, abs=1e-12)  # right knee at hip height


def test_stance_heights_leave_the_bipeds_data_alone():
    b = Biped()
    mm = b.stance_model("L")
    own = mm.create_data()
    q = np.array([0.1, 0.3, -0.2, 0.4, 0.1])
    b.stance_heights(np.zeros(5), "L")
    before = np.array(mm.data.oMi[3].translation)
    b.stance_heights(q, "L", own)
    np.testing.assert_array_equal(mm.data.oMi[3].translation, before)
    assert not np.allclose(own.oMi[3].translation, before)


def test_simulator_geometry_is_the_pinocchio_one():
    rng = np.random.default_rng(11)
    for mode in "LR":
        for _ in range(20):
            x = rng.uniform(-1.5, 1.5, 10)
            g = _geometry(BIPED, x, mode)
            np.testing.assert_array_equal(g[:4], BIPED.stance_heights(x[:5], mode))
            assert g[4] == abs(x[0])
            np.testing.assert_allclose(
                g[:4], closed_form_heights(BIPED.params, x, mode), rtol=0, atol=1e-12
            )


# ---------------------------------------------------------------------- floating model, energy
def closed_form_links(p: BipedParams, q):
    """Hip-relative (mass, inertia, CoM position (2,), angle) of the 5 links, by hand.

    Angles are counter-clockwise (the sign of the angular velocity).  The torso points up from
    the hip at theta_body forward of the vertical; each leg link hangs at its absolute angle phi
    from the downward vertical, the point at distance s along it is at s (sin phi, -cos phi).
    """

    def e(phi):
        return np.array([math.sin(phi), -math.cos(phi)])

    tb = q[0]
    # the torso leans forward (clockwise) by theta_body: its angle counter-clockwise is -theta_body
    out = [
        (
            p.m_body,
            p.inertia("body"),
            p.c_body * p.l_body * np.array([math.sin(tb), math.cos(tb)]),
            -tb,
        )
    ]
    for ih, ik in ((1, 3), (2, 4)):
        pt = q[ih] - tb
        ps = pt - q[ik]
        knee = p.l_thigh * e(pt)
        out.append((p.m_thigh, p.inertia("thigh"), p.c_thigh * p.l_thigh * e(pt), pt))
        out.append((p.m_shank, p.inertia("shank"), knee + p.c_shank * p.l_shank * e(ps), ps))
    return out


def closed_form_ankles(p: BipedParams, q):
    tb = q[0]
    res = []
    for ih, ik in ((1, 3), (2, 4)):
        pt = q[ih] - tb
        ps = pt - q[ik]
        res.append(
            np.array(
                [
                    p.l_thigh * math.sin(pt) + p.l_shank * math.sin(ps),
                    -p.l_thigh * math.cos(pt) - p.l_shank * math.cos(ps),
                ]
            )
        )
    return res


def _fd_jacobian(f, q, eps=1e-6):
    cols = []
    for i in range(5):
        d = np.zeros(5)
        d[i] = eps
        cols.append((f(q + d) - f(q - d)) / (2 * eps))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("biped", [BIPED, ODD], ids=["table1", "odd"])
def test_floating_ankle_jacobian_against_finite_differences(biped):
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = rng.uniform(-1.5, 1.5, 5)
        for k, side in enumerate("lr"):
            E = biped._floating_ankle_jacobian(q, side)
            J = _fd_jacobian(lambda x, k=k: closed_form_ankles(biped.params, x)[k], q)
            np.testing.assert_allclose(E[:, :5], J, atol=1e-8)
            np.testing.assert_array_equal(E[:, 5:], np.eye(2))  # world = hip + relative


@pytest.mark.parametrize("biped", [BIPED, ODD], ids=["table1", "odd"])
def test_potential_energy_against_the_link_sum(biped):
    p = biped.params
    rng = np.random.default_rng(6)
    for _ in range(10):
        q = rng.uniform(-1.5, 1.5, 5)
        for mode in "LR":
            stance = closed_form_ankles(p, q)[0 if mode == "L" else 1]
            y = sum(
                m * (c[1] - stance[1] + p.ankle_height) for m, _, c, _ in closed_form_links(p, q)
            )
            assert biped.potential_energy(q, mode) == pytest.approx(p.gravity * y, rel=1e-12)


@pytest.mark.parametrize("biped", [BIPED, ODD], ids=["table1", "odd"])
def test_angular_momentum_against_the_link_sum(biped):
    """L_p = Σ m_i (c_i - p) × v_i + I_i ω_i, velocities by finite differences of the positions."""
    p = biped.params
    rng = np.random.default_rng(8)
    for _ in range(10):
        q, qd = rng.uniform(-1.2, 1.2, 5), rng.normal(0.0, 2.0, 5)
        v_hip = rng.normal(0.0, 1.0, 2)
        point = rng.normal(0.0, 0.5, 2)
        qe = np.concatenate([qd, v_hip])
        eps = 1e-6
        plus = closed_form_links(p, q + eps * qd)
        minus = closed_form_links(p, q - eps * qd)
        L = 0.0
        for (m, inertia, c, _), (_, _, cp, ap), (_, _, cm, am) in zip(
            closed_form_links(p, q), plus, minus, strict=True
        ):
            v = v_hip + (cp - cm) / (2 * eps)
            w = (ap - am) / (2 * eps)
            r = c - point
            L += m * (r[0] * v[1] - r[1] * v[0]) + inertia * w
        assert biped.angular_momentum(q, qe, point) == pytest.approx(L, rel=1e-7, abs=1e-8)


# ---------------------------------------------------------------------- vectorised kinematics
@pytest.mark.parametrize("biped", [BIPED, ODD], ids=["table1", "odd"])
def test_vectorised_com_and_ankles_match_pinocchio(biped):
    """gbmpc.model.kinematics on a (k, 5) batch = Pinocchio per state (centerOfMass,
    jacobianCenterOfMass, the ankle Jacobian of the floating model), hip-relative."""
    import pinocchio as pin

    fm = biped._float  # floating model rooted at the hip: world = hip-relative at hip (0, 0)
    q = np.random.default_rng(12).uniform(-1.5, 1.5, (40, 5))
    com, Jcom = biped.com_position(q), biped.com_jacobian(q)
    (p_l, p_r), (J_l, J_r) = biped.ankle_positions(q), biped.ankle_jacobians(q)
    data = fm.model.createData()
    for i, qi in enumerate(q):
        qe = fm.T @ np.concatenate([qi, [0.0, 0.0]])
        c = pin.centerOfMass(fm.model, data, qe)
        Jc = pin.jacobianCenterOfMass(fm.model, data, qe)[:2] @ fm.T  # v_pin = T v
        np.testing.assert_allclose(com[i], c[:2], rtol=0, atol=1e-12)
        np.testing.assert_allclose(Jcom[i], Jc[:, :5], rtol=0, atol=1e-12)
        for side, pos, J in (("l", p_l, J_l), ("r", p_r, J_r)):
            j, M = fm.frames[f"ankle_{side}"]
            pin.forwardKinematics(fm.model, data, qe)
            np.testing.assert_allclose(pos[i], (data.oMi[j] * M).translation[:2], atol=1e-12)
            E = biped._floating_ankle_jacobian(qi, side)
            np.testing.assert_allclose(J[i], E[:, :5], rtol=0, atol=1e-12)
