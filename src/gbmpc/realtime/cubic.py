"""The cubic of eq. (10) on plain 5-vectors, for the 1 kHz path.

``q*(τ) = a0 + a1 τ + a2 τ² + a3 τ³`` with ``q*(0) = q0``, ``q̇*(0) = q̇0``, ``q*(h) = q1``,
``q̇*(h) = q̇1``.  :func:`gbmpc.transition.hermite_coefficients` is the batched, validated
version used offline; this one writes into a caller's buffers and allocates nothing.
:func:`tracking_error` (compiled) is the measured state's distance from the cubic, in
tolerances.

The coefficients are linear in the end states: ``A = B(h) Z`` with ``Z = [q0; q̇0; q1; q̇1]``
(4, 5) and the Hermite basis

``B(h) = [[1, 0, 0, 0], [0, 1, 0, 0], [-3/h², -2/h, 3/h², -1/h], [2/h³, 1/h², -2/h³, 1/h²]]``,

so a fit is one (6, 4) × (4, 5) product: the rows ``a0 … a3`` and the acceleration rows
``c2 = 2 a2``, ``c3 = 6 a3`` (``q̈*(τ) = c2 + c3 τ``) at once.
"""

from __future__ import annotations

import numpy as np

from gbmpc.realtime._compiled import tracking_error

__all__ = ["CubicFitter", "fit_cubic", "eval_cubic", "tracking_error"]


class CubicFitter:
    """Fits of the cubic into caller-owned (6, 5) buffers, with the basis buffer reused.

    ``fit(x0, x1, h, out)`` writes ``out[:4] = (a0, a1, a2, a3)`` and
    ``out[4:] = (c2, c3)``; nothing is allocated or validated (hot path).
    """

    __slots__ = ("_B", "_Bh", "_Z", "_z0", "_z1")

    def __init__(self) -> None:
        self._B = np.zeros((6, 4))
        self._B[0, 0] = 1.0
        self._B[1, 1] = 1.0
        self._Bh = self._B[2:].reshape(-1)  # the h-dependent rows, flat (a view)
        self._Z = np.zeros((4, 5))
        z = self._Z.reshape(-1)
        self._z0 = z[:10]  # [q0, q̇0] (views)
        self._z1 = z[10:]  # [q1, q̇1]

    def fit(self, x0: np.ndarray, x1: np.ndarray, h: float, out: np.ndarray) -> np.ndarray:
        """Coefficients of the cubic from ``x0`` to ``x1`` (10,) in ``h`` s into ``out`` (6, 5)."""
        self._z0[:] = x0
        self._z1[:] = x1
        r = 1.0 / h
        r2 = r * r
        r3 = r2 * r
        # rows a2, a3, c2 = 2 a2, c3 = 6 a3 of B(h)
        self._Bh[:] = (
            -3.0 * r2, -2.0 * r, 3.0 * r2, -r,
            2.0 * r3, r2, -2.0 * r3, r2,
            -6.0 * r2, -4.0 * r, 6.0 * r2, -2.0 * r,
            12.0 * r3, 6.0 * r2, -12.0 * r3, 6.0 * r2,
        )  # fmt: skip
        return np.dot(self._B, self._Z, out=out)


_FITTER = CubicFitter()


def fit_cubic(x0: np.ndarray, x1: np.ndarray, h: float, out: np.ndarray) -> np.ndarray:
    """Write the coefficients of the cubic from ``x0`` to ``x1`` in ``h`` s into ``out``.

    Parameters
    ----------
    x0, x1 : ndarray (10,)
        Start and end states (q, q̇) [rad, rad/s] (not validated: hot path).
    h : float
        Duration [s], > 0.
    out : ndarray (4, 5) or (6, 5)
        Rows a0 [rad], a1 [rad/s], a2 [rad/s²], a3 [rad/s³]; with six rows also the
        acceleration rows c2 = 2 a2 [rad/s²], c3 = 6 a3 [rad/s³].

    Returns
    -------
    ndarray
        ``out``.

    Notes
    -----
    Uses a module-level :class:`CubicFitter` (not thread-safe; a controller owns its own).
    """
    if out.shape[0] == 6:
        return _FITTER.fit(x0, x1, h, out)
    buf = _FITTER.fit(x0, x1, h, np.empty((6, 5)))
    out[:] = buf[:4]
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
