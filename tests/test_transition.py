"""Tests of gbmpc.transition: the cubic (10), its costs, mode invariance and the III-F law.

Tolerances: cubic end states 1e-12 (absolute, angles of order 1); closed form of J̃* vs
quadrature of eq. (8) 1e-9 relative; exact cost vs dense trapezoid 1e-6 relative; real-time
law q̈ = v* 1e-10 absolute.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import brentq

import oracle
from gbmpc.model import MIRROR_U, Biped, mirror
from gbmpc.transition import (
    cubic,
    exact_cost,
    hermite_coefficients,
    midpoint_cost,
    mode_invariance,
    realtime_input,
    swing_height_derivatives,
)

BIPED = Biped()


def biped():
    return BIPED


def random_posture_L(rng, n):
    """Mode-L postures (left ankle clearly lower): stance knee slightly bent, swing knee bent."""
    q = np.empty((n, 5))
    q[:, 0] = rng.uniform(-0.15, 0.15, n)
    q[:, 1] = rng.uniform(-0.4, 0.4, n)
    q[:, 2] = rng.uniform(-0.4, 0.5, n)
    q[:, 3] = rng.uniform(0.0, 0.3, n)
    q[:, 4] = rng.uniform(0.4, 1.2, n)
    return q


def random_edges(rng, k, vel=0.6):
    x0 = np.hstack([random_posture_L(rng, k), rng.normal(0.0, vel, (k, 5))])
    x1 = np.hstack([random_posture_L(rng, k), rng.normal(0.0, vel, (k, 5))])
    h = rng.uniform(0.15, 0.6, k)
    return x0, x1, h


def random_R(rng):
    A = rng.normal(size=(6, 6))
    return A @ A.T / 6.0 + 0.5 * np.eye(6)


def on_switching_surface(rng, forward: bool):
    """A mode-L posture with both ankles at the same height (swing ahead if ``forward``)."""
    b = biped()
    while True:
        q = np.array(
            [
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.3, 0.3),
                0.0,
                rng.uniform(0.15, 0.35),
                rng.uniform(0.0, 0.1),
            ]
        )

        def g(s, q=q):
            qq = q.copy()
            qq[2] = s
            return float(b.swing_ankle_height(qq, "L"))

        # the swing ankle is lowest near phi_thigh = knee / 2; search away from it
        s_low = q[0] + 0.5 * q[4]
        if g(s_low) >= 0:
            continue
        s_hi = s_low + 1.2 if forward else s_low - 1.2
        if g(s_hi) <= 0:
            continue
        q[2] = brentq(g, s_low, s_hi, xtol=1e-15, rtol=1e-15)
        return q


def with_slope(q, qd, slope):
    """Adjust qd minimally so the swing height has time derivative ``slope`` [m/s]."""
    J_l, J_r = biped().ankle_jacobians(q)
    d = J_r[1] - J_l[1]
    return qd + (slope - d @ qd) / (d @ d) * d


# ---------------------------------------------------------------------------- the cubic
finite = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    arrays(float, 10, elements=finite),
    arrays(float, 10, elements=finite),
    st.floats(0.05, 2.0),
)
def test_cubic_hits_end_states_and_v_is_linear(x0, x1, h):
    q, qd, v = cubic(x0, x1, h, np.array([0.0, h]))
    np.testing.assert_allclose(q[0], x0[:5], rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd[0], x0[5:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(q[1], x1[:5], rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd[1], x1[5:], rtol=0, atol=1e-12)
    t = np.linspace(0.0, h, 7)
    _, _, v = cubic(x0, x1, h, t)
    lin = v[0] + (v[-1] - v[0]) * (t / h)[:, None]
    scale = 1.0 + np.max(np.abs(v))
    np.testing.assert_allclose(v, lin, rtol=0, atol=1e-12 * scale)


def test_cubic_derivatives_and_paper_matrix():
    rng = np.random.default_rng(1)
    x0, x1, h = random_edges(rng, 4)
    A = hermite_coefficients(x0, x1, h)
    # the paper's matrix of eq. (10)
    for i in range(4):
        hk = h[i]
        P = np.array(
            [
                [1, 0, -3 / hk**2, 2 / hk**3],
                [0, 1, -2 / hk, 1 / hk**2],
                [0, 0, 3 / hk**2, -2 / hk**3],
                [0, 0, -1 / hk, 1 / hk**2],
            ]
        )
        Q = np.column_stack([x0[i, :5], x0[i, 5:], x1[i, :5], x1[i, 5:]])
        np.testing.assert_allclose((Q @ P).T, A[i], rtol=1e-13, atol=1e-12)
    t = rng.uniform(0, 1, (4, 3)) * h[:, None]
    eps = 1e-6
    q, qd, v = cubic(x0, x1, h, t)
    qp, qdp, _ = cubic(x0, x1, h, t + eps)
    qm, qdm, _ = cubic(x0, x1, h, t - eps)
    np.testing.assert_allclose(qd, (qp - qm) / (2 * eps), atol=1e-7)
    np.testing.assert_allclose(v, (qdp - qdm) / (2 * eps), atol=1e-6)


def test_cubic_shapes():
    rng = np.random.default_rng(2)
    x0, x1, h = random_edges(rng, 3)
    assert cubic(x0[0], x1[0], h[0], 0.1)[0].shape == (5,)
    assert cubic(x0[0], x1[0], h[0], [0.1, 0.2])[0].shape == (2, 5)
    assert cubic(x0, x1, h, 0.1)[0].shape == (3, 5)
    assert cubic(x0, x1, h, [0.1, 0.2])[0].shape == (3, 2, 5)
    assert cubic(x0, x1, h, np.zeros((3, 4)))[0].shape == (3, 4, 5)
    assert cubic(x0, x1[0], 0.3, 0.1)[0].shape == (3, 5)
    assert hermite_coefficients(x0, x1, h).shape == (3, 4, 5)
    # the values, not only the shapes: every broadcast element is the independent Hermite-basis
    # cubic of its own edge (tests/oracle.py), and the coefficients reproduce it as a polynomial
    ts = np.array([[0.0, 0.05, 0.1, 0.2], [0.03, 0.1, 0.15, 0.25], [0.01, 0.02, 0.2, 0.3]])
    ts = ts * (h[:, None] / 0.3)
    q_b, qd_b, v_b = cubic(x0, x1, h, ts)
    A = hermite_coefficients(x0, x1, h)
    for i in range(3):
        for j in range(4):
            ref = oracle.hermite(x0[i], x1[i], h[i], ts[i, j])
            for got, want in zip((q_b[i, j], qd_b[i, j], v_b[i, j]), ref, strict=True):
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
            powers = ts[i, j] ** np.arange(4)
            np.testing.assert_allclose(powers @ A[i], ref[0], rtol=1e-12, atol=1e-12)
        # the same edge alone gives the same numbers as inside the batch
        np.testing.assert_allclose(cubic(x0[i], x1[i], h[i], ts[i])[0], q_b[i], atol=1e-15)
    # one shared end state and h broadcast against the batch
    q_s = cubic(x0, x1[0], 0.3, 0.1)[0]
    for i in range(3):
        np.testing.assert_allclose(q_s[i], oracle.hermite(x0[i], x1[0], 0.3, 0.1)[0], atol=1e-12)


# ---------------------------------------------------------------------------- costs
def eq8_quadrature(b, x0, x1, h, mode, R, nodes=20, delta=None):
    """∫ ||B^-1 (M(q̄) v(t) + h(q̄, q̄̇))||²_R̂ dt by Gauss–Legendre (single-state Pinocchio)."""
    qbar = 0.5 * (x0[:5] + x1[:5])
    qdbar = 0.5 * (x0[5:] + x1[5:])
    M = b.mass_matrix(qbar, mode)
    hb = b.bias(qbar, qdbar, mode)
    Binv = np.linalg.inv(b.B(mode))
    ui = b.input_indices(mode)
    Rh = R[np.ix_(ui, ui)]
    xi, w = np.polynomial.legendre.leggauss(nodes)
    t = 0.5 * h * (xi + 1)
    _, _, v = cubic(x0, x1, h, t)
    if delta is not None:
        v = v + delta(t)
    u = (v @ M.T + hb) @ Binv.T
    return 0.5 * h * np.sum(w * np.einsum("ni,ij,nj->n", u, Rh, u))


@pytest.mark.parametrize("mode", ["L", "R"])
def test_midpoint_closed_form_equals_quadrature_of_eq8(mode):
    rng = np.random.default_rng(3)
    b = biped()
    x0, x1, h = random_edges(rng, 6)
    if mode == "R":
        x0, x1 = mirror(x0), mirror(x1)
    R = random_R(rng)
    J = midpoint_cost(b, x0, x1, h, mode, R=R)
    ref = np.array([eq8_quadrature(b, x0[i], x1[i], h[i], mode, R) for i in range(6)])
    np.testing.assert_allclose(J, ref, rtol=1e-9)
    # single edge gives a scalar equal to the batch entry
    assert np.isclose(midpoint_cost(b, x0[0], x1[0], h[0], mode, R=R), J[0], rtol=1e-14)


def test_cubic_minimises_eq8_among_admissible_perturbations():
    rng = np.random.default_rng(4)
    b = biped()
    x0, x1, h = random_edges(rng, 3)
    R = random_R(rng)
    for i in range(3):
        hk = h[i]
        best = eq8_quadrature(b, x0[i], x1[i], hk, "L", R)
        assert np.isclose(best, midpoint_cost(b, x0[i], x1[i], hk, "L", R=R), rtol=1e-9)
        for _ in range(5):
            r = rng.normal(size=5)
            for scale in (1e-3, 1.0, 30.0):

                def dd(t, r=r, hk=hk, scale=scale):
                    # d²/dt² of t²(h−t)²: 2(h−t)² − 8t(h−t) + 2t²
                    s = 2 * (hk - t) ** 2 - 8 * t * (hk - t) + 2 * t**2
                    return scale * s[:, None] * r[None, :] / hk**2

                worse = eq8_quadrature(b, x0[i], x1[i], hk, "L", R, delta=dd)
                assert worse > best


def test_mixed_modes_and_mirror_symmetry_of_costs():
    rng = np.random.default_rng(5)
    b = biped()
    x0, x1, h = random_edges(rng, 6)
    R = random_R(rng)
    RC = MIRROR_U @ R @ MIRROR_U
    JL = midpoint_cost(b, x0, x1, h, "L", R=R)
    JR = midpoint_cost(b, mirror(x0), mirror(x1), h, "R", R=RC)
    np.testing.assert_allclose(JR, JL, rtol=1e-10)
    EL = exact_cost(b, x0, x1, h, "L", R=R)
    ER = exact_cost(b, mirror(x0), mirror(x1), h, "R", R=RC)
    np.testing.assert_allclose(ER, EL, rtol=1e-10)
    modes = np.array(["L", "R", "L", "R", "R", "L"])
    xa = np.where((modes == "R")[:, None], mirror(x0), x0)
    xb = np.where((modes == "R")[:, None], mirror(x1), x1)
    np.testing.assert_allclose(midpoint_cost(b, xa, xb, h, modes), midpoint_cost(b, x0, x1, h, "L"))
    np.testing.assert_allclose(exact_cost(b, xa, xb, h, modes), exact_cost(b, x0, x1, h, "L"))


def test_exact_cost_converges_with_nodes():
    rng = np.random.default_rng(6)
    b = biped()
    x0, x1, h = random_edges(rng, 8)
    E = {n: exact_cost(b, x0, x1, h, "L", nodes=n) for n in (4, 8, 16, 32)}
    d48 = np.abs(E[4] - E[32]) / E[32]
    d816 = np.abs(E[8] - E[32]) / E[32]
    d1632 = np.abs(E[16] - E[32]) / E[32]
    assert np.all(d816 <= d48 + 1e-15)
    assert np.all(d1632 <= d816 + 1e-15)
    assert np.max(d1632) < 1e-10
    assert np.max(d816) < 1e-4


def test_exact_cost_matches_dense_trapezoid_of_single_state_inverse_dynamics():
    rng = np.random.default_rng(7)
    b = biped()
    x0, x1, h = random_edges(rng, 2)
    R = random_R(rng)
    for i, mode in ((0, "L"), (1, "R")):
        a, c = (x0[i], x1[i]) if mode == "L" else (mirror(x0[i]), mirror(x1[i]))
        t = np.linspace(0.0, h[i], 4001)
        q, qd, v = cubic(a, c, h[i], t)
        u = np.array([b.inverse_dynamics(q[j], qd[j], v[j], mode) for j in range(t.size)])
        f = np.einsum("ni,ij,nj->n", u, R, u)
        ref = np.trapezoid(f, t)
        got = exact_cost(b, a, c, h[i], mode, R=R, nodes=32)
        assert abs(got - ref) <= 1e-6 * ref


def test_exact_equals_midpoint_at_a_constant_state(capsys):
    rng = np.random.default_rng(8)
    b = biped()
    q = random_posture_L(rng, 3)
    x = np.hstack([q, np.zeros((3, 5))])
    h = np.array([0.2, 0.5, 1.3])
    R = random_R(rng)
    J = midpoint_cost(b, x, x, h, "L", R=R)
    E = exact_cost(b, x, x, h, "L", R=R)
    ui = b.input_indices("L")
    Rh = R[np.ix_(ui, ui)]
    ref = []
    for i in range(3):
        ubar = np.linalg.solve(b.B("L"), b.bias(q[i], np.zeros(5), "L"))
        ref.append(h[i] * ubar @ Rh @ ubar)
    np.testing.assert_allclose(J, ref, rtol=1e-10)
    np.testing.assert_allclose(E, ref, rtol=1e-10)
    # How far they differ on moving edges (reported, not asserted).
    x0, x1, hh = random_edges(rng, 3)
    ratio = exact_cost(b, x0, x1, hh, "L") / midpoint_cost(b, x0, x1, hh, "L")
    with capsys.disabled():
        print(f"\n[exact/midpoint on 3 random moving edges: {np.round(ratio, 3)}]")


# ---------------------------------------------------------------------------- mode invariance
def brute_force(b, x0, x1, h, pre, n=20000, tol=1e-9):
    """Reference verdict by dense sampling; returns ok and the interior min minus threshold."""
    k = h.shape[0]
    t = np.linspace(0.0, 1.0, n + 1)[None, :] * h[:, None]
    t[:, -1] = h
    q, _, _ = cubic(x0, x1, h, t)
    g = b.swing_ankle_height(q.reshape(-1, 5), "L").reshape(k, n + 1)
    gs, ge = g[:, 0], g[:, -1]
    J_l, J_r = b.ankle_jacobians(x0[:, :5])
    ds = np.einsum("kj,kj->k", J_r[:, 1] - J_l[:, 1], x0[:, 5:])
    J_l, J_r = b.ankle_jacobians(x1[:, :5])
    de = np.einsum("kj,kj->k", J_r[:, 1] - J_l[:, 1], x1[:, 5:])
    st_touch = np.abs(gs) <= tol
    en_touch = pre & (np.abs(ge) <= tol)
    c = np.minimum(0.0, np.minimum(np.where(st_touch, gs, 0), np.where(en_touch, ge, 0)))
    ok = gs >= -tol
    ok &= ~(st_touch & (ds < 0))
    ok &= np.where(pre, en_touch & (de < 0), ge > tol)
    margin = g[:, 1:-1].min(axis=1) - c
    ok &= margin > 0
    return ok, margin


def test_swing_height_derivatives_match_finite_differences():
    rng = np.random.default_rng(9)
    b = biped()
    x0, x1, h = random_edges(rng, 5)
    t = rng.uniform(0.1, 0.9, (5, 3)) * h[:, None]
    g, g1, g2 = swing_height_derivatives(b, x0, x1, h, "L", t)
    q, _, _ = cubic(x0, x1, h, t)
    np.testing.assert_allclose(g, b.swing_ankle_height(q.reshape(-1, 5), "L").reshape(5, 3))
    eps = 1e-5
    gp, g1p, _ = swing_height_derivatives(b, x0, x1, h, "L", t + eps)
    gm, g1m, _ = swing_height_derivatives(b, x0, x1, h, "L", t - eps)
    np.testing.assert_allclose(g1, (gp - gm) / (2 * eps), atol=1e-8)
    np.testing.assert_allclose(g2, (g1p - g1m) / (2 * eps), atol=1e-7)
    gR = swing_height_derivatives(b, mirror(x0), mirror(x1), h, "R", t)
    for a, c in zip(gR, (g, g1, g2), strict=True):
        np.testing.assert_allclose(a, c, atol=1e-12)


def make_invariance_edges(rng):
    """Random free edges, edges into a pre-impact waypoint, and post-impact swings."""
    b = biped()
    x0, x1, h = random_edges(rng, 60, vel=0.8)
    pre = np.zeros(60, dtype=bool)
    # into a pre-impact waypoint, from a random posture
    A0, A1, hA = random_edges(rng, 30, vel=0.5)
    for i in range(30):
        q = on_switching_surface(rng, forward=True)
        A1[i, :5] = q
        A1[i, 5:] = with_slope(q, A1[i, 5:], -rng.uniform(0.05, 0.6))
    # whole swings: post-impact start (foot behind, lifting) to a pre-impact end
    B0, B1, hB = random_edges(rng, 30, vel=0.5)
    for i in range(30):
        q = on_switching_surface(rng, forward=False)
        B0[i, :5] = q
        B0[i, 9] = rng.uniform(3.0, 8.0)  # the swing knee flexes, then extends
        B0[i, 5:] = with_slope(q, B0[i, 5:], rng.uniform(0.05, 0.6))
        q = on_switching_surface(rng, forward=True)
        B1[i, :5] = q
        B1[i, 9] = -rng.uniform(3.0, 8.0)
        B1[i, 5:] = with_slope(q, B1[i, 5:], -rng.uniform(0.05, 0.6))
    hB = rng.uniform(0.3, 0.8, 30)
    x0 = np.vstack([x0, A0, B0])
    x1 = np.vstack([x1, A1, B1])
    h = np.concatenate([h, hA, hB])
    pre = np.concatenate([pre, np.ones(60, dtype=bool)])
    assert np.all(np.abs(b.swing_ankle_height(B0[:, :5], "L")) < 1e-12)
    return x0, x1, h, pre


def test_mode_invariance_agrees_with_brute_force():
    rng = np.random.default_rng(10)
    b = biped()
    x0, x1, h, pre = make_invariance_edges(rng)
    res = mode_invariance(b, x0, x1, h, "L", pre_impact_end=pre)
    ok_ref, margin = brute_force(b, x0, x1, h, pre)
    clear = np.abs(margin) > 1e-9
    assert clear.sum() >= 0.9 * clear.size
    np.testing.assert_array_equal(res.ok[clear], ok_ref[clear])
    # both verdicts occur, including on the whole-swing edges
    assert res.ok.any() and (~res.ok).any()
    assert res.ok[90:].any()
    assert np.all(res.reason[res.ok] == "")
    assert np.all(res.reason[~res.ok] != "")
    # min_height: the smallest interior local minimum or non-touching endpoint value; compare
    # with the discrete local minima of 20000 samples (which lie above the true ones by at
    # most max|g''| dt^2 / 8 < 1e-9 m)
    t = np.linspace(0, 1, 20001)[None, :] * h[:, None]
    q, _, _ = cubic(x0, x1, h, t)
    g = b.swing_ankle_height(q.reshape(-1, 5), "L").reshape(h.size, -1)
    inner = g[:, 1:-1]
    is_min = (inner <= g[:, :-2]) & (inner <= g[:, 2:])
    ref = np.where(is_min, inner, np.inf).min(axis=1)
    touch0 = np.abs(res.height_start) <= 1e-9
    touch1 = pre & (np.abs(res.height_end) <= 1e-9)
    ref = np.minimum(ref, np.where(touch0, np.inf, g[:, 0]))
    ref = np.minimum(ref, np.where(touch1, np.inf, g[:, -1]))
    np.testing.assert_array_equal(np.isfinite(res.min_height), np.isfinite(ref))
    fin = np.isfinite(ref)
    assert np.all(res.min_height[fin] <= ref[fin] + 1e-12)
    assert np.all(res.min_height[fin] >= ref[fin] - 1e-9)
    # mirror: the same edges in mode R
    resR = mode_invariance(b, mirror(x0), mirror(x1), h, "R", pre_impact_end=pre)
    np.testing.assert_array_equal(resR.ok, res.ok)
    np.testing.assert_allclose(resR.min_height, res.min_height, atol=1e-12)


def narrow_dip_edge():
    """Straight swing leg passing a slightly bent stance leg: a dip ~1e-3 h wide at t≈0.45 h."""
    q0 = np.array([0.0, 0.0, -0.5, 0.02, 0.0])
    q1 = np.array([0.0, 0.0, 0.6, 0.02, 0.0])
    qd = np.array([0.0, 0.0, 1.1, 0.0, 0.0])
    return np.concatenate([q0, qd]), np.concatenate([q1, qd]), 1.0


def test_verdict_only_certificates_agree_with_brute_force_and_mirror():
    """mode_invariance_ok and its unchecked run-time form against dense sampling (mode L),
    and mode R on the mirrored edges gives the same verdicts (the robot is symmetric)."""
    from gbmpc.model import mirror
    from gbmpc.transition import mode_invariance_ok, mode_invariance_ok_unchecked

    rng = np.random.default_rng(12)
    b = biped()
    x0, x1, h, pre = make_invariance_edges(rng)
    ok_ref, margin = brute_force(b, x0, x1, h, pre)
    clear = np.abs(margin) > 1e-9
    assert clear.sum() >= 0.9 * clear.size
    for samples in (8, 16):
        ok = mode_invariance_ok(b, x0, x1, h, "L", pre_impact_end=pre, samples=samples)
        fast = mode_invariance_ok_unchecked(b, x0, x1, h, "L", pre, samples=samples)
        np.testing.assert_array_equal(ok[clear], ok_ref[clear])
        np.testing.assert_array_equal(fast[clear], ok_ref[clear])
        fast_r = mode_invariance_ok_unchecked(b, mirror(x0), mirror(x1), h, "R", pre, samples)
        np.testing.assert_array_equal(fast_r[clear], ok_ref[clear])
    assert ok_ref[clear].any() and (~ok_ref[clear]).any()


def test_mode_invariance_catches_a_dip_between_the_samples():
    b = biped()
    x0, x1, h = narrow_dip_edge()
    n = 16
    q, _, _ = cubic(x0, x1, h, np.linspace(0, h, n + 1))
    coarse = b.swing_ankle_height(q, "L")
    assert np.all(coarse > 0), "the dip must lie between the coarse samples"
    res = mode_invariance(b, x0, x1, h, "L", samples=n)
    assert not res.ok[0]
    assert "interior" in res.reason[0]
    # the true minimum: crossing at hip_r = 0, t = 0.5 / 1.1
    assert abs(res.t_min[0] - 0.5 / 1.1) < 1e-6
    assert res.min_height[0] == pytest.approx(-0.4 * (1 - np.cos(0.02)), rel=1e-6)
    # with the stance knee straight the swing ankle only grazes the ground: must fail too
    x0s, x1s = x0.copy(), x1.copy()
    x0s[3] = x1s[3] = 0.0
    assert not mode_invariance(b, x0s, x1s, h, "L", samples=n).ok[0]
    # with the swing knee a little bent it clears the ground: must pass
    x0c, x1c = x0.copy(), x1.copy()
    x0c[4] = x1c[4] = 0.1
    res = mode_invariance(b, x0c, x1c, h, "L", samples=n)
    assert res.ok[0], res.reason[0]


def test_mode_invariance_endpoint_rules():
    rng = np.random.default_rng(11)
    b = biped()
    q = on_switching_surface(rng, forward=True)
    qd = with_slope(q, rng.normal(0, 0.3, 5), -0.3)
    x1 = np.concatenate([q, qd])
    x0 = np.concatenate([random_posture_L(rng, 1)[0], np.zeros(5)])
    x0[3], x0[4] = 0.05, 1.0
    # a touchdown counts only at a pre-impact end
    r_pre = mode_invariance(b, x0, x1, 0.4, "L", pre_impact_end=True)
    r_free = mode_invariance(b, x0, x1, 0.4, "L", pre_impact_end=False)
    assert not r_free.ok[0] and "non-pre-impact" in r_free.reason[0]
    # touchdown from below fails
    x1b = x1.copy()
    x1b[5:] = with_slope(q, qd, 0.3)
    r_up = mode_invariance(b, x0, x1b, 0.4, "L", pre_impact_end=True)
    assert not r_up.ok[0]
    # the pre-impact edge lands from above: by brute force on 20000 samples the swing ankle
    # stays above the ground inside (0, h) and reaches it only at t = h, so it must pass
    t_fine = np.linspace(0.0, 0.4, 20001)
    g_fine = b.swing_ankle_height(cubic(x0, x1, 0.4, t_fine)[0], "L")
    assert g_fine[1:-1].min() > 0.0 and abs(g_fine[-1]) < 1e-12
    assert r_pre.ok[0] and r_pre.reason[0] == ""
    # post-impact start must lift
    x0p = np.concatenate([on_switching_surface(rng, forward=False), np.zeros(5)])
    x0p[5:] = with_slope(x0p[:5], rng.normal(0, 0.3, 5), -0.2)
    r_sink = mode_invariance(b, x0p, x1, 0.5, "L", pre_impact_end=True)
    assert not r_sink.ok[0] and "lift" in r_sink.reason[0]
    # a start with the swing ankle below the stance ankle is the wrong mode
    r_wrong = mode_invariance(b, mirror(x0), x1, 0.5, "L", pre_impact_end=True)
    assert not r_wrong.ok[0] and "mode rule" in r_wrong.reason[0]


def test_mode_invariance_lift_off_from_rest_in_double_support():
    """g(0) = 0, g'(0) = 0: certified through g''(0) > 0 (second-order open-end bound)."""
    rng = np.random.default_rng(12)
    b = biped()
    q0 = on_switching_surface(rng, forward=False)
    x0 = np.concatenate([q0, np.zeros(5)])
    q1 = q0.copy()
    q1[4] += 0.4  # bend the swing knee: the swing ankle rises
    x1 = np.concatenate([q1, np.zeros(5)])
    g, g1, g2 = swing_height_derivatives(b, x0, x1, 0.5, "L", 0.0)
    assert abs(g) < 1e-12 and g1 == 0.0 and g2 > 0
    res = mode_invariance(b, x0, x1, 0.5, "L")
    assert res.ok[0], res.reason[0]


@pytest.mark.slow
def test_mode_invariance_many_edges_against_brute_force():
    rng = np.random.default_rng(13)
    b = biped()
    for _ in range(4):
        x0, x1, h, pre = make_invariance_edges(rng)
        res = mode_invariance(b, x0, x1, h, "L", pre_impact_end=pre, samples=8)
        ok_ref, margin = brute_force(b, x0, x1, h, pre)
        clear = np.abs(margin) > 1e-9
        np.testing.assert_array_equal(res.ok[clear], ok_ref[clear])


# ---------------------------------------------------------------------------- real time
@pytest.mark.parametrize("mode", ["L", "R"])
def test_realtime_input_gives_the_cubic_acceleration(mode):
    """realtime_input and the real-time core (fit_cubic + StanceDynamics) both make q̈ = v*."""
    from gbmpc.realtime.cubic import eval_cubic, fit_cubic
    from gbmpc.realtime.dynamics import StanceDynamics

    rng = np.random.default_rng(14)
    b = biped()
    x0, x1, h = random_edges(rng, 5)
    dyn = StanceDynamics(b)
    A = np.empty((4, 5))
    qs, qds, vs = np.zeros(5), np.zeros(5), np.zeros(5)
    for i in range(5):
        xs, xt = (x0[i], x1[i]) if mode == "L" else (mirror(x0[i]), mirror(x1[i]))
        xm = xs + rng.normal(0, 0.05, 10)  # measured start differs from the waypoint
        fit_cubic(xm, xt, h[i], A)
        for tau in rng.uniform(0, h[i], 4):
            q = xm[:5] + rng.normal(0, 0.05, 5)  # measured current state
            qd = xm[5:] + rng.normal(0, 0.2, 5)
            u = realtime_input(b, xm, xt, h[i], tau, q, qd, mode)
            _, _, v = cubic(xm, xt, h[i], tau)
            np.testing.assert_allclose(b.forward_dynamics(q, qd, u, mode), v, atol=1e-10)
            assert u[b.input_indices("R" if mode == "L" else "L")[-1]] == 0.0
            eval_cubic(A, tau, qs, qds, vs)
            uc = dyn.inverse_dynamics(mode, q, qd, vs)
            np.testing.assert_allclose(uc, u, rtol=1e-12, atol=1e-9)


# ---------------------------------------------------------------------------- bad input
def test_bad_inputs_raise_value_errors_naming_the_argument():
    b = biped()
    x = np.zeros(10)
    nan = x.copy()
    nan[3] = np.nan
    cases = [
        (lambda: cubic(np.zeros(9), x, 0.3, 0.1), "x0"),
        (lambda: cubic(x, nan, 0.3, 0.1), "x1"),
        (lambda: cubic(x, x, 0.0, 0.1), r"^h must be > 0"),
        (lambda: cubic(x, x, -1.0, 0.1), r"^h must be > 0"),
        (lambda: cubic(x, x, np.nan, 0.1), r"^h must be finite"),
        (lambda: cubic(x, x, 0.3, np.nan), r"^t must be finite"),
        (lambda: cubic(np.zeros((3, 10)), np.zeros((4, 10)), 0.3, 0.1), "batch"),
        (lambda: midpoint_cost(b, x, x, 0.3, "X"), "mode"),
        (lambda: midpoint_cost(b, np.zeros((2, 10)), x, 0.3, ["L"]), "mode"),
        (lambda: midpoint_cost(b, np.zeros((2, 10)), x, 0.3, ["L", "Q"]), "mode"),
        (lambda: midpoint_cost(b, x, x, 0.3, "L", R=np.eye(5)), r"^R must have shape \(6, 6\)"),
        (
            lambda: midpoint_cost(b, x, x, 0.3, "L", R=-np.eye(6)),
            r"^R must be positive semi-definite",
        ),
        (lambda: exact_cost(b, x, x, 0.3, "L", nodes=0), "nodes"),
        (lambda: exact_cost(b, x, x, [0.3, -0.1], "L"), r"^h must be > 0"),
        (lambda: mode_invariance(b, x, x, 0.3, "L", pre_impact_end="yes"), "pre_impact_end"),
        (lambda: mode_invariance(b, x, x, 0.3, "L", samples=1), "samples"),
        (lambda: realtime_input(b, nan, x, 0.3, 0.1, x[:5], x[5:], "L"), "x_start_measured"),
        (
            lambda: realtime_input(b, x, x, 0.3, 0.1, x[:4], x[5:], "L"),
            r"^q must have shape \(5,\)",
        ),
        (lambda: realtime_input(b, x, x, 0.3, 0.1, x[:5], x[5:], "LR"), "mode"),
        (lambda: realtime_input(b, x, x, 0.0, 0.1, x[:5], x[5:], "L"), r"^h must be > 0"),
    ]
    for fn, name in cases:
        with pytest.raises(ValueError, match=name):
            fn()
