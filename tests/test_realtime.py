"""Tests of the real-time core (gbmpc.realtime): cubic, stance dynamics, contact QP, protocol.

Independent references: the cubic's boundary conditions and derivatives by finite
differences; inverse dynamics against Pinocchio's forward dynamics (ABA) and the oracle's
momentum balance written here by hand (total force = m a_com − m g, moment about the ankle);
the QP against an independent solver (SciPy SLSQP) and its KKT conditions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import nnls

from gbmpc.controller import GraphController
from gbmpc.model import MIRROR_INDEX, Biped, BipedParams
from gbmpc.realtime import Controller
from gbmpc.realtime.contact_qp import ContactLimits, ContactQP
from gbmpc.realtime.cubic import eval_cubic, fit_cubic, tracking_error
from gbmpc.realtime.dynamics import StanceDynamics
from oracle import PARAMS

BIPED = Biped()
ROOT = Path(__file__).resolve().parents[1]
Q0 = np.array([0.1, 0.05, 0.35, 0.10, 0.60])

finite = st.floats(-3.0, 3.0, allow_nan=False)


# ---------------------------------------------------------------------------- cubic
@settings(max_examples=60, deadline=None)
@given(
    x0=st.lists(finite, min_size=10, max_size=10),
    x1=st.lists(finite, min_size=10, max_size=10),
    h=st.floats(0.05, 2.0),
)
def test_cubic_meets_its_four_boundary_conditions(x0, x1, h):
    x0, x1 = np.array(x0), np.array(x1)
    A = fit_cubic(x0, x1, h, np.empty((4, 5)))
    q, qd, v = np.zeros(5), np.zeros(5), np.zeros(5)
    eval_cubic(A, 0.0, q, qd, v)
    np.testing.assert_allclose(q, x0[:5], atol=1e-12)
    np.testing.assert_allclose(qd, x0[5:], atol=1e-12)
    eval_cubic(A, h, q, qd, v)
    scale = 1.0 + np.abs(x0).max() + np.abs(x1).max()
    np.testing.assert_allclose(q, x1[:5], atol=1e-10 * scale)
    np.testing.assert_allclose(qd, x1[5:], atol=1e-10 * scale / h)


def test_cubic_fit_acceleration_rows_are_the_second_derivative():
    """The six-row fit: rows 4, 5 are q̈*(τ) = c2 + c3 τ, checked by central differences."""
    rng = np.random.default_rng(11)
    x0, x1, h = rng.normal(size=10), rng.normal(size=10), 0.35
    K = fit_cubic(x0, x1, h, np.empty((6, 5)))
    e = 1e-4
    for t in (0.0, 0.1, 0.35):
        q = [np.polynomial.polynomial.polyval(t + d, K[:4]) for d in (-e, 0.0, e)]
        np.testing.assert_allclose(K[4] + K[5] * t, (q[2] - 2 * q[1] + q[0]) / e**2, atol=1e-5)
    # and the four-row fit is the same cubic
    np.testing.assert_allclose(fit_cubic(x0, x1, h, np.empty((4, 5))), K[:4], rtol=0, atol=0)


def test_cubic_derivatives_by_finite_differences():
    rng = np.random.default_rng(3)
    x0, x1, h = rng.normal(size=10), rng.normal(size=10), 0.6
    A = fit_cubic(x0, x1, h, np.empty((4, 5)))
    t, e = 0.23, 1e-5
    out = [np.zeros((3, 5)) for _ in range(3)]
    for k, tk in enumerate((t - e, t, t + e)):
        eval_cubic(A, tk, *out[k])
    np.testing.assert_allclose(out[1][1], (out[2][0] - out[0][0]) / (2 * e), atol=1e-8)
    np.testing.assert_allclose(out[1][2], (out[2][1] - out[0][1]) / (2 * e), atol=1e-7)
    # the third derivative is constant: v is affine in t
    v = [np.zeros(5) for _ in range(3)]
    for k, tk in enumerate((0.0, 0.3, 0.6)):
        z = np.zeros(5)
        eval_cubic(A, tk, z, z.copy(), v[k])
    np.testing.assert_allclose(v[1], 0.5 * (v[0] + v[2]), atol=1e-12)


def test_tracking_error_is_the_largest_scaled_deviation_from_the_cubic():
    """The compiled test against numpy's polynomial evaluation of the cubic and its derivative
    (an independent evaluation), on random cubics and states; boundary: on the cubic it is 0."""
    rng = np.random.default_rng(11)
    for _ in range(200):
        A = rng.normal(size=(4, 5))
        tau, tq, tqd = rng.uniform(0.0, 0.8), rng.uniform(1e-3, 0.1), rng.uniform(1e-2, 1.0)
        q = np.polynomial.polynomial.polyval(tau, A)
        qd = np.polynomial.polynomial.polyval(tau, np.polynomial.polynomial.polyder(A))
        x = np.concatenate([q, qd]) + rng.normal(scale=0.05, size=10)
        want = max(np.abs(x[:5] - q).max() / tq, np.abs(x[5:] - qd).max() / tqd)
        assert tracking_error(A, tau, x, tq, tqd) == pytest.approx(want, rel=1e-9, abs=1e-9)
        assert tracking_error(A, tau, np.concatenate([q, qd]), tq, tqd) < 1e-9


# ---------------------------------------------------------------------------- dynamics
@pytest.mark.parametrize("mode", ["L", "R"])
@pytest.mark.parametrize("params", [BipedParams(), BipedParams(m_body=27.0, l_thigh=0.43)])
def test_inverse_dynamics_then_forward_dynamics_returns_the_acceleration(mode, params):
    biped = Biped(params)
    dyn = StanceDynamics(biped)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = Q0 + 0.2 * rng.normal(size=5)
        qd, v = rng.normal(size=5), 3.0 * rng.normal(size=5)
        u = dyn.inverse_dynamics(mode, q, qd, v).copy()
        assert u[5 if mode == "L" else 4] == 0.0  # the swing ankle carries no torque
        np.testing.assert_allclose(biped.forward_dynamics(q, qd, u, mode), v, atol=1e-9)
        # the per-tick path of the paper / reanchor laws: the acceleration given as T v
        dyn.to_pin(mode, v[None, :], dyn.v_pin[None, :])
        u_pin = dyn.inverse_dynamics_pin(mode, np.r_[q, qd])
        np.testing.assert_allclose(biped.forward_dynamics(q, qd, u_pin, mode), v, atol=1e-9)


@pytest.mark.parametrize("mode", ["L", "R"])
def test_segment_reference_in_pinocchio_coordinates_is_the_cubic_acceleration(mode):
    # the rows a segment keeps (rows_to_pin of the fit's v* = C0 + C1 τ, compiled, no BLAS)
    # are Pinocchio's coordinates of the cubic's second derivative: forward dynamics of the
    # input they produce returns d²q*/dτ² of the cubic itself (an independent polynomial)
    dyn = StanceDynamics(BIPED)
    rng = np.random.default_rng(11)
    for _ in range(5):
        x0, x1 = np.r_[Q0, rng.normal(size=5)], np.r_[Q0 + 0.1 * rng.normal(size=5), 0 * Q0]
        h = float(rng.uniform(0.1, 0.5))
        K = fit_cubic(x0, x1, h, np.empty((6, 5)))
        Cp = dyn.rows_to_pin(mode, K[4:], np.empty((2, 5)))
        np.testing.assert_allclose(Cp, K[4:] @ BIPED.stance_model(mode).T.T, rtol=1e-14, atol=1e-12)
        for tau in (0.0, 0.4 * h, h):
            a = 2.0 * K[2] + 6.0 * tau * K[3]  # the cubic's second derivative
            dyn.v_pin[:] = Cp[0] + tau * Cp[1]
            q = K[0] + tau * (K[1] + tau * (K[2] + tau * K[3]))
            x = np.r_[q, K[1] + tau * (2.0 * K[2] + 3.0 * tau * K[3])]
            u = dyn.inverse_dynamics_pin(mode, x).copy()
            np.testing.assert_allclose(BIPED.forward_dynamics(x[:5], x[5:], u, mode), a, atol=1e-8)


@pytest.mark.parametrize("params", list(PARAMS.values()), ids=list(PARAMS))
def test_compiled_inverse_dynamics_equals_pinocchio(params):
    """u and (F_x, N, m_a) of the compiled Newton–Euler pass equal Pinocchio's RNEA
    (Biped.inverse_dynamics) and centre-of-mass acceleration (Biped.ground_reaction) at 1e-12
    (scale-aware), both modes, both entry points (paper and Pinocchio coordinates of v)."""
    biped = Biped(params)
    dyn = StanceDynamics(biped)
    rng = np.random.default_rng(21)
    worst_u = worst_w = 0.0
    for _ in range(300):
        q = rng.uniform(-1.2, 1.2, 5)
        qd, v = rng.normal(0.0, 3.0, 5), rng.normal(0.0, 40.0, 5)
        for mode in ("L", "R"):
            u_ref = biped.inverse_dynamics(q, qd, v, mode)
            fx, fn = biped.ground_reaction(q, qd, v, mode).force
            ankle = 4 if mode == "L" else 5
            w_ref = np.array([fx, fn, u_ref[ankle] + params.ankle_height * fx])
            u_scale = 1.0 + np.abs(u_ref).max()
            w_scale = biped.total_mass * params.gravity + np.abs(w_ref).max()
            u = dyn.inverse_dynamics(mode, q, qd, v, wrench=True)
            worst_u = max(worst_u, np.abs(u - u_ref).max() / u_scale)
            worst_w = max(worst_w, np.abs(dyn.wrench - w_ref).max() / w_scale)
            assert (dyn.fx, dyn.fn, dyn.ma) == tuple(dyn.wrench)
            dyn.to_pin(mode, v[None, :], dyn.v_pin[None, :])
            u = dyn.inverse_dynamics_pin(mode, np.r_[q, qd], wrench=True)
            worst_u = max(worst_u, np.abs(u - u_ref).max() / u_scale)
            worst_w = max(worst_w, np.abs(dyn.wrench - w_ref).max() / w_scale)
    assert worst_u < 1e-12
    assert worst_w < 1e-12


def test_compiled_inverse_dynamics_is_mirror_symmetric():
    """Mode R of the mirrored state (legs swapped) needs the mirrored input of mode L."""
    dyn = StanceDynamics(BIPED)
    rng = np.random.default_rng(22)
    idx = list(MIRROR_INDEX)
    uidx = [1, 0, 3, 2, 5, 4]  # u = (hip_l, hip_r, knee_l, knee_r, ankle_l, ankle_r), swapped
    for _ in range(100):
        q, qd, v = rng.uniform(-1.0, 1.0, 5), rng.normal(0.0, 3.0, 5), rng.normal(0.0, 30.0, 5)
        ul = dyn.inverse_dynamics("L", q, qd, v).copy()
        wl = dyn.wrench.copy()
        ur = dyn.inverse_dynamics("R", q[idx], qd[idx], v[idx]).copy()
        np.testing.assert_allclose(ur[uidx], ul, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(dyn.wrench, wl, rtol=1e-12, atol=1e-9)


def test_standing_still_the_foot_carries_the_weight_under_the_com():
    """q̇ = 0, q̈ = 0: N = m g, F_x = 0, CoP = horizontal CoM offset from the ankle (by hand)."""
    dyn = StanceDynamics(BIPED)
    q = np.array([0.05, 0.1, 0.3, 0.2, 0.5])
    dyn.inverse_dynamics("L", q, np.zeros(5), np.zeros(5), wrench=True)
    fx, n, ma = dyn.wrench
    W = BIPED.total_mass * BIPED.params.gravity
    assert n == pytest.approx(W, rel=1e-12)
    assert abs(fx) < 1e-9
    # moment balance of the whole robot about the ankle: the CoP is under the CoM
    com = BIPED.com_position(q)
    ankle = BIPED.ankle_positions(q)[0]
    assert -ma / n == pytest.approx(com[0] - ankle[0], abs=1e-9)


@pytest.mark.parametrize("mode", ["L", "R"])
def test_wrench_map_is_the_derivative_of_the_wrench(mode):
    """G from CRBA and the CoM Jacobian equals central differences of RNEA + CoM passes."""
    dyn = StanceDynamics(BIPED)
    rng = np.random.default_rng(11)
    q, qd, v = Q0 + 0.1 * rng.normal(size=5), rng.normal(size=5), rng.normal(size=5)
    G = dyn.wrench_map(mode, q).copy()
    e = 1e-3
    for i in range(5):
        d = np.zeros(5)
        d[i] = e
        dyn.inverse_dynamics(mode, q, qd, v + d, wrench=True)
        wp = dyn.wrench.copy()
        dyn.inverse_dynamics(mode, q, qd, v - d, wrench=True)
        wm = dyn.wrench.copy()
        np.testing.assert_allclose(G[:, i], (wp - wm) / (2 * e), rtol=1e-7, atol=1e-7)


# ---------------------------------------------------------------------------- contact QP
def _violating_case(mode="L"):
    """A state and a commanded acceleration whose exact inverse dynamics tips the foot."""
    q = np.array([0.1, 0.05, 0.35, 0.10, 0.60])
    if mode == "R":
        q = q[[0, 2, 1, 4, 3]]
    qd = np.array([0.3, -1.0, 1.5, 0.5, -2.0])
    v = np.array([-30.0, 20.0, -10.0, 15.0, 5.0])
    return q, qd, v


@pytest.mark.parametrize("mode", ["L", "R"])
def test_qp_keeps_the_wrench_inside_the_limits_and_matches_an_independent_solver(mode):
    lim = ContactLimits(normal_min=30.0, mu=0.7, cop_margin=0.015)
    dyn = StanceDynamics(BIPED)
    qp = ContactQP(dyn, lim)
    q, qd, v = _violating_case(mode)
    dyn.inverse_dynamics(mode, q, qd, v, wrench=True)
    assert min(qp.margins(dyn.wrench)) < -1.0  # the plain law leaves the limits
    u = qp.input(mode, q, qd, v).copy()
    assert qp.active
    # the acceleration the QP realised, by the model's forward dynamics
    a = BIPED.forward_dynamics(q, qd, u, mode)
    gr = BIPED.ground_reaction(q, qd, a, mode)
    p = BIPED.params
    fx, n = gr.force
    assert n >= lim.normal_min - 1e-6
    assert abs(fx) <= lim.mu * n + 1e-6
    assert -p.foot_heel + lim.cop_margin - 1e-9 <= gr.cop <= p.foot_toe - lim.cop_margin + 1e-9
    # optimality certificate, independent of the QP's own rows: the constraint gradients by
    # central differences of the plain inverse dynamics; KKT: W δ = Σ λ_i ∇g_i with λ >= 0
    # on the active constraints (convex problem: KKT <=> optimal).
    w = ContactQP._perm(lim.weights, mode)
    delta = a - v

    def g(d):
        dyn.inverse_dynamics(mode, q, qd, v + d, wrench=True)
        return np.array(qp.margins(dyn.wrench))

    g0 = g(delta)
    active = np.flatnonzero(g0 < 1e-6 * BIPED.total_mass * BIPED.params.gravity)
    assert active.size >= 1
    grads = np.zeros((5, 5))
    for i in range(5):
        e = np.zeros(5)
        e[i] = 1e-4
        grads[:, i] = (g(delta + e) - g(delta - e)) / 2e-4
    lam, res = nnls(grads[active].T, w * delta)
    assert res <= 1e-6 * np.linalg.norm(w * delta)
    assert np.all(lam >= 0.0)


def test_qp_is_not_solved_when_the_plain_inverse_dynamics_is_admissible():
    dyn = StanceDynamics(BIPED)
    qp = ContactQP(dyn)
    q = np.array([0.05, 0.1, 0.3, 0.2, 0.5])
    u = qp.input("L", q, np.zeros(5), np.zeros(5)).copy()
    assert not qp.active and qp.solves == 0 and qp.calls == 1
    exact = BIPED.inverse_dynamics(q, np.zeros(5), np.zeros(5), "L")
    np.testing.assert_allclose(u, exact, atol=1e-12)


def test_contact_limits_reject_bad_values_naming_the_field():
    with pytest.raises(ValueError, match="ContactLimits.mu"):
        ContactLimits(mu=0.0)
    with pytest.raises(ValueError, match="ContactLimits.cop_margin"):
        ContactLimits(cop_margin=0.2)
    with pytest.raises(ValueError, match="ContactLimits.weights"):
        ContactLimits(weights=(1.0, 1.0, 1.0, 1.0, -1.0))
    with pytest.raises(ValueError, match="ContactLimits.normal_min"):
        ContactLimits(normal_min=float("nan"))


# ---------------------------------------------------------------------------- protocol
def test_graph_controller_implements_the_protocol():
    from gbmpc.graph import GraphSpec, build_graph

    graph = build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper.toml"), BIPED)
    for law in ("paper", "qp", "mpc"):
        assert isinstance(GraphController(graph, BIPED, "slow", law), Controller)


def test_cli_offers_exactly_the_controllers_laws():
    from gbmpc import cli
    from gbmpc.controller import LAWS

    assert cli.LAWS == LAWS
