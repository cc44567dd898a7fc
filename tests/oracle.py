"""An independent oracle of the 5-link biped (docs/model.md), shared by the tests.

It shares no code with Pinocchio, the sympy generator, CasADi or MuJoCo: every point of the
robot is written, from the stance ankle, as a sum of link vectors ``d_k eps(psi_k)`` with
``eps(psi) = (sin psi, -cos psi)`` and absolute angles ``psi = Phi q`` (Phi a constant integer
matrix).  Then, exactly (d'Alembert / Lagrange),

* velocity ``J_c q̇`` with ``J_c = sum_k d_k eps'(psi_k) Phi_k``, ``eps' = (cos, sin)``;
* the velocity-product acceleration ``J̇_c q̇ = -sum_k d_k psi̇_k² eps(psi_k)``;
* ``M = sum m J_cᵀ J_c + I J_ωᵀ J_ω``, ``h = sum m J_cᵀ (J̇_c q̇) + sum m g J_c,yᵀ``
  (J_ω constant, so the rotational part adds no velocity term);
* the input matrix B from the power of each torque (hip and knee on their relative angle,
  the stance ankle on the dorsiflexion ``-phi_shank``);
* the impact on the floating model (q, r), r the old stance ankle: ``D_e Δq̇e = Eᵀ Λ``,
  ``E q̇e⁺ = 0`` with ``D_e = sum m [J_c, I]ᵀ [J_c, I] + I ωωᵀ`` and E the landing ankle's
  Jacobian, solved as one KKT system.
"""

from __future__ import annotations

import numpy as np

from gbmpc.model import BipedParams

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
    # a light, long-legged robot with a short torso (nothing like Table I)
    "long_legs": BipedParams(
        m_body=8.0,
        m_thigh=4.0,
        m_shank=2.5,
        l_body=0.3,
        l_thigh=0.55,
        l_shank=0.6,
        c_body=0.62,
        c_thigh=0.35,
        c_shank=0.45,
        I_body=0.09,
        I_thigh=0.13,
        I_shank=0.08,
        gravity=9.81,
    ),
}

# index of theta_hip / theta_knee of each side in q
_HIP = {"l": 1, "r": 2}
_KNEE = {"l": 3, "r": 4}
MIRROR_C = np.eye(5)[[0, 2, 1, 4, 3]]


def _phi_rows(side):
    """Rows of Phi of the thigh and shank of ``side``: q_hip - q0 and that minus q_knee."""
    t = np.zeros(5)
    t[0], t[_HIP[side]] = -1.0, 1.0
    s = t.copy()
    s[_KNEE[side]] = -1.0
    return t, s


def _sides(mode):
    return ("l", "r") if mode == "L" else ("r", "l")


def _inertias(p: BipedParams):
    Ib = p.I_body if p.I_body is not None else p.m_body * p.l_body**2 / 12
    It = p.I_thigh if p.I_thigh is not None else p.m_thigh * p.l_thigh**2 / 12
    Is = p.I_shank if p.I_shank is not None else p.m_shank * p.l_shank**2 / 12
    return Ib, It, Is


def bodies(p: BipedParams, mode: str):
    """Each body as (mass, inertia, [(d_k, Phi_k row)], omega row), rooted at the stance ankle."""
    st, sw = _sides(mode)
    t_st, s_st = _phi_rows(st)
    t_sw, s_sw = _phi_rows(sw)
    torso = np.zeros(5)
    torso[0] = -1.0  # (sin q0, cos q0) = -eps(-q0)
    Ib, It, Is = _inertias(p)
    to_knee = [(-p.l_shank, s_st)]
    to_hip = to_knee + [(-p.l_thigh, t_st)]
    return [
        (p.m_shank, Is, [(-(1 - p.c_shank) * p.l_shank, s_st)], s_st),
        (p.m_thigh, It, to_knee + [(-(1 - p.c_thigh) * p.l_thigh, t_st)], t_st),
        (p.m_body, Ib, to_hip + [(-p.c_body * p.l_body, torso)], torso),
        (p.m_thigh, It, to_hip + [(p.c_thigh * p.l_thigh, t_sw)], t_sw),
        (p.m_shank, Is, to_hip + [(p.l_thigh, t_sw), (p.c_shank * p.l_shank, s_sw)], s_sw),
    ]


def point_kinematics(segments, q, qd):
    """Position, Jacobian (2, 5) and J̇ q̇ of a point given as link vectors from the ankle."""
    pos, J, acc = np.zeros(2), np.zeros((2, 5)), np.zeros(2)
    for d, row in segments:
        psi, dpsi = row @ q, row @ qd
        pos += d * np.array([np.sin(psi), -np.cos(psi)])
        J += d * np.outer([np.cos(psi), np.sin(psi)], row)
        acc += -d * dpsi**2 * np.array([np.sin(psi), -np.cos(psi)])
    return pos, J, acc


def swing_ankle_segments(p: BipedParams, mode: str):
    """The swing ankle as link vectors from the stance ankle."""
    st, sw = _sides(mode)
    t_st, s_st = _phi_rows(st)
    t_sw, s_sw = _phi_rows(sw)
    return [(-p.l_shank, s_st), (-p.l_thigh, t_st), (p.l_thigh, t_sw), (p.l_shank, s_sw)]


def dynamics(p: BipedParams, q, qd, mode: str):
    """(M, h) of mode ``mode`` at one state, by the closed forms of the module docstring."""
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    M = np.zeros((5, 5))
    h = np.zeros(5)
    for m, inertia, segments, w in bodies(p, mode):
        _, J, acc = point_kinematics(segments, q, qd)
        M += m * J.T @ J + inertia * np.outer(w, w)
        h += m * J.T @ acc + m * p.gravity * J[1]
    return M, h


oracle = dynamics  # the name the first oracle tests used


def power(qd, u, mode):
    """Mechanical power of u (6,) written from the torque definitions, not from B."""
    phi_shank = {"l": qd[1] - qd[0] - qd[3], "r": qd[2] - qd[0] - qd[4]}
    stance = "l" if mode == "L" else "r"
    ankle = 4 if stance == "l" else 5
    return u[0] * qd[1] + u[1] * qd[2] + u[2] * qd[3] + u[3] * qd[4] - u[ankle] * phi_shank[stance]


def input_matrix(mode):
    """B (5, 6): generalised force of each torque, column k = power of the unit torque k."""
    return np.array([[power(e, u, mode) for u in np.eye(6)] for e in np.eye(5)])


def swing_ankle_index(mode):
    """Index in u (6,) of the swing ankle torque (zero by convention)."""
    return 5 if mode == "L" else 4


def inverse_dynamics(p: BipedParams, q, qd, v, mode):
    """u (6,) with M v + h = B u and the swing ankle torque 0."""
    M, h = dynamics(p, q, qd, mode)
    B = input_matrix(mode)
    keep = [k for k in range(6) if k != swing_ankle_index(mode)]
    u = np.zeros(6)
    u[keep] = np.linalg.solve(B[:, keep], M @ np.asarray(v, float) + h)
    return u


def floating_mass_matrix(p: BipedParams, q, mode):
    """D_e (7, 7) in (q, r), r = world position of the stance ankle of ``mode``."""
    q = np.asarray(q, float)
    D = np.zeros((7, 7))
    for m, inertia, segments, w in bodies(p, mode):
        _, J, _ = point_kinematics(segments, q, np.zeros(5))
        Je = np.hstack([J, np.eye(2)])
        we = np.r_[w, 0.0, 0.0]
        D += m * Je.T @ Je + inertia * np.outer(we, we)
    return D


def impact(p: BipedParams, q, qd_minus, kind: str):
    """(q̇⁺ (5,), Λ (2,), q̇e⁺ (7,)) of a strike: kind "LR" (right lands) or "RL"."""
    old = kind[0]
    q = np.asarray(q, float)
    D = floating_mass_matrix(p, q, old)
    _, J_sw, _ = point_kinematics(swing_ankle_segments(p, old), q, np.zeros(5))
    E = np.hstack([J_sw, np.eye(2)])
    qe_minus = np.r_[np.asarray(qd_minus, float), 0.0, 0.0]  # stance ankle at rest before
    K = np.block([[D, -E.T], [E, np.zeros((2, 2))]])
    sol = np.linalg.solve(K, np.r_[D @ qe_minus, 0.0, 0.0])
    return sol[:5], sol[7:], sol[:7]


def landing_ankle_velocity(p: BipedParams, q, qe, kind: str):
    """World velocity of the landing ankle for a floating velocity qe (7,) in (q̇, ṙ)."""
    _, J_sw, _ = point_kinematics(
        swing_ankle_segments(p, kind[0]), np.asarray(q, float), np.zeros(5)
    )
    return J_sw @ qe[:5] + qe[5:]


def angular_momentum_about_landing_ankle(p: BipedParams, q, qe, kind: str):
    """Σ (m (c - a) × ċ + I ω) about the landing ankle a, floating velocity qe (7,)."""
    old = kind[0]
    q, qe = np.asarray(q, float), np.asarray(qe, float)
    a, _, _ = point_kinematics(swing_ankle_segments(p, old), q, np.zeros(5))
    total = 0.0
    for m, inertia, segments, w in bodies(p, old):
        c, J, _ = point_kinematics(segments, q, np.zeros(5))
        vc = J @ qe[:5] + qe[5:]
        rel = c - a
        total += m * (rel[0] * vc[1] - rel[1] * vc[0]) + inertia * (w @ qe[:5])
    return total


def ankle_positions(p: BipedParams, q):
    """Hip-relative ankles (p_l, p_r) from the absolute leg angles of docs/model.md."""
    q = np.asarray(q, float)

    def e(phi):
        return np.array([np.sin(phi), -np.cos(phi)])

    out = []
    for side in ("l", "r"):
        phi_t = q[_HIP[side]] - q[0]
        phi_s = phi_t - q[_KNEE[side]]
        out.append(p.l_thigh * e(phi_t) + p.l_shank * e(phi_s))
    return out[0], out[1]


def progress(p: BipedParams, q0, q1, mode):
    """Pr^x (eq. 15): forward travel of the hip over the fixed stance ankle [m]."""
    i = 0 if mode == "L" else 1
    return ankle_positions(p, q0)[i][0] - ankle_positions(p, q1)[i][0]


def hermite(x0, x1, h, t):
    """The cubic Hermite (q, q̇, q̈) through (q0, q̇0) at 0 and (q1, q̇1) at h, by its basis."""
    q0, v0, q1, v1 = x0[:5], x0[5:], x1[:5], x1[5:]
    s = t / h
    h00, h10, h01, h11 = (
        2 * s**3 - 3 * s**2 + 1,
        s**3 - 2 * s**2 + s,
        -2 * s**3 + 3 * s**2,
        s**3 - s**2,
    )
    d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    a00, a10, a01, a11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
    q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
    qd = (d00 * q0 + d10 * h * v0 + d01 * q1 + d11 * h * v1) / h
    qdd = (a00 * q0 + a10 * h * v0 + a01 * q1 + a11 * h * v1) / h**2
    return q, qd, qdd


def exact_cost(p: BipedParams, x0, x1, h, mode, nodes=8):
    """∫ uᵀu dt along the cubic, u by the oracle's inverse dynamics, Gauss–Legendre."""
    s, w = np.polynomial.legendre.leggauss(nodes)
    total = 0.0
    for si, wi in zip(s, w, strict=True):
        t = 0.5 * h * (si + 1.0)
        q, qd, v = hermite(x0, x1, h, t)
        u = inverse_dynamics(p, q, qd, v, mode)
        total += 0.5 * h * wi * (u @ u)
    return total


def midpoint_cost(p: BipedParams, x0, x1, h, mode):
    """Eq. (8) with the state frozen at the midpoint: ∫ ||ū(t)||² dt, ū from the oracle.

    ū is linear in t, so 3 Gauss–Legendre nodes integrate ||ū||² exactly.
    """
    qbar, qdbar = 0.5 * (x0[:5] + x1[:5]), 0.5 * (x0[5:] + x1[5:])
    s, w = np.polynomial.legendre.leggauss(3)
    total = 0.0
    for si, wi in zip(s, w, strict=True):
        t = 0.5 * h * (si + 1.0)
        _, _, v = hermite(x0, x1, h, t)
        u = inverse_dynamics(p, qbar, qdbar, v, mode)
        total += 0.5 * h * wi * (u @ u)
    return total


def random_states(seed, k):
    """k seeded random states (q (k, 5) over the whole circle, q̇ (k, 5) ~ N(0, 3))."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, (k, 5)), rng.normal(0.0, 3.0, (k, 5))


def ground_reaction(p: BipedParams, q, qd, qdd, mode):
    """Stance-foot force (F_x, N) = Σ m (a_c + g ŷ) and CoP = -τ_ankle / N from the ankle.

    Newton on the whole robot (the massless foot passes the ground force to the ankle) and the
    moment balance of the massless foot about its ankle (sole at the ankle: ankle_height 0).
    """
    if p.ankle_height != 0.0:
        raise ValueError("oracle.ground_reaction assumes ankle_height = 0")
    q, qd, qdd = (np.asarray(a, float) for a in (q, qd, qdd))
    F = np.zeros(2)
    for m, _, segments, _ in bodies(p, mode):
        _, J, acc = point_kinematics(segments, q, qd)
        F += m * (J @ qdd + acc + np.array([0.0, p.gravity]))
    u = inverse_dynamics(p, q, qd, qdd, mode)
    tau = u[4] if mode == "L" else u[5]
    return F, -tau / F[1]
