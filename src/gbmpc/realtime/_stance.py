"""Compiled (numba) stance inverse dynamics of the 1 kHz path, :class:`StanceDynamics`.

:func:`stance_input` is eq. (5) and the stance wrench of one state in one call: the input
``u = B_I⁻¹ (M_I(q) v + h_I(q, q̇))`` (6,) and ``(F_x, N, m_a)``, and (a few flops more) the
swing ankle's height over the stance ankle and its rate.  It is a scalar Newton–Euler
pass over the five links with the stance ankle a fixed pivot, in the paper's coordinates
(conventions of :mod:`gbmpc.model.kinematics` and ``tools/generate_kernels.py``):

* absolute angles ``a = A q``: ``a0 = θ_body``, ``a1 = φ_thigh,st = θ_hip,st − θ_body``,
  ``a2 = φ_shank,st = a1 − θ_knee,st`` and ``a3``, ``a4`` the same for the swing leg;
  ``e(φ) = (sin φ, −cos φ)``;
* hip ``H = −l_t e(a1) − l_s e(a2)`` (the chain seen from the ankle), torso centre
  ``H + c_b l_b (sin a0, cos a0)``, thigh centres ``H + c_t l_t e(a_thigh)``, shank centres
  ``H + l_t e(a_thigh) + c_s l_s e(a_shank)``;
* every centre ``r_k`` is a sum of terms ``c f(a_j)``; its acceleration is the sum of
  ``c (f'(a_j) ä_j + f''(a_j) ȧ_j²)``, the force on it ``f_k = m_k (r̈_k + g ŷ)``;
* the generalised force of the absolute angles is ``Q_a,j = Σ_k (∂r_k/∂a_j) · f_k + I_j ä_j``
  (``M v + h`` in those coordinates, by d'Alembert), and ``Q = Aᵀ Q_a`` in the paper's ``q``;
* ``u = P Q`` with ``P`` the mode's (6, 5) map ``B_I⁻¹`` (swing-ankle row 0), the ground force
  ``(F_x, N) = Σ_k f_k``, and ``m_a = u_ankle + a F_x`` (``a`` the ankle height), the
  definitions of :class:`~gbmpc.realtime.dynamics.StanceDynamics`.

Mode R is mode L of the mirrored state (legs swapped), its generalised force mirrored back.
Tests hold ``u`` to Pinocchio's RNEA (:meth:`gbmpc.model.Biped.inverse_dynamics`) and the
wrench to Pinocchio's centre of mass at 1e-12 (scale-aware), on random states, both modes and
other robot parameters.  Arguments are not validated (the caller's constructor did); nothing
is allocated per call but the returned tuple of three floats.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["rows_times", "stance_input"]


@njit(cache=False, nogil=True)
def stance_input(p, x, vin, V, P, T, ankle, ah, stance_left, u, w, qp):
    """u (6,) and the stance wrench of the acceleration ``V @ vin`` at the state ``x``.

    Parameters
    ----------
    p : ndarray (13,)
        Robot parameters (:data:`gbmpc.model.kernels.PARAM_NAMES`, the last one gravity).
    x : ndarray (10,)
        State (q, q̇) [rad, rad/s], paper coordinates.
    vin : ndarray (5,)
        Commanded acceleration in the coordinates that ``V`` maps to the paper's.
    V : ndarray (5, 5)
        ``v = V vin`` [rad/s²] (the identity, or ``T⁻¹`` for Pinocchio coordinates).
    P : ndarray (6, 5)
        ``u = P Q``, the mode's ``B_I⁻¹`` in the paper's coordinates.
    T : ndarray (5, 5)
        Pinocchio's coordinates of the mode, ``qp = T q`` is written (the contact QP's
        configuration).
    ankle : int
        Index of the stance-ankle torque in u.
    ah : float
        Ankle height [m].
    stance_left : bool
        Mode "L".
    u, w, qp : ndarray (6,), (3,), (5,)
        Outputs: input [N m], wrench ``(F_x [N], N [N], m_a [N m])``, ``T q``.

    Returns
    -------
    tuple of float
        ``(F_x, N, m_a, y, ẏ)``: the wrench and the swing ankle's height over the stance
        ankle [m] and its rate [m/s] (``y = l_t (cos a1 − cos a3) + l_s (cos a2 − cos a4)``,
        0 at a touchdown on level ground; the state's, whatever the acceleration).
    """
    mb, mt, ms = p[0], p[1], p[2]
    lb, lt, ls = p[3], p[4], p[5]
    cb, ct, cs = p[6], p[7], p[8]
    ib, it, is_ = p[9], p[10], p[11]
    g = p[12]
    # joint indices of the stance (st) and swing (sw) legs in q
    if stance_left:
        hs, hw, ks, kw = 1, 2, 3, 4
    else:
        hs, hw, ks, kw = 2, 1, 4, 3
    v0 = 0.0
    v1 = 0.0
    v2 = 0.0
    v3 = 0.0
    v4 = 0.0
    for j in range(5):
        v0 += V[0, j] * vin[j]
        v1 += V[hs, j] * vin[j]
        v2 += V[hw, j] * vin[j]
        v3 += V[ks, j] * vin[j]
        v4 += V[kw, j] * vin[j]
    # absolute angles, rates and accelerations
    a0, d0, e0 = x[0], x[5], v0
    a1, d1, e1 = x[hs] - x[0], x[5 + hs] - x[5], v1 - v0
    a2, d2, e2 = a1 - x[ks], d1 - x[5 + ks], e1 - v3
    a3, d3, e3 = x[hw] - x[0], x[5 + hw] - x[5], v2 - v0
    a4, d4, e4 = a3 - x[kw], d3 - x[5 + kw], e3 - v4
    s0, c0 = math.sin(a0), math.cos(a0)
    s1, c1 = math.sin(a1), math.cos(a1)
    s2, c2 = math.sin(a2), math.cos(a2)
    s3, c3 = math.sin(a3), math.cos(a3)
    s4, c4 = math.sin(a4), math.cos(a4)
    # e(φ) = (s, −c), e' = n = (c, s), e'' = −e; torso t = (s0, c0), t' = (c0, −s0), t'' = −t
    # D_j = f'(a_j) ä_j + f''(a_j) ȧ_j²
    D0x, D0y = c0 * e0 - s0 * d0 * d0, -s0 * e0 - c0 * d0 * d0
    D1x, D1y = c1 * e1 - s1 * d1 * d1, s1 * e1 + c1 * d1 * d1
    D2x, D2y = c2 * e2 - s2 * d2 * d2, s2 * e2 + c2 * d2 * d2
    D3x, D3y = c3 * e3 - s3 * d3 * d3, s3 * e3 + c3 * d3 * d3
    D4x, D4y = c4 * e4 - s4 * d4 * d4, s4 * e4 + c4 * d4 * d4
    # hip and centre accelerations
    hx, hy = -lt * D1x - ls * D2x, -lt * D1y - ls * D2y
    # forces f_k = m_k (r̈_k + g ŷ): torso, stance thigh, stance shank, swing thigh, swing shank
    fbx, fby = mb * (hx + cb * lb * D0x), mb * (hy + cb * lb * D0y + g)
    f1x, f1y = mt * (hx + ct * lt * D1x), mt * (hy + ct * lt * D1y + g)
    f2x, f2y = ms * (hx + lt * D1x + cs * ls * D2x), ms * (hy + lt * D1y + cs * ls * D2y + g)
    f3x, f3y = mt * (hx + ct * lt * D3x), mt * (hy + ct * lt * D3y + g)
    f4x, f4y = ms * (hx + lt * D3x + cs * ls * D4x), ms * (hy + lt * D3y + cs * ls * D4y + g)
    # generalised forces of the absolute angles: Q_a,j = Σ_k ∂r_k/∂a_j · f_k + I_j ä_j
    q0 = cb * lb * (c0 * fbx - s0 * fby) + ib * e0
    gx, gy = fbx + f3x + f4x, fby + f3y + f4y  # the links that move with the hip only
    q1 = (c1 * (-lt * gx + (ct - 1.0) * lt * f1x) + s1 * (-lt * gy + (ct - 1.0) * lt * f1y)) + (
        it * e1
    )
    q2 = c2 * (-ls * (gx + f1x) + (cs - 1.0) * ls * f2x) + s2 * (
        -ls * (gy + f1y) + (cs - 1.0) * ls * f2y
    )
    q2 += is_ * e2
    q3 = c3 * (ct * lt * f3x + lt * f4x) + s3 * (ct * lt * f3y + lt * f4y) + it * e3
    q4 = cs * ls * (c4 * f4x + s4 * f4y) + is_ * e4
    # Q = Aᵀ Q_a in the paper's q (stance/swing joints back to their indices)
    Q0 = q0 - q1 - q2 - q3 - q4
    Qhs, Qhw, Qks, Qkw = q1 + q2, q3 + q4, -q2, -q4
    for i in range(6):
        ui = P[i, 0] * Q0
        ui += P[i, hs] * Qhs
        ui += P[i, hw] * Qhw
        ui += P[i, ks] * Qks
        ui += P[i, kw] * Qkw
        u[i] = ui
    for i in range(5):
        acc = 0.0
        for j in range(5):
            acc += T[i, j] * x[j]
        qp[i] = acc
    fx = fbx + f1x + f2x + f3x + f4x
    fn = fby + f1y + f2y + f3y + f4y
    ma = u[ankle] + ah * fx
    w[0] = fx
    w[1] = fn
    w[2] = ma
    y = lt * (c1 - c3) + ls * (c2 - c4)
    yd = -lt * s1 * d1 - ls * s2 * d2 + lt * s3 * d3 + ls * s4 * d4
    return fx, fn, ma, y, yd


@njit(cache=False, nogil=True)
def rows_times(R, M, out):
    """``out = R M`` for C-contiguous float (k, 5) ``R``, (5, 5) ``M``, (k, 5) ``out``.

    Each entry summed in the order j = 0..4 (that of the dgemm of numpy's OpenBLAS on
    this project's machines); no BLAS call: a small product inside a 1 kHz tick whose code
    is cold (a decision tick) costs ~7 µs through ``np.dot``, ~1 µs here.
    """
    for i in range(R.shape[0]):
        for k in range(M.shape[1]):
            acc = 0.0
            for j in range(M.shape[0]):
                acc += R[i, j] * M[j, k]
            out[i, k] = acc
