"""The certified mode-invariance check of an edge (the swing ankle stays above the stance ankle)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gbmpc.model import Biped
from gbmpc.model.kinematics import LINK_MAP, link_lengths
from gbmpc.transition.edges import _mode_groups, as_edges
from gbmpc.transition.hermite import _coeffs, cubic

__all__ = [
    "ModeInvariance",
    "mode_invariance",
    "mode_invariance_ok",
    "mode_invariance_ok_unchecked",
    "swing_height_derivatives",
]


# Link angles as linear maps of q: phi_thigh_l, phi_shank_l, phi_thigh_r, phi_shank_r.
_LINKS = LINK_MAP


def _link_lengths(biped: Biped) -> np.ndarray:
    return link_lengths(biped.params)


def _height_derivs(biped, q, qd, v, is_L):
    """Swing height g, g', g'' at states (n, 5); is_L (n,) bool. Units m, m/s, m/s^2."""
    p_l, p_r = biped.ankle_positions(q)
    sgn = np.where(is_L, 1.0, -1.0)  # g = sgn * (y_r - y_l)
    g = sgn * (p_r[:, 1] - p_l[:, 1])
    J_l, J_r = biped.ankle_jacobians(q)
    g1 = sgn * np.einsum("nj,nj->n", J_r[:, 1] - J_l[:, 1], qd)
    # y_i = -sum l cos(phi); y_i'' = sum l (cos(phi) phi'^2 + sin(phi) phi'')
    phi, dphi, ddphi = q @ _LINKS.T, qd @ _LINKS.T, v @ _LINKS.T
    terms = _link_lengths(biped) * (np.cos(phi) * dphi**2 + np.sin(phi) * ddphi)
    g2 = sgn * (terms[:, 2] + terms[:, 3] - terms[:, 0] - terms[:, 1])
    return g, g1, g2


def swing_height_derivatives(biped: Biped, x0, x1, h, mode, t):
    """Swing-ankle height along the cubic and its first two time derivatives.

    Parameters
    ----------
    biped : Biped
    x0, x1, h, mode :
        One edge or k edges, as in :func:`midpoint_cost`.
    t : float, (m,) or (k, m)
        Times [s], as in :func:`cubic`.

    Returns
    -------
    g, g1, g2 : ndarray, shape batch + t.shape[-1:]
        Swing-ankle height above the stance ankle [m] and its derivatives [m/s, m/s^2].
    """
    q, qd, v = cubic(x0, x1, h, t)
    shape = q.shape[:-1]
    _, _, hh, _ = as_edges(x0, x1, h)
    _, modes = _mode_groups(mode, hh.shape[0])
    if len(shape) == 0:
        is_L = np.asarray(modes[0] == "L")
    else:
        lead = (modes == "L").reshape((-1,) + (1,) * (len(shape) - 1))
        is_L = np.broadcast_to(lead if hh.shape[0] == shape[0] else lead[:1], shape)
    out = _height_derivs(
        biped, q.reshape(-1, 5), qd.reshape(-1, 5), v.reshape(-1, 5), is_L.reshape(-1)
    )
    return tuple(a.reshape(shape) for a in out)


def _curvature_bounds(biped, Phi, a, b):
    """Bounds on |g''| and |g'''| over [a, b] for link-angle cubics Phi (n, 4 coeffs, 4 links).

    For one link, d^2/dt^2 (l cos phi) = -l (cos phi phi'^2 + sin phi phi''), so
    |.| <= l (phi'^2 + |phi''|); d^3/dt^3 is bounded by l (|phi'|^3 + 3 |phi'| |phi''| +
    |phi'''|). g is a signed sum over the four leg links.
    """
    Pc = np.ascontiguousarray(np.asarray(Phi)[:, 1:, :].reshape(-1, 12).T)
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return _bounds(Pc, a, b, _link_lengths(biped).tolist())


def _bounds(Pc, a, b, lengths):
    """:func:`_curvature_bounds` from rows ``Pc`` (12, n): row 4 (i - 1) + l is t^i of link l.

    The four links at once (a leading axis of length 4), summed link by link in order; a, b
    (n,).
    """
    C = np.asarray(Pc).reshape(3, 4, -1)
    c1, c2, c3 = C[0], C[1], C[2]
    lk = np.asarray(lengths, dtype=float)[:, None]
    p1, p2 = 2.0 * c2, 3.0 * c3  # phi' = c1 + p1 t + p2 t^2
    d1 = np.maximum(np.abs(c1 + a * (p1 + a * p2)), np.abs(c1 + b * (p1 + b * p2)))
    with np.errstate(divide="ignore", invalid="ignore"):
        tv = np.where(p2 != 0.0, -p1 / (2.0 * p2), a)
    tv = np.clip(tv, a, b)
    d1 = np.maximum(d1, np.abs(c1 + tv * (p1 + tv * p2)))
    s3 = 6.0 * c3
    d2 = np.maximum(np.abs(p1 + s3 * a), np.abs(p1 + s3 * b))
    t2 = lk * (d1**2 + d2)
    t3 = lk * (d1**3 + 3.0 * d1 * d2 + np.abs(s3))
    L2 = t2[0] + t2[1]
    L2 += t2[2]
    L2 += t2[3]
    L3 = t3[0] + t3[1]
    L3 += t3[2]
    L3 += t3[3]
    return L2, L3


@dataclass(frozen=True)
class ModeInvariance:
    """Result of :func:`mode_invariance` for k edges (all arrays have leading shape (k,)).

    Attributes
    ----------
    ok : ndarray of bool
        The edge is mode-invariant.
    min_height : ndarray of float
        Smallest swing-ankle height above the stance ankle [m] over the interior local minima
        of the height on (0, h) and the endpoints that are not allowed to touch the ground;
        ``inf`` if there is none (e.g. a whole swing from lift-off to touchdown).
    t_min : ndarray of float
        Time of ``min_height`` [s] (NaN where ``min_height`` is inf).
    reason : ndarray of str
        Empty for ok edges, else why the edge fails (the first rule broken).
    height_start, height_end : ndarray of float
        Swing height at t = 0 and t = h [m].
    slope_start, slope_end : ndarray of float
        Its time derivative at t = 0 and t = h [m/s].
    """

    ok: np.ndarray
    min_height: np.ndarray
    t_min: np.ndarray
    reason: np.ndarray
    height_start: np.ndarray
    height_end: np.ndarray
    slope_start: np.ndarray
    slope_end: np.ndarray


def mode_invariance(
    biped: Biped,
    x0,
    x1,
    h,
    mode,
    pre_impact_end=False,
    samples: int = 64,
    touch_tol: float = 1e-9,
    max_depth: int = 12,
) -> ModeInvariance:
    """Certify mode invariance of the cubic of eq. (10) on each edge (model.md rule).

    Let ``g(t)`` be the swing-ankle height above the stance ankle along ``q*(t)``.

    Rules
    -----
    * Start: ``g(0) > touch_tol`` (normal start), or ``|g(0)| <= touch_tol`` (post-impact,
      double-support start) and then the swing foot must lift: ``g'(0) >= 0`` and
      ``g > 0`` just after, certified below (so ``g'(0) > 0``, or ``g'(0) = 0`` with
      ``g''(0) > 0``). ``g(0) < -touch_tol`` fails (wrong mode, eq. 4).
    * End: if ``pre_impact_end`` the edge must reach the ground from above:
      ``|g(h)| <= touch_tol`` and ``g'(h) < 0`` (the height goes to 0 linearly); else the
      foot must still be in the air, ``g(h) > touch_tol``.
    * Interior: ``g(t) > c`` for every ``0 < t < h``, with ``c = min(0, g(0), g(h))`` over
      the touching endpoints only (``|c| <= touch_tol``): the ground level is shifted by the
      endpoint's rounding error so that a touchdown at ``g(h) = -1e-12`` is not mistaken for
      a penetration just before h.

    Certificate (exact, not sampling)
    ---------------------------------
    g and g' are sampled at ``samples + 1`` equispaced times (vectorised over all edges).
    Every sample interval [a, b] must be certified ``g > c`` by one of

    * the chord bound ``min(g_a, g_b) - L2 (b - a)^2 / 8 > c + eps_g``,
    * a one-sided Taylor bound ``min(g_a, g_a + g'_a Δ - L2 Δ^2 / 2) > c + eps_g`` (or
      from b),
    * at a touching endpoint (open end), the second-order bound
      ``g(a + s) >= g_a + s (g'_a + g''_a s / 2 - L3 s^2 / 6)``: with ``g_a >= c``,
      ``g'_a >= 0`` and the concave bracket positive at ``s = Δ`` the height exceeds c on
      (a, b] (mirror image at t = h),

    where L2, L3 bound |g''|, |g'''| on [a, b] analytically (from the link-angle cubics).
    An interval that is not certified is split in 8 and re-checked (only those intervals
    and only the edges that need it); a sample at or below ``c + eps_g`` in (0, h) is a
    witness of failure. ``eps_g = 16 eps (l_thigh + l_shank) ≈ 3e-15 m`` is the rounding of a
    computed height: a clearance below it cannot be told from a touch (so a swing ankle
    that exactly grazes the ground fails), and every certificate must clear it too.
    After ``max_depth`` splits (interval ~ h / 64 / 8^12) an uncertified interval
    fails the edge conservatively: the height is within rounding of the threshold there.
    Interior local minima (sign changes - to + of g' between samples at any level) are
    refined by vectorised safeguarded Newton on g' (bisection fallback) to machine precision
    to report ``min_height``.

    Parameters
    ----------
    biped : Biped
    x0, x1 : array_like, shape (10,) or (k, 10)
        Start and end states [rad, rad/s].
    h : float or array_like (k,)
        Transition time [s], > 0.
    mode : {"L", "R"} or array_like of k modes
    pre_impact_end : bool or array_like of k bool
        The edge ends at a pre-impact waypoint (on S_LR / S_RL).
    samples : int
        Number of initial sample intervals (>= 2).
    touch_tol : float
        Height tolerance [m] of a touching endpoint (>= 0).
    max_depth : int
        Maximum number of interval splits.

    Returns
    -------
    ModeInvariance
        Arrays of shape (k,) (also for a single edge, k = 1).
    """
    x0, x1, h, _ = as_edges(x0, x1, h)
    k = h.shape[0]
    _, modes = _mode_groups(mode, k)
    is_L = modes == "L"
    pre = _check_invariance_args(pre_impact_end, k, samples, touch_tol, max_depth)
    r = _invariance(biped, _coeffs(x0, x1, h), h, is_L, pre, samples, touch_tol, max_depth, True)
    code, gs, ge, ds, de = r.code, r.gs, r.ge, r.ds, r.de
    start_touch, end_touch = r.start_touch, r.end_touch

    # Refine the brackets of local minima of all edges: safeguarded Newton on g' (bisection
    # whenever the Newton step leaves the bracket), vectorised.
    be, ba, bb = r.brackets
    cf, sg = r.P[:, be], r.sgn[be]
    tm = 0.5 * (ba + bb)
    tol = 4 * np.finfo(float).eps * h[be]
    for _ in range(80):
        if be.size == 0:
            break
        _, gm1, gm2 = _heights(cf, sg, r.kappa, tm, 2)
        neg = gm1 < 0
        ba = np.where(neg, tm, ba)
        bb = np.where(neg, bb, tm)
        with np.errstate(divide="ignore", invalid="ignore"):
            tn = tm - gm1 / gm2
        inside = (gm2 > 0) & (tn > ba) & (tn < bb)
        tn = np.where(inside, tn, 0.5 * (ba + bb))
        done = np.abs(tn - tm) <= tol
        tm = tn
        if np.all(done | (bb - ba <= tol)):
            break
    gm = _heights(cf, sg, r.kappa, tm, 0)[0] if be.size else np.zeros(0)
    min_h = np.full(k, np.inf)
    t_min = np.full(k, np.nan)
    cand_e = np.concatenate([be, np.flatnonzero(~start_touch), np.flatnonzero(~end_touch)])
    cand_g = np.concatenate([gm, gs[~start_touch], ge[~end_touch]])
    cand_t = np.concatenate([tm, np.zeros(int((~start_touch).sum())), h[~end_touch]])
    if cand_e.size:
        order = np.lexsort((cand_g, cand_e))
        first = np.ones(order.size, dtype=bool)
        first[1:] = cand_e[order][1:] != cand_e[order][:-1]
        sel = order[first]
        min_h[cand_e[sel]] = cand_g[sel]
        t_min[cand_e[sel]] = cand_t[sel]
    return ModeInvariance(
        ok=code == 0,
        min_height=min_h,
        t_min=t_min,
        reason=np.asarray(_MI_REASONS, dtype=object)[code].astype(str),
        height_start=gs,
        height_end=ge,
        slope_start=ds,
        slope_end=de,
    )


def _check_invariance_args(pre_impact_end, k, samples, touch_tol, max_depth):
    """Validate the options of :func:`mode_invariance`; returns pre_impact_end as (k,) bool."""
    pre = np.asarray(pre_impact_end)
    if pre.dtype != bool or pre.ndim > 1 or (pre.ndim == 1 and pre.shape[0] != k):
        raise ValueError(f"pre_impact_end must be a bool or ({k},) bool array, got {pre!r}")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise ValueError(f"samples must be an integer >= 2, got {samples!r}")
    if not (np.isfinite(touch_tol) and touch_tol >= 0):
        raise ValueError(f"touch_tol must be finite and >= 0, got {touch_tol!r}")
    if isinstance(max_depth, bool) or not isinstance(max_depth, (int, np.integer)):
        raise ValueError(f"max_depth must be an integer >= 0, got {max_depth!r}")
    if max_depth < 0:
        raise ValueError(f"max_depth must be an integer >= 0, got {max_depth!r}")
    return np.broadcast_to(pre, (k,))


def mode_invariance_ok(
    biped: Biped,
    x0,
    x1,
    h,
    mode,
    pre_impact_end=False,
    samples: int = 16,
    touch_tol: float = 1e-9,
    max_depth: int = 12,
) -> np.ndarray:
    """Only the verdict ``mode_invariance(...).ok`` (k,) bool, without the diagnostics.

    The same certified check as :func:`mode_invariance` (same rules, bounds, witnesses and
    ``eps_g``), organised for speed (the graph build calls it on every candidate edge):

    * an edge that fails an endpoint rule is not sampled; the interior is first sampled at
      every (samples // 4)-th grid time with g alone (one cos per link), and an edge with a
      witness there is dropped before the full grid;
    * on the grid only g is computed; the chord bound needs nothing else, and g' is evaluated
      only at the ends of the (few) intervals the chord bound does not certify;
    * before the first split, intervals are re-checked with local curvature bounds;
    * the local minima are not located (no ``min_height``).

    The verdicts are those of :func:`mode_invariance` with the same arguments, except that an
    edge that ``mode_invariance`` fails only because ``max_depth`` runs out ("clearance not
    certified") may be certified here (by the extra local-bound check; with the default
    ``max_depth`` this needs a clearance within ~1e-13 m of the ground).
    Arguments as in :func:`mode_invariance`.
    """
    x0, x1, h, _ = as_edges(x0, x1, h)
    k = h.shape[0]
    _, modes = _mode_groups(mode, k)
    pre = _check_invariance_args(pre_impact_end, k, samples, touch_tol, max_depth)
    A = _coeffs(x0, x1, h)
    return _invariance(biped, A, h, modes == "L", pre, samples, touch_tol, max_depth, False).ok


def mode_invariance_ok_unchecked(
    biped: Biped,
    x0: np.ndarray,
    x1: np.ndarray,
    h: np.ndarray,
    mode: str,
    pre_impact_end: np.ndarray,
    samples: int = 16,
    touch_tol: float = 1e-9,
    max_depth: int = 12,
) -> np.ndarray:
    """:func:`mode_invariance_ok` for inputs the caller has already checked (run-time path).

    ``x0``, ``x1`` float (k, 10), ``h`` float (k,) > 0, ``mode`` "L" or "R" (one mode for the
    batch), ``pre_impact_end`` bool (k,); nothing is validated or broadcast.  The same
    certificate and verdicts as :func:`mode_invariance_ok`.
    """
    k = h.shape[0]
    is_L = np.full(k, mode == "L")
    A = _coeffs(x0, x1, h)
    return _invariance(biped, A, h, is_L, pre_impact_end, samples, touch_tol, max_depth, False).ok


# Reason codes of the mode-invariance rules (index = code, 0 = ok).
_MI_REASONS = (
    "",
    "start: swing ankle below the stance ankle (mode rule (4))",
    "start: post-impact swing foot does not lift (g'(0) < 0)",
    "end: pre-impact waypoint off the ground (|g(h)|>tol)",
    "end: touchdown not from above (g'(h) >= 0)",
    "end: foot on the ground at a non-pre-impact waypoint",
    "interior: swing ankle at or below the ground",
    "interior: clearance not certified (touches ground)",
)
_WITNESS, _UNCERTIFIED = 6, 7
_SPLIT = 8  # pieces an uncertified interval is split into


def _heights(cf, sgn, kappa, t, order):
    """Swing height g (and g', g'' for order 1, 2) at times t from link-angle coefficients.

    ``cf`` (16, ...) holds the cubic coefficients of the four link angles (row 4 i + l: t^i of
    link l) broadcastable against t; ``sgn`` is +1 (mode L) / -1 (mode R), broadcastable too.
    ``g = sgn sum_l kappa_l (-cos phi_l)`` with the signed link lengths ``kappa``
    ``kappa`` (4,) (the swing leg positive); one cos (and sin) per link and time.

    The four links are evaluated at once (a leading axis of length 4) and summed link by link
    in order 0..3, the same operations per element as a loop over the links.
    """
    C = np.asarray(cf).reshape((4, 4) + np.shape(cf)[1:])  # (coefficient, link, ...)
    t = np.asarray(t)[None]
    a0, a1, a2, a3 = C[0], C[1], C[2], C[3]
    kap = np.asarray(kappa, dtype=float).reshape((4,) + (1,) * (max(a0.ndim, t.ndim) - 1))
    phi = a3 * t
    phi += a2
    phi *= t
    phi += a1
    phi *= t
    phi += a0
    cs = np.cos(phi)
    terms = cs * -kap
    g = terms[0] + terms[1]
    g += terms[2]
    g += terms[3]
    g1 = g2 = None
    if order >= 1:
        d = (3.0 * a3) * t
        d += 2.0 * a2
        d *= t
        d += a1
        sn = np.sin(phi)
        term = sn * d
        term *= kap
        g1 = term[0] + term[1]
        g1 += term[2]
        g1 += term[3]
        if order >= 2:
            dd = (6.0 * a3) * t
            dd += 2.0 * a2
            dd *= sn
            d *= d
            d *= cs
            d += dd
            d *= kap
            g2 = d[0] + d[1]
            g2 += d[2]
            g2 += d[3]
    return (
        g * sgn,
        None if g1 is None else g1 * sgn,
        None if g2 is None else g2 * sgn,
    )


@dataclass
class _Invariance:
    code: np.ndarray  # (k,) int8 reason code, 0 = ok
    gs: np.ndarray
    ge: np.ndarray
    ds: np.ndarray
    de: np.ndarray
    start_touch: np.ndarray
    end_touch: np.ndarray
    brackets: tuple | None  # (edge, a, b) of the interior local minima (if collected)
    P: np.ndarray  # (16, k) link-angle coefficients
    sgn: np.ndarray  # (k,)
    kappa: tuple  # signed link lengths

    @property
    def ok(self) -> np.ndarray:
        return self.code == 0


def _invariance(biped, A, h, is_L, pre, samples, touch_tol, max_depth, collect):
    """The certificate of :func:`mode_invariance` (its docstring) on coefficient batch A.

    ``collect``: also sample edges that failed at an endpoint and collect the brackets of the
    interior local minima of every edge (for ``min_height``); else an edge that fails is
    dropped at once (interior samples only for edges that pass the endpoint rules, refinement
    only of edges without a witness).
    """
    k = h.shape[0]
    n = int(samples)
    P = _link_coeffs(A)
    sgn = np.where(is_L, 1.0, -1.0)
    lengths = _link_lengths(biped).tolist()
    kappa = tuple((np.array([-1.0, -1.0, 1.0, 1.0]) * lengths).tolist())

    # Endpoints: g, g', g'' at t = 0 and t = h.
    ends = np.stack([np.zeros(k), h], axis=1)
    gE, g1E, g2E = _heights(P[:, :, None], sgn[:, None], kappa, ends, 2)
    gs, ge, ds, de = gE[:, 0], gE[:, 1], g1E[:, 0], g1E[:, 1]
    g2s, g2e = g2E[:, 0], g2E[:, 1]

    code = np.zeros(k, dtype=np.int8)

    def fail(mask, c):
        new = mask & (code == 0)
        code[new] = c

    start_touch = np.abs(gs) <= touch_tol
    end_touch = pre & (np.abs(ge) <= touch_tol)
    fail(gs < -touch_tol, 1)
    fail(start_touch & (ds < 0), 2)
    fail(pre & (np.abs(ge) > touch_tol), 3)
    fail(end_touch & (de >= 0), 4)
    fail(~pre & (ge <= touch_tol), 5)
    c = np.minimum(0.0, np.minimum(np.where(start_touch, gs, 0.0), np.where(end_touch, ge, 0.0)))
    # Rounding of a computed height (difference of two ankle heights ~ leg length): a height
    # within eps_g of the threshold cannot be told from a touch, so certificates must clear
    # c + eps_g and samples at or below it are witnesses.
    eps_g = 16.0 * np.finfo(float).eps * biped.params.leg_length
    ceps = c + eps_g

    # Interior samples (of the edges still alive, or of all when collecting).
    rows = np.arange(k) if collect else np.flatnonzero(code == 0)
    if not collect and n >= 8:
        # Cheap rejection first: g alone (one cos per link) at every (n // 4)-th grid time;
        # a sample there at or below c + eps_g is the same witness the full grid would give.
        tc = (np.arange(n // 4, n, n // 4) / n)[None, :] * h[rows, None]
        gc = _heights(P[:, rows, None], sgn[rows, None], kappa, tc, 0)[0]
        low = (gc <= ceps[rows, None]).any(axis=1)
        code[rows[low]] = _WITNESS
        rows = rows[~low]
    hr = h[rows]
    tg = (np.arange(n + 1) / n)[None, :] * hr[:, None]
    tg[:, -1] = hr  # exact endpoint
    # g' on the grid only when collecting (brackets); else only where the chord bound fails.
    gi, g1i, _ = _heights(P[:, rows, None], sgn[rows, None], kappa, tg[:, 1:-1], int(collect))
    low = (gi <= ceps[rows, None]).any(axis=1)
    fail(_mask(k, rows[low]), _WITNESS)
    G = np.concatenate([gs[rows, None], gi, ge[rows, None]], axis=1)
    G1 = np.concatenate([ds[rows, None], g1i, de[rows, None]], axis=1) if collect else None

    br_e, br_a, br_b = [], [], []

    def add_brackets(e, a, b, g1a, g1b):
        m = (g1a < 0) & (g1b >= 0)
        br_e.append(e[m])
        br_a.append(a[m])
        br_b.append(b[m])

    if collect:
        add_brackets(
            np.repeat(rows, n),
            tg[:, :-1].ravel(),
            tg[:, 1:].ravel(),
            G1[:, :-1].ravel(),
            G1[:, 1:].ravel(),
        )

    def certify(ie, ia, ib, iga, igb, i1a, i1b, L2, L3, col=None):
        """Certified intervals; per-edge values by ie, or by the (K, 1) columns ``col``."""
        if col is None:
            ce, st, et, cc, g2a, g2b, he = (
                x[ie] for x in (ceps, start_touch, end_touch, c, g2s, g2e, h)
            )
        else:
            ce, st, et, cc, g2a, g2b, he = col
        d = ib - ia
        q2 = L2 * d**2
        cert = np.minimum(iga, igb) - q2 / 8.0 > ce
        cert |= np.minimum(iga, iga + i1a * d - 0.5 * q2) > ce
        cert |= np.minimum(igb, igb - i1b * d - 0.5 * q2) > ce
        if st.any() or et.any():
            q3 = L3 * d**2 / 6.0
            open_l = st & (ia == 0.0)
            ql = i1a + 0.5 * g2a * d - q3
            cert |= open_l & (iga >= cc) & (i1a >= 0) & (ql > 0)
            open_r = et & (ib == he)
            qr = -i1b + 0.5 * g2b * d - q3
            cert |= open_r & (igb >= cc) & (i1b <= 0) & (qr > 0)
        return cert

    # Level 0 on the (edges, intervals) grid of the live edges, with per-edge bounds over
    # [0, h] (cheap); local bounds once refining.
    live = code[rows] == 0
    rl = rows[live]
    if not live.all():
        tg, G = tg[live], G[live]
        G1 = G1[live] if collect else None
    L2g, L3g = _bounds(P[4:, rl], np.zeros(rl.size), h[rl], lengths)
    ta, tb, Ga, Gb = tg[:, :-1], tg[:, 1:], G[:, :-1], G[:, 1:]
    if collect:
        col = tuple(x[rl, None] for x in (ceps, start_touch, end_touch, c, g2s, g2e, h))
        args = (ta, tb, Ga, Gb, G1[:, :-1], G1[:, 1:], L2g[:, None], L3g[:, None], col)
        r, j = np.nonzero(~certify(None, *args))  # row-major: edge by edge, in time order
        ie = rl[r]
        ia, ib, iga, igb = ta[r, j], tb[r, j], Ga[r, j], Gb[r, j]
        i1a, i1b = G1[r, j], G1[r, j + 1]
    else:
        # The chord bound needs g alone; g' only at the ends of the intervals it fails on.
        chord = np.minimum(Ga, Gb) - L2g[:, None] * (tb - ta) ** 2 / 8.0 > ceps[rl, None]
        r, j = np.nonzero(~chord)
        ie = rl[r]
        ia, ib, iga, igb = ta[r, j], tb[r, j], Ga[r, j], Gb[r, j]
        g1ab = _heights(P[:, np.tile(ie, 2)], np.tile(sgn[ie], 2), kappa, np.r_[ia, ib], 1)[1]
        i1a, i1b = g1ab[: ie.size], g1ab[ie.size :]
        keep = ~certify(ie, ia, ib, iga, igb, i1a, i1b, L2g[r], L3g[r])
        ie, ia, ib, iga, igb, i1a, i1b = (x[keep] for x in (ie, ia, ib, iga, igb, i1a, i1b))
        if ie.size:  # second chance with local bounds before splitting
            L2, L3 = _bounds(P[4:, ie], ia, ib, lengths)
            keep = ~certify(ie, ia, ib, iga, igb, i1a, i1b, L2, L3)
            ie, ia, ib, iga, igb, i1a, i1b = (x[keep] for x in (ie, ia, ib, iga, igb, i1a, i1b))

    frac = np.arange(1, _SPLIT) / _SPLIT
    for depth in range(int(max_depth) + 1):
        if depth > 0:
            alive = code[ie] == 0
            if not alive.all():
                ie, ia, ib, iga, igb, i1a, i1b = (
                    x[alive] for x in (ie, ia, ib, iga, igb, i1a, i1b)
                )
            if ie.size == 0:
                break
            L2, L3 = _bounds(P[4:, ie], ia, ib, lengths)
            keep = ~certify(ie, ia, ib, iga, igb, i1a, i1b, L2, L3)
            ie, ia, ib, iga, igb, i1a, i1b = (x[keep] for x in (ie, ia, ib, iga, igb, i1a, i1b))
        if ie.size == 0:
            break
        if depth == max_depth:
            fail(_mask(k, ie), _UNCERTIFIED)
            break
        # Split each uncertified interval into _SPLIT pieces.
        ne = np.repeat(ie, _SPLIT - 1)
        nt = (ia[:, None] + (ib - ia)[:, None] * frac[None, :]).ravel()
        ng, n1, _ = _heights(P[:, ne], sgn[ne], kappa, nt, 1)
        fail(_mask(k, ne[ng <= ceps[ne]]), _WITNESS)
        m = ie.size
        T = np.concatenate([ia[:, None], nt.reshape(m, -1), ib[:, None]], axis=1)
        G = np.concatenate([iga[:, None], ng.reshape(m, -1), igb[:, None]], axis=1)
        G1 = np.concatenate([i1a[:, None], n1.reshape(m, -1), i1b[:, None]], axis=1)
        ie = np.repeat(ie, _SPLIT)
        ia, ib = T[:, :-1].ravel(), T[:, 1:].ravel()
        iga, igb = G[:, :-1].ravel(), G[:, 1:].ravel()
        i1a, i1b = G1[:, :-1].ravel(), G1[:, 1:].ravel()
        if collect:
            add_brackets(ie, ia, ib, i1a, i1b)

    brackets = tuple(np.concatenate(x) for x in (br_e, br_a, br_b)) if collect else None
    return _Invariance(code, gs, ge, ds, de, start_touch, end_touch, brackets, P, sgn, kappa)


def _link_coeffs(A):
    """Cubic coefficients of the link angles (``A @ _LINKS.T``) as rows P (16, k), 4 i + l."""
    At = np.ascontiguousarray(A.transpose(1, 2, 0))  # (4 coeffs, 5 joints, k)
    P = np.empty((4, 4, A.shape[0]))
    np.subtract(At[:, 1], At[:, 0], out=P[:, 0])  # thigh l: q1 - q0
    np.subtract(P[:, 0], At[:, 3], out=P[:, 1])  # shank l: q1 - q0 - q3
    np.subtract(At[:, 2], At[:, 0], out=P[:, 2])  # thigh r: q2 - q0
    np.subtract(P[:, 2], At[:, 4], out=P[:, 3])  # shank r: q2 - q0 - q4
    return P.reshape(16, -1)


def _mask(k, idx):
    m = np.zeros(k, dtype=bool)
    m[idx] = True
    return m
