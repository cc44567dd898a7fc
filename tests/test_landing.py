"""The landing ankle's torque (gbmpc.realtime.landing) against independent references.

* the lean post-impact velocity and the compiled kernel's equal :meth:`Biped.impact`
  (Pinocchio impulse dynamics with all its checks);
* the wrench of the held input in the new stance, affine in the landing-ankle torque, equals
  Pinocchio's forward dynamics (ABA) of that input followed by the ground reaction;
* the chosen torque maximises the smallest margin of the contact QP's rows (against a dense
  grid);
* the prediction of a touchdown uses the swing ankle's height and rate (finite differences of
  :meth:`Biped.swing_ankle_height`);
* the mechanism: a late backward push on the fast gait whose held input leaves the friction
  cone at the touchdown is survived with the torque and fails without it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gbmpc.analysis.survival import Scenario, run_scenario
from gbmpc.controller import GraphController
from gbmpc.graph import GraphSpec, build_graph
from gbmpc.model import Biped, BipedParams
from gbmpc.realtime.contact_qp import ContactQP
from gbmpc.realtime.dynamics import StanceDynamics
from gbmpc.realtime.landing import LandingPreload
from gbmpc.simulate import Push

ROOT = Path(__file__).resolve().parents[1]
BIPED = Biped()
KIND = {"L": "LR", "R": "RL"}
OTHER = {"L": "R", "R": "L"}


@pytest.fixture(scope="module")
def graph():
    return build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper.toml"), BIPED)


def _preload(**kw):
    return LandingPreload(BIPED, StanceDynamics(BIPED), ContactQP(StanceDynamics(BIPED)), **kw)


def _pre_impact_states(graph, n, seed):
    """n perturbed pre-impact states (x, mode) of the graph."""
    rng = np.random.default_rng(seed)
    pre = np.flatnonzero(graph.kinds == "pre_impact")
    out = []
    for i in rng.choice(pre, n):
        x = graph.states[i].copy()
        x[:5] += rng.normal(0.0, 0.005, 5)
        x[5:] += rng.normal(0.0, 0.3, 5)
        out.append((x, str(graph.modes[i])))
    return out


def test_post_impact_velocity_equals_the_impact(graph):
    data = BIPED.floating_data()
    for x, mode in _pre_impact_states(graph, 30, 1):
        ref = BIPED.impact(x[:5], x[5:], KIND[mode]).qd_plus
        got = BIPED.post_impact_velocity(x[:5], x[5:], KIND[mode], data)
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    "params", [BipedParams(), BipedParams(m_body=27.0, l_thigh=0.43, l_shank=0.37)]
)
def test_compiled_post_impact_velocity_equals_pinocchio_impulse_dynamics(graph, params):
    """The kernel's q̇⁺ (generalised momentum of the new stance kept, the landing ankle's
    velocity from the old stance's kinematics) against :meth:`Biped.impact` (Pinocchio's
    impulse dynamics on the floating model), both impacts, another robot too."""
    biped = Biped(params)
    pre = LandingPreload(biped, StanceDynamics(biped), ContactQP(StanceDynamics(biped)))
    rng = np.random.default_rng(8)
    for x, mode in _pre_impact_states(graph, 30, 9):
        ref = biped.impact(x[:5], x[5:], KIND[mode]).qd_plus
        pre.affine_wrench(mode, x, rng.normal(0.0, 30.0, 6))
        scale = 1.0 + np.abs(ref).max()
        np.testing.assert_allclose(pre.qd_plus, ref, rtol=0.0, atol=1e-12 * scale)


def test_held_input_wrench_is_the_forward_dynamics(graph):
    """w(τ) = w_a + w_b τ against ABA of the held input in the new mode, then the ground
    reaction (force from the CoM acceleration, moment from the stance-ankle torque)."""
    pre = _preload()
    dyn = StanceDynamics(BIPED)
    rng = np.random.default_rng(2)
    p = BIPED.params
    for x, mode in _pre_impact_states(graph, 20, 3):
        u = rng.normal(0.0, 30.0, 6)
        wa, wb, new = pre.affine_wrench(mode, x, u)
        assert new == OTHER[mode]
        qd_plus = BIPED.impact(x[:5], x[5:], KIND[mode]).qd_plus
        for tau in (-40.0, 0.0, 25.0):
            held = u.copy()
            held[dyn.ankle_index(new)] = tau
            held[dyn.ankle_index(mode)] = 0.0  # the lifting foot's ankle: no effect
            v = BIPED.forward_dynamics(x[:5], qd_plus, held, new)
            gr = BIPED.ground_reaction(x[:5], qd_plus, v, new)
            fx, n = gr.force
            ma = tau + p.ankle_height * fx  # m_a = τ_ankle + a F_x
            np.testing.assert_allclose(wa + wb * tau, [fx, n, ma], rtol=1e-9, atol=1e-8)
            assert ma == pytest.approx(-gr.cop * n, rel=1e-9, abs=1e-8)


def test_the_torque_maximises_the_smallest_margin(graph):
    pre = _preload()
    qp = pre.qp
    p, lim = BIPED.params, qp.limits
    lf = p.foot_toe + p.foot_heel - 2.0 * lim.cop_margin
    scale = np.array([1.0, 1.0, 1.0, 1.0 / lf, 1.0 / lf])
    rng = np.random.default_rng(4)
    grid = np.linspace(-200.0, 200.0, 40001)
    for x, mode in _pre_impact_states(graph, 12, 5):
        u = rng.normal(0.0, 20.0, 6)
        tau = pre.torque(mode, x, u)
        wa, wb, _ = pre.affine_wrench(mode, x, u)

        def worst(t, wa=wa, wb=wb):
            return float(np.min(np.asarray(qp.margins(wa + wb * t)) * scale))

        best = max(worst(t) for t in grid)
        assert -200.0 <= tau <= 200.0
        assert worst(tau) >= best - 1e-6
    assert pre.count == 12


def test_a_touchdown_is_predicted_from_the_swing_ankle_height_and_rate(graph):
    """The tick's inverse dynamics gives the swing ankle's height over the stance ankle (the
    model's :meth:`Biped.swing_ankle_height`, 1e-12) and its rate (central difference along
    q̇); imminent ⇔ ẏ < 0 and y ≤ −ẏ · window.  Graph states of every kind (in the air, about
    to land) with perturbed rates, both modes."""
    window = 0.02
    pre = _preload(window=window)
    dyn = StanceDynamics(BIPED)
    rng = np.random.default_rng(6)
    got, expect, clear = [], [], []
    for i in rng.choice(np.flatnonzero(graph.kinds != "post_impact"), 300):
        x, mode = graph.states[i].copy(), str(graph.modes[i])
        x[5:] += rng.normal(0.0, 0.5, 5)
        dyn.inverse_dynamics(mode, x[:5], x[5:], rng.normal(0.0, 5.0, 5))
        y = float(BIPED.swing_ankle_height(x[:5], mode))
        eps = 1e-6
        yd = float(
            BIPED.swing_ankle_height(x[:5] + eps * x[5:], mode)
            - BIPED.swing_ankle_height(x[:5] - eps * x[5:], mode)
        ) / (2.0 * eps)
        assert dyn.swing_height == pytest.approx(y, abs=1e-12)
        assert dyn.swing_rate == pytest.approx(yd, abs=1e-7)
        got.append(pre.imminent(dyn.swing_height, dyn.swing_rate))
        expect.append(yd < 0.0 and y <= -yd * window)  # from the model's height alone
        clear.append(abs(y + yd * window) > 1e-6 and abs(yd) > 1e-6)  # not on the boundary
    got, expect, clear = np.array(got), np.array(expect), np.array(clear)
    assert clear.sum() >= 280
    np.testing.assert_array_equal(got[clear], expect[clear])
    assert 10 <= expect[clear].sum() <= clear.sum() - 10


@pytest.mark.parametrize(("kw", "field"), [({"window": 0.0}, "window"), ({"max_torque": -1.0},
                                          "max_torque")])  # fmt: skip
def test_bad_settings_are_rejected_naming_the_field(kw, field, graph):
    with pytest.raises(ValueError, match=field):
        _preload(**kw)
    with pytest.raises(ValueError, match="landing_window"):
        GraphController(graph, BIPED, "slow", "mpc", landing_window=-1.0)


@pytest.mark.slow
def test_a_late_push_that_slips_at_the_touchdown_is_survived_with_the_landing_torque():
    """Fast gait on the demo graph, −15 N s on the torso at 90 % of a step (0.1 s before the
    touchdown).  Without the landing torque the held input of the last tick before the
    touchdown leaves the friction cone in the new stance (|F_x| / N ≈ 0.87 > μ = 0.8) and the
    run ends at the touchdown; with it the robot walks 5 more steps."""
    g = build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper_refined.toml"), BIPED)
    runs = {}
    for window in (0.0, 0.002):
        sc = Scenario(
            motion="fast", start="fast.a", steps=6, push_step=1,
            controller={"landing_window": window},
        )  # fmt: skip
        nominal, _ = run_scenario(g, sc, "mpc", biped=BIPED)
        t1, t2 = nominal.events[0].t, nominal.events[1].t
        tp = t1 + 0.9 * (t2 - t1)
        runs[window] = run_scenario(g, sc, "mpc", biped=BIPED, pushes=(Push(tp, -15.0),))
    off, _ = runs[0.0]
    on, ctl = runs[0.002]
    assert off.fell and off.failure == "friction cone exceeded"
    assert off.fail_time == pytest.approx(off.events[-1].t, abs=1e-9)  # at the touchdown
    assert not on.fell and len(on.events) == 6
    assert ctl.summary()["landing_torques"] >= 6  # one or two ticks before every touchdown
