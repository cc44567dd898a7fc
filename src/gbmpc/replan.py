"""Decisions from the measured state: the receding-horizon step of Graph-based MPC.

The paper's controller (III-F) decides only at waypoints and only among graph edges.  Between
waypoints a disturbed robot is open-loop in the contact sense: the cubic re-anchored to the same
waypoint at the same arrival time may demand a stance-ankle torque the foot cannot give.

:class:`MeasuredStatePlanner` re-decides from the measured state ``x`` (mode ``I``): over
candidate waypoints ``j`` of mode ``I`` (every gait's regular and pre-impact nodes, the
stand-still node; every node with an edge in the active subgraph) and arrival times ``h`` on a
grid, it minimises

    J(j, h) = ∫₀ʰ uᵀu dt − γ · Pr(x, x_j) + V(j)

(the edge cost of eq. 14 along the cubic from the *measured* state, with the active motion's
γ, plus the DP cost-to-go ``V`` of the active subgraph as terminal cost), over candidates whose
cubic is

* contact-valid at the quadrature nodes and both ends: ``N ≥ N_min``, ``|F_x| ≤ μ N``, centre of
  pressure inside the foot with ``cop_margin`` (the stance wrench that exact inverse dynamics
  of the cubic needs), and
* mode-invariant (the certified check of :mod:`gbmpc.transition`: the swing foot stays above the
  ground, and touches it at the end only for a pre-impact target).

The integral uses ``nodes`` Gauss–Legendre points (4 by default: a ranking, not the graph's
8-node cost).  All candidates are scored in one compiled call
(:meth:`gbmpc.realtime.edge_check.EdgeCheck.score`: per sample the 1 kHz path's inverse
dynamics and its wrench), the start sampled first and a candidate dropped at its first
violating sample (after a push most fail at τ = 0); :meth:`MeasuredStatePlanner.evaluate` is
the same cost and violation batched in numpy with the generated kernels, the reference a test
holds the scoring to.  Measured on 146 decisions recorded in pushed MuJoCo runs (up to 441
candidates each): 0.15 ms median, 0.34 ms p99 per decision, against 1.3 / 2.8 ms with the numpy
evaluation after a τ = 0 screen (the plans identical).  Mode invariance is certified cheapest
candidate first, one cubic at a time, by the compiled certificate of
:class:`~gbmpc.realtime.edge_check.EdgeCheck` (the batched certificate's verdicts, held equal
by a test), until one passes.  A 1-D refinement of ``h``
(on the best target) may follow the grid.  The result names the best candidate and whether
one was valid at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gbmpc.graph import Graph, Subgraph
from gbmpc.model import Biped
from gbmpc.realtime.dynamics import StanceDynamics
from gbmpc.realtime.edge_check import EdgeCheck
from gbmpc.transition import hermite_coefficients_unchecked

__all__ = ["PlannerOptions", "Plan", "MeasuredStatePlanner"]


@dataclass(frozen=True)
class PlannerOptions:
    """Options of :class:`MeasuredStatePlanner`.

    Attributes
    ----------
    h_grid : tuple of float
        Arrival times [s] tried for every candidate at a waypoint or touchdown, each in
        (0, 3].
    h_grid_inside : tuple of float
        The same for re-plans inside an edge (the contact QP active, a re-anchored cubic not
        valid: after a disturbance), each in (0, 3]; by default 21, 10 ms apart up to 0.13 s.
        After a push the valid arrivals are narrow windows (the 11-point grid missed the one
        that saves +13 N s at 70 % of a fast step on MuJoCo); at a waypoint the measured
        state is near the node, and the finer grid there trades speed for a marginal
        predicted violation (measured: the speed ramp's 1.0 m/s phase at 0.942 m/s).
    nodes : int
        Gauss–Legendre nodes of the effort integral, 1..16.
    normal_min : float
        Least normal force [N] of a valid candidate, >= 0.
    mu : float
        Friction coefficient of a valid candidate, in (0, 2].
    cop_margin : float
        CoP margin [m] from heel and toe of a valid candidate, in [0, 0.1).
    refine : bool
        Refine h of the best target by golden section on [h/1.3, 1.3 h].
    """

    h_grid: tuple[float, ...] = (0.08, 0.11, 0.15, 0.2, 0.26, 0.33, 0.42, 0.53, 0.66, 0.82, 1.0)
    h_grid_inside: tuple[float, ...] = (
        *(0.05, 0.06, 0.07, 0.08, 0.09, 0.1, 0.11, 0.12, 0.13, 0.15, 0.17),
        *(0.2, 0.23, 0.26, 0.3, 0.33, 0.42, 0.53, 0.66, 0.82, 1.0),
    )
    nodes: int = 4
    normal_min: float = 30.0
    mu: float = 0.7
    cop_margin: float = 0.01
    refine: bool = False

    def __post_init__(self) -> None:
        for name in ("h_grid", "h_grid_inside"):
            hg = getattr(self, name)
            if not hg or not all(isinstance(h, (int, float)) and 0.0 < h <= 3.0 for h in hg):
                raise ValueError(f"PlannerOptions.{name} must be times in (0, 3] s, got {hg!r}")
        if isinstance(self.nodes, bool) or not isinstance(self.nodes, int):
            raise ValueError(f"PlannerOptions.nodes must be an int in [1, 16], got {self.nodes!r}")
        if not 1 <= self.nodes <= 16:
            raise ValueError(f"PlannerOptions.nodes must be in [1, 16], got {self.nodes!r}")
        if not (math.isfinite(self.normal_min) and self.normal_min >= 0.0):
            raise ValueError(f"PlannerOptions.normal_min must be >= 0, got {self.normal_min!r}")
        if not 0.0 < self.mu <= 2.0:
            raise ValueError(f"PlannerOptions.mu must be in (0, 2], got {self.mu!r}")
        if not 0.0 <= self.cop_margin < 0.1:
            raise ValueError(
                f"PlannerOptions.cop_margin must be in [0, 0.1) m, got {self.cop_margin!r}"
            )


@dataclass(frozen=True)
class Plan:
    """The planner's choice.

    Attributes
    ----------
    node : int
        Target waypoint (-1: no valid candidate).
    h : float
        Arrival time from now [s].
    cost : float
        J(j, h) of the choice (inf if none valid).
    valid : int
        Number of contact-valid candidates out of ``candidates`` (mode invariance is
        certified cheapest first, only until one passes).
    candidates : int
    violation : float
        Contact violation of the choice over the weight: 0 for a choice, inf when no
        candidate is valid (the controller then keeps its current plan).
    """

    node: int
    h: float
    cost: float
    valid: int
    candidates: int
    violation: float = 0.0

    @property
    def feasible(self) -> bool:
        """A contact-valid, mode-invariant candidate was found."""
        return self.node >= 0 and self.violation == 0.0


class MeasuredStatePlanner:
    """Choose the next waypoint and its arrival time from the measured state.

    Parameters
    ----------
    graph : Graph
    biped : Biped
        The controller's model.
    options : PlannerOptions, optional
    """

    def __init__(self, graph: Graph, biped: Biped, options: PlannerOptions | None = None) -> None:
        if not isinstance(graph, Graph):
            raise ValueError(f"graph must be a gbmpc.graph.Graph, got {type(graph).__name__}")
        if not isinstance(biped, Biped):
            raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
        options = PlannerOptions() if options is None else options
        if not isinstance(options, PlannerOptions):
            raise ValueError(f"options must be a PlannerOptions, got {type(options).__name__}")
        self.graph = graph
        self.biped = biped
        self.options = options
        self._h = np.asarray(options.h_grid, dtype=float)
        self._h_inside = np.asarray(options.h_grid_inside, dtype=float)
        xi, w = np.polynomial.legendre.leggauss(options.nodes)
        self._xi = np.concatenate([[-1.0], xi, [1.0]])  # quadrature nodes plus both ends
        self._w = np.concatenate([[0.0], w, [0.0]])
        p = biped.params
        self._mass = biped.total_mass
        self._g = p.gravity
        self._a = p.ankle_height
        self._ankle = {md: int(biped.stance_model(md).u_index[4]) for md in ("L", "R")}
        pl = biped.ankle_positions(graph.states[:, :5])  # (left, right), each (n_nodes, 2)
        self._ankle_x = (pl[0][:, 0].copy(), pl[1][:, 0].copy())
        self._pre = graph.kinds == "pre_impact"
        self._X1 = np.ascontiguousarray(graph.states, dtype=float).copy()  # the kernel's copy
        self._grids: dict = {}  # (subgraph, mode, inside) -> candidate nodes, times, buffers
        # the one-cubic check under these options: the candidates' scoring and certificate
        # here, the controller's check of re-anchors and edge starts
        #: :class:`EdgeCheck` with these options' contact limits and samples
        self.check = EdgeCheck(
            StanceDynamics(biped), options.normal_min, options.mu, options.cop_margin,
            options.nodes,
        )  # fmt: skip
        self.calls = 0

    def candidates(self, sub: Subgraph, mode: str) -> np.ndarray:
        """Nodes a decision in ``mode`` may target under the subgraph ``sub``."""
        g = self.graph
        ok = (g.modes == mode) & (g.kinds != "post_impact")
        ok &= (sub.first_edge >= 0) | (g.kinds == "pre_impact")
        return np.flatnonzero(ok)

    def evaluate(self, x, mode: str, sub: Subgraph, nodes, h) -> tuple[np.ndarray, np.ndarray]:
        """Cost J (k,) and contact violation (k,) of the cubics from ``x`` to ``nodes`` in ``h``.

        ``x`` (10,) float, ``nodes`` (k,) graph nodes and ``h`` (k,) > 0 are not validated.
        Batched numpy with the generated kernels: the reference of :meth:`decide`'s compiled
        scoring (:meth:`EdgeCheck.score`), which a test holds to it; every candidate is
        sampled in full (J finite also where contact-invalid).

        The violation is the largest excess over the samples of ``N_min − N``,
        ``|F_x| − μ N`` and the CoP rows (moments over the admissible foot length) [N],
        divided by the robot's weight; 0 means contact-valid.
        """
        g, b = self.graph, self.biped
        nodes = np.asarray(nodes, dtype=int)
        h = np.asarray(h, dtype=float)
        k = nodes.size
        x1 = g.states[nodes]
        A = hermite_coefficients_unchecked(np.broadcast_to(x, (k, 10)), x1, h)  # (k, 4, 5)
        a0, a1, a2, a3 = (A[:, i, None, :] for i in range(4))
        t = 0.5 * h[:, None] * (self._xi[None, :] + 1.0)  # (k, n)
        tt = t[..., None]
        q = a0 + tt * (a1 + tt * (a2 + tt * a3))
        qd = a1 + tt * (2.0 * a2 + 3.0 * tt * a3)
        v = 2.0 * a2 + 6.0 * tt * a3
        n = t.shape[1]
        Q, QD, V = (z.reshape(-1, 5) for z in (q, qd, v))
        u, acc = b.stance_batch(Q, QD, V, mode)
        fx = self._mass * acc[:, 0]
        fn = self._mass * (acc[:, 1] + self._g)
        ma = u[:, self._ankle[mode]] + self._a * fx
        violation = self._violation(fx, fn, ma).reshape(k, n).max(axis=1)
        effort = 0.5 * h * ((u * u).sum(axis=1).reshape(k, n) @ self._w)
        side = 0 if mode == "L" else 1  # the stance ankle's horizontal position, now and at j
        progress = b.ankle_positions(x[:5])[side][0] - self._ankle_x[side][nodes]
        J = effort - sub.gamma * progress + sub.cost_to_go[nodes]
        return J, violation

    def _violation(self, fx, fn, ma) -> np.ndarray:
        """Contact violation over the weight of stance wrenches (F_x, N, m_a), arrays [N, N m]:
        the largest of the limit rows of :meth:`EdgeCheck.excess` (the one definition), 0
        where all hold."""
        rows = self.check.excess(fx, fn, ma)
        return np.maximum.reduce([*rows, np.zeros_like(fn)]) / self.check.weight

    def _score(self, x, mode, sub, nodes, h, effort, viol) -> np.ndarray:
        """J (k,) of the cubics from ``x`` to ``nodes`` in ``h`` (inf where contact-invalid),
        their violations into ``viol`` (:meth:`EdgeCheck.score`, one compiled call)."""
        self.check.score(x, self._X1, nodes, h, mode, effort, viol)
        side = 0 if mode == "L" else 1  # the stance ankle's horizontal position, now and at j
        x_now = self.biped.ankle_positions(x[:5])[side][0]
        return effort - sub.gamma * (x_now - self._ankle_x[side][nodes]) + sub.cost_to_go[nodes]

    def _best(self, x, mode, nodes, h, J, viol) -> int:
        """The cheapest contact-valid, mode-invariant candidate; -1 if there is none.

        Certified cheapest first, one cubic at a time (the compiled certificate, the batched
        one's verdicts), until one passes.  No fallback to a least-violating candidate:
        re-timing to a plan that is not predicted feasible made late pushes worse than keeping
        the current plan under the contact QP (measured: slow gait, −5 N·s at 90 % of a step
        falls with the fallback, survives without it).
        """
        valid = np.flatnonzero(viol == 0.0)
        order = valid[np.argsort(J[valid], kind="stable")]
        X1 = self._X1
        for i in order:
            i = int(i)
            A = hermite_coefficients_unchecked(x[None], X1[nodes[i] : nodes[i] + 1], h[i : i + 1])
            if self.check.invariant(A[0], float(h[i]), mode, bool(self._pre[nodes[i]])):
                return i
        return -1

    def _grid(self, sub, mode: str, inside: bool):
        """Candidate nodes (int64), times and score buffers of one (subgraph, mode, grid)."""
        key = (sub, mode, inside)
        got = self._grids.get(key)
        if got is None:
            cand = self.candidates(sub, mode)
            grid = self._h_inside if inside else self._h
            nodes = np.repeat(cand, grid.size).astype(np.int64)
            got = (nodes, np.tile(grid, cand.size), np.empty(nodes.size), np.empty(nodes.size))
            self._grids[key] = got
        return got

    def decide(self, x, mode: str, sub: Subgraph, inside: bool = False) -> Plan:
        """The best (target, arrival time) from the measured ``x`` (10,) in ``mode``.

        ``sub`` is the active motion's subgraph (γ and the cost-to-go V); ``inside``: a
        re-plan inside an edge (arrival times ``h_grid_inside``, else ``h_grid``).
        """
        self.calls += 1
        nodes, h, effort, viol = self._grid(sub, mode, inside)
        if nodes.size == 0:
            return Plan(-1, math.nan, math.inf, 0, 0, math.inf)
        J = self._score(x, mode, sub, nodes, h, effort, viol)
        i = self._best(x, mode, nodes, h, J, viol)
        nvalid = int(np.count_nonzero(viol == 0.0))
        if i < 0:
            return Plan(-1, math.nan, math.inf, nvalid, int(nodes.size), math.inf)
        best_node, best_h, best_J = int(nodes[i]), float(h[i]), float(J[i])
        if self.options.refine:
            best_h, best_J = self._refine(x, mode, sub, best_node, best_h, best_J)
        return Plan(best_node, best_h, best_J, nvalid, int(nodes.size), 0.0)

    def _refine(self, x, mode, sub, node, h0, J0):
        lo, hi = h0 / 1.3, min(h0 * 1.3, 3.0)
        hs = np.linspace(lo, hi, 9)
        nodes = np.full(hs.size, node, dtype=np.int64)
        effort, viol = np.empty(hs.size), np.empty(hs.size)
        J = self._score(x, mode, sub, nodes, hs, effort, viol)
        viol = np.where(J < J0, viol, np.inf)
        i = self._best(x, mode, nodes, hs, J, viol)
        if i >= 0:
            return float(hs[i]), float(J[i])
        return h0, J0
