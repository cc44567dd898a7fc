"""Inter-waypoint control: the cubic of eq. (10), its costs, mode invariance, real time (III-F).

A package of one concept per module, all names re-exported here:

* :mod:`~gbmpc.transition.edges` -- validation of edge batches (:func:`as_edges`,
  :func:`check_weight`; h in [``H_MIN``, ``H_MAX``] = [1e-6, 1e6] s, |state| <= ``STATE_MAX``
  = 1e6);
* :mod:`~gbmpc.transition.hermite` -- the cubic (:func:`hermite_coefficients`, :func:`cubic`);
* :mod:`~gbmpc.transition.costs` -- :func:`midpoint_cost`, :func:`exact_cost`;
* :mod:`~gbmpc.transition.invariance` -- the certificate (:func:`mode_invariance`, its
  verdict-only form :func:`mode_invariance_ok`, :func:`swing_height_derivatives`);
* :mod:`~gbmpc.transition.interwaypoint` -- the III-F law, validated (:func:`realtime_input`;
  the 1 kHz implementation is :mod:`gbmpc.realtime`).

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
ankle on the open interval, :func:`realtime_input` is the
III-F control law (validated; the 1 kHz implementation is :mod:`gbmpc.realtime`).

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
* the verdict alone (``mode_invariance_ok``, used by the graph build): 4 µs per edge with
  ``samples=64``, 1.7 µs with ``samples=16`` (2--3 µs on the candidate sets of
  ``benchmarks/bench_graph.py``, where ~40 % of the candidates fail);
* ``realtime_input``: ~100 µs per call (it validates and rebuilds the cubic each call; the
  real-time core, :mod:`gbmpc.realtime`, does the same in a few µs).
"""

from __future__ import annotations

from gbmpc.transition.costs import exact_cost, midpoint_cost
from gbmpc.transition.edges import H_MAX, H_MIN, STATE_MAX, as_edges, check_weight
from gbmpc.transition.hermite import cubic, hermite_coefficients, hermite_coefficients_unchecked
from gbmpc.transition.interwaypoint import realtime_input
from gbmpc.transition.invariance import (
    ModeInvariance,
    mode_invariance,
    mode_invariance_ok,
    mode_invariance_ok_unchecked,
    swing_height_derivatives,
)

__all__ = [
    "hermite_coefficients",
    "hermite_coefficients_unchecked",
    "cubic",
    "midpoint_cost",
    "exact_cost",
    "ModeInvariance",
    "mode_invariance",
    "mode_invariance_ok",
    "mode_invariance_ok_unchecked",
    "swing_height_derivatives",
    "realtime_input",
    "check_weight",
    "as_edges",
    "H_MIN",
    "H_MAX",
    "STATE_MAX",
    "MEASURED",
]

#: Timings of the module docstring [µs per edge, or per call for the controller].
MEASURED: dict[str, float] = {
    "midpoint_cost": 1.5,
    "exact_cost_8_nodes": 15.0,
    "mode_invariance_64_samples": 17.0,
    "mode_invariance_16_samples": 8.0,
    "mode_invariance_verdict_16_samples": 1.7,
}

#: Former private names (kept so existing callers keep working).
_as_edges = as_edges
_mode_invariance_ok = mode_invariance_ok
