"""An independent oracle for M_I and h_I, and physics checks of the Pinocchio model.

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

PARAMS = {
    "table1": BipedParams(),
    "odd": BipedParams(
        m_body=27.0,
        m_thigh=7.5,
        m_shank=4.5,
        l_body=0.58,
        l_thigh=0.43,
        l_shank=0.39,
        c_body=0.37,
        c_thigh=0.41,
        c_shank=0.58,
        I_body=1.1,
        I_thigh=0.09,
        I_shank=0.04,
        ankle_height=0.06,
        gravity=9.8,
    ),
}

# index of theta_hip / theta_knee of each side in q
_HIP = {"l": 1, "r": 2}
_KNEE = {"l": 3, "r": 4}


def _phi_rows(side):
    """Rows of Phi of the thigh and shank of ``side``: q_hip - q0 and that minus q_knee."""
    t = np.zeros(5)
    t[0], t[_HIP[side]] = -1.0, 1.0
    s = t.copy()
    s[_KNEE[side]] = -1.0
    return t, s


def _bodies(p: BipedParams, mode: str):
    """Each body as (mass, inertia, [(d_k, Phi_k row)], omega row), rooted at the stance ankle."""
    st, sw = ("l", "r") if mode == "L" else ("r", "l")
    t_st, s_st = _phi_rows(st)
    t_sw, s_sw = _phi_rows(sw)
    torso = np.zeros(5)
    torso[0] = -1.0  # (sin q0, cos q0) = -eps(-q0)
    Ib = p.I_body if p.I_body is not None else p.m_body * p.l_body**2 / 12
    It = p.I_thigh if p.I_thigh is not None else p.m_thigh * p.l_thigh**2 / 12
    Is = p.I_shank if p.I_shank is not None else p.m_shank * p.l_shank**2 / 12
    to_knee = [(-p.l_shank, s_st)]
    to_hip = to_knee + [(-p.l_thigh, t_st)]
    return [
        (p.m_shank, Is, [(-(1 - p.c_shank) * p.l_shank, s_st)], s_st),
        (p.m_thigh, It, to_knee + [(-(1 - p.c_thigh) * p.l_thigh, t_st)], t_st),
        (p.m_body, Ib, to_hip + [(-p.c_body * p.l_body, torso)], torso),
        (p.m_thigh, It, to_hip + [(p.c_thigh * p.l_thigh, t_sw)], t_sw),
        (p.m_shank, Is, to_hip + [(p.l_thigh, t_sw), (p.c_shank * p.l_shank, s_sw)], s_sw),
    ]


def oracle(p: BipedParams, q, qd, mode: str):
    """(M, h) of mode ``mode`` at one state, by the closed forms of the module docstring."""
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    M = np.zeros((5, 5))
    h = np.zeros(5)
    for m, inertia, segments, w in _bodies(p, mode):
        J = np.zeros((2, 5))
        acc = np.zeros(2)  # J̇_c q̇
        for d, row in segments:
            psi, dpsi = row @ q, row @ qd
            J += d * np.outer([np.cos(psi), np.sin(psi)], row)
            acc += -d * dpsi**2 * np.array([np.sin(psi), -np.cos(psi)])
        M += m * J.T @ J + inertia * np.outer(w, w)
        h += m * J.T @ acc + m * p.gravity * J[1]
    return M, h


def _random_states(seed, k):
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, (k, 5)), rng.normal(0.0, 3.0, (k, 5))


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
    phi_shank = {"l": qd[1] - qd[0] - qd[3], "r": qd[2] - qd[0] - qd[4]}
    stance = "l" if mode == "L" else "r"
    ankle = 4 if stance == "l" else 5
    return u[0] * qd[1] + u[1] * qd[2] + u[2] * qd[3] + u[3] * qd[4] - u[ankle] * phi_shank[stance]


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
