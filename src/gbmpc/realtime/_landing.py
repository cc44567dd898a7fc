"""Compiled (numba) landing-ankle torque of :class:`gbmpc.realtime.landing.LandingPreload`.

One call from the measured state before a touchdown to the torque, no Python or BLAS in
between (the Pinocchio path it replaces cost ~0.3 ms on the cold ticks where it runs):

* **maps of the new stance** at ``q``: :func:`gbmpc.realtime._stance.stance_input` with
  ``q̇ = 0`` and gravity 0 is linear in the acceleration, so its value at ``v = e_j`` is
  column j of the input map ``D = P M`` (6, 5) and of the wrench map ``G`` (3, 5); the rows
  ``(F_x, N)`` of ``G`` are ``m J_com``;
* **impact** (rigid, perfectly inelastic, the landing ankle pinned after it, the other foot
  free: the model of :meth:`gbmpc.model.Biped.impact`): projected on the new stance's
  coordinates the impulse drops out and the generalised momentum is kept,
  ``M q̇⁺ = M q̇⁻ + (m J_com)ᵀ V_a``, with ``V_a`` the landing ankle's velocity before the
  touchdown (the old stance's kinematics; every centre of mass moves with the new ankle plus
  ``J_k q̇``), so ``q̇⁺ = q̇⁻ + D_I⁻¹ P_I (m J_com)ᵀ V_a`` (``D_I = P_I M`` the actuated
  rows); a test holds it to Pinocchio's impulse dynamics at 1e-12;
* **held input** ``u`` in the new stance: ``δ = D_I⁻¹ (ū − u₀)`` with ``u₀`` the actuated
  inputs of zero acceleration at ``(q, q̇⁺)`` and ``ū`` the held hip and knee torques with
  the landing-ankle entry τ, so the wrench is ``w(τ) = w_a + w_b τ``;
* **torque**: the τ in ``[−T, T]`` maximising the smallest of the contact QP's five margins
  (the CoP rows over the admissible foot length), the best of both ends and of the pairwise
  intersections of the affine margins.

One LU factorisation (partial pivoting) of ``D_I`` serves the three solves.  Arguments are
not validated; ``ws`` is the caller's workspace (:func:`workspace_size`).
"""

from __future__ import annotations

import math

from numba import njit

from gbmpc.realtime._stance import stance_input

__all__ = ["affine_wrench", "landing_torque", "workspace_size"]


def workspace_size() -> int:
    """Length of the float workspace of :func:`affine_wrench` and :func:`landing_torque`."""
    return 10 + 5 + 5 + 6 + 3 + 5 + 25 + 15 + 25 + 5 + 5 + 5


@njit(cache=False, nogil=True)
def _lu(A, piv):
    """In-place LU with partial pivoting of the (n, n) ``A``; row swaps into ``piv``."""
    n = A.shape[0]
    for c in range(n):
        r = c
        big = abs(A[c, c])
        for i in range(c + 1, n):
            if abs(A[i, c]) > big:
                big = abs(A[i, c])
                r = i
        piv[c] = r
        if r != c:
            for j in range(n):
                t = A[c, j]
                A[c, j] = A[r, j]
                A[r, j] = t
        d = A[c, c]
        for i in range(c + 1, n):
            f = A[i, c] / d
            A[i, c] = f
            for j in range(c + 1, n):
                A[i, j] -= f * A[c, j]


@njit(cache=False, nogil=True)
def _lu_solve(A, piv, b):
    """Solve ``A x = b`` in place in ``b`` from :func:`_lu`'s factors."""
    n = A.shape[0]
    for c in range(n):
        r = piv[c]
        if r != c:
            t = b[c]
            b[c] = b[r]
            b[r] = t
    for i in range(1, n):
        acc = b[i]
        for j in range(i):
            acc -= A[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= A[i, j] * b[j]
        b[i] = acc / A[i, i]


@njit(cache=False, nogil=True)
def affine_wrench(p, p0, x, u, old_left, ah, lt, ls, P, T, ankle, idx, k, ws, piv, wa, wb, qd):
    """``w(τ) = w_a + w_b τ`` of the held input ``u`` after the touchdown that ends a mode.

    Parameters
    ----------
    p, p0 : ndarray (13,)
        Robot parameters of :func:`stance_input`; ``p0`` the same with gravity 0.
    x : ndarray (10,)
        Measured state before the touchdown (taken as the impact state).
    u : ndarray (6,)
        Held input [N m].
    old_left : bool
        The mode that ends is "L".
    ah, lt, ls : float
        Ankle height, thigh and shank lengths [m].
    P, T : ndarray (6, 5), (5, 5)
        The *new* mode's ``u = P Q`` and Pinocchio coordinates (:meth:`kernel_maps`).
    ankle : int
        The new stance ankle's index in u.
    idx : ndarray (5,) of int64
        The new mode's actuated entries of u; ``k`` the new stance ankle's place among them.
    ws : ndarray (workspace_size(),), piv : ndarray (5,) of int64
        Workspace.
    wa, wb, qd : ndarray (3,), (3,), (5,)
        Outputs: ``w_a`` [N, N, N m], ``w_b`` [1/m, 1/m, 1], the post-impact velocity q̇⁺.
    """
    xs = ws[0:10]
    v = ws[10:15]
    y = ws[15:20]
    uu = ws[20:26]
    w = ws[26:29]
    qp = ws[29:34]
    D = ws[34:59].reshape((5, 5))
    G = ws[59:74].reshape((3, 5))
    V = ws[74:99].reshape((5, 5))
    z = ws[99:104]
    new_left = not old_left
    # the landing ankle's velocity before the touchdown (old stance ankle fixed)
    if old_left:
        hs, hw, ks, kw = 1, 2, 3, 4
    else:
        hs, hw, ks, kw = 2, 1, 4, 3
    a1, d1 = x[hs] - x[0], x[5 + hs] - x[5]
    a2, d2 = a1 - x[ks], d1 - x[5 + ks]
    a3, d3 = x[hw] - x[0], x[5 + hw] - x[5]
    a4, d4 = a3 - x[kw], d3 - x[5 + kw]
    c1, s1, c2, s2 = math.cos(a1), math.sin(a1), math.cos(a2), math.sin(a2)
    c3, s3, c4, s4 = math.cos(a3), math.sin(a3), math.cos(a4), math.sin(a4)
    vax = -lt * c1 * d1 - ls * c2 * d2 + lt * c3 * d3 + ls * c4 * d4
    vay = -lt * s1 * d1 - ls * s2 * d2 + lt * s3 * d3 + ls * s4 * d4
    # the new stance's input and wrench maps at q (q̇ = 0, no gravity: linear in v)
    for i in range(5):
        for j in range(5):
            V[i, j] = 1.0 if i == j else 0.0
    for j in range(5):
        xs[j] = x[j]
        xs[5 + j] = 0.0
    for j in range(5):
        for i in range(5):
            v[i] = 0.0
        v[j] = 1.0
        stance_input(p0, xs, v, V, P, T, ankle, ah, new_left, uu, w, qp)
        for i in range(5):
            D[i, j] = uu[idx[i]]
        for i in range(3):
            G[i, j] = w[i]
    _lu(D, piv)
    # impact: q̇⁺ = q̇⁻ + D_I⁻¹ P_I (m J_com)ᵀ V_a
    for j in range(5):
        z[j] = G[0, j] * vax + G[1, j] * vay
    for i in range(5):
        acc = 0.0
        for j in range(5):
            acc += P[idx[i], j] * z[j]
        y[i] = acc
    _lu_solve(D, piv, y)
    for j in range(5):
        qd[j] = x[5 + j] + y[j]
    # u₀, w₀ at (q, q̇⁺) with zero acceleration, then δ = D_I⁻¹ (ū − u₀)
    for j in range(5):
        xs[5 + j] = qd[j]
        v[j] = 0.0
    stance_input(p, xs, v, V, P, T, ankle, ah, new_left, uu, w, qp)
    for i in range(5):
        y[i] = (0.0 if i == k else u[idx[i]]) - uu[idx[i]]
    _lu_solve(D, piv, y)
    for i in range(5):
        z[i] = 1.0 if i == k else 0.0
    _lu_solve(D, piv, z)
    for r in range(3):
        a = w[r]
        b = 0.0
        for j in range(5):
            a += G[r, j] * y[j]
            b += G[r, j] * z[j]
        wa[r] = a
        wb[r] = b


@njit(cache=False, nogil=True)
def _worst(m, g, t):
    worst = math.inf
    for r in range(5):
        worst = min(worst, m[r] + g[r] * t)
    return worst


@njit(cache=False, nogil=True)
def landing_torque(
    p, p0, x, u, old_left, ah, lt, ls, P, T, ankle, idx, k, ws, piv, wa, wb, qd, lim, t_max
):
    """The τ [N m] in ``[−t_max, t_max]`` maximising the smallest scaled contact margin.

    ``lim`` = ``(N_min, μ, toe, heel, 1 / l_f)``: the contact QP's rows
    ``N − N_min``, ``μ N − F_x``, ``μ N + F_x``, ``(toe N + m_a) / l_f`` and
    ``(−m_a − heel N) / l_f`` (``toe``, ``heel`` the admissible CoP bounds [m], ``l_f`` the
    admissible foot length).  Other arguments and outputs: :func:`affine_wrench`.
    """
    affine_wrench(p, p0, x, u, old_left, ah, lt, ls, P, T, ankle, idx, k, ws, piv, wa, wb, qd)
    nmin, mu, toe, heel, s = lim[0], lim[1], lim[2], lim[3], lim[4]
    fx, n, ma = wa[0], wa[1], wa[2]
    bx, bn, bm = wb[0], wb[1], wb[2]
    m = ws[104:109]
    g = ws[109:114]
    m[0], g[0] = n - nmin, bn
    m[1], g[1] = mu * n - fx, mu * bn - bx
    m[2], g[2] = mu * n + fx, mu * bn + bx
    m[3], g[3] = (toe * n + ma) * s, (toe * bn + bm) * s
    m[4], g[4] = (-ma - heel * n) * s, (-bm - heel * bn) * s
    # both ends, then every pairwise intersection inside the interval (the first best kept)
    best_t = -t_max
    best = _worst(m, g, best_t)
    w = _worst(m, g, t_max)
    if w > best:
        best, best_t = w, t_max
    for i in range(5):
        for j in range(i + 1, 5):
            ds = g[i] - g[j]
            if ds != 0.0:
                t = (m[j] - m[i]) / ds
                if -t_max < t < t_max:
                    w = _worst(m, g, t)
                    if w > best:
                        best, best_t = w, t
    return best_t
