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
