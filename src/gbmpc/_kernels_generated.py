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

__all__ = ["CHUNK", "PARAM_NAMES", "mass_matrix_L", "bias_L"]

#: Order of the parameter vector ``p``.
PARAM_NAMES = ("m_body", "m_thigh", "m_shank", "l_body", "l_thigh", "l_shank", "c_body", "c_thigh", "c_shank", "I_body", "I_thigh", "I_shank", "g")

#: States per block: small enough for the cache and for a single-threaded BLAS call.
CHUNK = 2048

# absolute angles a = _A @ q: a0 = theta_body, a1 = phi_thigh_l, a2 = phi_shank_l, a3 = phi_thigh_r, a4 = phi_shank_r
_A = np.array([[1.0, 0.0, 0.0, 0.0, 0.0], [-1.0, 1.0, 0.0, 0.0, 0.0], [-1.0, 1.0, 0.0, -1.0, 0.0], [-1.0, 0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 1.0, 0.0, -1.0]])

# mass_matrix_L: rows of the table Z (a = _A @ q, the absolute angles):
#   0: 1, 1: sin(a0), 2: sin(a1), 3: sin(a2), 4: sin(a3), 5: sin(a4)
#   6: cos(a0), 7: cos(a1), 8: cos(a2), 9: cos(a3), 10: cos(a4), 11: cos(q1)
#   12: cos(q3), 13: cos(q4), 14: cos(q1 - q2), 15: cos(q1 - q3), 16: cos(-q1 + q2 + q3), 17: cos(q1 - q2 + q4)
#   18: cos(q1 - q2 - q3 + q4)
_M_L_P1 = (np.array([6, 7, 9, 7, 6, 8, 7, 8]), np.array([7, 8, 10, 9, 8, 9, 10, 10]))
_M_L_P2 = (np.array([1, 2, 4, 2, 1, 3, 2, 3]), np.array([2, 3, 5, 4, 3, 4, 5, 5]))
_M_L_SIG = np.array([[-1.0], [1.0], [1.0], [1.0], [-1.0], [1.0], [1.0], [1.0]])
_M_L_Z = np.array([0, 11, 12, 13, 14, 15, 16, 17, 18])  # Z row of each basis function
_M_L_SYM = np.array([0, 1, 2, 3, 4, 1, 5, 6, 7, 8, 2, 6, 9, 10, 11, 3, 7, 10, 12, 13, 4, 8, 11, 13, 14])  # (i, j) -> index of the upper-triangle entry

# bias_L: rows of the table Z (a = _A @ q, the absolute angles):
#   0: 1, 1: sin(a0), 2: sin(a1), 3: sin(a2), 4: sin(a3), 5: sin(a4)
#   6: cos(a0), 7: cos(a1), 8: cos(a2), 9: cos(a3), 10: cos(a4), 11: sin(q1)
#   12: sin(q3), 13: sin(q4), 14: sin(q1 - q2), 15: sin(q1 - q3), 16: sin(-q1 + q2 + q3), 17: sin(q1 - q2 + q4)
#   18: sin(q1 - q2 - q3 + q4)
_H_L_P1 = (np.array([2, 3, 5, 4, 3, 4, 5, 5]), np.array([6, 7, 9, 7, 6, 8, 7, 8]))
_H_L_P2 = (np.array([1, 2, 4, 2, 1, 3, 2, 3]), np.array([7, 8, 10, 9, 8, 9, 10, 10]))
_H_L_SIG = np.array([[1.0], [-1.0], [-1.0], [-1.0], [1.0], [-1.0], [-1.0], [-1.0]])
_H_L_Z = np.array([1, 2, 3, 4, 5, 11, 11, 12, 12, 13, 13, 14, 14, 15, 15, 16, 16, 17, 17, 18, 18])  # Z row of each basis function
_H_L_R = np.array([0, 0, 0, 0, 0, 1, 2, 2, 3, 4, 5, 2, 4, 1, 3, 3, 4, 2, 5, 3, 5])  # R row of each basis function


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
    # coefficients: upper-triangle entries (row-major) x basis functions
    K = np.array([
        [k0, k6, -k4, k5, -k1, k7, -k2, -k5, -k3],
        [-k8, -k13, k4, 0.0, k9, -k14, k10, k12, k11],
        [-k15, 0.0, 0.0, -k5, k9, 0.0, k10, k12, k11],
        [k16, 0.0, -k17, 0.0, 0.0, k14, -k10, 0.0, -k11],
        [k18, 0.0, 0.0, k12, 0.0, 0.0, 0.0, -k12, -k11],
        [k8, 0.0, -k4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, -k9, 0.0, -k10, -k12, -k11],
        [-k16, 0.0, k17, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, k12, k11],
        [k15, 0.0, 0.0, k5, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, k10, 0.0, k11],
        [-k18, 0.0, 0.0, -k12, 0.0, 0.0, 0.0, 0.0, 0.0],
        [k16, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -k11],
        [k18, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ])
    q = np.asarray(q, dtype=float)
    lead = q.shape[:-1]
    q = q.reshape(-1, 5)
    out = np.empty((q.shape[0], 25))
    for i in range(0, q.shape[0], CHUNK):
        qc = q[i:i + CHUNK]
        Z = np.empty((19, qc.shape[0]))
        Z[0] = 1.0
        a = _A @ qc.T
        np.sin(a, out=Z[1:6])
        np.cos(a, out=Z[6:11])
        P1, P2 = _M_L_P1, _M_L_P2
        Z[11:] = Z[P1[0]] * Z[P1[1]] + _M_L_SIG * (Z[P2[0]] * Z[P2[1]])
        B = Z[_M_L_Z]
        np.take(B.T @ K.T, _M_L_SYM, axis=1, out=out[i:i + CHUNK])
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
    # coefficients: entries of h x basis functions
    K = np.array([
        [-k8, -k2, -k3, -k0, -k7, -k9, k9, k6, -k6, -k10, k10, k1, -k1, -k11, k11, k4, -k4, k10, -k10, k5, -k5],
        [0.0, k2, k3, 0.0, 0.0, k9, 0.0, -k6, k6, 0.0, 0.0, 0.0, k1, k11, 0.0, 0.0, k4, 0.0, k10, 0.0, k5],
        [0.0, 0.0, 0.0, k0, k7, 0.0, 0.0, 0.0, 0.0, k10, -k10, -k1, 0.0, 0.0, 0.0, -k4, 0.0, -k10, 0.0, -k5, 0.0],
        [0.0, 0.0, -k3, 0.0, 0.0, 0.0, 0.0, k6, 0.0, 0.0, 0.0, 0.0, 0.0, -k11, 0.0, 0.0, -k4, 0.0, 0.0, 0.0, -k5],
        [0.0, 0.0, 0.0, 0.0, -k7, 0.0, 0.0, 0.0, 0.0, -k10, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, k10, 0.0, k5, 0.0],
    ])
    q = np.asarray(q, dtype=float)
    lead = q.shape[:-1]
    q = q.reshape(-1, 5)
    qd = np.asarray(qd, dtype=float).reshape(-1, 5)
    out = np.empty((q.shape[0], 5))
    for i in range(0, q.shape[0], CHUNK):
        qc = q[i:i + CHUNK]
        Z = np.empty((19, qc.shape[0]))
        Z[0] = 1.0
        a = _A @ qc.T
        np.sin(a, out=Z[1:6])
        np.cos(a, out=Z[6:11])
        P1, P2 = _H_L_P1, _H_L_P2
        Z[11:] = Z[P1[0]] * Z[P1[1]] + _H_L_SIG * (Z[P2[0]] * Z[P2[1]])
        R = np.empty((6, qc.shape[0]))
        R[0] = 1.0
        np.square(_A @ qd[i:i + CHUNK].T, out=R[1:])  # squared absolute rates
        B = Z[_H_L_Z] * R[_H_L_R]
        out[i:i + CHUNK] = B.T @ K.T
    return out.reshape(lead + (5,))
