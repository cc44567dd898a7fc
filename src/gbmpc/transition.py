"""Inter-waypoint control: the cubic of eq. (10), its costs, mode invariance, real time (III-F).

Between two waypoints ``x0 = (q0, qd0)`` and ``x1 = (q1, qd1)`` (each in R^10, angles [rad],
rates [rad/s]) and a transition time ``h`` [s] the optimal trajectory of Problem 2 is the cubic
Hermite spline ``q*(t)`` of eq. (10); its acceleration ``v*(t) = q̈*(t)`` is linear in t.

Costs of an edge (``u`` [N m] is the 6-vector of inputs, ``R`` (6, 6) its weight):

* :func:`midpoint_cost` -- the paper's ``J̃*_v`` (eq. 8/11) in the closed form of model.md:
  ``ū(t) = B_I^-1 (M_I(q̄) v*(t) + h_I(q̄, q̄̇))`` is linear in t, so
  ``J̃* = (h/3) (ū0ᵀ R̂ ū0 + ū0ᵀ R̂ ūh + ūhᵀ R̂ ūh)`` with q̄, q̄̇ the midpoint state.
* :func:`exact_cost` -- ``∫_0^h uᵀ R u dt`` with u from exact inverse dynamics along the cubic,
  by Gauss--Legendre quadrature.

:func:`mode_invariance` certifies (not just samples) that the swing ankle stays above the stance
ankle on the open interval, :func:`realtime_input` and :class:`InterWaypointController` are the
III-F control law.

Batched functions accept one edge (x0, x1 of shape (10,), scalar h) or k edges (shape (k, 10),
h scalar or (k,)); ``mode`` is ``"L"``/``"R"`` or an array of k modes (edges are grouped by mode
and each group is evaluated in one batched call; there is no Python loop per edge).

Measured on the development machine (2 shared cores under load ~3.5, numpy 2.4, Pinocchio 4.1,
generated closed-form batch kernels of ``gbmpc.kernels``), 1e4 random mode-L edges, best of 3:

* ``midpoint_cost``: 1.5 µs per edge;
* ``exact_cost`` (8 Gauss--Legendre nodes): 15 µs per edge;
* ``mode_invariance``: 14--17 µs per edge with ``samples=64``, 7--8 µs with ``samples=16``
  (the verdict is certified either way; fewer samples only move work to the refinement;
  most of the time goes into locating the local minima for ``min_height``);
* the verdict alone (``_mode_invariance_ok``, used by the graph build): 4 µs per edge with
  ``samples=64``, 1.7 µs with ``samples=16`` (2--3 µs on the candidate sets of
  ``benchmarks/bench_graph.py``, where ~40 % of the candidates fail);
* ``InterWaypointController.input``: 7 µs per call (``realtime_input``, which validates
  and rebuilds the cubic each call, ~100 µs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gbmpc.model import MODES, Biped, check_mode, check_vector

__all__ = [
    "hermite_coefficients",
    "cubic",
    "midpoint_cost",
    "exact_cost",
    "ModeInvariance",
    "mode_invariance",
    "swing_height_derivatives",
    "realtime_input",
    "InterWaypointController",
    "check_weight",
    "MEASURED",
]

#: Timings of the module docstring [µs per edge, or per call for the controller].
MEASURED: dict[str, float] = {
    "midpoint_cost": 1.5,
    "exact_cost_8_nodes": 15.0,
    "mode_invariance_64_samples": 17.0,
    "mode_invariance_16_samples": 8.0,
    "mode_invariance_verdict_16_samples": 1.7,
    "InterWaypointController.input": 7.3,
}


# ---------------------------------------------------------------------------- validation
#: Allowed transition times of an edge [s]: below 1 µs the cubic's coefficients (∝ 1/h³)
#: leave the float range for ordinary states; no motion lasts 10⁶ s.
H_MIN = 1e-6
H_MAX = 1e6
#: Largest allowed |entry| of a state (rad, rad/s) given to the edge functions.
STATE_MAX = 1e6


def _as_edges(x0, x1, h, positive_h: bool = True):
    """Validate and broadcast an edge batch.

    Returns x0 (k, 10), x1 (k, 10), h (k,), and ``batched`` (False for a single edge).
    ``positive_h=False`` leaves the sign of h to the caller (impact edges have h = 0).
    """
    x0 = check_vector(x0, "x0", 10, batch=True)
    x1 = check_vector(x1, "x1", 10, batch=True)
    if isinstance(h, str | bytes | bool) or np.iscomplexobj(h):
        raise ValueError(f"h must be a real scalar or (k,) array, got {type(h).__name__}")
    try:
        h_arr = np.asarray(h, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"h must be a real scalar or (k,) array, got {type(h).__name__}") from exc
    if h_arr.ndim > 1:
        raise ValueError(f"h must be a scalar or have shape (k,), got {h_arr.shape}")
    if not np.all(np.isfinite(h_arr)):
        raise ValueError(f"h must be finite, got {h_arr}")
    if positive_h and np.any((h_arr < H_MIN) | (h_arr > H_MAX)):
        raise ValueError(
            f"h must be a transition time in [{H_MIN:g}, {H_MAX:g}] s (allowed: "
            f"[{H_MIN:g}, {H_MAX:g}]), got {h_arr}"
        )
    for nm, a in (("x0", x0), ("x1", x1)):
        big = float(a @ a) > STATE_MAX**2 if a.ndim == 1 else np.max(np.abs(a), initial=0.0)
        if big is True or (big is not False and big > STATE_MAX):
            raise ValueError(f"{nm} entries must satisfy |x| <= {STATE_MAX:g} (allowed range)")
    batched = x0.ndim == 2 or x1.ndim == 2 or h_arr.ndim == 1
    sizes = {a.shape[0] for a in (x0, x1) if a.ndim == 2}
    if h_arr.ndim == 1:
        sizes.add(h_arr.shape[0])
    if len(sizes) > 1:
        sizes.discard(1)
    if len(sizes) > 1:
        raise ValueError(
            f"x0, x1 and h have incompatible batch sizes: x0 {x0.shape}, x1 {x1.shape}, "
            f"h {h_arr.shape}"
        )
    k = sizes.pop() if sizes else 1
    x0 = np.broadcast_to(np.atleast_2d(x0), (k, 10))
    x1 = np.broadcast_to(np.atleast_2d(x1), (k, 10))
    h_arr = np.broadcast_to(np.atleast_1d(h_arr), (k,))
    return x0, x1, h_arr, batched


def _mode_groups(mode, k: int):
    """Split k edges by mode: list of (mode, index array) and the per-edge mode array."""
    if isinstance(mode, str):
        check_mode(mode, "mode")
        return [(mode, np.arange(k))], np.full(k, mode)
    try:
        m = np.asarray(mode)
    except Exception as exc:  # pragma: no cover - defensive
        raise ValueError(f"mode must be 'L', 'R' or an array of them, got {mode!r}") from exc
    if m.ndim == 0:
        raise ValueError(f"mode must be 'L', 'R' or an array of {k} of them, got {mode!r}")
    if m.ndim != 1 or m.shape[0] != k:
        raise ValueError(f"mode must be 'L', 'R' or an array of {k} of them, got shape {m.shape}")
    m = m.astype(object)
    bad = ~np.isin(m, np.array(MODES, dtype=object))
    if np.any(bad):
        raise ValueError(f"mode entries must be 'L' or 'R', got {m[bad][0]!r}")
    groups = [(md, np.flatnonzero(m == md)) for md in MODES]
    return [(md, idx) for md, idx in groups if idx.size], m.astype("<U1")


def check_weight(R, name: str = "R") -> np.ndarray:
    """Validate the input weight R (6, 6): finite, symmetric, positive semi-definite.

    ``None`` gives the identity (model.md default).
    """
    if R is None:
        return np.eye(6)
    try:
        R = np.asarray(R, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real (6, 6) array") from exc
    if R.shape != (6, 6):
        raise ValueError(f"{name} must have shape (6, 6), got {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError(f"{name} must be finite")
    scale = max(1.0, float(np.max(np.abs(R))))
    if np.max(np.abs(R - R.T)) > 1e-12 * scale:
        raise ValueError(f"{name} must be symmetric")
    if np.min(np.linalg.eigvalsh(R)) < -1e-12 * scale:
        raise ValueError(f"{name} must be positive semi-definite")
    return R


def _out(values, batched):
    return values if batched else values[0]


# ---------------------------------------------------------------------------- the cubic
def _coeffs(x0, x1, h):
    """Power-basis coefficients (k, 4, 5) of q*(t) = a0 + a1 t + a2 t^2 + a3 t^3."""
    q0, qd0 = x0[:, :5], x0[:, 5:]
    q1, qd1 = x1[:, :5], x1[:, 5:]
    hh = h[:, None]
    dq = q1 - q0
    a2 = (3.0 * dq - hh * (2.0 * qd0 + qd1)) / hh**2
    a3 = (-2.0 * dq + hh * (qd0 + qd1)) / hh**3
    return np.stack([q0, qd0, a2, a3], axis=1)


def hermite_coefficients(x0, x1, h) -> np.ndarray:
    """Coefficients of the cubic Hermite spline of eq. (10).

    ``q*(t) = a0 + a1 t + a2 t^2 + a3 t^3`` with ``q*(0) = q0, q̇*(0) = qd0, q*(h) = q1,
    q̇*(h) = qd1``; this is the paper's matrix of eq. (10) times ``(1, t, t^2, t^3)``.

    Parameters
    ----------
    x0, x1 : array_like, shape (10,) or (k, 10)
        Start and end states ``(q, q̇)`` [rad, rad/s].
    h : float or array_like (k,)
        Transition time [s], > 0.

    Returns
    -------
    ndarray, shape (4, 5) or (k, 4, 5)
        Rows ``a0 = q0`` [rad], ``a1 = qd0`` [rad/s], ``a2`` [rad/s^2], ``a3`` [rad/s^3].
    """
    x0, x1, h, batched = _as_edges(x0, x1, h)
    return _out(_coeffs(x0, x1, h), batched)


def _eval(A, t):
    """Evaluate q, q̇, v of coefficient batch A (k, 4, 5) at t (k, m) -> each (k, m, 5)."""
    t = t[..., None]
    a0, a1, a2, a3 = (A[:, i, None, :] for i in range(4))
    q = a0 + t * (a1 + t * (a2 + t * a3))
    qd = a1 + t * (2.0 * a2 + 3.0 * t * a3)
    v = 2.0 * a2 + 6.0 * t * a3
    return q, qd, v


def cubic(x0, x1, h, t):
    """Evaluate the cubic of eq. (10): posture, rate and acceleration ``v = q̈*``.

    Parameters
    ----------
    x0, x1 : array_like, shape (10,) or (k, 10)
        Start and end states [rad, rad/s].
    h : float or array_like (k,)
        Transition time [s], > 0.
    t : float, array_like (m,) or (k, m)
        Times since the start of the edge [s]; a 1-D t is shared by all edges, a 2-D t gives
        per-edge times. Values outside [0, h] extrapolate the polynomial.

    Returns
    -------
    q, qd, v : ndarray
        Shape ``batch + t.shape[-1:] + (5,)``: (5,) for one edge and scalar t, (m, 5) for one
        edge and t (m,), (k, 5) for k edges and scalar t, (k, m, 5) otherwise.
        Units rad, rad/s, rad/s^2.
    """
    x0, x1, h, batched = _as_edges(x0, x1, h)
    k = h.shape[0]
    if isinstance(t, str | bytes) or np.iscomplexobj(t):
        raise ValueError(f"t must be real, got {type(t).__name__}")
    try:
        t_arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"t must be real, got {type(t).__name__}") from exc
    if not np.all(np.isfinite(t_arr)) or np.any(np.abs(t_arr) > H_MAX):
        raise ValueError(f"t must be finite times in [-{H_MAX:g}, {H_MAX:g}] s, got {t_arr}")
    if t_arr.ndim == 0:
        tt = np.broadcast_to(t_arr, (k, 1))
    elif t_arr.ndim == 1:
        tt = np.broadcast_to(t_arr, (k, t_arr.shape[0]))
    elif t_arr.ndim == 2 and batched and t_arr.shape[0] == k:
        tt = t_arr
    else:
        raise ValueError(f"t must be a scalar, (m,) or ({k}, m) for this batch, got {t_arr.shape}")
    q, qd, v = _eval(_coeffs(x0, x1, h), tt)
    if t_arr.ndim == 0:
        q, qd, v = q[:, 0], qd[:, 0], v[:, 0]
    if not batched:
        q, qd, v = q[0], qd[0], v[0]
    return q, qd, v


# ---------------------------------------------------------------------------- costs
def midpoint_cost(biped: Biped, x0, x1, h, mode, R=None):
    """The paper's transition cost ``J̃*_v`` (eq. 8, 11) in closed form [N^2 m^2 s].

    With the state frozen at the midpoint ``q̄ = (q0 + q1)/2``, ``q̄̇ = (qd0 + qd1)/2``,
    ``ū(t) = B_I^-1 (M_I(q̄) v*(t) + h_I(q̄, q̄̇))`` is linear in t and

    ``J̃* = (h/3) (ū(0)ᵀ R̂ ū(0) + ū(0)ᵀ R̂ ū(h) + ū(h)ᵀ R̂ ū(h))``,

    which equals ``∫_0^h ||v* - Ȳ||^2_R̄ dt`` of eq. (8) exactly (model.md).

    Parameters
    ----------
    biped : Biped
    x0, x1 : array_like, shape (10,) or (k, 10)
        Start and end states [rad, rad/s].
    h : float or array_like (k,)
        Transition time [s], > 0.
    mode : {"L", "R"} or array_like of k modes
        Stance mode of each edge.
    R : array_like (6, 6), optional
        Input weight on the full u (symmetric PSD); identity by default. R̂ (the weight of
        u_I) is R without the swing-ankle row and column.

    Returns
    -------
    float or ndarray (k,)
        ``J̃*`` per edge (a float for a single edge).
    """
    x0, x1, h, batched = _as_edges(x0, x1, h)
    R = check_weight(R)
    groups, _ = _mode_groups(mode, h.shape[0])
    A = _coeffs(x0, x1, h)
    v0 = 2.0 * A[:, 2]
    vh = v0 + 6.0 * h[:, None] * A[:, 3]
    qbar = 0.5 * (x0[:, :5] + x1[:, :5])
    qdbar = 0.5 * (x0[:, 5:] + x1[:, 5:])
    out = np.empty(h.shape[0])
    for md, idx in groups:
        M = biped.mass_matrix_batch(qbar[idx], md)
        hb = biped.bias_batch(qbar[idx], qdbar[idx], md)
        Binv_T = np.linalg.inv(biped.B(md)).T
        ui = biped.input_indices(md)
        Rh = R[np.ix_(ui, ui)]
        u0 = (np.einsum("kij,kj->ki", M, v0[idx]) + hb) @ Binv_T
        uh = (np.einsum("kij,kj->ki", M, vh[idx]) + hb) @ Binv_T
        r0 = u0 @ Rh
        out[idx] = (
            h[idx]
            / 3.0
            * (np.einsum("ki,ki->k", r0, u0 + uh) + np.einsum("ki,ij,kj->k", uh, Rh, uh))
        )
    return _out(out, batched)


def exact_cost(biped: Biped, x0, x1, h, mode, R=None, nodes: int = 8):
    """``∫_0^h uᵀ R u dt`` along the cubic, u by exact inverse dynamics [N^2 m^2 s].

    ``u(t) = inverse_dynamics(q*(t), q̇*(t), v*(t))`` at the cubic's own state (not the
    frozen midpoint). Gauss--Legendre quadrature with ``nodes`` points on [0, h]; all
    edges x nodes are evaluated in one batched inverse-dynamics call per mode.

    Parameters
    ----------
    biped : Biped
    x0, x1 : array_like, shape (10,) or (k, 10)
        Start and end states [rad, rad/s].
    h : float or array_like (k,)
        Transition time [s], > 0.
    mode : {"L", "R"} or array_like of k modes
    R : array_like (6, 6), optional
        Input weight (identity by default).
    nodes : int
        Number of Gauss--Legendre nodes (>= 1). The integrand is smooth (trigonometric in
        a cubic); 8 nodes give ~1e-6 relative on typical edges, see the tests.

    Returns
    -------
    float or ndarray (k,)
    """
    x0, x1, h, batched = _as_edges(x0, x1, h)
    R = check_weight(R)
    if isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)) or nodes < 1:
        raise ValueError(f"nodes must be an integer >= 1, got {nodes!r}")
    groups, _ = _mode_groups(mode, h.shape[0])
    xi, w = np.polynomial.legendre.leggauss(int(nodes))
    t = 0.5 * h[:, None] * (xi[None, :] + 1.0)
    q, qd, v = _eval(_coeffs(x0, x1, h), t)
    out = np.empty(h.shape[0])
    n = int(nodes)
    for md, idx in groups:
        u = biped.inverse_dynamics_batch(
            q[idx].reshape(-1, 5), qd[idx].reshape(-1, 5), v[idx].reshape(-1, 5), md
        )
        uRu = np.einsum("ni,ij,nj->n", u, R, u).reshape(idx.size, n)
        out[idx] = 0.5 * h[idx] * (uRu @ w)
    return _out(out, batched)


# ---------------------------------------------------------------------------- mode invariance
# Link angles as linear maps of q: phi_thigh_l, phi_shank_l, phi_thigh_r, phi_shank_r.
_LINKS = np.array(
    [
        [-1.0, 1.0, 0.0, 0.0, 0.0],
        [-1.0, 1.0, 0.0, -1.0, 0.0],
        [-1.0, 0.0, 1.0, 0.0, 0.0],
        [-1.0, 0.0, 1.0, 0.0, -1.0],
    ]
)


def _link_lengths(biped: Biped) -> np.ndarray:
    p = biped.params
    return np.array([p.l_thigh, p.l_shank, p.l_thigh, p.l_shank])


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
    _, _, hh, _ = _as_edges(x0, x1, h)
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

    One pass per link over contiguous (n,) arrays; a, b (n,).
    """
    L2 = L3 = None
    for lk in range(4):
        c1, c2, c3 = Pc[lk], Pc[4 + lk], Pc[8 + lk]
        p1, p2 = 2.0 * c2, 3.0 * c3  # phi' = c1 + p1 t + p2 t^2
        d1 = np.maximum(np.abs(c1 + a * (p1 + a * p2)), np.abs(c1 + b * (p1 + b * p2)))
        with np.errstate(divide="ignore", invalid="ignore"):
            tv = np.where(p2 != 0.0, -p1 / (2.0 * p2), a)
        tv = np.clip(tv, a, b)
        d1 = np.maximum(d1, np.abs(c1 + tv * (p1 + tv * p2)))
        s3 = 6.0 * c3
        d2 = np.maximum(np.abs(p1 + s3 * a), np.abs(p1 + s3 * b))
        t2 = lengths[lk] * (d1**2 + d2)
        t3 = lengths[lk] * (d1**3 + 3.0 * d1 * d2 + np.abs(s3))
        L2 = t2 if L2 is None else L2 + t2
        L3 = t3 if L3 is None else L3 + t3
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
    x0, x1, h, _ = _as_edges(x0, x1, h)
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


def _mode_invariance_ok(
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
    x0, x1, h, _ = _as_edges(x0, x1, h)
    k = h.shape[0]
    _, modes = _mode_groups(mode, k)
    pre = _check_invariance_args(pre_impact_end, k, samples, touch_tol, max_depth)
    A = _coeffs(x0, x1, h)
    return _invariance(biped, A, h, modes == "L", pre, samples, touch_tol, max_depth, False).ok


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
    """
    g = g1 = g2 = None
    for lk, kap in enumerate(kappa):
        a0, a1, a2, a3 = cf[lk], cf[4 + lk], cf[8 + lk], cf[12 + lk]
        phi = a3 * t
        phi += a2
        phi *= t
        phi += a1
        phi *= t
        phi += a0
        cs = np.cos(phi)
        g = cs * -kap if g is None else g - kap * cs
        if order >= 1:
            d = (3.0 * a3) * t
            d += 2.0 * a2
            d *= t
            d += a1
            sn = np.sin(phi)
            term = sn * d
            g1 = term * kap if g1 is None else g1 + kap * term
            if order >= 2:
                dd = (6.0 * a3) * t
                dd += 2.0 * a2
                dd *= sn
                d *= d
                d *= cs
                d += dd
                g2 = d * kap if g2 is None else g2 + kap * d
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


# ---------------------------------------------------------------------------- real time
def realtime_input(biped: Biped, x_start_measured, x_target, h, tau, q, qd, mode) -> np.ndarray:
    """The III-F control law: u(t) = inverse dynamics of v*(tau) on the measured state.

    ``v*(tau; x(t_k), x_{k+1}, h)`` is the acceleration of the cubic re-anchored at the state
    measured at the start of the edge; u makes ``q̈ = v*`` exactly at the measured current
    state ``(q, qd)``.

    Parameters
    ----------
    biped : Biped
    x_start_measured : array_like (10,)
        State measured at the start of the edge, x(t_k) [rad, rad/s].
    x_target : array_like (10,)
        Target waypoint x_{k+1}.
    h : float
        Transition time of the edge [s], > 0.
    tau : float
        Time since the start of the edge [s] (``t - t_k``).
    q, qd : array_like (5,)
        Measured current posture and rate [rad, rad/s].
    mode : {"L", "R"}

    Returns
    -------
    ndarray (6,)
        Input u [N m], swing-ankle torque 0.
    """
    x0 = check_vector(x_start_measured, "x_start_measured", 10)
    x1 = check_vector(x_target, "x_target", 10)
    if np.ndim(h) != 0:
        raise ValueError(f"h must be a scalar, got shape {np.shape(h)}")
    if np.ndim(tau) != 0 or not np.isfinite(tau):
        raise ValueError(f"tau must be a finite scalar, got {tau!r}")
    check_mode(mode, "mode")
    _, _, v = cubic(x0, x1, h, float(tau))
    return biped.inverse_dynamics(q, qd, v, mode)


class InterWaypointController:
    """Real-time III-F controller: one cubic evaluation and one RNEA per call.

    ``start_edge`` computes the cubic (re-anchored at the measured state) once per edge;
    ``input`` then costs one affine evaluation of ``v*`` plus one Pinocchio RNEA on the
    measured state, with preallocated buffers (the only allocation is Pinocchio's return).

    Parameters
    ----------
    biped : Biped

    Notes
    -----
    Uses the Pinocchio stance model of ``biped`` (its coordinate map ``q_pin = T q``) with
    a private ``pinocchio.Data``, so it does not disturb other users of ``biped``. The
    result equals :func:`realtime_input` (tested at 1e-12).
    """

    def __init__(self, biped: Biped) -> None:
        if not isinstance(biped, Biped):
            raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
        self.biped = biped
        self._stance = {}
        for md in MODES:
            mm = biped._mm(md)
            self._stance[md] = (
                mm.model,
                mm.model.createData(),
                np.ascontiguousarray(mm.T),
                np.ascontiguousarray(mm.T.T),
                np.ascontiguousarray(mm.Binv),
                np.asarray(mm.u_index),
            )
        self.mode: str | None = None
        self.h = 0.0
        self._c2 = np.zeros(5)  # v*(tau) = c2 + c3 * tau
        self._c3 = np.zeros(5)
        self._v = np.zeros(5)
        self._qp = np.zeros(5)
        self._qdp = np.zeros(5)
        self._vp = np.zeros(5)
        self._gen = np.zeros(5)
        self._uI = np.zeros(5)
        self._u = np.zeros(6)

    def start_edge(self, x_measured, x_target, h, mode) -> None:
        """Begin an edge: fit the cubic from the measured x(t_k) to the target in time h.

        Parameters
        ----------
        x_measured, x_target : array_like (10,)
            Measured state at the edge start and target waypoint [rad, rad/s].
        h : float
            Transition time [s], > 0.
        mode : {"L", "R"}
        """
        x0 = check_vector(x_measured, "x_measured", 10)
        x1 = check_vector(x_target, "x_target", 10)
        if np.ndim(h) != 0:
            raise ValueError(f"h must be a scalar, got shape {np.shape(h)}")
        self.mode = check_mode(mode, "mode")
        A = hermite_coefficients(x0, x1, h)
        self.h = float(h)
        self._c2[:] = 2.0 * A[2]
        self._c3[:] = 6.0 * A[3]

    def input(self, tau: float, q, qd, out: np.ndarray | None = None) -> np.ndarray:
        """Input u (6,) [N m] at time ``tau`` [s] into the edge for the measured (q, qd).

        ``q``, ``qd`` must be float arrays of shape (5,) (not validated: hot path).
        The result is written to ``out`` if given, else to an internal buffer that the
        next call overwrites (copy it to keep it).
        """
        if self.mode is None:
            raise RuntimeError("start_edge must be called before input")
        model, data, T, TT, Binv, ui = self._stance[self.mode]
        v = self._v
        np.multiply(self._c3, tau, out=v)
        v += self._c2
        np.dot(T, q, out=self._qp)
        np.dot(T, qd, out=self._qdp)
        np.dot(T, v, out=self._vp)
        tau_pin = pin.rnea(model, data, self._qp, self._qdp, self._vp)
        np.dot(TT, tau_pin, out=self._gen)
        np.dot(Binv, self._gen, out=self._uI)
        u = self._u if out is None else out
        u[:] = 0.0
        u[ui] = self._uI
        return u
