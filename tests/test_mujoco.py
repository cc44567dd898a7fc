"""Independent physics check with MuJoCo: dynamics with the stance foot welded, and contact.

MuJoCo needs massive feet; ours are massless. The foot mass (default 1e-4 kg) is the only
physical difference, so the tolerances of the dynamics check scale with it.
"""

from __future__ import annotations

import mujoco  # installed by ".[all]" (extra mujoco): missing must fail, not skip
import numpy as np
import pytest

from gbmpc.model import Biped, BipedParams, mirror
from gbmpc.validate.mujoco_check import (
    FOOT_MASS,
    compare_dynamics,
    cubic_reference,
    mjcf,
    validate_contact,
)

BIPED = Biped()
# Mode L posture: torso leaning forward, swing (right) leg folded up, CoP 3 cm behind the ankle.
Q_STAND = np.array([0.1, 0.25, 0.5, 0.1, 0.9])
ZERO = np.zeros(5)
DT = 0.002


def _motion(dq, h, mode="L", tail=0.2):
    q0 = Q_STAND if mode == "L" else mirror(Q_STAND)
    q1 = q0 + (np.asarray(dq) if mode == "L" else mirror(np.asarray(dq)))
    t = np.arange(0.0, h + tail + 1e-9, DT)
    return cubic_reference(q0, ZERO, q1, ZERO, h, t)


# ----------------------------------------------------------------------------- MJCF
def test_mjcf_has_the_masses_and_inertias_of_the_params():
    p = BipedParams(m_body=18.0, c_body=0.4, I_thigh=0.2, foot_toe=0.12, foot_heel=0.08)
    for fixed in (False, True):
        m = mujoco.MjModel.from_xml_string(mjcf(p, "L", fixed))
        name = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i): i for i in range(m.nbody)}
        assert m.body_mass[name["torso"]] == pytest.approx(p.m_body)
        assert m.body_inertia[name["torso"]][1] == pytest.approx(p.inertia("body"))
        assert m.body_ipos[name["torso"]][2] == pytest.approx(p.c_body * p.l_body)
        assert m.body_inertia[name["thigh_r"]][1] == pytest.approx(0.2)
        n_feet = 2 if not fixed else 1  # the fixed stance foot is the ground
        assert m.body_mass.sum() == pytest.approx(p.total_mass + n_feet * FOOT_MASS)
        assert m.nu == 6
        assert m.nv == (9 if not fixed else 6)


def test_mjcf_rejects_massless_feet():
    with pytest.raises(ValueError, match="foot_mass"):
        mjcf(BipedParams(), "L", True, foot_mass=0.0)


# ----------------------------------------------------------------------------- dynamics
@pytest.mark.parametrize("mode", ["L", "R"])
def test_mass_matrix_bias_and_input_matrix_agree(mode):
    """M, h (mapped to our q, swing foot level) agree to ~0.04 * foot_mass/kg relative."""
    rng = np.random.default_rng(7)
    biped = Biped(BipedParams(c_thigh=0.45, I_shank=0.15, m_body=22.0))
    m = mujoco.MjModel.from_xml_string(mjcf(biped.params, mode, True))
    tol = 0.5 * FOOT_MASS  # relative; measured <= 0.05 * FOOT_MASS
    for _ in range(10):
        q = rng.normal(scale=0.6, size=5)
        qd = rng.normal(scale=1.5, size=5)
        r = compare_dynamics(biped, q, qd, mode, model=m)
        assert r.M_rel_err < tol
        assert r.h_rel_err < tol
        assert r.B_err < 1e-12


def test_dynamics_residual_is_the_foot_mass():
    """The residual shrinks proportionally with the foot mass."""
    rng = np.random.default_rng(3)
    q, qd = rng.normal(scale=0.5, size=5), rng.normal(size=5)
    errs = [compare_dynamics(BIPED, q, qd, "L", foot_mass=fm) for fm in (1e-3, 1e-5)]
    for a, b in ((errs[0].M_rel_err, errs[1].M_rel_err), (errs[0].h_rel_err, errs[1].h_rel_err)):
        assert 30.0 < a / b < 300.0  # ~100 for a 100x lighter foot


# ----------------------------------------------------------------------------- contact
@pytest.mark.parametrize(
    ("mode", "params"),
    [
        ("L", BipedParams()),
        ("R", BipedParams()),
        ("L", BipedParams(ankle_height=0.05, foot_toe=0.18, foot_heel=0.08)),
    ],
)
def test_static_standing_weight_and_cop(mode, params):
    biped = Biped(params)
    q = Q_STAND if mode == "L" else mirror(Q_STAND)
    Q = np.tile(q, (101, 1))
    Z = np.zeros_like(Q)
    r = validate_contact(biped, Q, Z, Z, mode, DT)
    weight = biped.total_mass * params.gravity
    assert r.flat_foot_held
    assert not r.model_cop_outside
    assert r.max_slip < 1e-6
    assert r.max_rotation < 1e-3  # the soft contact's own tilt: ~1e-6 .. 1e-4 rad
    # N = weight (+ 2e-3 N: the two feet), no horizontal force, the same CoP.
    np.testing.assert_allclose(r.force_mujoco[:, 1], weight + 2 * 9.81 * FOOT_MASS, atol=0.01)
    np.testing.assert_allclose(r.force_mujoco[:, 0], 0.0, atol=0.01)
    cop = biped.ground_reaction(q, ZERO, ZERO, mode).cop
    assert abs(cop) > 0.02  # a non-trivial CoP
    np.testing.assert_allclose(r.cop_mujoco, cop, atol=1e-5)  # measured ~1e-7 m


def test_gentle_motion_keeps_the_foot_flat_and_agrees():
    Q, QD, QDD = _motion([0.15, 0.1, -0.2, 0.1, -0.2], 1.0)
    r = validate_contact(BIPED, Q, QD, QDD, "L", DT, skip=0.02)
    assert not r.model_cop_outside
    assert r.flat_foot_held
    assert r.compared.sum() > 0.9 * len(r.t)
    # measured: |dF| rms 0.05 N, max 0.3 N (of ~590 N); CoP rms 0.1 mm, max 0.7 mm
    assert r.rms_force_err < 0.5 and r.max_force_err < 3.0
    assert r.rms_cop_err < 5e-4 and r.max_cop_err < 2e-3
    assert r.max_slip < 1e-4 and r.max_rotation < 1e-4
    assert np.nanmax(np.abs(r.tracking_error)) < 1e-3


@pytest.mark.parametrize(
    ("dq", "h", "sign"),
    [
        ([-0.3, -0.15, -0.15, 0.0, 0.0], 0.6, +1),  # CoP behind the heel late: the toe lifts
        ([0.3, 0.15, 0.15, 0.0, 0.0], 0.7, -1),  # CoP ahead of the toe late: the heel lifts
    ],
)
def test_cop_outside_the_foot_tips_the_mujoco_foot(dq, h, sign):
    Q, QD, QDD = _motion(dq, h)
    gr = BIPED.ground_reaction_batch(Q, QD, QDD, "L")
    inside = (gr["cop"] < BIPED.params.foot_toe) & (gr["cop"] > -BIPED.params.foot_heel)
    assert inside[: int(0.3 / DT)].all()  # feasible for a while
    r = validate_contact(BIPED, Q, QD, QDD, "L", DT, skip=0.02)
    assert r.model_cop_outside
    assert not r.flat_foot_held
    assert r.t_model_violation is not None and r.t_tipped is not None
    # MuJoCo's foot tips shortly after our model's CoP leaves the sole, not before.
    assert r.t_model_violation <= r.t_tipped < r.t_model_violation + 0.1
    assert np.nanmax(sign * r.foot_rotation) > 0.03
    # Before that, the two agree (measured: CoP rms 0.5 mm, force rms 2 N).
    assert r.rms_cop_err < 2e-3 and r.rms_force_err < 5.0


def test_validate_contact_checks_its_arguments():
    Q = np.tile(Q_STAND, (3, 1))
    with pytest.raises(ValueError, match="shape"):
        validate_contact(BIPED, Q, Q[:2], Q, "L", DT)
    with pytest.raises(ValueError, match="dt"):
        validate_contact(BIPED, Q, Q, Q, "L", 0.0)
    with pytest.raises(ValueError, match="mode"):
        validate_contact(BIPED, Q, Q, Q, "X", DT)
