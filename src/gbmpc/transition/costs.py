"""Transition costs of an edge: the paper's midpoint J̃*_v (eq. 8/11) and the exact cost."""

from __future__ import annotations

import numpy as np

from gbmpc.model import Biped
from gbmpc.transition.edges import _mode_groups, _out, as_edges, check_weight
from gbmpc.transition.hermite import _coeffs, _eval

__all__ = ["midpoint_cost", "exact_cost"]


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
    x0, x1, h, batched = as_edges(x0, x1, h)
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
    x0, x1, h, batched = as_edges(x0, x1, h)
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
