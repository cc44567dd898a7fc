"""Ordinary nonlinear MPC of the biped: the baseline that Graph-based MPC is measured against.

The same hybrid model and the same objective as the graph, solved online over a receding
horizon with a given contact schedule (as most legged NMPC):

    minimise   sum_k dt_k u_kᵀ R̂ u_k  -  γ · (forward travel of the hip over the stance ankle)
               + terminal penalty to the gait's pre-impact waypoint
    subject to M_L(q) q̈ + h_L(q, q̇) = B_L u     (implicit, at every collocation point)
               q̇⁺ = H(q) q̇⁻ at the scheduled touchdown (momentum form of the KKT impact)
               swing ankle height ≥ 0 in flight, = 0 at the scheduled touchdown,
               torque, knee, torso and contact (N > 0, friction cone, CoP in the foot) limits.

Formulation choices (each to keep the exact Hessian small and the solve fast):

* **one mode.** The NLP lives in *stance coordinates*: z = q in mode L and z = C q in mode R
  (C the mirror). Every phase is then a mode-L phase, one expression serves both modes, and a
  touchdown maps (z, ż⁻) to (C z, C v) with ``M_R(z) v = S_rᵀ D_e(z) S_l ż⁻`` — the KKT impact
  equations with the floating mass matrix D_e, projected on the null space of the landing
  constraint (5 equations, no impulse variables; the impulse Λ is an explicit expression and
  is constrained to push, ``Λ_y ≥ 0``, inside the friction cone).
* **implicit dynamics.** The Euler-Lagrange residual ``d/dt ∂T/∂q̇ − ∂T/∂q + ∂V/∂q − B u`` is
  built by CasADi's AD from the kinetic and potential energy (no mass-matrix inverse); q̈ at a
  collocation point is the derivative of the collocation polynomial of q̇.
* **Radau IIA collocation** of degree ``degree`` (default 2, order 3), input piecewise constant
  per interval (as the zero-order hold that applies it).
* **schedule.** The horizon is the rest of the current step (``intervals`` intervals of equal
  length ``t_rem / intervals``) plus ``steps_ahead`` full steps of the gait's step time T
  (``intervals`` intervals each, i.e. the sampling time T / intervals). The touchdown times are
  parameters, so one compiled NLP serves every instant of the step.
* **warm start** from the previous solution, primal and dual (``warm_start_init_point``); at a
  touchdown the solution is shifted by one step (the internal coordinates make a periodic gait
  a perfect shift).
* **jit**: the NLP (with its exact Hessian) is generated as C, compiled once with gcc and cached
  by a hash of the problem under ``~/.cache/gbmpc/nmpc`` (or ``$GBMPC_CACHE``).

Closed loop: :class:`NMPCController` has the simulator's controller protocol (``update(t, x)``,
``on_impact(t, x_plus, new_mode)``), the same ``set_motion(name)`` / ``reset(x0)`` as
``GraphController``, re-solves every ``period`` seconds and plays the planned inputs back in
between (zero-order hold on the collocation intervals). Within ``t_rem_min`` of the scheduled
touchdown the last plan (which lands on schedule) is played back to the touchdown instead of
being re-solved: a re-solve would clamp the rest of the step to ``t_rem_min`` and push the
touchdown that far ahead again at every re-solve (the touchdown recedes, the foot lands late and
the impact throws the robot). After a stop, the swing to the stand-still posture is planned to
a fixed rest time (``t_stand + T``, the horizon shrinking, with the step's clearance profile),
then the posture is held over a receding horizon ``T`` long.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from gbmpc.constraints import DEFAULT_LIMITS
from gbmpc.fileio import cache_file_ok, record_cache_digest
from gbmpc.model import MIRROR, MIRROR_U, Biped, BipedParams, check_mode  # noqa: F401

__all__ = [
    "NMPCOptions",
    "Motion",
    "SymbolicModel",
    "symbolic_model",
    "NMPCProblem",
    "SolveResult",
    "NMPCController",
    "load_motion",
    "stand_motion",
    "cache_dir",
]

_C = np.asarray(MIRROR)
# u (6-vector) in the stance frame: (hip_st, hip_sw, knee_st, knee_sw, ankle_st) = u_I of mode L.
_UI_L = np.array([0, 1, 2, 3, 4])


def _gbmpc_version() -> str:
    from gbmpc import __version__

    return str(__version__)


def cache_dir() -> Path:
    """Directory of the compiled NLPs: ``$GBMPC_CACHE/nmpc`` or ``~/.cache/gbmpc/nmpc``."""
    base = os.environ.get("GBMPC_CACHE")
    root = Path(base) if base else Path.home() / ".cache" / "gbmpc"
    return root / "nmpc"


# ----------------------------------------------------------------------------- model
@dataclass(frozen=True)
class SymbolicModel:
    """CasADi functions of the mode-L model (stance coordinates), all SX.

    Attributes
    ----------
    inv_dyn : Function (q, qd, qdd) -> M_L(q) qdd + h_L(q, qd)  (5)
    ankles : Function (q) -> (p_l, p_r), hip-relative ankle positions (2 each)
    ankle_vel : Function (q, qd) -> (v_l, v_r), hip-relative ankle velocities
    grf : Function (q, qd, qdd) -> ground force on the stance foot (F_x, N) (2)
    impact : Function (q, qd_minus, v) -> (residual (5), impulse Λ (2), lift velocity (2))
        residual = S_rᵀ D_e (S_r v − S_l qd_minus); zero when v = H_LR(q) qd_minus.
    B : ndarray (5, 5), the constant input matrix B_L.
    """

    inv_dyn: ca.Function
    ankles: ca.Function
    ankle_vel: ca.Function
    grf: ca.Function
    impact: ca.Function
    B: np.ndarray


def symbolic_model(biped: Biped) -> SymbolicModel:
    """Build the mode-L model of ``biped`` as CasADi SX functions (Lagrangian + AD)."""
    p: BipedParams = biped.params
    q = ca.SX.sym("q", 5)
    qd = ca.SX.sym("qd", 5)
    qdd = ca.SX.sym("qdd", 5)
    vh = ca.SX.sym("vh", 2)  # hip velocity (floating model)
    tb = q[0]
    pt_l, pt_r = q[1] - tb, q[2] - tb
    ps_l, ps_r = pt_l - q[3], pt_r - q[4]

    def e(phi):
        return ca.vertcat(ca.sin(phi), -ca.cos(phi))

    knee_l, knee_r = p.l_thigh * e(pt_l), p.l_thigh * e(pt_r)
    ank_l = knee_l + p.l_shank * e(ps_l)
    ank_r = knee_r + p.l_shank * e(ps_r)
    bodies = [  # (mass, inertia, hip-relative COM, absolute angle)
        (p.m_body, p.inertia("body"), p.c_body * p.l_body * ca.vertcat(ca.sin(tb), ca.cos(tb)), tb),
        (p.m_thigh, p.inertia("thigh"), p.c_thigh * p.l_thigh * e(pt_l), pt_l),
        (p.m_shank, p.inertia("shank"), knee_l + p.c_shank * p.l_shank * e(ps_l), ps_l),
        (p.m_thigh, p.inertia("thigh"), p.c_thigh * p.l_thigh * e(pt_r), pt_r),
        (p.m_shank, p.inertia("shank"), knee_r + p.c_shank * p.l_shank * e(ps_r), ps_r),
    ]
    m_tot = biped.total_mass
    com = sum(m * c for m, _, c, _ in bodies) / m_tot
    J_l = ca.jacobian(ank_l, q)
    J_r = ca.jacobian(ank_r, q)

    def kinetic(q_dot, v_hip):
        T = 0
        for m, inertia, c, ang in bodies:
            v = v_hip + ca.jtimes(c, q, q_dot)
            w = ca.jtimes(ang, q, q_dot)
            T += 0.5 * m * ca.dot(v, v) + 0.5 * inertia * w**2
        return T

    # mode L: the hip moves about the fixed left ankle, v_hip = -J_l qd
    T_L = kinetic(qd, -J_l @ qd)
    V_L = m_tot * p.gravity * (com[1] - ank_l[1])
    dTdqd = ca.gradient(T_L, qd)
    inv_dyn = (
        ca.jtimes(dTdqd, q, qd)
        + ca.jtimes(dTdqd, qd, qdd)
        - ca.gradient(T_L, q)
        + ca.gradient(V_L, q)
    )
    # stance-ankle-relative COM: acceleration -> ground force F = m (a + g)
    c_rel = com - ank_l
    vel = ca.jtimes(c_rel, q, qd)
    acc = ca.jtimes(vel, q, qd) + ca.jtimes(vel, qd, qdd)
    F = m_tot * (acc + ca.vertcat(0.0, p.gravity))
    # floating model: D_e = Hessian of T in (qd, v_hip)
    ve = ca.vertcat(qd, vh)
    D = ca.hessian(kinetic(qd, vh), ve)[0]
    D = ca.substitute(D, ve, ca.DM.zeros(7))  # D_e depends on q only
    v = ca.SX.sym("v", 5)
    S_l = ca.vertcat(ca.SX.eye(5), -J_l)
    S_r = ca.vertcat(ca.SX.eye(5), -J_r)
    dqe = S_r @ v - S_l @ qd
    res = S_r.T @ (D @ dqe)
    impulse = (D @ dqe)[5:7]
    lift = (J_l - J_r) @ v  # world velocity of the old stance (left) ankle after the strike
    B = np.asarray(biped.B("L"), dtype=float)
    return SymbolicModel(
        inv_dyn=ca.Function("inv_dyn_L", [q, qd, qdd], [inv_dyn]),
        ankles=ca.Function("ankles", [q], [ank_l, ank_r]),
        ankle_vel=ca.Function("ankle_vel", [q, qd], [J_l @ qd, J_r @ qd]),
        grf=ca.Function("grf_L", [q, qd, qdd], [F]),
        impact=ca.Function("impact_LR", [q, qd, v], [res, impulse, lift]),
        B=B,
    )


# ----------------------------------------------------------------------------- options
@dataclass(frozen=True)
class NMPCOptions:
    """Options of the NMPC (horizon, sampling, limits, solver, jit).

    Parameters
    ----------
    intervals : int
        Collocation intervals per step; the sampling time of a full step is T / intervals.
    steps_ahead : int
        Full steps after the current one in the horizon (horizon = rest of the step +
        ``steps_ahead`` steps).
    degree : int
        Radau IIA collocation degree (order 2 degree - 1).
    period : float
        Re-solve period [s] in closed loop; in between, the plan is played back.
    u_max : (hip, knee, ankle) torque limits [N m].
    knee_min : float
        Lower bound of both knee angles [rad].
    body_max : float
        |θ_body| bound [rad].
    mu : float
        Friction coefficient used in the constraints (the simulator uses 0.8 by default).
    cop_margin : float
        Margin [m] of the centre of pressure from heel and toe.
    normal_min : float
        Minimum normal force as a fraction of the weight.
    lift_min, landing_min : float
        Minimum vertical speed [m/s] of the lifting ankle after / the landing ankle before a
        touchdown.
    impulse_min : float
        Minimum vertical impulse at a touchdown [N s].
    w_q, w_qd : float
        Weights of the penalty on (z - z_target)² and (ż - ż_target)² at the end of every
        phase (every scheduled touchdown: the gait's pre-impact waypoint c).
    clearance : float
        Swing clearance [m]: height ≥ 4 s (1 - s) clearance at step fraction s.
    qd_max : float
        Joint rate bound [rad/s].
    t_rem_min : float
        The rest of a step is never planned shorter than this [s]. Closer to the scheduled
        touchdown than this, the controller does not re-solve but plays its last plan (which
        lands on schedule) to the touchdown; only past the plan's end (a late touchdown) is
        the rest of the step clamped to ``t_rem_min``.
    jit : bool
        Compile the NLP with gcc (cached by hash) instead of the CasADi virtual machine.
    jit_flags : str
        Compiler flags of the jit.
    solver : {"ipopt", "fatrop"}
    max_iter : int
        Iteration limit per solve.
    tol : float
        IPOPT tolerance.
    apply : {"u", "id"}
        How the plan is applied between solves: "u" plays back the planned inputs (zero-order
        hold, as the NLP assumes); "id" applies the planned acceleration (the derivative of the
        collocation polynomial of q̇) by exact inverse dynamics on the measured state, as
        GraphController does with its cubic.
    """

    intervals: int = 12
    steps_ahead: int = 1
    degree: int = 2
    period: float = 0.04
    u_max: tuple[float, float, float] = DEFAULT_LIMITS.torque_limit
    knee_min: float = DEFAULT_LIMITS.knee_min
    body_max: float = float(DEFAULT_LIMITS.body_max)
    mu: float = DEFAULT_LIMITS.mu
    cop_margin: float = 0.03
    normal_min: float = DEFAULT_LIMITS.normal_min
    lift_min: float = DEFAULT_LIMITS.lift_min
    landing_min: float = DEFAULT_LIMITS.landing_min
    impulse_min: float = DEFAULT_LIMITS.impulse_min
    w_q: float = 3e3
    w_qd: float = 30.0
    t_rem_min: float = 0.08
    clearance: float = 0.02
    qd_max: float = 20.0
    jit: bool = False
    jit_flags: str = "-O1"
    solver: str = "ipopt"
    apply: str = "id"
    max_iter: int = 100
    tol: float = 1e-6

    def __post_init__(self) -> None:
        for name in ("intervals", "degree", "max_iter"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name} must be an int >= 1, got {v!r}")
        if isinstance(self.steps_ahead, bool) or not isinstance(self.steps_ahead, int):
            raise ValueError(f"steps_ahead must be an int >= 0, got {self.steps_ahead!r}")
        if self.steps_ahead < 0:
            raise ValueError(f"steps_ahead must be >= 0, got {self.steps_ahead!r}")
        for name in ("period", "mu", "t_rem_min", "tol"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if self.apply not in ("u", "id"):
            raise ValueError(f"apply must be 'u' or 'id', got {self.apply!r}")
        if self.solver not in ("ipopt", "fatrop"):
            raise ValueError(f"solver must be 'ipopt' or 'fatrop', got {self.solver!r}")

    def key(self) -> dict:
        """The options that change the NLP (for the cache hash)."""
        d = asdict(self)
        for k in ("period", "t_rem_min", "max_iter", "tol", "jit", "apply"):
            d.pop(k)
        return d


@dataclass
class Motion:
    """What the NMPC tracks for one motion of the scenario.

    ``kind`` "walk": ``gamma``, step time ``T``, and the gait's half cycle a → b → c in stance
    coordinates (mode L): ``x_a`` (post-impact), ``x_b``, ``x_c`` (pre-impact, the terminal
    target of every step), ``T1``. ``kind`` "stand": ``x_c`` is the stand-still state (q̇ = 0),
    ``T`` the time given to come to rest.
    """

    name: str
    kind: str
    gamma: float
    T: float
    x_c: np.ndarray
    x_a: np.ndarray | None = None
    x_b: np.ndarray | None = None
    T1: float | None = None

    def half_cycle(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈) of the gait's half cycle a → b → c (cubic Hermite pieces) at times t."""
        from gbmpc.transition import cubic

        t = np.clip(np.asarray(t, dtype=float), 0.0, self.T)
        if self.kind != "walk":
            q = np.broadcast_to(self.x_c[:5], t.shape + (5,)).copy()
            return q, np.zeros_like(q), np.zeros_like(q)
        out = [np.zeros(t.shape + (5,)) for _ in range(3)]
        first = t <= self.T1
        for mask, xa, xb, t0, h in (
            (first, self.x_a, self.x_b, 0.0, self.T1),
            (~first, self.x_b, self.x_c, self.T1, self.T - self.T1),
        ):
            for i in np.flatnonzero(mask):
                vals = cubic(xa, xb, h, float(t[i] - t0))
                for o, v in zip(out, vals, strict=True):
                    o[i] = v
        return out[0], out[1], out[2]


def _stance(x: np.ndarray, mode: str) -> np.ndarray:
    """State in stance coordinates (mode L frame): x if mode L, C x if mode R."""
    x = np.asarray(x, dtype=float)
    return x.copy() if mode == "L" else x[[0, 2, 1, 4, 3, 5, 7, 6, 9, 8]]


def load_motion(path, name: str | None = None) -> Motion:
    """A walking :class:`Motion` from a gait JSON file (schema gbmpc.gait/1)."""
    from gbmpc.gait.result import Gait

    path = Path(path)
    d = Gait.from_json(path).to_dict()  # the one validated gait-JSON parser
    wp = d["waypoints"]

    def x(k):
        return _stance(np.array(wp[k]["q"] + wp[k]["qd"], dtype=float), wp[k]["mode"])

    nm = name or path.stem
    if d.get("kind", "walk") == "stand":
        xs = x("a")
        xs[5:] = 0.0
        return Motion(nm, "stand", 0.0, float(d["T"]), xs)
    return Motion(
        nm, "walk", float(d["gamma"]), float(d["T"]), x("c"), x("a"), x("b"), float(d["T1"])
    )


# ----------------------------------------------------------------------------- the NLP
@dataclass
class SolveResult:
    """One NMPC solve.

    Attributes
    ----------
    success : bool
        IPOPT reported success (or an acceptable level).
    status : str
        The solver's return status.
    iterations : int
    wall_time : float
        Wall time of the solver call [s] (including CasADi's overhead).
    u : ndarray (n, 6)
        Planned inputs of the first phase (actual, not stance, coordinates are made by the
        controller), stance frame 6-vectors with the swing ankle 0.
    dt : float
        Interval length of the first phase [s].
    cost : float
        Objective value.
    dyn_residual : float
        Max |M q̈ + h − B u| over all collocation points [N m].
    x : ndarray
        The primal solution (for inspection).
    """

    success: bool
    status: str
    iterations: int
    wall_time: float
    u: np.ndarray
    dt: float
    cost: float
    dyn_residual: float
    x: np.ndarray = field(repr=False)
    qd_points: np.ndarray | None = field(default=None, repr=False)


class NMPCProblem:
    """The NLP of one horizon: ``phases`` phases of ``intervals`` Radau intervals each,
    separated by touchdowns (impact reset maps), in stance coordinates.

    Parameters (runtime) of the NLP: the initial state z0 (10), the duration of each phase,
    γ, the terminal target (10) and whether the last phase ends at a touchdown.

    Parameters
    ----------
    biped : Biped
        The controller's model.
    phases : int
        Number of phases (>= 1). ``phases = 1`` with no final touchdown is the stand-still
        problem.
    options : NMPCOptions
    """

    def __init__(self, biped: Biped, phases: int, options: NMPCOptions | None = None) -> None:
        if not isinstance(biped, Biped):
            raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
        self.biped = biped
        self.options = opt = options if options is not None else NMPCOptions()
        if isinstance(phases, bool) or not isinstance(phases, int) or phases < 1:
            raise ValueError(f"phases must be an int >= 1, got {phases!r}")
        self.phases = phases
        self.model = sm = symbolic_model(biped)
        p = biped.params
        N, d = opt.intervals, opt.degree
        tau = np.array([0.0] + list(ca.collocation_points(d, "radau")))
        Cm = np.zeros((d + 1, d + 1))  # Cm[r, j] = dL_r/dtau (tau_j)
        for r in range(d + 1):
            coeff = np.poly1d([1.0])
            for s in range(d + 1):
                if s != r:
                    coeff *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
            Cm[r] = np.polyder(coeff)(tau)
        self.tau = tau
        #: dL_r/dtau as polynomials (for the planned acceleration inside an interval)
        self.dlagrange = []
        for r in range(d + 1):
            coeff = np.poly1d([1.0])
            for s_ in range(d + 1):
                if s_ != r:
                    coeff *= np.poly1d([1.0, -tau[s_]]) / (tau[r] - tau[s_])
            self.dlagrange.append(np.polyder(coeff))
        weight = p.gravity * biped.total_mass
        toe, heel = p.foot_toe - opt.cop_margin, p.foot_heel - opt.cop_margin
        mu = opt.mu

        # One collocation interval as an SX function (called N x phases times).
        sX0 = ca.SX.sym("X0", 10)
        sXc = ca.SX.sym("Xc", 10, d)
        sU = ca.SX.sym("U", 5)
        sh = ca.SX.sym("h")
        s_a, s_b = ca.SX.sym("s_a"), ca.SX.sym("s_b")  # step fraction at the interval ends
        Xs = [sX0] + [sXc[:, j] for j in range(d)]
        gi = []
        for j in range(1, d + 1):
            dq = sum(Cm[r, j] * Xs[r][:5] for r in range(d + 1))
            dqd = sum(Cm[r, j] * Xs[r][5:] for r in range(d + 1))
            qj, qdj = Xs[j][:5], Xs[j][5:]
            qdd = dqd / sh
            a_l, a_r = sm.ankles(qj)
            F = sm.grf(qj, qdj, qdd)
            sj = s_a + tau[j] * (s_b - s_a)
            gi += [
                dq - sh * qdj,
                sm.inv_dyn(qj, qdj, qdd) - sm.B @ sU,
                a_r[1] - a_l[1] - 4.0 * opt.clearance * sj * (1.0 - sj),
                F[1] / weight,
                (mu * F[1] - F[0]) / weight,
                (mu * F[1] + F[0]) / weight,
                (sU[4] + toe * F[1]) / weight,
                (heel * F[1] - sU[4]) / weight,
            ]
        interval = ca.Function(
            "interval", [sX0, sXc, sU, sh, s_a, s_b], [ca.vertcat(*gi), sh * ca.dot(sU, sU)]
        )
        per_point = 16
        lo_pt = np.r_[np.zeros(11), opt.normal_min, np.zeros(4)]
        hi_pt = np.r_[np.zeros(10), np.full(6, np.inf)]
        # The touchdown as an SX function.
        zq, zqd, sV = ca.SX.sym("zq", 5), ca.SX.sym("zqd", 5), ca.SX.sym("V", 5)
        res, lam, lift = sm.impact(zq, zqd, sV)
        vl, vr = sm.ankle_vel(zq, zqd)
        touchdown = ca.Function(
            "touchdown",
            [zq, zqd, sV],
            [
                ca.vertcat(
                    res,
                    lam[1],
                    mu * lam[1] - lam[0],
                    mu * lam[1] + lam[0],
                    lift[1],
                    vr[1] - vl[1],
                )
            ],
        )
        lo_td = np.r_[np.zeros(5), opt.impulse_min, 0.0, 0.0, opt.lift_min, -np.inf]
        hi_td = np.r_[np.zeros(5), np.inf, np.inf, np.inf, np.inf, -opt.landing_min]
        px_l = ca.Function("px_l", [zq], [sm.ankles(zq)[0][0]])

        P_z0 = ca.MX.sym("z0", 10)
        P_dt = ca.MX.sym("dt", phases)
        P_s0 = ca.MX.sym("s0", phases)  # step fraction at the start of each phase
        P_gamma = ca.MX.sym("gamma")
        P_target = ca.MX.sym("target", 10, phases)  # the state at the end of each phase
        P_wt = ca.MX.sym("wt", phases)  # weight factor of each phase's end penalty
        params = ca.vertcat(P_z0, P_dt, P_s0, P_gamma, ca.vec(P_target), P_wt)
        self.n_params = params.shape[0]

        w, lbw, ubw = [], [], []
        g, lbg, ubg = [], [], []
        self._x_blocks: list[tuple[int, int]] = []  # per phase
        self._v_blocks: list[tuple[int, int]] = []  # per impact
        self._g_blocks: list[tuple[int, int]] = []
        self._u_index: list[np.ndarray] = []  # per phase: indices of U in w, (N, 5)
        self._z_index: list[np.ndarray] = []  # per phase: (N, d, 10)
        nw = [0]
        ng = [0]
        dyn_g: list[int] = []

        def add_w(sym, lo, hi):
            w.append(ca.vec(sym))
            n = sym.numel()
            lbw.extend(np.broadcast_to(lo, n).tolist())
            ubw.extend(np.broadcast_to(hi, n).tolist())
            start = nw[0]
            nw[0] += n
            return np.arange(start, nw[0])

        def add_g(expr, lo, hi):
            g.append(expr)
            n = expr.shape[0]
            lbg.extend(np.broadcast_to(lo, n).tolist())
            ubg.extend(np.broadcast_to(hi, n).tolist())
            start = ng[0]
            ng[0] += n
            return np.arange(start, ng[0])

        umax = np.array([opt.u_max[0]] * 2 + [opt.u_max[1]] * 2 + [opt.u_max[2]])
        qlo = np.array([-opt.body_max, -np.pi, -np.pi, opt.knee_min, opt.knee_min])
        qhi = np.array([opt.body_max, np.pi, np.pi, 2.8, 2.8])
        xlo = np.concatenate([qlo, np.full(5, -opt.qd_max)])
        xhi = np.concatenate([qhi, np.full(5, opt.qd_max)])

        J = 0
        progress = 0
        z_start = P_z0
        self._touchdown_g = None
        for ph in range(phases):
            h = P_dt[ph]
            x0b, g0b = nw[0], ng[0]
            uidx = np.zeros((N, 5), dtype=int)
            zidx = np.zeros((N, d, 10), dtype=int)
            Xk = z_start
            for k in range(N):
                U = ca.MX.sym(f"U{ph}_{k}", 5)
                uidx[k] = add_w(U, -umax, umax)
                Xc = ca.MX.sym(f"X{ph}_{k}", 10, d)
                zidx[k] = add_w(Xc, np.tile(xlo, d), np.tile(xhi, d)).reshape(d, 10)
                sa = P_s0[ph] + (1.0 - P_s0[ph]) * (k / N)
                sb = P_s0[ph] + (1.0 - P_s0[ph]) * ((k + 1) / N)
                gk, Jk = interval(Xk, Xc, U, h, sa, sb)
                lo, hi = np.tile(lo_pt, d), np.tile(hi_pt, d)
                if k == N - 1:  # touchdown at the end of the phase: height = 0
                    hi = hi.copy()
                    hi[per_point * (d - 1) + 10] = 0.0
                idx = add_g(gk, lo, hi)
                for j in range(d):
                    dyn_g.extend(idx[per_point * j + 5 : per_point * j + 10].tolist())
                if k == N - 1 and ph == phases - 1:
                    self._touchdown_g = int(idx[per_point * (d - 1) + 10])
                J += Jk
                Xk = Xc[:, d - 1]
            self._u_index.append(uidx)
            self._z_index.append(zidx)
            self._x_blocks.append((x0b, nw[0]))
            self._g_blocks.append((g0b, ng[0]))
            progress += px_l(z_start[:5]) - px_l(Xk[:5])
            err = Xk - P_target[:, ph]
            J += P_wt[ph] * (opt.w_q * ca.sumsqr(err[:5]) + opt.w_qd * ca.sumsqr(err[5:]))
            if ph < phases - 1:  # touchdown: reset map to the next stance frame
                v0 = nw[0]
                V = ca.MX.sym(f"V{ph}", 5)
                add_w(V, -opt.qd_max, opt.qd_max)
                add_g(touchdown(Xk[:5], Xk[5:], V), lo_td, hi_td)
                self._v_blocks.append((v0, nw[0]))
                z_start = ca.vertcat(_C @ Xk[:5], _C @ V)
        J += -P_gamma * progress
        self.n_w, self.n_g = nw[0], ng[0]
        self.lbw, self.ubw = np.array(lbw), np.array(ubw)
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self._dyn_g = np.array(dyn_g)
        self._w = ca.vertcat(*w)
        self._g = ca.vertcat(*g)
        self._J = J
        self._p = params
        self.progress_fn = ca.Function("progress", [self._w, params], [progress])
        self.g_fn = ca.Function("g", [self._w, params], [self._g])
        self.solver = self._make_solver()

    # ------------------------------------------------------------------ solver
    def problem_hash(self) -> str:
        """Hash of everything the compiled NLP depends on."""
        key = {
            "params": self.biped.params.to_dict(),
            "options": self.options.key(),
            "phases": self.phases,
            "casadi": ca.__version__,
            "gbmpc": _gbmpc_version(),
            "version": 6,
        }
        return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]

    def _make_solver(self) -> ca.Function:
        opt = self.options
        nlp = {"x": self._w, "p": self._p, "f": self._J, "g": self._g}
        # The MX graph (one interval function called N times) is expanded to SX: the fastest
        # for CasADi's virtual machine, and for the generated C (measured: the MX graph's
        # Hessian costs ~3x more, compiled or not).
        s_opts: dict = {
            "print_time": False,
            "error_on_fail": False,
            "expand": not opt.jit,  # a compiled library is loaded as is
        }
        if opt.solver == "ipopt":
            s_opts["ipopt"] = {
                "print_level": 0,
                "max_iter": opt.max_iter,
                "tol": opt.tol,
                "acceptable_tol": 1e-4,
                "acceptable_iter": 5,
                "mu_strategy": "adaptive",
                "linear_solver": "mumps",
                "sb": "yes",
            }
        else:
            s_opts["fatrop"] = {"print_level": 0, "max_iter": opt.max_iter, "tol": opt.tol}
            s_opts["structure_detection"] = "auto"
        w_opts = {k: (dict(v) if isinstance(v, dict) else v) for k, v in s_opts.items()}
        if opt.solver == "ipopt":
            w_opts["ipopt"].update(
                {
                    "warm_start_init_point": "yes",
                    "warm_start_bound_push": 1e-6,
                    "warm_start_slack_bound_push": 1e-6,
                    "warm_start_mult_bound_push": 1e-6,
                    "mu_strategy": "monotone",
                    "mu_init": 1e-4,
                }
            )
        if not opt.jit:
            self.compiled = None
            source = nlp
        else:  # C code of the NLP functions, compiled once with gcc, cached by hash
            self.compiled = source = str(self._compile(nlp))
        self.cold_solver = ca.nlpsol("nmpc_cold", opt.solver, source, s_opts)
        return ca.nlpsol("nmpc_warm", opt.solver, source, w_opts)

    def _compile(self, nlp) -> Path:
        import subprocess

        opt = self.options
        d = cache_dir()
        d.mkdir(parents=True, exist_ok=True)
        tag = f"nmpc_{self.problem_hash()}"
        lib = d / f"{tag}.so"
        if cache_file_ok(lib):  # SHA-256 recorded at compile time; else compile again
            return lib
        import shutil

        tmp = d / f"{tag}_{os.getpid()}"
        tmp.mkdir(exist_ok=True)
        probe = ca.nlpsol("probe", opt.solver, nlp, {"print_time": False, "expand": True})
        cname = f"{tag}.c"
        cwd = os.getcwd()
        try:  # generate_dependencies writes into the working directory
            os.chdir(tmp)
            probe.generate_dependencies(cname)
        finally:
            os.chdir(cwd)
        src = tmp / cname
        out = tmp / f"{tag}.so"
        cmd = ["gcc", "-fPIC", "-shared", *opt.jit_flags.split(), str(src), "-o", str(out), "-lm"]
        subprocess.run(cmd, check=True, capture_output=True)
        os.replace(out, lib)
        record_cache_digest(lib)
        shutil.rmtree(tmp, ignore_errors=True)
        return lib

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        z0,
        dt,
        gamma,
        target,
        touchdown_at_end=True,
        w0=None,
        lam_x0=None,
        lam_g0=None,
        s0=None,
        weights=None,
    ) -> tuple[SolveResult, dict]:
        """Solve once. Returns the result and the raw solution (for the next warm start).

        ``z0`` initial state (stance coordinates), ``dt`` interval length of each phase,
        ``gamma``, ``target`` terminal state, ``s0`` step fraction at the start of each phase
        (default 0: the swing clearance profile 4 s (1 - s) clearance starts at 0),
        ``weights`` factor of each phase's end penalty (default 1).
        """
        wt = np.ones(self.phases) if weights is None else np.asarray(weights, float)
        s0 = np.zeros(self.phases) if s0 is None else np.asarray(s0, float)
        p = np.concatenate(
            [
                np.asarray(z0, float),
                np.asarray(dt, float),
                s0,
                [float(gamma)],
                np.broadcast_to(np.asarray(target, float), (self.phases, 10)).ravel(),
                wt,
            ]
        )
        ubg = self.ubg
        if self._touchdown_g is not None and not touchdown_at_end:
            ubg = ubg.copy()
            ubg[self._touchdown_g] = np.inf
        args = {"p": p, "lbx": self.lbw, "ubx": self.ubw, "lbg": self.lbg, "ubg": ubg}
        if w0 is not None:
            args["x0"] = np.clip(w0, self.lbw, self.ubw)
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        solver = self.solver if lam_g0 is not None else self.cold_solver
        t0 = time.perf_counter()
        sol = solver(**args)
        wall = time.perf_counter() - t0
        st = solver.stats()
        x = np.array(sol["x"]).ravel()
        gval = np.array(sol["g"]).ravel()
        status = str(st.get("return_status", st.get("return_status", "?")))
        ok = bool(st.get("success", False)) or status == "Solved_To_Acceptable_Level"
        U = x[self._u_index[0]]
        Z = x[self._z_index[0]]  # (N, d, 10)
        starts = np.concatenate([np.asarray(z0, float)[None, 5:], Z[:-1, -1, 5:]], axis=0)
        qd_points = np.concatenate([starts[:, None, :], Z[:, :, 5:]], axis=1)
        res = SolveResult(
            success=ok,
            status=status,
            iterations=int(st.get("iter_count", -1)),
            wall_time=wall,
            u=U,
            dt=float(np.asarray(dt, float)[0]),
            cost=float(sol["f"]),
            dyn_residual=float(np.abs(gval[self._dyn_g]).max()),
            x=x,
            qd_points=qd_points,
        )
        raw = {
            "x": x,
            "lam_x": np.array(sol["lam_x"]).ravel(),
            "lam_g": np.array(sol["lam_g"]).ravel(),
        }
        return res, raw

    # ------------------------------------------------------------------ warm starts
    def shift(self, raw: dict) -> dict:
        """Shift a solution by one phase (after a touchdown): phase i <- phase i+1, the last
        phase and impact repeated."""
        out = {k: v.copy() for k, v in raw.items()}
        if self.phases < 2:
            return out
        for key, blocks in (
            ("x", self._x_blocks),
            ("lam_x", self._x_blocks),
            ("lam_g", self._g_blocks),
        ):
            v = raw[key]
            for i in range(self.phases - 1):
                a0, a1 = blocks[i]
                b0, b1 = blocks[i + 1]
                out[key][a0:a1] = v[b0:b1]
        return out

    def guess(self, motion: Motion, z0, dts) -> np.ndarray:
        """Initial primal guess: each phase follows the motion's half cycle (time-scaled),
        inputs by inverse dynamics."""
        w = np.zeros(self.n_w)
        for ph in range(self.phases):
            h = float(dts[ph])
            T = h * self.options.intervals
            for k in range(self.options.intervals):
                for j in range(self.options.degree):
                    t = (k + self.tau[j + 1]) * h
                    s = t / T * motion.T
                    q, qd, _ = motion.half_cycle(np.array([s]))
                    w[self._z_index[ph][k, j]] = np.concatenate([q[0], qd[0] * motion.T / T])
                s = (k + 0.5) * h / T * motion.T
                q, qd, qdd = motion.half_cycle(np.array([s]))
                sc = motion.T / T
                tau_ = self.model.inv_dyn(q[0], qd[0] * sc, qdd[0] * sc**2)
                w[self._u_index[ph][k]] = np.linalg.solve(self.model.B, np.array(tau_).ravel())
            if ph < self.phases - 1:
                v0, v1 = self._v_blocks[ph]
                w[v0:v1] = _C @ (motion.x_a[5:] if motion.x_a is not None else np.zeros(5))
        return np.clip(w, self.lbw, self.ubw)


# ----------------------------------------------------------------------------- closed loop
class NMPCController:
    """Receding-horizon NMPC with the simulator's controller protocol.

    Parameters
    ----------
    biped : Biped
        The controller's model.
    motions : dict of str to Motion
        The motions (walks from gait files, and one stand-still, ``kind="stand"``).
    motion : str
        The initial motion.
    options : NMPCOptions, optional
    mode0 : {"L", "R"}
        The initial stance.
    standing : bool
        True if the robot starts at rest (a walk then begins with a full step from x0).

    Notes
    -----
    Every ``options.period`` seconds (and right after every touchdown) the NLP is solved from
    the measured state, warm-started; between solves the planned piecewise-constant inputs are
    played back. ``solves`` records every solve (time, iterations, status).
    """

    def __init__(
        self,
        biped: Biped,
        motions: dict,
        motion: str,
        options: NMPCOptions | None = None,
        mode0: str = "L",
        standing: bool = True,
    ) -> None:
        self.biped = biped
        self.options = opt = options if options is not None else NMPCOptions()
        self.motions = dict(motions)
        if not self.motions:
            raise ValueError("motions must not be empty")
        self.walk = NMPCProblem(biped, 1 + opt.steps_ahead, opt)
        self._hold: NMPCProblem | None = None
        self._mode0 = check_mode(mode0, "mode0")
        self._standing0 = bool(standing)
        self.set_motion(motion)
        self.reset()

    @property
    def hold(self) -> NMPCProblem:
        if self._hold is None:
            self._hold = NMPCProblem(self.biped, 1, self.options)
        return self._hold

    def set_motion(self, name: str) -> None:
        """Switch the requested motion (takes effect at the next solve)."""
        if name not in self.motions:
            raise ValueError(f"unknown motion {name!r}; have {sorted(self.motions)}")
        self.motion = name
        self._next_solve = -np.inf

    def reset(self, x0=None, mode: str | None = None, t0: float = 0.0) -> None:
        """Forget the plan and the warm starts; the robot is at rest if it started so."""
        self.mode = check_mode(mode, "mode") if mode is not None else self._mode0
        self.standing = self._standing0
        self.stopping = False
        self.t_step = float(t0)
        # when the robot began to stand after a walk (the rest is due T later); None: at rest
        # from the start (the horizon recedes, T long)
        self.t_stand: float | None = None
        self.steps = 0
        self._walk_motion = None
        self._raw: dict[int, dict] = {}
        self._plan: np.ndarray | None = None
        self._dt = 1.0
        self._t_plan = 0.0
        self._next_solve = -np.inf
        self._last_ok = False
        self.fallbacks = 0
        self.holds = 0
        self.solves: list[dict] = []

    def on_impact(self, t: float, x_plus, new_mode: str) -> None:
        self.mode = check_mode(new_mode, "new_mode")
        self.t_step = float(t)
        self.steps += 1
        if id(self.walk) in self._raw:
            self._raw[id(self.walk)] = self.walk.shift(self._raw[id(self.walk)])
        if self.stopping:
            self.standing, self.stopping = True, False
            self.t_stand = float(t)
        self._last_ok = False  # the old plan is in the old stance frame: never fall back to it
        self._next_solve = -np.inf

    def update(self, t: float, x) -> np.ndarray:
        if t >= self._next_solve - 1e-12 or self._plan is None:
            self._solve(float(t), np.asarray(x, dtype=float))
        s = (t - self._t_plan) / self._dt
        k = max(min(int(s + 1e-9), len(self._plan) - 1), 0)
        if self.options.apply == "id":
            tau = min(s - k, 1.0)
            dl = self.walk.dlagrange
            v = sum(dl[r](tau) * self._qd_points[k, r] for r in range(len(dl))) / self._dt
            if self.mode == "R":
                v = v[[0, 2, 1, 4, 3]]
            x = np.asarray(x, dtype=float)
            return self.biped.inverse_dynamics(x[:5], x[5:], v, self.mode)
        u_st = np.zeros(6)
        u_st[:5] = self._plan[k]
        return u_st if self.mode == "L" else MIRROR_U @ u_st

    # ------------------------------------------------------------------ one solve
    def _solve(self, t: float, x: np.ndarray) -> None:
        opt = self.options
        N = opt.intervals
        z0 = _stance(x, self.mode)
        m = self.motions[self.motion]
        if self._freeze_touchdown(t, m):
            # Too close to the scheduled touchdown: the current plan (which lands at the
            # scheduled time) is played back to the touchdown instead of being re-solved.
            self.holds += 1
            self._next_solve = t + opt.period
            return
        if m.kind == "walk":
            if self.standing:
                self.standing = False
                self.t_step = t
            self.stopping = False
            self._walk_motion = m
            pr = self.walk
            t_rem = max(m.T - (t - self.t_step), opt.t_rem_min)
            dts = [t_rem / N] + [m.T / N] * opt.steps_ahead
            s0 = [1.0 - t_rem / m.T] + [0.0] * opt.steps_ahead
            # the touchdown reference fades out as the touchdown nears (a soft reference that
            # cannot be met in the last instants must not dominate them)
            wts = [min(1.0, t_rem / m.T)] + [1.0] * opt.steps_ahead
            gamma, target, td, guide = m.gamma, m.x_c, True, m
        elif self.standing:
            pr = self.hold
            if self.t_stand is not None and m.T - (t - self.t_stand) < opt.t_rem_min:
                self.t_stand = None  # the rest is reached: hold it as from the start
            t_rem, s0 = m.T, [1.0]  # at rest: a receding horizon T long, no clearance profile
            if self.t_stand is not None:
                # After a stop the trailing leg swings to the stand-still posture: the rest is
                # due at t_stand + T (the horizon shrinks to it) and the swing keeps the step's
                # clearance profile. (A target always T ahead and no clearance let the foot
                # graze the ground, the cheapest torque: a spurious touchdown, the trailing
                # foot not lifting.) Once the rest is due, the horizon recedes again (a short
                # one is too weak to hold the posture: the robot drifts over).
                t_rem = m.T - (t - self.t_stand)
                s0 = [1.0 - t_rem / m.T]
            dts = [t_rem / N]
            wts = [1.0]
            gamma, target, td, guide = 0.0, m.x_c, False, m
        else:  # finish the step, then come to rest at the stand-still posture
            self.stopping = True
            wm = self._walk_motion or next(v for v in self.motions.values() if v.kind == "walk")
            pr = self.walk
            t_rem = max(wm.T - (t - self.t_step), opt.t_rem_min)
            dts = [t_rem / N] + [wm.T / N] * (opt.steps_ahead - 1) + [m.T / N]
            s0 = [1.0 - t_rem / wm.T] + [0.0] * opt.steps_ahead
            wts = [min(1.0, t_rem / wm.T)] + [1.0] * opt.steps_ahead
            if opt.steps_ahead == 0:
                dts, s0, wts = [t_rem / N], s0[:1], [1.0]
            target = np.array([wm.x_c] * (len(dts) - 1) + [m.x_c])
            gamma, td, guide = 0.0, False, wm
        raw = raw_prev = self._raw.get(id(pr))
        if raw is None:
            w0 = pr.guess(guide, z0, dts) if guide.kind == "walk" else self._rest_guess(pr, m)
            res, raw = pr.solve(
                z0, dts, gamma, target, touchdown_at_end=td, w0=w0, s0=s0, weights=wts
            )
        else:
            res, raw = pr.solve(
                z0,
                dts,
                gamma,
                target,
                touchdown_at_end=td,
                w0=raw["x"],
                lam_x0=raw["lam_x"],
                lam_g0=raw["lam_g"],
                s0=s0,
                weights=wts,
            )
        if not res.success and not self._last_ok and raw_prev is not None:
            # No valid plan to fall back on (e.g. right after a touchdown): retry cold.
            w0 = pr.guess(guide, z0, dts) if guide.kind == "walk" else self._rest_guess(pr, m)
            res2, raw2 = pr.solve(
                z0, dts, gamma, target, touchdown_at_end=td, w0=w0, s0=s0, weights=wts
            )
            res2.wall_time += res.wall_time
            res2.iterations += res.iterations
            res, raw = res2, raw2
        keep_old = not res.success and self._plan is not None and self._last_ok
        if np.all(np.isfinite(raw["x"])) and not keep_old:
            self._raw[id(pr)] = raw
        self.solves.append(
            {
                "t": t,
                "wall_time": res.wall_time,
                "iterations": res.iterations,
                "status": res.status,
                "success": res.success,
                "problem": "hold" if pr is self._hold else "walk",
            }
        )
        self._next_solve = t + opt.period
        if keep_old:
            # A failed solve is not applied: the previous plan goes on (held at its end).
            self.fallbacks += 1
            return
        self._last_ok = res.success
        self._plan = res.u
        self._qd_points = res.qd_points
        self._dt = res.dt
        self._t_plan = t

    def _freeze_touchdown(self, t: float, m: Motion) -> bool:
        """True if the touchdown is less than ``t_rem_min`` ahead and the current plan of
        this step (successful, not yet played out) lands then.

        A re-solve there would have to clamp the rest of the step to ``t_rem_min`` and so
        push the touchdown ``t_rem_min`` ahead again at every re-solve: the foot never
        lands on time (the touchdown recedes) and the late impact throws the robot.
        """
        if self.standing or self._plan is None or not self._last_ok:
            return False
        wm = m if m.kind == "walk" else self._walk_motion
        if wm is None or self._t_plan < self.t_step - 1e-12:
            return False
        t_rem = wm.T - (t - self.t_step)
        t_end = self._t_plan + len(self._plan) * self._dt
        return t_rem < self.options.t_rem_min and t < t_end - 1e-9

    def _rest_guess(self, pr: NMPCProblem, m: Motion) -> np.ndarray:
        w = np.zeros(pr.n_w)
        u = np.linalg.solve(pr.model.B, np.array(pr.model.inv_dyn(m.x_c[:5], 0, 0)).ravel())
        for ph in range(pr.phases):
            w[pr._z_index[ph]] = m.x_c
            w[pr._u_index[ph]] = u
        return np.clip(w, pr.lbw, pr.ubw)

    def solve_stats(self) -> dict:
        """Median / p99 / max solve time [µs], iterations and failures."""
        wt = np.array([s["wall_time"] for s in self.solves]) * 1e6
        if wt.size == 0:
            return {"solves": 0}
        return {
            "solves": int(wt.size),
            "median_us": float(np.median(wt)),
            "p99_us": float(np.percentile(wt, 99)),
            "max_us": float(wt.max()),
            "mean_iterations": float(np.mean([s["iterations"] for s in self.solves])),
            "failures": int(sum(not s["success"] for s in self.solves)),
            "fallbacks": int(self.fallbacks),
            "touchdown_holds": int(self.holds),
        }


def stand_motion(biped: Biped, T: float = 0.8, name: str = "stand") -> Motion:
    """The stand-still motion of :func:`gbmpc.gait.stand_still` (posture, q̇ = 0)."""
    from gbmpc.gait import stand_still

    g = stand_still(biped)
    return Motion(name, "stand", 0.0, float(T), _stance(g.x("a"), g.waypoints["a"].mode))
