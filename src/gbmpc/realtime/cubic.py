"""The cubic of eq. (10) on plain 5-vectors, for the 1 kHz path.

``q*(τ) = a0 + a1 τ + a2 τ² + a3 τ³`` with ``q*(0) = q0``, ``q̇*(0) = q̇0``, ``q*(h) = q1``,
``q̇*(h) = q̇1``.  :func:`gbmpc.transition.hermite_coefficients` is the batched, validated
version used offline; this one writes into a caller's (4, 5) buffer and allocates nothing.
"""

from __future__ import annotations

import numpy as np

__all__ = ["fit_cubic", "eval_cubic"]


def fit_cubic(x0: np.ndarray, x1: np.ndarray, h: float, out: np.ndarray) -> np.ndarray:
    """Write the coefficients of the cubic from ``x0`` to ``x1`` in ``h`` s into ``out``.

    Parameters
    ----------
    x0, x1 : ndarray (10,)
        Start and end states (q, q̇) [rad, rad/s] (not validated: hot path).
    h : float
        Duration [s], > 0.
    out : ndarray (4, 5)
        Rows a0 [rad], a1 [rad/s], a2 [rad/s²], a3 [rad/s³].

    Returns
    -------
    ndarray (4, 5)
        ``out``.
    """
    q0, qd0, q1, qd1 = x0[:5], x0[5:], x1[:5], x1[5:]
    a0, a1, a2, a3 = out[0], out[1], out[2], out[3]
    hh = h * h
    np.subtract(q1, q0, out=a3)  # dq
    np.multiply(qd0, 2.0, out=a2)  # a2 = (3 dq - h (2 qd0 + qd1)) / h^2
    a2 += qd1
    a2 *= -h
    a2 += a3
    a2 += a3
    a2 += a3
    a2 /= hh
    np.add(qd0, qd1, out=a0)  # a3 = (-2 dq + h (qd0 + qd1)) / h^3
    a0 *= h
    a3 *= -2.0
    a3 += a0
    a3 /= hh * h
    a0[:] = q0
    a1[:] = qd0
    return out


def eval_cubic(A: np.ndarray, tau: float, q: np.ndarray, qd: np.ndarray, v: np.ndarray) -> None:
    """Evaluate q*(τ), q̇*(τ), v*(τ) = q̈*(τ) of coefficients ``A`` (4, 5) into q, qd, v."""
    a0, a1, a2, a3 = A[0], A[1], A[2], A[3]
    np.multiply(a3, tau, out=q)
    q += a2
    q *= tau
    q += a1
    q *= tau
    q += a0
    np.multiply(a3, 3.0 * tau, out=qd)
    qd += 2.0 * a2
    qd *= tau
    qd += a1
    np.multiply(a3, 6.0 * tau, out=v)
    v += 2.0 * a2
