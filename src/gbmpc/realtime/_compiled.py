"""Compiled (numba) kernels of the one-cubic check, :class:`gbmpc.realtime.EdgeCheck`.

Scalar kernels on float64 arrays, compiled once per process (at the first
:class:`~gbmpc.realtime.EdgeCheck`; nothing is cached on disk); :func:`valid` is the two
checks below in one call, :func:`wrench` the stance wrench of one state:

* :func:`contact_violation` — the stance wrench that exact inverse dynamics of a cubic needs at
  the check's samples, in closed form: with the stance ankle a fixed pivot and massless feet,
  ``F = Σ mᵢ aᵢ + m g ŷ`` (aᵢ the link centres' accelerations) and the ground's moment about the
  ankle ``M_A = d L_A/dt + g Σ mᵢ (xᵢ − x_A)`` (``L_A`` the angular momentum about the ankle,
  counter-clockwise positive), so ``m_a = a F_x − M_A`` (``a`` the ankle height; the CoP is
  ``d = −m_a / N`` forward of the ankle).  Conventions of :mod:`gbmpc.model.kinematics`.  A
  test holds ``(F_x, N, m_a)`` to :class:`~gbmpc.realtime.dynamics.StanceDynamics`
  (Pinocchio's RNEA and centre of mass) at 1e-12.
* :func:`score` — the measured-state planner's candidates in one call: per cubic the effort
  ``∫ uᵀu`` by Gauss–Legendre and the same contact rows, each sample by the 1 kHz path's
  inverse dynamics (:func:`gbmpc.realtime._stance.stance_input`), a candidate ending at its
  first violating sample;
* :func:`invariant` — the mode-invariance certificate of
  :func:`gbmpc.transition.mode_invariance_ok_unchecked`, transcribed operation by operation
  from the pure-Python version this module replaced (endpoints, witness samples, curvature
  bounds, interval tests, subdivision into 8 pieces depth first); a test holds its verdicts to
  the batched certificate's.

Arguments are not validated (the check's constructor did); nothing is allocated per call.
"""

from __future__ import annotations

import math

from numba import njit

from gbmpc.model.kernels import PARAM_NAMES
from gbmpc.realtime._stance import stance_input

__all__ = [
    "PARAMS",
    "contact_violation",
    "fit_valid",
    "invariant",
    "scratch_size",
    "score",
    "stack_rows",
    "tracking_error",
    "valid",
    "wrench",
]

#: Order of the parameter vector of the kernels: the generated dynamics kernels' robot
#: parameters (:data:`gbmpc.model.kernels.PARAM_NAMES`, "g" the gravity), then the check's.
PARAMS = PARAM_NAMES + (
    "ankle_height",
    "normal_min",
    "mu",
    "toe",
    "heel",
    "weight",
    "kappa_0",
    "kappa_1",
    "kappa_2",
    "kappa_3",
    "length_0",
    "length_1",
    "length_2",
    "length_3",
    "touch_tol",
    "eps_g",
    "samples",
    "max_depth",
)
_AH, _NMIN, _MU, _TOE, _HEEL, _WEIGHT = (
    PARAMS.index(k) for k in ("ankle_height", "normal_min", "mu", "toe", "heel", "weight")
)
_KAP, _LEN = PARAMS.index("kappa_0"), PARAMS.index("length_0")
_TT, _EPS, _SAMPLES, _DEPTH = (
    PARAMS.index(k) for k in ("touch_tol", "eps_g", "samples", "max_depth")
)


def scratch_size(samples: int) -> int:
    """Length of the 1-D scratch buffer of the kernels for ``samples`` grid intervals."""
    return 34 + 2 * (samples + 1) + 27


def stack_rows(samples: int, max_depth: int) -> int:
    """Rows of the interval stack of :func:`invariant`."""
    return samples + 8 * (max_depth + 1)


@njit(cache=False, nogil=True)
def wrench(p, q, qd, v, stance_left, out):
    """Stance wrench ``out = (F_x [N], N [N], m_a [N m])`` of q̈ = v at (q, q̇).

    ``p`` the parameter vector (:data:`PARAMS`), ``q, qd, v`` (5,) in the paper's coordinates,
    ``stance_left`` the mode (True: "L").
    """
    mb, mt, ms = p[0], p[1], p[2]
    lb, lt, ls = p[3], p[4], p[5]
    cb, ct, cs = p[6], p[7], p[8]
    ib, it, is_ = p[9], p[10], p[11]
    g, ah = p[12], p[_AH]
    tb, db, ab = q[0], qd[0], v[0]
    # leg-link angles, rates and accelerations: thigh = hip - body, shank = thigh - knee
    if stance_left:
        hs, ks, hw, kw = 1, 3, 2, 4
    else:
        hs, ks, hw, kw = 2, 4, 1, 3
    pts, dts, ats = q[hs] - tb, qd[hs] - db, v[hs] - ab
    pss, dss, ass = pts - q[ks], dts - qd[ks], ats - v[ks]
    ptw, dtw, atw = q[hw] - tb, qd[hw] - db, v[hw] - ab
    psw, dsw, asw = ptw - q[kw], dtw - qd[kw], atw - v[kw]
    # unit vectors e(phi) = (sin, -cos) and their second derivatives
    s_ts, c_ts = math.sin(pts), math.cos(pts)
    s_ss, c_ss = math.sin(pss), math.cos(pss)
    s_tw, c_tw = math.sin(ptw), math.cos(ptw)
    s_sw, c_sw = math.sin(psw), math.cos(psw)
    s_b, c_b = math.sin(tb), math.cos(tb)
    # hip-relative positions (x, y) and accelerations of the link centres and the stance ankle
    ax_ts, ay_ts = c_ts * ats - s_ts * dts * dts, s_ts * ats + c_ts * dts * dts
    ax_ss, ay_ss = c_ss * ass - s_ss * dss * dss, s_ss * ass + c_ss * dss * dss
    ax_tw, ay_tw = c_tw * atw - s_tw * dtw * dtw, s_tw * atw + c_tw * dtw * dtw
    ax_sw, ay_sw = c_sw * asw - s_sw * dsw * dsw, s_sw * asw + c_sw * dsw * dsw
    # stance ankle (hip-relative) and its acceleration
    xa, ya = lt * s_ts + ls * s_ss, -lt * c_ts - ls * c_ss
    axa, aya = lt * ax_ts + ls * ax_ss, lt * ay_ts + ls * ay_ss
    # link centres relative to the stance ankle: r = p - p_A, a = a_hip - a_A
    # torso: cb lb (sin tb, cos tb), angle counter-clockwise = -tb
    rbx, rby = cb * lb * s_b - xa, cb * lb * c_b - ya
    abx = cb * lb * (c_b * ab - s_b * db * db) - axa
    aby = cb * lb * (-s_b * ab - c_b * db * db) - aya
    # thighs: ct lt e(pt); shanks: lt e(pt) + cs ls e(ps); leg angles counter-clockwise = phi
    r1x, r1y = ct * lt * s_ts - xa, -ct * lt * c_ts - ya
    a1x, a1y = ct * lt * ax_ts - axa, ct * lt * ay_ts - aya
    r2x, r2y = lt * s_ts + cs * ls * s_ss - xa, -lt * c_ts - cs * ls * c_ss - ya
    a2x, a2y = lt * ax_ts + cs * ls * ax_ss - axa, lt * ay_ts + cs * ls * ay_ss - aya
    r3x, r3y = ct * lt * s_tw - xa, -ct * lt * c_tw - ya
    a3x, a3y = ct * lt * ax_tw - axa, ct * lt * ay_tw - aya
    r4x, r4y = lt * s_tw + cs * ls * s_sw - xa, -lt * c_tw - cs * ls * c_sw - ya
    a4x, a4y = lt * ax_tw + cs * ls * ax_sw - axa, lt * ay_tw + cs * ls * ay_sw - aya
    m = mb + 2.0 * (mt + ms)
    fx = mb * abx + mt * (a1x + a3x) + ms * (a2x + a4x)
    fn = mb * aby + mt * (a1y + a3y) + ms * (a2y + a4y) + m * g
    dL = (
        mb * (rbx * aby - rby * abx)
        + mt * (r1x * a1y - r1y * a1x + r3x * a3y - r3y * a3x)
        + ms * (r2x * a2y - r2y * a2x + r4x * a4y - r4y * a4x)
        - ib * ab
        + it * (ats + atw)
        + is_ * (ass + asw)
    )
    moment = dL + g * (mb * rbx + mt * (r1x + r3x) + ms * (r2x + r4x))
    out[0] = fx
    out[1] = fn
    out[2] = ah * fx - moment


@njit(cache=False, nogil=True)
def contact_violation(p, A, h, stance_left, c, stop, scr):
    """Largest contact violation over the weight of the cubic ``A`` (4, 5) over [0, h] at
    the samples ``τ = c h`` (c (n,) fractions), or the first one above ``stop``.

    The limit rows are those of :meth:`EdgeCheck.excess`: ``N_min − N``, ``|F_x| − μ N`` and
    the CoP rows as moments over the admissible foot length.  ``p`` the parameter vector
    (:data:`PARAMS`), ``scr`` the scratch buffer (:func:`scratch_size`).
    """
    nmin, mu, toe, heel, weight = p[_NMIN], p[_MU], p[_TOE], p[_HEEL], p[_WEIGHT]
    q, qd, v, w = scr[0:5], scr[5:10], scr[10:15], scr[15:18]
    lf = toe - heel
    worst = 0.0
    for i in range(c.shape[0]):
        t = c[i] * h
        for j in range(5):
            a0, a1, a2, a3 = A[0, j], A[1, j], A[2, j], A[3, j]
            q[j] = a0 + t * (a1 + t * (a2 + t * a3))
            qd[j] = a1 + t * (2.0 * a2 + 3.0 * t * a3)
            v[j] = 2.0 * a2 + 6.0 * t * a3
        wrench(p, q, qd, v, stance_left, w)
        fx, fn, ma = w[0], w[1], w[2]
        e = max(
            max(nmin - fn, abs(fx) - mu * fn),
            max(-(toe * fn + ma) / lf, (ma + heel * fn) / lf),
        )
        if e > worst:
            worst = e
            if worst / weight > stop:
                break
    return worst / weight


@njit(cache=False, nogil=True)
def _height(P, kap, sgn, t, order):
    """Swing-ankle height above the stance ankle and its first two derivatives at t."""
    g = g1 = g2 = 0.0
    for ln in range(4):
        a0, a1, a2, a3 = P[ln, 0], P[ln, 1], P[ln, 2], P[ln, 3]
        k = kap[ln]
        phi = ((a3 * t + a2) * t + a1) * t + a0
        cs = math.cos(phi)
        g = g + cs * -k if ln else cs * -k
        if order >= 1:
            sn = math.sin(phi)
            d = (3.0 * a3 * t + 2.0 * a2) * t + a1
            term = sn * d * k
            g1 = g1 + term if ln else term
            if order >= 2:
                dd = ((6.0 * a3) * t + 2.0 * a2) * sn
                t2 = (d * d * cs + dd) * k
                g2 = g2 + t2 if ln else t2
    return g * sgn, g1 * sgn, g2 * sgn


@njit(cache=False, nogil=True)
def _bounds(P, lens, lo, hi):
    """Bounds (L2, L3) of the height's second and third derivatives over [lo, hi]."""
    L2 = L3 = 0.0
    for ln in range(4):
        c1, c2, c3 = P[ln, 1], P[ln, 2], P[ln, 3]
        p1, p2 = 2.0 * c2, 3.0 * c3
        d1 = max(abs(c1 + lo * (p1 + lo * p2)), abs(c1 + hi * (p1 + hi * p2)))
        tv = -p1 / (2.0 * p2) if p2 != 0.0 else lo
        tv = min(max(tv, lo), hi)
        d1 = max(d1, abs(c1 + tv * (p1 + tv * p2)))
        s3 = 6.0 * c3
        d2 = max(abs(p1 + s3 * lo), abs(p1 + s3 * hi))
        lk = lens[ln]
        t2 = lk * (d1**2 + d2)
        t3 = lk * (d1**3 + 3.0 * d1 * d2 + abs(s3))
        L2 = L2 + t2 if ln else t2
        L3 = L3 + t3 if ln else t3
    return L2, L3


@njit(cache=False, nogil=True)
def _certify(ia, ib, ga, gb, g1a, g1b, L2, L3, h, c, ceps, st, et, g2s, g2e):
    """Is the height certified above ``c`` (+ rounding) on [ia, ib]?"""
    d = ib - ia
    q2 = L2 * d**2
    if min(ga, gb) - q2 / 8.0 > ceps:
        return True
    if min(ga, ga + g1a * d - 0.5 * q2) > ceps:
        return True
    if min(gb, gb - g1b * d - 0.5 * q2) > ceps:
        return True
    if st or et:
        q3 = L3 * d**2 / 6.0
        if st and ia == 0.0 and ga >= c and g1a >= 0.0 and g1a + 0.5 * g2s * d - q3 > 0:
            return True
        if et and ib == h and gb >= c and g1b <= 0.0 and -g1b + 0.5 * g2e * d - q3 > 0:
            return True
    return False


@njit(cache=False, nogil=True)
def invariant(p, A, h, stance_left, pre, scr, stack):
    """Certified mode invariance of the cubic ``A`` (4, 5) over [0, h].

    ``pre``: the target is a pre-impact waypoint.  From the parameter vector ``p``
    (:data:`PARAMS`): the height's link coefficients ``kappa``, the link lengths, the touch
    tolerance, the rounding allowance ``eps_g``, the grid intervals ``samples`` and the
    subdivision levels ``max_depth``.  Scratch: ``scr`` (:func:`scratch_size`), ``stack``
    (:func:`stack_rows`, 7).  Uncertified intervals are split into 8 pieces.
    """
    sgn = 1.0 if stance_left else -1.0
    kap, lens = p[_KAP : _KAP + 4], p[_LEN : _LEN + 4]
    tt, eps_g = p[_TT], p[_EPS]
    n, max_depth = int(p[_SAMPLES]), int(p[_DEPTH])
    P = scr[18:34].reshape((4, 4))
    tg = scr[34 : 35 + n]
    G = scr[35 + n : 36 + 2 * n]
    W = scr[36 + 2 * n : 63 + 2 * n].reshape((3, 9))
    # link-angle cubics (thigh l, shank l, thigh r, shank r), coefficients t^0..t^3
    for r in range(4):
        a_b, a_hl, a_hr, a_kl, a_kr = A[r, 0], A[r, 1], A[r, 2], A[r, 3], A[r, 4]
        thl = a_hl - a_b
        thr = a_hr - a_b
        P[0, r] = thl
        P[1, r] = thl - a_kl
        P[2, r] = thr
        P[3, r] = thr - a_kr
    gs, ds, g2s = _height(P, kap, sgn, 0.0, 2)
    ge, de, g2e = _height(P, kap, sgn, h, 2)
    st = abs(gs) <= tt
    et = pre and abs(ge) <= tt
    if (
        gs < -tt
        or (st and ds < 0.0)
        or (pre and abs(ge) > tt)
        or (et and de >= 0.0)
        or (not pre and ge <= tt)
    ):
        return False
    c = min(0.0, min(gs if st else 0.0, ge if et else 0.0))
    ceps = c + eps_g
    if n >= 8:  # the cheap rejection samples of the batched certificate
        for m in range(n // 4, n, n // 4):
            if _height(P, kap, sgn, (m / n) * h, 0)[0] <= ceps:
                return False
    for m in range(n):
        tg[m] = (m / n) * h
    tg[n] = h
    G[0] = gs
    for m in range(1, n):
        gm = _height(P, kap, sgn, tg[m], 0)[0]
        if gm <= ceps:
            return False
        G[m] = gm
    G[n] = ge
    L2g, L3g = _bounds(P, lens, 0.0, h)
    top = 0  # uncertified intervals (a, b, g(a), g(b), g'(a), g'(b), depth)
    for j in range(n):
        ia, ib, ga, gb = tg[j], tg[j + 1], G[j], G[j + 1]
        if min(ga, gb) - L2g * (ib - ia) ** 2 / 8.0 > ceps:  # chord bound, g alone
            continue
        g1a = _height(P, kap, sgn, ia, 1)[1]
        g1b = _height(P, kap, sgn, ib, 1)[1]
        if _certify(ia, ib, ga, gb, g1a, g1b, L2g, L3g, h, c, ceps, st, et, g2s, g2e):
            continue
        L2, L3 = _bounds(P, lens, ia, ib)  # second chance with local bounds
        if _certify(ia, ib, ga, gb, g1a, g1b, L2, L3, h, c, ceps, st, et, g2s, g2e):
            continue
        _push(stack, top, ia, ib, ga, gb, g1a, g1b, 0.0)
        top += 1
    T, Gs, G1 = W[0], W[1], W[2]
    while top > 0:
        top -= 1
        ia, ib = stack[top, 0], stack[top, 1]
        ga, gb = stack[top, 2], stack[top, 3]
        g1a, g1b = stack[top, 4], stack[top, 5]
        depth = int(stack[top, 6])
        if depth == max_depth:
            return False  # uncertified at the deepest level
        T[0], Gs[0], G1[0] = ia, ga, g1a
        for f in range(1, 8):
            t = ia + (ib - ia) * (f / 8.0)
            gt, g1t, _ = _height(P, kap, sgn, t, 1)
            if gt <= ceps:
                return False  # witness
            T[f], Gs[f], G1[f] = t, gt, g1t
        T[8], Gs[8], G1[8] = ib, gb, g1b
        for j in range(8):
            a_, b_ = T[j], T[j + 1]
            L2, L3 = _bounds(P, lens, a_, b_)
            if not _certify(
                a_, b_, Gs[j], Gs[j + 1], G1[j], G1[j + 1], L2, L3, h, c, ceps, st, et, g2s, g2e
            ):
                _push(stack, top, a_, b_, Gs[j], Gs[j + 1], G1[j], G1[j + 1], depth + 1.0)
                top += 1
    return True


@njit(cache=False, nogil=True)
def valid(p, A, h, stance_left, pre, c, tol, scr, stack):
    """Contact violation ≤ ``tol`` and certified mode invariance (the two kernels above)."""
    if contact_violation(p, A, h, stance_left, c, tol, scr) > tol:
        return False
    return invariant(p, A, h, stance_left, pre, scr, stack)


@njit(cache=False, nogil=True)
def fit_valid(p, x0, x1, h, K, stance_left, pre, c, tol, scr, stack):
    """The cubic from ``x0`` to ``x1`` (10,) in ``h`` s into ``K`` (6, 5), then :func:`valid`.

    ``K`` gets the rows of :class:`gbmpc.realtime.cubic.CubicFitter` (a0 … a3, c2 = 2 a2,
    c3 = 6 a3) by the Hermite basis on scalars; the check reads ``K[:4]``.
    """
    r = 1.0 / h
    r2 = r * r
    r3 = r2 * r
    for j in range(5):
        q0, qd0, q1, qd1 = x0[j], x0[5 + j], x1[j], x1[5 + j]
        a2 = -3.0 * r2 * q0 - 2.0 * r * qd0 + 3.0 * r2 * q1 - r * qd1
        a3 = 2.0 * r3 * q0 + r2 * qd0 - 2.0 * r3 * q1 + r2 * qd1
        K[0, j] = q0
        K[1, j] = qd0
        K[2, j] = a2
        K[3, j] = a3
        K[4, j] = 2.0 * a2
        K[5, j] = 6.0 * a3
    return valid(p, K[:4], h, stance_left, pre, c, tol, scr, stack)


@njit(cache=False, nogil=True)
def score(p, x, X1, nodes, h, stance_left, c, wq, order, P, T, ankle, eye, effort, viol, scr):
    """Effort and contact violation of the cubics from ``x`` to the states ``X1[nodes]`` in ``h``.

    For each candidate k the cubic Hermite spline (eq. 10, the basis of
    :func:`gbmpc.transition.hermite_coefficients`) from ``x`` (10,) to ``X1[nodes[k]]`` in
    ``h[k]`` s is sampled at ``τ = c h`` in the sequence ``order`` (the start first: after a
    push most candidates fail there), each sample by one inverse dynamics with its wrench
    (:func:`gbmpc.realtime._stance.stance_input`, the 1 kHz path's).  A sample outside a limit
    row of :meth:`EdgeCheck.excess` ends the candidate: ``viol[k]`` = that excess over the
    weight (> 0), ``effort[k]`` = inf.  Otherwise ``viol[k]`` = 0 and ``effort[k]`` =
    ``h/2 Σᵢ wq[i] |u(cᵢ h)|²`` [N² m² s] (``wq`` the Gauss–Legendre weights on [−1, 1], 0 at
    the ends).  ``P``, ``T``, ``ankle`` the mode's maps (:class:`StanceDynamics`), ``eye``
    the (5, 5) identity, ``scr`` the scratch buffer (:func:`scratch_size`).
    """
    nmin, mu, toe, heel, weight = p[_NMIN], p[_MU], p[_TOE], p[_HEEL], p[_WEIGHT]
    ah = p[_AH]
    lf = toe - heel
    xs, vin, u, w, qp = scr[0:10], scr[10:15], scr[15:21], scr[21:24], scr[24:29]
    a2, a3 = scr[29:34], scr[34:39]
    for k in range(nodes.shape[0]):
        j = nodes[k]
        hk = h[k]
        for i in range(5):
            dq = X1[j, i] - x[i]
            a2[i] = (3.0 * dq - hk * (2.0 * x[5 + i] + X1[j, 5 + i])) / hk**2
            a3[i] = (-2.0 * dq + hk * (x[5 + i] + X1[j, 5 + i])) / hk**3
        worst = 0.0
        acc = 0.0
        for s in range(order.shape[0]):
            m = order[s]
            t = c[m] * hk
            for i in range(5):
                xs[i] = x[i] + t * (x[5 + i] + t * (a2[i] + t * a3[i]))
                xs[5 + i] = x[5 + i] + t * (2.0 * a2[i] + 3.0 * t * a3[i])
                vin[i] = 2.0 * a2[i] + 6.0 * t * a3[i]
            fx, fn, ma, _, _ = stance_input(p, xs, vin, eye, P, T, ankle, ah, stance_left, u, w, qp)
            e = max(
                max(nmin - fn, abs(fx) - mu * fn),
                max(-(toe * fn + ma) / lf, (ma + heel * fn) / lf),
            )
            if e > 0.0:
                worst = e
                break
            uu = 0.0
            for i in range(6):
                uu += u[i] * u[i]
            acc += wq[m] * uu
        if worst > 0.0:
            viol[k] = worst / weight
            effort[k] = math.inf
        else:
            viol[k] = 0.0
            effort[k] = 0.5 * hk * acc


@njit(cache=False, nogil=True)
def tracking_error(A, tau, x, tol_q, tol_qd):
    """Largest ``|q* − q| / tol_q`` and ``|q̇* − q̇| / tol_qd`` over the 5 coordinates.

    ``A`` (4, 5): the cubic ``q* = A0 + A1 τ + A2 τ² + A3 τ³``; ``x`` (10,) = (q, q̇) measured;
    ``tau`` [s] the time since the cubic's anchor; tolerances [rad, rad/s] positive.
    """
    e = 0.0
    for i in range(5):
        a0, a1, a2, a3 = A[0, i], A[1, i], A[2, i], A[3, i]
        eq = abs(a0 + tau * (a1 + tau * (a2 + tau * a3)) - x[i]) / tol_q
        ev = abs(a1 + tau * (2.0 * a2 + 3.0 * tau * a3) - x[5 + i]) / tol_qd
        if eq > e:
            e = eq
        if ev > e:
            e = ev
    return e


@njit(cache=False, nogil=True)
def _push(stack, top, a, b, ga, gb, g1a, g1b, depth):
    stack[top, 0] = a
    stack[top, 1] = b
    stack[top, 2] = ga
    stack[top, 3] = gb
    stack[top, 4] = g1a
    stack[top, 5] = g1b
    stack[top, 6] = depth
