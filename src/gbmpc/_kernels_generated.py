"""Closed-form mode-L mass matrix and bias of the planar 5-link biped.

GENERATED FILE -- DO NOT EDIT.  Regenerate with ``.venv/bin/python tools/generate_kernels.py``
(the test suite checks that this file equals a fresh regeneration).

Derived with sympy by Lagrange's equations in the paper's coordinates
``q = (theta_body, theta_hip_l, theta_hip_r, theta_knee_l, theta_knee_r)``, the left ankle a
fixed pivot at the origin (see ``tools/generate_kernels.py`` for the derivation), so that
``M_L(q) q̈ + h_L(q, q̇) = B_L u_L``.  Plain numpy, vectorised over a batch of states.

Parameter vector ``p`` (a tuple or array of floats), in this order::

    m_body, m_thigh, m_shank, l_body, l_thigh, l_shank, c_body, c_thigh, c_shank, I_body, I_thigh, I_shank, g

masses [kg], lengths [m], centre-of-mass fractions from the proximal joint (torso: from the
hip, thigh: from the hip, shank: from the knee), rotational inertias about each centre of mass
[kg m^2], gravity [m/s^2] along -y.
"""

# fmt: off
import numpy as np

__all__ = ["PARAM_NAMES", "mass_matrix_L", "bias_L"]

#: Order of the parameter vector ``p``.
PARAM_NAMES = ("m_body", "m_thigh", "m_shank", "l_body", "l_thigh", "l_shank", "c_body", "c_thigh", "c_shank", "I_body", "I_thigh", "I_shank", "g")


def mass_matrix_L(q, p):
    """M_L(q) [kg m^2]: q (k, 5) -> (k, 5, 5), symmetric (upper triangle computed once)."""
    (m_body, m_thigh, m_shank, l_body, l_thigh, l_shank, c_body, c_thigh, c_shank, I_body, I_thigh, I_shank, g,) = p
    x0 = l_thigh**2
    x1 = m_shank*x0
    x2 = c_shank**2
    x3 = l_shank**2
    x4 = m_shank*x3
    x5 = 2*x4
    x6 = c_thigh**2
    x7 = 2*m_thigh
    x8 = x0*x7
    x9 = c_thigh*m_thigh
    x10 = c_shank*x5
    x11 = m_body*x3 - x10 + x3*x7 + x5
    x12 = m_body*x0 - 2*x0*x9 + x11 + x8
    x13 = m_shank + x9
    x14 = x0*x13
    x15 = l_shank*l_thigh
    x16 = x13*x15
    x17 = x15*(c_thigh*m_thigh - m_body - m_shank - x7)
    x18 = c_shank*m_shank*x15
    x19 = c_body*l_body*m_body
    x20 = l_thigh*x19
    x21 = l_shank*x19
    x22 = I_shank + x2*x4
    x23 = I_thigh + m_thigh*x0*x6 + x1 + x22
    k0 = I_body + 2*I_shank + 2*I_thigh + c_body**2*l_body**2*m_body + 2*x1 + x12 + x2*x5 + x6*x8
    k1 = 2*x14
    k2 = 2*x16
    k3 = x10
    k4 = 2*x17
    k5 = 2*x18
    k6 = 2*x20
    k7 = 2*x21
    k8 = x12 + x23
    k9 = x14
    k10 = x16
    k11 = c_shank*x4
    k12 = x18
    k13 = x20
    k14 = x21
    k15 = x23
    k16 = x11 + x22
    k17 = x17
    k18 = x22
    q = np.asarray(q, dtype=float)
    lead = q.shape[:-1]
    q0, q1, q2, q3, q4 = np.ascontiguousarray(q.reshape(-1, 5).T)
    n = q0.shape[0]
    # absolute angles a0 = theta_body, a1 = phi_thigh_l, a2 = phi_shank_l, a3 = phi_thigh_r, a4 = phi_shank_r
    a0 = q0
    a1 = -q0 + q1
    a2 = -q0 + q1 - q3
    a3 = -q0 + q2
    a4 = -q0 + q2 - q4
    s0 = np.sin(a0)
    s1 = np.sin(a1)
    s2 = np.sin(a2)
    s3 = np.sin(a3)
    s4 = np.sin(a4)
    c0 = np.cos(a0)
    c1 = np.cos(a1)
    c2 = np.cos(a2)
    c3 = np.cos(a3)
    c4 = np.cos(a4)
    C0 = c0*c1 - s0*s1  # cos(q1)
    C1 = c1*c2 + s1*s2  # cos(q3)
    C2 = c3*c4 + s3*s4  # cos(q4)
    C3 = c1*c3 + s1*s3  # cos(q1 - q2)
    C4 = c0*c2 - s0*s2  # cos(q1 - q3)
    C5 = c2*c3 + s2*s3  # cos(-q1 + q2 + q3)
    C6 = c1*c4 + s1*s4  # cos(q1 - q2 + q4)
    C7 = c2*c4 + s2*s4  # cos(q1 - q2 - q3 + q4)
    out = np.empty((n, 5, 5))
    out[:, 0, 0] = k0 + k6 * C0 - k4 * C1 + k5 * C2 - k1 * C3 + k7 * C4 - k2 * C5 - k5 * C6 - k3 * C7
    out[:, 0, 1] = -k8 - k13 * C0 + k4 * C1 + k9 * C3 - k14 * C4 + k10 * C5 + k12 * C6 + k11 * C7
    out[:, 1, 0] = out[:, 0, 1]
    out[:, 0, 2] = -k15 - k5 * C2 + k9 * C3 + k10 * C5 + k12 * C6 + k11 * C7
    out[:, 2, 0] = out[:, 0, 2]
    out[:, 0, 3] = k16 - k17 * C1 + k14 * C4 - k10 * C5 - k11 * C7
    out[:, 3, 0] = out[:, 0, 3]
    out[:, 0, 4] = k18 + k12 * C2 - k12 * C6 - k11 * C7
    out[:, 4, 0] = out[:, 0, 4]
    out[:, 1, 1] = k8 - k4 * C1
    out[:, 1, 2] = -k9 * C3 - k10 * C5 - k12 * C6 - k11 * C7
    out[:, 2, 1] = out[:, 1, 2]
    out[:, 1, 3] = -k16 + k17 * C1
    out[:, 3, 1] = out[:, 1, 3]
    out[:, 1, 4] = k12 * C6 + k11 * C7
    out[:, 4, 1] = out[:, 1, 4]
    out[:, 2, 2] = k15 + k5 * C2
    out[:, 2, 3] = k10 * C5 + k11 * C7
    out[:, 3, 2] = out[:, 2, 3]
    out[:, 2, 4] = -k18 - k12 * C2
    out[:, 4, 2] = out[:, 2, 4]
    out[:, 3, 3] = k16
    out[:, 3, 4] = -k11 * C7
    out[:, 4, 3] = out[:, 3, 4]
    out[:, 4, 4] = k18
    return out.reshape(lead + (5, 5))


def bias_L(q, qd, p):
    """h_L(q, q̇) = Coriolis/centrifugal + gravity [N m]: (k, 5), (k, 5) -> (k, 5)."""
    (m_body, m_thigh, m_shank, l_body, l_thigh, l_shank, c_body, c_thigh, c_shank, I_body, I_thigh, I_shank, g,) = p
    x0 = c_thigh*m_thigh + m_shank
    x1 = g*l_thigh
    x2 = m_body + 2*m_thigh
    x3 = c_thigh*m_thigh - m_shank - x2
    x4 = g*l_shank
    x5 = l_shank*l_thigh
    x6 = c_shank*m_shank
    x7 = c_body*l_body*m_body
    k0 = x0*x1
    k1 = l_thigh**2*x0
    k2 = x1*x3
    k3 = x4*(c_shank*m_shank - 2*m_shank - x2)
    k4 = x0*x5
    k5 = l_shank**2*x6
    k6 = x3*x5
    k7 = x4*x6
    k8 = g*x7
    k9 = l_thigh*x7
    k10 = x5*x6
    k11 = l_shank*x7
    q = np.asarray(q, dtype=float)
    lead = q.shape[:-1]
    q0, q1, q2, q3, q4 = np.ascontiguousarray(q.reshape(-1, 5).T)
    n = q0.shape[0]
    # absolute angles a0 = theta_body, a1 = phi_thigh_l, a2 = phi_shank_l, a3 = phi_thigh_r, a4 = phi_shank_r
    a0 = q0
    a1 = -q0 + q1
    a2 = -q0 + q1 - q3
    a3 = -q0 + q2
    a4 = -q0 + q2 - q4
    s0 = np.sin(a0)
    s1 = np.sin(a1)
    s2 = np.sin(a2)
    s3 = np.sin(a3)
    s4 = np.sin(a4)
    c0 = np.cos(a0)
    c1 = np.cos(a1)
    c2 = np.cos(a2)
    c3 = np.cos(a3)
    c4 = np.cos(a4)
    S1 = c0*s1 + c1*s0  # sin(q1)
    S2 = -c1*s2 + c2*s1  # sin(q3)
    S3 = -c3*s4 + c4*s3  # sin(q4)
    S6 = -c1*s3 + c3*s1  # sin(q1 - q2)
    S7 = c0*s2 + c2*s0  # sin(q1 - q3)
    S10 = c2*s3 - c3*s2  # sin(-q1 + q2 + q3)
    S11 = -c1*s4 + c4*s1  # sin(q1 - q2 + q4)
    S12 = -c2*s4 + c4*s2  # sin(q1 - q2 - q3 + q4)
    qd = np.asarray(qd, dtype=float)
    v0, v1, v2, v3, v4 = np.ascontiguousarray(qd.reshape(-1, 5).T)
    # absolute rates r = d/dt (a0, ..., a4)
    r0 = v0
    r1 = -v0 + v1
    r2 = -v0 + v1 - v3
    r3 = -v0 + v2
    r4 = -v0 + v2 - v4
    rr_0_0 = r0 ** 2
    rr_1_1 = r1 ** 2
    rr_2_2 = r2 ** 2
    rr_3_3 = r3 ** 2
    rr_4_4 = r4 ** 2
    b0 = S1 * rr_0_0
    b1 = S10 * rr_2_2
    b2 = S10 * rr_3_3
    b3 = S11 * rr_1_1
    b4 = S11 * rr_4_4
    b5 = S12 * rr_2_2
    b6 = S12 * rr_4_4
    b7 = S2 * rr_1_1
    b8 = S2 * rr_2_2
    b9 = S3 * rr_3_3
    b10 = S3 * rr_4_4
    b11 = S6 * rr_1_1
    b12 = S6 * rr_3_3
    b13 = S7 * rr_0_0
    out = np.empty((n, 5))
    out[:, 0] = -k8 * s0 - k2 * s1 - k0 * s3 - k3 * s2 - k7 * s4 - k9 * b0 + k9 * S1 * rr_1_1 + k4 * b1 - k4 * b2 - k10 * b3 + k10 * b4 - k5 * b5 + k5 * b6 - k6 * b7 + k6 * b8 + k10 * b9 - k10 * b10 - k1 * b11 + k1 * b12 - k11 * b13 + k11 * S7 * rr_2_2
    out[:, 1] = k2 * s1 + k3 * s2 + k9 * b0 + k4 * b2 - k10 * b4 - k5 * b6 + k6 * b7 - k6 * b8 - k1 * b12 + k11 * b13
    out[:, 2] = k0 * s3 + k7 * s4 - k4 * b1 + k10 * b3 + k5 * b5 - k10 * b9 + k10 * b10 + k1 * b11
    out[:, 3] = -k3 * s2 - k4 * b2 + k5 * b6 - k6 * b7 - k11 * b13
    out[:, 4] = -k7 * s4 - k10 * b3 - k5 * b5 + k10 * b9
    return out.reshape(lead + (5,))
