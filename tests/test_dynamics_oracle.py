"""The independent oracle (tests/oracle.py) for M_I and h_I, and physics checks of Pinocchio.

The oracle shares no code with Pinocchio or with the sympy generator: every centre of mass is
written, from the stance ankle, as a sum of link vectors ``d_k eps(psi_k)`` with
``eps(psi) = (sin psi, -cos psi)`` and absolute angles ``psi = Phi q`` (Phi a constant integer
matrix).  Then, exactly (d'Alembert),

* velocity ``J_c q̇`` with ``J_c = sum_k d_k eps'(psi_k) Phi_k``, ``eps' = (cos, sin)``;
* the velocity-product acceleration ``J̇_c q̇ = -sum_k d_k psi̇_k² eps(psi_k)``;
* ``M = sum m J_cᵀ J_c + I J_ωᵀ J_ω``, ``h = sum m J_cᵀ (J̇_c q̇) + sum m g J_c,yᵀ``
  (J_ω constant, so the rotational part adds no velocity term).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gbmpc.model import MIRROR, Biped, BipedParams
from oracle import PARAMS, oracle, power, random_states

_random_states = random_states


@pytest.fixture(scope="module", params=sorted(PARAMS))
def case(request):
    p = PARAMS[request.param]
    return p, Biped(p)


@pytest.mark.parametrize("mode", ["L", "R"])
def test_oracle_matches_pinocchio(case, mode):
    p, biped = case
    q, qd = _random_states(11, 100)
    for x, y in zip(q, qd, strict=True):
        M, h = oracle(p, x, y, mode)
        np.testing.assert_allclose(biped.mass_matrix(x, mode), M, rtol=0, atol=1e-9)
        np.testing.assert_allclose(biped.bias(x, y, mode), h, rtol=0, atol=1e-9)


@pytest.mark.parametrize("mode", ["L", "R"])
def test_oracle_matches_batched_kernel(case, mode):
    p, biped = case
    q, qd = _random_states(12, 100)
    M_b, h_b = biped.mass_matrix_batch(q, mode), biped.bias_batch(q, qd, mode)
    for i, (x, y) in enumerate(zip(q, qd, strict=True)):
        M, h = oracle(p, x, y, mode)
        np.testing.assert_allclose(M_b[i], M, rtol=0, atol=1e-9)
        np.testing.assert_allclose(h_b[i], h, rtol=0, atol=1e-9)


def test_oracle_by_hand_upright():
    """Standing straight and still: no gravity torque; M_44 = I_shank + m (c l)^2 (swing shank)."""
    p = BipedParams()
    M, h = oracle(p, np.zeros(5), np.zeros(5), "L")
    np.testing.assert_allclose(h, 0.0, atol=1e-12)
    assert M[4, 4] == pytest.approx(p.m_shank * p.l_shank**2 / 12 + p.m_shank * 0.2**2)
    # theta_knee_r moves only the right shank
    assert M[4, 4] == pytest.approx(-M[2, 4] - p.m_shank * 0.2 * 0.4)


@pytest.mark.parametrize("mode", ["L", "R"])
def test_mass_matrix_symmetric_positive_definite(case, mode):
    _, biped = case
    q, _ = _random_states(13, 200)
    for M in biped.mass_matrix_batch(q, mode):
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 1e-6
    for x in q[:50]:
        M = biped.mass_matrix(x, mode)
        np.testing.assert_allclose(M, M.T, atol=1e-13)
        np.linalg.cholesky(M)


def test_mirror_symmetry(case):
    """M_R(Cq) = C M_L(q) C and h_R(Cq, Cq̇) = C h_L(q, q̇), on the separate Pinocchio models."""
    _, biped = case
    C = MIRROR
    q, qd = _random_states(14, 100)
    for x, y in zip(q, qd, strict=True):
        np.testing.assert_allclose(
            biped.mass_matrix(C @ x, "R"), C @ biped.mass_matrix(x, "L") @ C, atol=1e-12
        )
        np.testing.assert_allclose(
            biped.bias(C @ x, C @ y, "R"), C @ biped.bias(x, y, "L"), atol=1e-10
        )


def _mdot_quadratic(biped, q, qd, mode, eps=1e-3):
    """q̇ᵀ Ṁ q̇ with Ṁ = d/dt M(q + t q̇) by the 6th-order central difference."""
    w = {1: 3 / 4, 2: -3 / 20, 3: 1 / 60}
    dM = sum(
        c * (biped.mass_matrix(q + j * eps * qd, mode) - biped.mass_matrix(q - j * eps * qd, mode))
        for j, c in w.items()
    )
    return qd @ (dM / eps) @ qd


@pytest.mark.parametrize("mode", ["L", "R"])
def test_skew_symmetry_of_mdot_minus_2c(case, mode):
    """q̇ᵀ (Ṁ - 2 C) q̇ = 0, with C q̇ = h(q, q̇) - h(q, 0) (passivity of the Coriolis terms)."""
    _, biped = case
    q, qd = _random_states(15, 40)
    qd = qd / 3.0
    for x, y in zip(q, qd, strict=True):
        cq = biped.bias(x, y, mode) - biped.bias(x, np.zeros(5), mode)
        lhs = _mdot_quadratic(biped, x, y, mode)
        scale = max(1.0, abs(lhs))
        assert abs(lhs - 2.0 * y @ cq) <= 1e-8 * scale


def _power(q, qd, u, mode):
    """Mechanical power of u (6,) written from the torque definitions, not from B."""
    return power(qd, u, mode)


@pytest.mark.parametrize("mode", ["L", "R"])
def test_energy_balance_under_random_torque(case, mode):
    """d/dt E = q̇ᵀ B u along an accurate integration with random (smooth) torques."""
    p, biped = case
    rng = np.random.default_rng(16 if mode == "L" else 17)
    x0 = np.concatenate([rng.normal(0.0, 0.3, 5), rng.normal(0.0, 1.0, 5)])
    u0, u1 = rng.normal(0.0, 30.0, 6), rng.normal(0.0, 30.0, 6)
    T = 0.4

    def u_of(t):
        return u0 + (u1 - u0) * np.sin(np.pi * t / T)

    def f(t, z):
        q, qd = z[:5], z[5:10]
        u = u_of(t)
        qdd = biped.forward_dynamics(q, qd, u, mode)
        # augmented with the work done by u
        return np.concatenate([qd, qdd, [_power(q, qd, u, mode)]])

    sol = solve_ivp(
        f,
        (0.0, T),
        np.concatenate([x0, [0.0]]),
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        dense_output=False,
        t_eval=np.linspace(0.0, T, 9),
    )
    assert sol.success
    E0 = biped.total_energy(x0[:5], x0[5:], mode)  # O(100) J
    for z in sol.y.T:
        E = biped.total_energy(z[:5], z[5:10], mode)
        assert abs(E - E0 - z[10]) <= 1e-8, (E - E0, z[10])
    # the torques did real work: the check is not vacuous
    assert abs(sol.y[10, -1]) > 1e-2


@pytest.mark.parametrize("mode", ["L", "R"])
def test_forward_dynamics_agrees_with_oracle(case, mode):
    """Pinocchio's ABA with B u_I solves the oracle's M q̈ + h = B u_I; swing ankle is inert."""
    p, biped = case
    q, qd = _random_states(18, 20)
    rng = np.random.default_rng(19)
    for x, y in zip(q, qd, strict=True):
        u = rng.normal(0.0, 20.0, 6)
        qdd = biped.forward_dynamics(x, y, u, mode)
        M, h = oracle(p, x, y, mode)
        # generalised force from the power of u (B written out independently)
        Q = np.array([_power(x, e, u, mode) for e in np.eye(5)])
        np.testing.assert_allclose(M @ qdd + h, Q, atol=1e-8 * max(1.0, np.abs(Q).max()))
        swing = 5 if mode == "L" else 4
        u2 = u.copy()
        u2[swing] += 100.0
        np.testing.assert_allclose(biped.forward_dynamics(x, y, u2, mode), qdd, atol=1e-12)
