"""The cubic Hermite spline of eq. (10) between two waypoints and its coefficients."""

from __future__ import annotations

import numpy as np

from gbmpc.transition.edges import H_MAX, _out, as_edges

__all__ = ["hermite_coefficients", "hermite_coefficients_unchecked", "cubic"]


def _coeffs(x0, x1, h):
    """Power-basis coefficients (k, 4, 5) of q*(t) = a0 + a1 t + a2 t^2 + a3 t^3."""
    q0, qd0 = x0[:, :5], x0[:, 5:]
    q1, qd1 = x1[:, :5], x1[:, 5:]
    hh = h[:, None]
    dq = q1 - q0
    a2 = (3.0 * dq - hh * (2.0 * qd0 + qd1)) / hh**2
    a3 = (-2.0 * dq + hh * (qd0 + qd1)) / hh**3
    return np.stack([q0, qd0, a2, a3], axis=1)


def hermite_coefficients_unchecked(x0: np.ndarray, x1: np.ndarray, h: np.ndarray) -> np.ndarray:
    """:func:`hermite_coefficients` of float (k, 10), (k, 10), (k,) arrays, not validated.

    For callers that checked their inputs (the controller's run-time planner): (k, 4, 5).
    """
    return _coeffs(x0, x1, h)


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
    x0, x1, h, batched = as_edges(x0, x1, h)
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
    x0, x1, h, batched = as_edges(x0, x1, h)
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
