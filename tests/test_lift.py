"""The swing lift of law "mpc" (gbmpc.realtime.lift): its height, rate and knee gain against
the biped's kinematics (finite differences), and the acceleration it adds."""

from __future__ import annotations

import numpy as np
import pytest

from gbmpc.model import Biped
from gbmpc.realtime.lift import SwingLift

BIPED = Biped()


@pytest.mark.parametrize("mode", ["L", "R"])
def test_height_rate_and_knee_gain_match_the_kinematics(mode):
    rng = np.random.default_rng(21)
    lift = SwingLift(BIPED, 0.02)
    k = lift.knee_index(mode)
    e = 1e-6
    for _ in range(50):
        x = np.r_[rng.uniform(-0.6, 0.6, 5), rng.uniform(-3.0, 3.0, 5)]
        y, yd, gain = lift.height(mode, x)
        q, qd = x[:5], x[5:]
        ref = float(BIPED.swing_ankle_height(q, mode))
        assert y == pytest.approx(ref, abs=1e-12)
        rate = (
            BIPED.swing_ankle_height(q + e * qd, mode) - BIPED.swing_ankle_height(q - e * qd, mode)
        ) / (2 * e)
        assert yd == pytest.approx(float(rate), abs=1e-7)
        dq = np.zeros(5)
        dq[k] = e
        dk = (BIPED.swing_ankle_height(q + dq, mode) - BIPED.swing_ankle_height(q - dq, mode)) / (
            2 * e
        )
        assert gain == pytest.approx(float(dk), abs=1e-7)


def test_the_lift_acts_only_on_a_low_falling_foot_and_is_capped():
    # a trailing leg: swing (right) hip behind, knee bent
    x = np.zeros(10)
    x[1], x[2], x[4] = 0.3, -0.35, 0.05
    y, _, gain = SwingLift(BIPED, 0.02).height("L", x)
    c = y + 0.01  # the foot 1 cm below the clearance
    lift = SwingLift(BIPED, c, omega=20.0, max_acc=200.0)
    assert gain > lift.min_gain
    x[9] = -0.3 / gain  # the knee rate that gives ẏ = −0.3 m/s (ẏ is linear in q̇)
    yy, yd, g = lift.height("L", x)
    assert yd == pytest.approx(-0.3, rel=1e-12) and yy == y
    want = (400.0 * 0.01 + 40.0 * 0.3) / g  # ω² (c − y) − 2 ω ẏ over ∂y/∂θ_knee
    assert want < 200.0
    assert lift.knee_acceleration("L", x) == pytest.approx(want, rel=1e-9)
    x[9] = 0.3 / gain  # rising: nothing
    assert lift.knee_acceleration("L", x) == 0.0
    x[9] = -10.0 / gain  # falling fast: the cap
    assert lift.knee_acceleration("L", x) == 200.0
    assert SwingLift(BIPED, y - 1e-3).knee_acceleration("L", x) == 0.0  # above the clearance
    x[2], x[4] = 0.0, 0.0  # the swing shank vertical: knee flexion moves the ankle sideways
    assert abs(SwingLift(BIPED, c).height("L", x)[2]) < 0.05
    assert SwingLift(BIPED, c).knee_acceleration("L", x) == 0.0


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"clearance": 0.0}, "clearance"),
        ({"omega": -1.0}, "omega"),
        ({"max_acc": float("inf")}, "max_acc"),
        ({"min_gain": True}, "min_gain"),
    ],
)
def test_bad_settings_are_rejected_naming_the_field(kw, field):
    args = {"clearance": 0.02} | kw
    with pytest.raises(ValueError, match=field):
        SwingLift(BIPED, **args)
