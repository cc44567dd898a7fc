"""The real-time controller of Graph-based MPC (paper III-F): trace the active subgraph.

:class:`GraphController` is a controller for :func:`gbmpc.simulate.simulate` (``update(t, x)``
and ``on_impact(t, x_plus, new_mode)``).  At every waypoint it looks up the edge
``(x_k, x_k+1, h_k)`` of the active subgraph at the current node and, until the edge ends, applies

    u(t) = F_I(q(t))^-1 (v(t) - G_I(q(t), q̇(t)))     (exact inverse dynamics, eq. 5)

on the *measured* state, with ``v`` from the cubic of eq. (10) re-anchored at the state
measured at the start of the edge (:mod:`gbmpc.realtime`).

Timing
------
An edge that starts at the node reached at (planned) time ``t_k`` ends at ``t_k + h_k``.  The
controller notices the end at its first call with ``t >= t_k + h_k`` (the next control sample
in ZOH, or a solver stage in continuous mode), at time ``t_s``; the next edge's cubic is anchored
at the state measured then, ``x(t_s)``, and keeps the planned arrival ``t_k + h_k + h_k+1`` (its
duration is ``t_k + h_k + h_k+1 - t_s``; if that is below half of ``h_k+1`` the edge is re-timed
to end at ``t_s + h_k+1``).  Impact edges (``h = 0``) are not control intervals: the touchdown is
taken when the simulator reports it (``on_impact``) and the next edge starts there, from the
measured post-impact state, timed from the touchdown.

Touchdowns (``on_impact``)
--------------------------
* On plan: the controller was on the edge into a pre-impact node P (or extending it, see
  below) and the touchdown is within ``impact_window`` s of the planned arrival: continue at the
  post-impact node of P (the node its impact edge leads to).
* Otherwise (early touchdown, late beyond the window, or a touchdown on an edge that does not end
  at a pre-impact node): re-enter the graph at the post-impact node ``i`` of the new mode that
  has an edge in the active subgraph and minimises

      d(x⁺, x_i) + reentry_weight · (J_i − min_j J_j),

  ``d`` the reset metric below and ``J`` the cost-to-go of the active subgraph (N steps).  If the
  new mode has no such post-impact node, any node of the new mode with an edge is used.
* Either way the next edge starts from the measured post-impact state ``x⁺``.

Late touchdown: when an edge into a pre-impact node ends and no touchdown has happened, the
controller keeps the same cubic and extrapolates it past ``h`` (``v*`` stays linear in t, so the
commanded acceleration and the ground reaction do not jump; the cubic ends with the swing ankle
moving down, ``g'(h) < 0``, so the foot keeps going down) until the simulator reports the
touchdown.  (A jump to ``v* = 0`` at the planned arrival was tried first: on the physical-profile
gaits it throws the centre of pressure off the foot.)  ``time_to_go`` is then negative.

Motions: :meth:`GraphController.set_motion` selects the active subgraph; the change takes effect
at the next waypoint (the end of the current edge or the next touchdown).

Reset metric (:meth:`GraphController.reset`, re-entry): over nodes of the same mode,

    d(x, x_i) = ||q − q_i||_2 + qd_weight · ||q̇ − q̇_i||_2     [rad, qd_weight in s]

(``qd_weight`` = 0.1 s by default: joint rates are ~10x the angles on the gaits).  Only nodes
with an edge in the active subgraph that are not pre-impact are candidates (a pre-impact
node's only edge is its impact).

Feedback laws (``law=``, never replacing the paper's silently):

* ``"paper"`` -- III-F: re-anchor once per edge, feed-forward ``v*`` in between;
* ``"reanchor"`` -- re-anchor the cubic at the measured state every ``reanchor_period`` s,
  toward the same target at the same arrival time (not within ``reanchor_min`` s of the
  arrival, where the cubic's accelerations blow up);
* ``"pd"`` -- the paper's cubic from the edge start plus joint-space PD on top of inverse
  dynamics: ``v = v* + Kp (q* − q) + Kd (q̇* − q̇)``;
* ``"qp"`` -- ``"reanchor"`` tracked through the contact QP
  (:class:`gbmpc.realtime.contact_qp.ContactQP`): where exact inverse dynamics of ``v*`` would
  take the stance wrench outside ``N ≥ N_min``, ``|F_x| ≤ μ N`` or the CoP margin, the nearest
  admissible acceleration (weighted) is realised instead, so a push saturates the ankle rather
  than tipping the foot;
* ``"mpc"`` -- ``"qp"`` plus decisions from the measured state
  (:class:`gbmpc.replan.MeasuredStatePlanner`): at every waypoint, touchdown and re-anchor the
  cubic to the planned waypoint is checked from the measured state (contact-valid and
  mode-invariant: :class:`gbmpc.realtime.edge_check.EdgeCheck`, the planner's check for one
  cubic, compiled, ~13 µs in the loop; by default a re-anchor happens only where the measured
  state is off the cubic by more than ``reanchor_error``); if it is not, and whenever the
  contact QP is active inside an edge (at most every ``replan_min`` s), the next waypoint and
  its arrival time are re-chosen by ``cost(x → x_j, h) + V(j)`` over the graph's nodes and a
  time grid.  With no valid
  candidate the current plan is kept; if that happens within ``reanchor_skip_window`` of the
  arrival, re-anchoring is skipped and the rest of the edge tracks the kept cubic with
  feedback on top (``hold_feedback``): the PD of law ``"pd"`` before an interior waypoint, a
  PD on the torso angle alone before a touchdown (``hold_torso_omega``), so the push's error
  is fed back rather than left to grow under a feed-forward acceleration.  For ``lift_time``
  s after each touchdown a trailing foot that comes back down below ``lift_clearance`` is
  lifted by the swing knee (:class:`gbmpc.realtime.lift.SwingLift`, on top of the reference,
  through the contact QP): after a late backward push the re-anchored cubics let it fall back
  onto the ground ("trailing foot does not lift").

The tracking (exact inverse dynamics or the contact QP) and the cubic are the real-time core
(:mod:`gbmpc.realtime`: :class:`~gbmpc.realtime.dynamics.StanceDynamics` is the one
inverse-dynamics implementation).  Where the subgraph comes from is an injected
:class:`gbmpc.policy.EdgePolicy` (the offline table by default; the online DP baseline is
another policy).

Continuous control (``simulate(..., rate=None)``) evaluates the controller at solver stages and
then at the recorded samples (back in time).  The controller keeps its timeline of segments
(each: anchor time, cubic coefficients, mode): a call at an earlier time uses the segment that
was active then, so between touchdowns the input is a function of ``(t, x)`` only; an edge (or a
re-anchor) starts at the first call at or after its planned time, which may be a solver stage up
to one solver step late (tens of ms on these smooth dynamics) with a stage state of low order.
A later call at exactly the segment's start time re-takes the anchor from its state, so
:meth:`GraphController.breakpoints` (zero-impulse pushes at the planned waypoint times, at
which the simulator calls the controller with its accepted state) makes continuous runs anchor
exactly; without them a continuous run is only an approximation of the sampled law.  With a
control rate (ZOH) the controller is called once per sample, in order, and none of this
arises.  ``on_impact`` drops the segments that started after the touchdown (at trial points
beyond it).

Hot path: ``update`` within an edge validates nothing (``reset`` did), does one affine
evaluation of ``v*`` and one compiled inverse-dynamics pass that also gives the stance wrench
(:class:`~gbmpc.realtime.dynamics.StanceDynamics`, held to Pinocchio's RNEA at 1e-12), with
preallocated buffers (the contact laws add, on ticks where a limit is active, one CRBA, one
CoM Jacobian and one 5×5 DAQP solve; law ``"mpc"`` for 0.25 s after a touchdown the swing
lift's height test, a few trigonometric functions on Python floats), and returns an internal
(6,) buffer that the next call overwrites; starting an edge allocates its segment record and
a log entry.
"""

from __future__ import annotations

import bisect
import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gbmpc.constraints import DEFAULT_LIMITS
from gbmpc.graph import Graph
from gbmpc.model import Biped, check_mode, check_vector
from gbmpc.policy import EdgePolicy, TablePolicy
from gbmpc.realtime.contact_qp import ContactLimits, ContactQP
from gbmpc.realtime.cubic import CubicFitter, tracking_error
from gbmpc.realtime.dynamics import StanceDynamics
from gbmpc.realtime.landing import LandingPreload
from gbmpc.realtime.lift import SwingLift
from gbmpc.replan import MeasuredStatePlanner, PlannerOptions

__all__ = [
    "LAWS",
    "GraphController",
    "ResetResult",
    "Decision",
]

#: Feedback laws of :class:`GraphController`.
LAWS: tuple[str, ...] = ("paper", "reanchor", "pd", "qp", "mpc")

#: Laws that re-anchor the cubic inside an edge every ``reanchor_period``.
_REANCHOR_LAWS = ("reanchor", "qp", "mpc")
#: Laws that track through the contact-constrained QP.
_QP_LAWS = ("qp", "mpc")

_EVENTS = (
    "start",
    "edge",
    "switch",
    "impact",
    "reenter",
    "late",
    "dead_end",
    "reset",
    "replan",
    "replan_failed",
)


@dataclass(frozen=True)
class ResetResult:
    """Where :meth:`GraphController.reset` put the controller.

    Attributes
    ----------
    node : int
        The node snapped to; ``name`` its name, ``mode`` its mode, ``kind`` its kind.
    distance : float
        ``d(x0, x_node) = ||q − q_i|| + qd_weight ||q̇ − q̇_i||`` (0 when exactly on the node).
    dq, dqd : float
        ``||q − q_i||`` [rad] and ``||q̇ − q̇_i||`` [rad/s].
    exact : bool
        ``x0`` equals the node's state exactly.
    motion : str
        The active motion.
    """

    node: int
    name: str
    mode: str
    kind: str
    distance: float
    dq: float
    dqd: float
    exact: bool
    motion: str


class Decision(NamedTuple):
    """One decision of the controller (an entry of :attr:`GraphController.log`).

    ``event`` is one of ``start`` (first edge after a reset), ``edge`` (next edge at a waypoint),
    ``switch`` (a requested motion took effect), ``impact`` (touchdown on plan), ``reenter``
    (touchdown off plan: re-entry rule), ``late`` (edge into a pre-impact node ended without
    touchdown: its cubic is extrapolated), ``dead_end`` (no edge at the node in the active
    subgraph: re-entry by the reset metric), ``reset``.  ``node`` is the waypoint the decision is
    taken at, ``edge`` the edge started (-1 = none), ``target`` its destination, ``h`` its
    planned duration [s], ``t`` the time [s].
    """

    t: float
    event: str
    motion: str
    node: int
    edge: int = -1
    target: int = -1
    h: float = 0.0
    detail: str = ""


class _Segment:
    """A piece of the reference: cubic coefficients in ``tau = t - t0`` and bookkeeping."""

    __slots__ = (
        "t0",
        "t1",
        "t_next",
        "K",
        "A",
        "Cp",
        "x0",
        "mode",
        "edge",
        "src",
        "dst",
        "kind",
        "late",
        "hold",
    )

    def __init__(self, t0, t1, t_next, K, x0, mode, edge, src, dst, kind, dyn):
        self.t0 = float(t0)
        self.t1 = float(t1)  # planned arrival at dst (inf: extension)
        self.t_next = float(t_next)  # next advance (edge end or re-anchor)
        self.mode = mode
        self.Cp = np.empty((2, 5))
        self.set(K, x0, dyn)
        self.edge = int(edge)
        self.src = int(src)
        self.dst = int(dst)
        self.kind = kind  # "edge" or "reanchor"
        self.late = False  # past its planned arrival at a pre-impact node, no touchdown yet
        self.hold = 0  # law "mpc", hold_feedback: 1 = PD on the kept cubic, 2 = torso PD only

    def set(self, K, x0, dyn: StanceDynamics) -> None:
        """Take the fit ``K`` (6, 5) of :class:`CubicFitter` and the anchor ``x0`` (10,)."""
        self.K = K
        self.A = K[:4]  # (4, 5): q* = A0 + A1 τ + A2 τ² + A3 τ³
        # K[4:] (2, 5): v* = C0 + C1 τ, kept as the same rows in Pinocchio coordinates
        dyn.rows_to_pin(self.mode, K[4:], self.Cp)
        self.x0 = x0.copy()  # the anchor (measured state at t0)


def _positive(value, name: str, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise ValueError(
            f"{name} must be finite and {'>=' if allow_zero else '>'} 0, got {value!r}"
        )
    return v


def _tolerances(value, name: str) -> tuple[float, float] | None:
    if value is None:
        return None
    if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"{name} must be None or two positive numbers, got {value!r}")
    return _positive(value[0], f"{name}[0]"), _positive(value[1], f"{name}[1]")


def _gain(value, name: str) -> np.ndarray:
    try:
        g = np.broadcast_to(np.asarray(value, dtype=float), (5,)).copy()
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a scalar or a (5,) array, got {value!r}") from exc
    if not np.all(np.isfinite(g)) or np.any(g < 0):
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    return g


class GraphController:
    """Trace the active subgraph of a :class:`gbmpc.graph.Graph` (paper III-F).

    Parameters
    ----------
    graph : Graph
        Nodes, edges and one subgraph per motion.
    biped : Biped, optional
        The controller's model (default Table I). The simulated robot may differ.
    motion : str, optional
        Initial active motion (default: the first subgraph of ``graph``).
    law : {"paper", "reanchor", "pd", "qp", "mpc"}
        Feedback law (module docstring); "paper" is III-F.
    reanchor_period : float
        Re-anchoring period [s] of ``law="reanchor"``.
    reanchor_min : float
        No re-anchoring within this time [s] of the planned arrival.
    kp, kd : float or (5,) array
        PD gains of ``law="pd"`` [1/s², 1/s] (default: ω = 20 rad/s, ζ = 1); also those of
        ``hold_feedback``.
    qd_weight : float
        Weight [s] of the rate error in the reset / re-entry metric.
    reentry_weight : float
        Weight of the cost-to-go in the touchdown re-entry rule [per unit of J].
    impact_window : float
        A touchdown within this time [s] of the planned arrival at a pre-impact node is on plan.
    contact : ContactLimits, optional
        Limits of the contact QP (laws "qp", "mpc"); default :class:`ContactLimits()`.
    planner : PlannerOptions, optional
        Options of the measured-state planner (law "mpc").
    replan_min : float
        Least time [s] between two in-edge re-plans (law "mpc").
    reanchor_error : (float, float) or None
        Law "mpc": re-anchor (and check the re-anchored cubic) only where the measured state
        is off the current cubic by more than ``(q_tol, q̇_tol)`` [rad, rad/s] in some
        coordinate, tested every ``reanchor_period`` (a compiled ~1 µs test); otherwise the
        cubic goes on unchanged.  ``None``: re-anchor at every period, as laws "reanchor" and
        "qp" do.  Default (0.003 rad, 0.03 rad/s), three times the benchmark's sensor noise
        (larger tolerances measured worse: README, "Event-triggered re-anchoring").
    reanchor_tolerance : float
        Law "mpc": a re-anchored cubic whose predicted contact violation exceeds this
        fraction of the robot's weight triggers a re-plan; if none is valid and the arrival is
        within ``reanchor_skip_window`` [s], the current cubic goes on instead.
    reanchor_skip_window : float
        See ``reanchor_tolerance``.
    hold_feedback : bool
        Law "mpc": where a re-anchor is skipped on an edge to an interior waypoint (not a
        pre-impact one), track the kept cubic with ``v = v* + Kp (q* − q) + Kd (q̇* − q̇)``
        through the contact QP for the rest of the edge (default True).  Without it the
        measured error of a push late in an edge is not fed back until the next waypoint.
        On the edge into a touchdown only the torso is fed back (``hold_torso_omega``): the
        full PD there made pushes in the last 10 % of a step worse (measured: the swing leg
        pulled back onto a landing the pushed robot cannot make).
    hold_torso_omega : float
        Law "mpc", ``hold_feedback`` on the edge into a touchdown: PD on the absolute torso
        angle alone, ``Kp = ω²``, ``Kd = 2 ω`` [rad/s] (critical damping), the legs' absolute
        angles kept on the cubic; 0 disables it (default 10 rad/s; 20 measured worse).
    lift_clearance : float
        Law "mpc": within ``lift_time`` [s] of a touchdown, while the swing ankle is less than
        this height [m] above the stance ankle and moving down, the swing knee gets the
        acceleration of :class:`gbmpc.realtime.lift.SwingLift` (a PD on the height, ω =
        ``lift_omega`` [rad/s]) on top of the reference; 0 disables it (default 0.02 m).
    lift_time, lift_omega : float
        See ``lift_clearance`` (defaults 0.25 s, 20 rad/s; ``lift_omega`` > 0).
    policy : EdgePolicy, optional
        Source of the subgraph (default: the graph's offline table, :class:`TablePolicy`).
    schedule : sequence of (steps, motion), optional
        Switch to ``motion`` after ``steps`` touchdowns counted from the last reset (requests
        are applied like :meth:`set_motion`, i.e. at the next waypoint; ``steps = 0`` at reset).
    x0, mode0, t0 :
        If ``x0`` is given, :meth:`reset` is called with them.
    """

    def __init__(
        self,
        graph: Graph,
        biped: Biped | None = None,
        motion: str | None = None,
        law: str = "paper",
        *,
        reanchor_period: float = 0.02,
        reanchor_min: float = 0.03,
        reanchor_error=(0.003, 0.03),
        kp=400.0,
        kd=40.0,
        qd_weight: float = 0.1,
        reentry_weight: float = 1e-4,
        impact_window: float = 0.02,
        contact: ContactLimits | None = None,
        planner: PlannerOptions | None = None,
        replan_min: float = 0.01,
        reanchor_tolerance: float = 0.25,
        reanchor_skip_window: float = 0.12,
        hold_feedback: bool = True,
        hold_torso_omega: float = 10.0,
        lift_clearance: float = 0.02,
        lift_time: float = 0.25,
        lift_omega: float = 20.0,
        landing_window: float = 0.002,
        policy: EdgePolicy | None = None,
        schedule=(),
        x0=None,
        mode0: str | None = None,
        t0: float = 0.0,
    ) -> None:
        if not isinstance(graph, Graph):
            raise ValueError(f"graph must be a gbmpc.graph.Graph, got {type(graph).__name__}")
        if not graph.subgraphs:
            raise ValueError("graph must have at least one subgraph (motion)")
        if biped is None:
            biped = Biped()
        if not isinstance(biped, Biped):
            raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
        if law not in LAWS:
            raise ValueError(f"law must be one of {LAWS}, got {law!r}")
        self.graph = graph
        self.biped = biped
        self.law = law
        self.reanchor_period = _positive(reanchor_period, "reanchor_period")
        self.reanchor_min = _positive(reanchor_min, "reanchor_min", allow_zero=True)
        self.reanchor_error = _tolerances(reanchor_error, "reanchor_error")
        self._err_on = law == "mpc" and self.reanchor_error is not None
        if self._err_on:  # compile the test now, not in the loop
            self._err_q, self._err_qd = self.reanchor_error
            self._xe = np.zeros(10)
            tracking_error(np.zeros((4, 5)), 0.0, self._xe, 1.0, 1.0)
        self.kp = _gain(kp, "kp")
        self.kd = _gain(kd, "kd")
        self.qd_weight = _positive(qd_weight, "qd_weight", allow_zero=True)
        self.reentry_weight = _positive(reentry_weight, "reentry_weight", allow_zero=True)
        self.impact_window = _positive(impact_window, "impact_window", allow_zero=True)
        self._motions = tuple(graph.subgraphs)
        self._motion = self._check_motion(motion if motion is not None else self._motions[0])
        self._pending: str | None = None
        self._schedule = self._check_schedule(schedule)
        # graph arrays
        E = graph.edges
        self._X = np.array(graph.states, dtype=float, order="C")  # writable rows: the check's x1
        self._Xr = list(self._X)  # the same rows as views, indexed without numpy's getitem
        self._modes = graph.modes
        self._kinds = graph.kinds
        self._dst = E.dst
        self._h = E.h
        self._imp = E.is_impact
        # the same as Python lists, for the scalar lookups of a decision
        self._mode_of = graph.modes.tolist()
        self._kind_of = graph.kinds.tolist()
        self._left_of = [m == "L" for m in self._mode_of]
        self._pre_of = [k == "pre_impact" for k in self._kind_of]
        self._dst_of = E.dst.tolist()
        self._h_of = E.h.tolist()
        self._imp_of = E.is_impact.tolist()
        imp = E.is_impact
        self._post_of = {int(s): int(d) for s, d in zip(E.src[imp], E.dst[imp], strict=True)}
        # law and buffers
        self._dyn = StanceDynamics(biped)
        if contact is not None and not isinstance(contact, ContactLimits):
            raise ValueError(f"contact must be a ContactLimits, got {type(contact).__name__}")
        self.contact = contact if contact is not None else ContactLimits()
        self._cqp = ContactQP(self._dyn, self.contact) if law in _QP_LAWS else None
        self.replan_min = _positive(replan_min, "replan_min", allow_zero=True)
        self.reanchor_tolerance = _positive(reanchor_tolerance, "reanchor_tolerance", True)
        self.reanchor_skip_window = _positive(reanchor_skip_window, "reanchor_skip_window", True)
        if not isinstance(hold_feedback, bool):
            raise ValueError(f"hold_feedback must be True or False, got {hold_feedback!r}")
        self.hold_feedback = hold_feedback
        w = _positive(hold_torso_omega, "hold_torso_omega", allow_zero=True)
        self.hold_torso_omega = w
        self._torso_kp, self._torso_kd = w * w, 2.0 * w
        self.lift_clearance = _positive(lift_clearance, "lift_clearance", allow_zero=True)
        self.lift_time = _positive(lift_time, "lift_time", allow_zero=True)
        self.lift_omega = _positive(lift_omega, "lift_omega")
        on = law == "mpc" and self.lift_clearance > 0.0 and self.lift_time > 0.0
        self._lift = SwingLift(biped, self.lift_clearance, self.lift_omega) if on else None
        self._t_touch = -math.inf  # the last touchdown (the lift's window)
        self.landing_window = _positive(landing_window, "landing_window", allow_zero=True)
        on = law == "mpc" and self.landing_window > 0.0
        self._landing = (
            LandingPreload(
                biped, StanceDynamics(biped), self._cqp, self.landing_window,
                DEFAULT_LIMITS.torque_limit[2],
            )
            if on
            else None
        )  # fmt: skip
        # the swing ankle of each mode: the other mode's stance ankle
        self._swing_ankle = {"L": self._dyn.ankle_index("R"), "R": self._dyn.ankle_index("L")}
        self._planner = MeasuredStatePlanner(graph, biped, planner) if law == "mpc" else None
        if self._planner is not None:  # the one-cubic check of re-anchors and edge starts
            self._check = self._planner.check  # the planner's limits; calls never interleave
        self._t_replan = -math.inf
        if policy is None:
            policy = TablePolicy(graph)
        if not isinstance(policy, EdgePolicy):
            raise ValueError(f"policy must be an EdgePolicy, got {type(policy).__name__}")
        self.policy = policy
        self._tick = 0  # calls that take decisions (the policy's cache key)
        self.decision_times: list[float] = []  # wall time [s] of every measured-state decision
        self._x = np.zeros(10)
        self._q = self._x[:5]
        self._qd = self._x[5:]
        self._P = np.zeros((3, 4))  # rows: d^k/dτ^k of (1, τ, τ², τ³), k = 0, 1, 2
        self._P[0, 0] = 1.0
        self._S = np.zeros((3, 5))  # q*, q̇*, v*
        self._e = np.zeros(5)
        self._e2 = np.zeros(5)
        self._v = np.zeros(5)
        self._tv = np.ones(2)  # (1, τ): v* = (1, τ) C
        self._fitter = CubicFitter()
        self._fast = law in ("paper", "reanchor")
        self._reanchoring = law in _REANCHOR_LAWS  # reference in Pinocchio coordinates
        self._vpin = self._dyn.v_pin
        self._id_pin = self._dyn.inverse_dynamics_pin
        self._input_pin = self._cqp.input_pin if self._cqp is not None else None
        self._segs: list[_Segment] = []
        self._starts: list[float] = []
        self._node = -1
        self._t0 = 0.0
        self._t_last = math.nan
        self._steps = 0
        self._reanchors = 0
        self._reanchor_skips = 0
        self._reanchors_kept = 0
        self.log: list[Decision] = []
        self._reset_result: ResetResult | None = None
        if x0 is not None:
            self.reset(x0, mode0, t0)

    def _fit(self, x0: np.ndarray, x1: np.ndarray, h: float) -> np.ndarray:
        """Coefficients (6, 5) of the cubic from x0 to x1 in h s (a new array per segment)."""
        return self._fitter.fit(x0, x1, h, np.empty((6, 5)))

    def _sub(self):
        """The active motion's subgraph, from the edge policy."""
        return self.policy.subgraph(self._motion, self._tick)

    # ------------------------------------------------------------------ validation
    def _check_motion(self, name) -> str:
        if not isinstance(name, str) or name not in self.graph.subgraphs:
            raise ValueError(f"motion must be one of {list(self._motions)}, got {name!r}")
        return name

    def _check_schedule(self, schedule):
        out = []
        try:
            items = list(schedule)
        except TypeError as exc:
            raise ValueError("schedule must be a sequence of (steps, motion)") from exc
        for item in items:
            try:
                steps, name = item
            except (TypeError, ValueError) as exc:
                raise ValueError(f"schedule entries must be (steps, motion), got {item!r}") from exc
            if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
                raise ValueError(f"schedule steps must be integers >= 0, got {steps!r}")
            out.append((int(steps), self._check_motion(name)))
        return sorted(out, key=lambda s: s[0])

    # ------------------------------------------------------------------ reports
    @property
    def motions(self) -> tuple[str, ...]:
        """Names of the motions (subgraphs)."""
        return self._motions

    @property
    def motion(self) -> str:
        """The active motion."""
        return self._motion

    @property
    def pending_motion(self) -> str | None:
        """A requested motion that takes effect at the next waypoint (None = none)."""
        return self._pending

    @property
    def node(self) -> int:
        """The node of the current edge's start (the last waypoint passed), -1 before reset."""
        return self._node

    @property
    def edge(self) -> int:
        """Index (into ``graph.edges``) of the current edge; -1 = none (not started)."""
        return self._segs[-1].edge if self._segs else -1

    @property
    def target(self) -> int:
        """Destination node of the current edge (-1 = none)."""
        return self._segs[-1].dst if self._segs else -1

    @property
    def phase(self) -> str:
        """'idle' (before reset), 'ready' (reset, no edge yet), 'edge' or 'late' (extrapolating)."""
        if self._node < 0:
            return "idle"
        if not self._segs:
            return "ready"
        return "late" if self._segs[-1].late else "edge"

    @property
    def time_to_go(self) -> float:
        """Planned arrival of the current edge minus the time of the last update [s].

        Negative during a late-touchdown extension, nan before the first update.
        """
        if not self._segs:
            return math.nan
        return self._segs[-1].t1 - self._t_last

    @property
    def steps(self) -> int:
        """Touchdowns since the last reset."""
        return self._steps

    @property
    def reanchors(self) -> int:
        """Re-anchorings inside edges (``law="reanchor"``) since the last reset."""
        return self._reanchors

    @property
    def reset_result(self) -> ResetResult | None:
        return self._reset_result

    def steps_per_motion(self) -> dict[str, int]:
        """Steps (touchdowns) per motion under which the step was taken (from :attr:`log`)."""
        out = dict.fromkeys(self._motions, 0)
        for d in self.log:
            if d.event in ("impact", "reenter"):
                out[d.motion] += 1
        return out

    def summary(self) -> dict:
        """Counts of the log and the steps per motion (for a demo)."""
        counts = dict.fromkeys(_EVENTS, 0)
        for d in self.log:
            counts[d.event] += 1
        return {
            "law": self.law,
            "motion": self._motion,
            "node": self._node,
            "node_name": str(self.graph.names[self._node]) if self._node >= 0 else None,
            "steps": self._steps,
            "steps_per_motion": self.steps_per_motion(),
            "events": counts,
            "reanchors": self._reanchors,
            "reanchor_skips": self._reanchor_skips,
            "reanchors_kept": self._reanchors_kept,
            "landing_torques": 0 if self._landing is None else self._landing.count,
            "reset": None if self._reset_result is None else self._reset_result.distance,
        }

    # ------------------------------------------------------------------ commands
    def set_motion(self, name: str) -> None:
        """Request the active subgraph ``name``; it takes effect at the next waypoint.

        Before the first edge after a reset the controller is at a waypoint: immediate.
        """
        name = self._check_motion(name)
        if self._node >= 0 and not self._segs:
            self._motion, self._pending = name, None
        else:
            self._pending = name

    def set_speed(self, v: float) -> str:
        """Request the speed motion whose commanded speed is nearest ``v`` [m/s].

        The commanded speeds are those stored in the subgraphs (speed motions of
        ``configs/speeds.toml``; ties: the slower).  No blend: the graph's nodes are the
        family's waypoints.  Returns the motion requested (see :meth:`set_motion`).
        """
        sp = {k: s.speed for k, s in self.graph.subgraphs.items() if s.speed is not None}
        if not sp:
            raise ValueError("set_speed needs a graph with speed motions (subgraph speeds)")
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
            raise ValueError(f"set_speed: v must be a finite speed [m/s], got {v!r}")
        name = min(sp, key=lambda k: (abs(sp[k] - v), abs(sp[k])))
        self.set_motion(name)
        return name

    def distances(self, x, mode: str | None = None):
        """Reset metric ``d(x, x_i)`` to every node (inf for other modes); also dq, dqd."""
        x = check_vector(x, "x", 10)
        dq = np.linalg.norm(self._X[:, :5] - x[:5], axis=1)
        dqd = np.linalg.norm(self._X[:, 5:] - x[5:], axis=1)
        d = dq + self.qd_weight * dqd
        if mode is not None:
            d = np.where(self._modes == check_mode(mode, "mode"), d, np.inf)
        return d, dq, dqd

    def _candidates(self, mode: str | None, kinds=None) -> np.ndarray:
        sub = self._sub()
        ok = (sub.first_edge >= 0) & (self._kinds != "pre_impact")
        if mode is not None:
            ok &= self._modes == mode
        if kinds is not None:
            ok &= np.isin(self._kinds, kinds)
        return ok

    def nearest(self, x, mode: str | None = None) -> int:
        """The candidate node nearest ``x`` by the reset metric (module docstring)."""
        d, _, _ = self.distances(x)
        ok = self._candidates(mode)
        if not np.any(ok):
            raise ValueError(
                f"no node of mode {mode!r} has an edge in the subgraph {self._motion!r}"
            )
        return int(np.flatnonzero(ok)[np.argmin(d[ok])])

    def reset(self, x0, mode: str | None = None, t0: float = 0.0) -> ResetResult:
        """Put the controller on the graph at the node ``x0`` is on, or the nearest one.

        Parameters
        ----------
        x0 : array_like (10,)
            The measured state.
        mode : {"L", "R"}, optional
            The stance mode; default: the mode of the node ``x0`` is exactly on, else
            ``Biped.mode_of(q0)`` (the lower ankle), else all modes.
        t0 : float
            The time of ``x0`` [s]. The first edge starts at the first update at or after t0.

        Returns
        -------
        ResetResult
            The node and the distance to it (the module docstring's metric).
        """
        self._tick += 1
        x0 = check_vector(x0, "x0", 10)
        if mode is not None:
            mode = check_mode(mode, "mode")
        t0 = float(t0)
        if not math.isfinite(t0):
            raise ValueError(f"t0 must be finite, got {t0!r}")
        self._segs.clear()
        self._starts.clear()
        self.log = []
        self._steps = 0
        self._reanchors = 0
        self._reanchor_skips = 0
        self._reanchors_kept = 0
        if self._landing is not None:
            self._landing.count = 0
        self._t0 = t0
        self._t_last = math.nan
        self._t_replan = t0  # the first edge is checked at its start; in-edge re-plans later
        self._t_touch = -math.inf
        self._apply_schedule()
        if self._pending is not None:
            self._motion, self._pending = self._pending, None
        exact = np.flatnonzero(np.all(self._X == x0, axis=1))
        if mode is not None:
            exact = exact[self._modes[exact] == mode]
        usable = self._candidates(None)
        exact = exact[usable[exact]]
        if exact.size:
            node = int(exact[0])
        else:
            if mode is None:
                mode = self.biped.mode_of(x0[:5])
            node = self.nearest(x0, mode)
        d, dq, dqd = self.distances(x0)
        self._node = node
        res = ResetResult(
            node=node,
            name=str(self.graph.names[node]),
            mode=str(self._modes[node]),
            kind=str(self._kinds[node]),
            distance=float(d[node]),
            dq=float(dq[node]),
            dqd=float(dqd[node]),
            exact=bool(exact.size),
            motion=self._motion,
        )
        self._reset_result = res
        self.log.append(Decision(t0, "reset", self._motion, node, detail=f"d={res.distance:.3g}"))
        return res

    def _apply_schedule(self) -> None:
        while self._schedule and self._schedule[0][0] <= self._steps:
            _, name = self._schedule.pop(0)
            self._pending = name

    # ------------------------------------------------------------------ timeline
    def _push(self, seg: _Segment) -> _Segment:
        self._segs.append(seg)
        self._starts.append(seg.t0)
        return seg

    def _t_next(self, t: float, t1: float) -> float:
        if not self._reanchoring:
            return t1
        tn = t + self.reanchor_period
        return tn if tn <= t1 - self.reanchor_min else t1

    def _start_edge(self, node: int, t: float, x: np.ndarray, t_plan: float, event: str):
        """Start the active subgraph's edge out of ``node`` from the measured (t, x)."""
        if self._pending is not None and self._pending != self._motion:
            self._motion = self._pending
            self.log.append(Decision(t, "switch", self._motion, node))
        self._pending = None
        sub = self._sub()
        e = int(sub.first_edge[node])
        if e < 0 or self._imp_of[e]:
            new = self.nearest(x, self._mode_of[node])
            self.log.append(
                Decision(t, "dead_end", self._motion, node, detail=f"re-entry at node {new}")
            )
            node, e = new, int(sub.first_edge[new])
        self._node = node
        h = self._h_of[e]
        dst = self._dst_of[e]
        t1 = t_plan + h
        detail = ""
        if t1 - t < 0.5 * h:
            t1 = t + h
            detail = f"re-timed ({t - t_plan:.3g} s late)"
        if self._planner is not None:
            K = np.empty((6, 5))  # the segment's own: the check fits into it
            if not self._plan_valid(x, node, dst, t1 - t, K) and self._replan(
                t, x, node, f"{event}: edge to {dst} not valid from the measured state", False
            ):
                return
        else:
            K = self._fit(x, self._Xr[dst], t1 - t)
        self._push(
            _Segment(
                t,
                t1,
                self._t_next(t, t1),
                K,
                x,
                self._mode_of[node],
                e,
                node,
                dst,
                "edge",
                self._dyn,
            )
        )
        self.log.append(Decision(t, event, self._motion, node, e, dst, h, detail))

    def _plan_valid(
        self, x: np.ndarray, node: int, dst: int, h: float, K: np.ndarray, tol: float = 0.0
    ) -> bool:
        """Is the cubic from the measured x to dst in h mode-invariant and contact-valid?

        The cubic is fitted into ``K`` (6, 5) (:meth:`_fit`'s rows) whatever the verdict;
        ``tol`` is the contact violation (over the weight,
        :meth:`MeasuredStatePlanner.evaluate`) accepted as valid.
        """
        tic = time.perf_counter()
        valid = self._check.fit_valid(
            x, self._Xr[dst], h, K, self._left_of[node], self._pre_of[dst], tol
        )
        self.decision_times.append(time.perf_counter() - tic)
        return valid

    def _replan(self, t: float, x: np.ndarray, node: int, reason: str, inside: bool) -> bool:
        """Measured-state decision: new target and arrival from (t, x); False if none valid.

        ``inside``: a re-plan inside an edge (the planner's ``h_grid_inside``).
        """
        tic = time.perf_counter()
        mode = self._mode_of[node]
        plan = self._planner.decide(x, mode, self._sub(), inside)
        self._t_replan = t
        if plan.node < 0:
            self.decision_times.append(time.perf_counter() - tic)
            self.log.append(
                Decision(t, "replan_failed", self._motion, node, detail=f"{reason}; none valid")
            )
            return False
        t1 = t + plan.h
        K = self._fit(x, self._Xr[plan.node], plan.h)
        self._push(
            _Segment(
                t, t1, self._t_next(t, t1), K, x, mode, -1, node, plan.node, "replan", self._dyn
            )
        )
        self._node = node
        self.decision_times.append(time.perf_counter() - tic)
        detail = (
            f"{reason}; J={plan.cost:.4g}, {plan.valid}/{plan.candidates} contact-valid, "
            f"violation {plan.violation:.3g}"
        )
        self.log.append(Decision(t, "replan", self._motion, node, -1, plan.node, plan.h, detail))
        return True

    def _advance(self, t: float, x: np.ndarray) -> None:
        """The last segment is due (t >= t_next): re-anchor, next edge, or extension."""
        while True:
            seg = self._segs[-1]
            if t < seg.t_next:
                return
            if seg.t_next < seg.t1 and t > seg.t1 - self.reanchor_min:
                seg.t_next = seg.t1  # too close to the arrival to re-anchor (a late call)
                continue
            if seg.t_next < seg.t1:  # re-anchor inside the edge (law "reanchor")
                if self._err_on:
                    self._xe[:] = x  # a contiguous float copy: one compiled signature
                    e = tracking_error(seg.A, t - seg.t0, self._xe, self._err_q, self._err_qd)
                    if e <= 1.0:
                        seg.t_next = self._t_next(t, seg.t1)  # on the cubic: keep it
                        self._reanchors_kept += 1
                        continue
                K, ok = None, True
                if self._planner is not None:
                    K = np.empty((6, 5))  # the new segment's own: the check fits into it
                    ok = self._plan_valid(
                        x, seg.src, seg.dst, seg.t1 - t, K, self.reanchor_tolerance
                    )
                if not ok:
                    # law "mpc": the re-anchored cubic is not contact-valid from the measured
                    # state: re-plan (target and arrival); failing that, late in the edge keep
                    # the current cubic under the QP (the 1/h² accelerations of a late
                    # re-anchor after a push tip the foot), earlier re-anchor as usual (the
                    # swing leg needs it: without it a forward push makes the foot strike early)
                    if t - self._t_replan >= self.replan_min and self._replan(
                        t, x, seg.src, "re-anchored cubic not contact-valid", True
                    ):
                        continue
                    if seg.t1 - t < self.reanchor_skip_window:
                        seg.t_next = self._t_next(t, seg.t1)
                        if self.hold_feedback:  # feed the error back while the cubic is kept
                            if self._kind_of[seg.dst] != "pre_impact":
                                seg.hold = 1
                            elif self.hold_torso_omega > 0.0:
                                seg.hold = 2
                        self._reanchor_skips += 1
                        continue
                if K is None:
                    K = self._fit(x, self._Xr[seg.dst], seg.t1 - t)
                self._push(
                    _Segment(
                        t,
                        seg.t1,
                        self._t_next(t, seg.t1),
                        K,
                        x,
                        seg.mode,
                        seg.edge,
                        seg.src,
                        seg.dst,
                        "reanchor",
                        self._dyn,
                    )
                )
                self._reanchors += 1
                continue
            node = seg.dst
            if self._kind_of[node] == "pre_impact":  # late touchdown: extrapolate the cubic
                seg.late = True
                seg.hold = 0  # the extrapolated cubic is no reference to feed back to
                seg.t_next = math.inf
                self.log.append(
                    Decision(
                        t,
                        "late",
                        self._motion,
                        node,
                        seg.edge,
                        node,
                        detail="no touchdown at the planned time: cubic extrapolated",
                    )
                )
                return
            self._start_edge(node, t, x, seg.t1, "edge")

    def _basis(self, tau: float) -> np.ndarray:
        """Rows d^k/dτ^k (1, τ, τ², τ³), k = 0, 1, 2, into the (3, 4) buffer (q*, q̇*, v* = P A)."""
        P = self._P
        P[0, 1] = tau
        P[0, 2] = tau * tau
        P[0, 3] = tau * tau * tau
        P[1, 1] = 1.0
        P[1, 2] = 2.0 * tau
        P[1, 3] = 3.0 * tau * tau
        P[2, 2] = 2.0
        P[2, 3] = 6.0 * tau
        return P

    def _hold(self, seg: _Segment, tau: float, x: np.ndarray) -> None:
        """Law "mpc", ``hold_feedback``: add ``T (Kp (q* − q) + Kd (q̇* − q̇))`` to ``v_pin``.

        ``seg.hold == 2`` (edge into a touchdown): the torso angle q₀ alone, with the hip
        angles moved with it (thigh angle = q_hip − q₀) so that the legs' absolute angles stay
        on the cubic.
        """
        P = self._basis(tau)
        S = self._S
        np.dot(P[:2], seg.A, out=S[:2])
        w = self._e2
        if seg.hold == 2:
            w[:3] = self._torso_kp * (S[0, 0] - x[0]) + self._torso_kd * (S[1, 0] - x[5])
            w[3:] = 0.0
        else:
            w.fill(0.0)
            self._add_pd(S, x[:5], x[5:], w)
        self._vpin += self._dyn.to_pin(seg.mode, w, self._e)

    def _add_pd(self, S: np.ndarray, q, qd, v: np.ndarray) -> None:
        """``v += Kp (q* − q) + Kd (q̇* − q̇)`` with q* = S[0], q̇* = S[1] (law pd, hold)."""
        e = self._e
        np.subtract(S[0], q, out=e)
        np.multiply(self.kp, e, out=e)
        v += e
        np.subtract(S[1], qd, out=e)
        np.multiply(self.kd, e, out=e)
        v += e

    def _reanchor_in_place(self, seg: _Segment, x: np.ndarray) -> None:
        """A later call at the newest segment's start time: take its (newer) state as anchor.

        In continuous mode the first call at or after an edge start may be a solver stage;
        the simulator's own call at that time (after a step, a push or a touchdown) carries the
        accepted state.
        """
        K = self._fit(x, self._Xr[seg.dst], seg.t1 - seg.t0)
        seg.set(K, x, self._dyn)

    def _segment_at(self, t: float) -> _Segment:
        i = bisect.bisect_right(self._starts, t) - 1
        return self._segs[max(i, 0)]

    # ------------------------------------------------------------------ protocol
    def update(self, t: float, x) -> np.ndarray:
        """Input u (6,) [N m] for the measured state ``x`` (10,) at time ``t`` [s].

        ``x`` must be a float array (10,): it is not validated here (hot path; ``reset``
        validated the set-up). Returns an internal buffer that the next call overwrites
        (copy it to keep it).
        """
        if self._node < 0:
            raise RuntimeError("reset(x0, mode, t0) must be called before update")
        if not self._segs:
            if not t >= self._t0 - 1e-12:
                raise ValueError(f"t = {t!r} is before the reset time t0 = {self._t0}")
            self._tick += 1
            self._start_edge(self._node, t, x, self._t0, "start")
        last = self._segs[-1]
        if t >= last.t_next:
            self._tick += 1
            self._advance(t, x)
            seg = self._segs[-1]
            self._t_last = t
        elif t > last.t0:
            seg = last
            self._t_last = t
        elif t == last.t0:
            seg = last
            self._t_last = t
            if not np.array_equal(x, seg.x0):
                self._reanchor_in_place(seg, x)
        else:
            seg = self._segment_at(t)
        tv = self._tv
        tv[1] = tau = t - seg.t0
        if self._fast:  # T v* = (1, τ) C T' in the segment's Pinocchio coordinates
            np.dot(tv, seg.Cp, out=self._vpin)
            return self._id_pin(seg.mode, x)
        if self._cqp is not None:  # laws qp, mpc: the same, through the contact QP
            np.dot(tv, seg.Cp, out=self._vpin)
            if seg.hold:
                self._hold(seg, tau, x)
            if self._lift is not None and 0.0 <= t - self._t_touch < self.lift_time:
                acc = self._lift.knee_acceleration(seg.mode, x)
                if acc:
                    e = self._e2
                    e.fill(0.0)
                    e[self._lift.knee_index(seg.mode)] = acc
                    self._vpin += self._dyn.to_pin(seg.mode, e, self._e)
            u = self._input_pin(seg.mode, x)
            if (
                self._planner is not None
                and self._cqp.active
                and t - self._t_replan >= self.replan_min
                and seg is self._segs[-1]
                and not seg.late
            ):
                self._tick += 1
                self._x[:] = x
                if self._replan(t, self._x, seg.src, "contact limit active", True):
                    seg = self._segs[-1]  # starts now: v* = C0
                    self._vpin[:] = seg.Cp[0]
                    u = self._input_pin(seg.mode, x)
            land = self._landing
            if land is not None and land.imminent(self._dyn.swing_height, self._dyn.swing_rate):
                u[self._swing_ankle[seg.mode]] = land.torque(seg.mode, x, u)
            return u
        self._x[:] = x  # law pd
        v = self._v
        P = self._basis(tau)
        S = self._S
        np.dot(P, seg.A, out=S)
        np.copyto(v, S[2])
        self._add_pd(S, self._q, self._qd, v)
        return self._dyn.inverse_dynamics(seg.mode, self._q, self._qd, v)

    __call__ = update

    def on_impact(self, t: float, x_plus, new_mode: str) -> None:
        """Touchdown at ``t`` with post-impact state ``x_plus`` in ``new_mode`` (module doc)."""
        self._tick += 1
        x = check_vector(x_plus, "x_plus", 10).copy()
        new_mode = check_mode(new_mode, "new_mode")
        t = float(t)
        if self._node < 0:
            raise RuntimeError("reset(x0, mode, t0) must be called before on_impact")
        # drop segments started after the touchdown (trial points beyond the event)
        while len(self._segs) > 1 and self._segs[-1].t0 > t:
            self._segs.pop()
            self._starts.pop()
        while self.log and self.log[-1].t > t:
            self.log.pop()
        seg = self._segs[-1] if self._segs else None
        step_motion = self._motion  # the step that ends here was taken under this motion
        self._steps += 1
        self._t_touch = t
        self._apply_schedule()
        switch = self._pending is not None and self._pending != self._motion
        if switch:  # the touchdown is a waypoint: a requested motion takes effect here
            self._motion = self._pending
        self._pending = None
        on_plan = (
            seg is not None
            and self._kind_of[seg.dst] == "pre_impact"
            and seg.dst in self._post_of
            and self._mode_of[self._post_of[seg.dst]] == new_mode
            and abs(t - seg.t1) <= self.impact_window
        )
        if on_plan:
            node = self._post_of[seg.dst]
            dec = Decision(
                t, "impact", step_motion, seg.dst, -1, node, 0.0, f"dt={t - seg.t1:+.3g}"
            )
        else:
            node = self._reentry(x, new_mode)
            where = "none" if seg is None else f"edge {seg.edge} -> {seg.dst}"
            dt = "" if seg is None or not math.isfinite(seg.t1) else f", dt={t - seg.t1:+.3g}"
            src = -1 if seg is None else seg.dst
            detail = f"off plan ({where}{dt}); re-entry in {self._motion!r}"
            dec = Decision(t, "reenter", step_motion, src, -1, node, 0.0, detail)
        self.log.append(dec)
        if switch:
            self.log.append(Decision(t, "switch", self._motion, node))
        self._start_edge(node, t, x, t, "edge")

    def _reentry(self, x: np.ndarray, mode: str) -> int:
        """Best post-impact node of ``mode``: d(x, x_i) + reentry_weight (J_i - min J)."""
        ok = self._candidates(mode, kinds=("post_impact",))
        if not np.any(ok):
            ok = self._candidates(mode)
        if not np.any(ok):
            raise ValueError(f"no node of mode {mode!r} in the subgraph {self._motion!r}")
        idx = np.flatnonzero(ok)
        d, _, _ = self.distances(x)
        J = self._sub().cost_to_go[idx]
        score = d[idx] + self.reentry_weight * (J - J.min())
        return int(idx[np.argmin(score)])

    # ------------------------------------------------------------------ plan
    def plan(self, t_final: float, node: int | None = None, t0: float | None = None):
        """The nominal schedule: waypoints (t, node) of the active subgraph up to ``t_final``.

        Follows the first edges from ``node`` (default: the current node) at ``t0`` (default:
        the reset time), impacts taking no time; ignores pending motion requests and schedules.
        Returns a list of (t, node, kind) with kind the node's kind.
        """
        node = self._node if node is None else int(node)
        if node < 0:
            raise RuntimeError("no node: reset first or pass node")
        t = self._t0 if t0 is None else float(t0)
        sub = self._sub()
        out = [(t, node, self._kind_of[node])]
        while True:
            e = int(sub.first_edge[node])
            if e < 0:
                break
            t_next = t + self._h_of[e]
            if t_next > t_final:
                break
            t, node = t_next, self._dst_of[e]
            out.append((t, node, self._kind_of[node]))
            if len(out) > 100000:
                break
        return out

    def breakpoint_times(self, t_final: float) -> tuple[float, ...]:
        """The planned non-impact waypoint times of :meth:`plan` before ``t_final`` [s].

        (With the re-anchoring laws also the planned re-anchoring instants.)

        :func:`gbmpc.simulate.breakpoints` turns them into zero-impulse pushes: passed to
        ``simulate(..., rate=None, disturbances=...)`` they make the simulator call the
        controller exactly at those times with its accepted state, so that in continuous mode
        each edge is anchored at the solver's solution at its start (not at a trial point up
        to one solver step later).  Impact waypoints need none (``on_impact`` gives the exact
        time and state).  Valid for runs that follow the plan (no disturbance).
        """
        plan = self.plan(t_final)
        times = {t for t, _, kind in plan if kind == "regular" and t > self._t0}
        if self.law in _REANCHOR_LAWS:  # and the re-anchoring instants inside every edge
            for (t, _, kind), (t1, _, _) in zip(plan[:-1], plan[1:], strict=True):
                if kind == "pre_impact":
                    continue
                while True:
                    tn = self._t_next(t, t1)
                    if tn >= t1:
                        break
                    times.add(tn)
                    t = tn
        return tuple(t for t in sorted(times) if t < t_final)

    # ------------------------------------------------------------------ reference
    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reference (q*, q̇*, v*) of the segment active at ``t`` (copies)."""
        if not self._segs:
            raise RuntimeError("no edge has started")
        seg = self._segment_at(float(t))
        tau = float(t) - seg.t0
        p = np.array([[1.0, tau, tau**2, tau**3], [0, 1, 2 * tau, 3 * tau**2], [0, 0, 2, 6 * tau]])
        S = p @ seg.A
        return S[0], S[1], S[2]

    def segments(self) -> list[dict]:
        """The timeline: anchor time, planned arrival, kind, edge, src, dst, mode per segment."""
        return [
            dict(t0=s.t0, t1=s.t1, kind=s.kind, edge=s.edge, src=s.src, dst=s.dst, mode=s.mode)
            for s in self._segs
        ]
