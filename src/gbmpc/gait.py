"""Gait design: waypoints and transition times by Downhill-Simplex (paper III-D).

The symmetric cycle ``a -(T1)-> b -(T-T1)-> c => d -(T1)-> e -(T-T1)-> f => a`` has the
unknowns x_b, x_c, T1, T.  Here x_c lies *exactly* on S_LR by construction: it is given by the
torso angle, the stance (left) hip and knee, the step length s and, by two-link inverse
kinematics with a flexed knee, the swing leg whose ankle is s ahead of the stance ankle at the
same height.  The other waypoints follow from the mirror relations (16) and the impacts:
``x_d = (q_c, H_LR(q_c) q̇_c)``, ``x_e = C x_b``, ``x_f = C x_c``,
``x_a = (C q_c, H_RL(C q_c) C q̇_c)``.

Decision vector z (21): ``q_b (5), q̇_b (5), theta_body_c, theta_hip_l_c, theta_knee_l_c,
step length, q̇_c (5), T1, T``.

The objective is J_cycle (17), the path cost over the half cycle a -> b -> c, with the exact
(quadrature of u^T R u along the cubic) or the midpoint (the paper's J̃*) transition cost.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np
from scipy.optimize import brentq, minimize

from gbmpc import constraints as cons
from gbmpc.model import mirror

__all__ = [
    "GaitDesign",
    "Gait",
    "Waypoint",
    "InfeasibleGaitError",
    "CycleProblem",
    "optimize_gait",
    "stand_still",
    "evaluate_gait",
    "cycle_cost",
    "consistency_check",
    "CycleController",
    "gait_for_speed",
    "SCHEMA",
]

SCHEMA = "gbmpc.gait/1"
PROFILES = ("paper", "physical")
COSTS = ("exact", "midpoint")
WAYPOINTS = ("a", "b", "c", "d", "e", "f")
NZ = 21


class InfeasibleGaitError(RuntimeError):
    """The optimiser found no gait that meets the design's constraints."""


def _real(name, v, lo=None, hi=None, lo_open=False):
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"GaitDesign.{name} must be a real number, got {v!r}")
    v = float(v)
    if not np.isfinite(v):
        raise ValueError(f"GaitDesign.{name} must be finite, got {v!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ValueError(f"GaitDesign.{name} must be {'>' if lo_open else '>='} {lo:g}, got {v!r}")
    if hi is not None and v > hi:
        raise ValueError(f"GaitDesign.{name} must be <= {hi:g}, got {v!r}")
    return v


def _pair(name, v):
    try:
        a, b = (float(x) for x in v)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"GaitDesign.{name} must be a pair (lo, hi), got {v!r}") from exc
    if not (np.isfinite(a) and np.isfinite(b)) or a >= b:
        raise ValueError(f"GaitDesign.{name} must be finite with lo < hi, got {v!r}")
    return a, b


@dataclass(frozen=True)
class GaitDesign:
    """What a gait optimisation is asked to do (validated on construction).

    Parameters
    ----------
    gamma : float
        Speed weight gamma of eq. (14) (>= 0).
    profile : {"physical", "paper"}
        Constraint profile (see :mod:`gbmpc.constraints`).
    cost : {"exact", "midpoint"} or None
        Objective transition cost; None: exact for physical, midpoint for paper.
    T1_bounds, T_bounds : (float, float)
        Bounds on T1 (a to b) and on the half-cycle time T [s].
    h_min : float
        Minimum duration of each edge [s] (so T - T1 >= h_min).
    clearance : float
        Swing toe/heel clearance over ``clearance_window`` of the swing [m].
    clearance_window : (float, float)
        Fractions of the swing time.
    mu, normal_min, knee_min, body_max_deg, hip_min, knee_height_min, lift_min, landing_min,
    impulse_min, torque_limit :
        Constraint limits (see :class:`gbmpc.constraints.Limits`).
    R : tuple of 6 floats or None
        Diagonal of the input weight R (None = identity).
    guess_step, guess_T, guess_T1, guess_hip : float
        Built-in initial guess: step length [m], T, T1 [s], hip height [m].
    starts, restarts, maxfev : int
        Nelder-Mead starts (the first from the guess, the others perturbed), restarts of each
        (a fresh simplex at its best point) and evaluations per Nelder-Mead run.
    penalty : float
        Weight of the quadratic exterior penalty of the scaled constraints.
    safety : float
        Constraints are imposed with this margin in scaled units (1 = 1 cm, 0.01 rad, 1 % of
        the weight, 1 N m) so that the dense re-check between samples holds.
    grid : int
        Samples per edge in the optimisation (endpoints included: grid + 1).
    refine : bool
        Run the SLSQP refinement after Nelder-Mead.
    slsqp_maxiter, slsqp_ftol :
        SLSQP settings.
    seed : int
        Seed of the perturbed starts.
    """

    gamma: float = 6000.0
    profile: str = "physical"
    cost: str | None = None
    T1_bounds: tuple[float, float] = (0.05, 1.5)
    T_bounds: tuple[float, float] = (0.15, 3.0)
    h_min: float = 0.05
    clearance: float = 0.02
    clearance_window: tuple[float, float] = (0.25, 0.75)
    mu: float = 0.8
    normal_min: float = 0.05
    knee_min: float = 0.0
    body_max_deg: float = 45.0
    hip_min: float = 0.05
    knee_height_min: float = 0.02
    lift_min: float = 0.02
    landing_min: float = 0.01
    impulse_min: float = 0.1
    torque_limit: tuple[float, float, float] = (200.0, 200.0, 200.0)
    R: tuple[float, ...] | None = None
    guess_step: float = 0.5
    guess_T: float = 0.6
    guess_T1: float = 0.3
    guess_hip: float = 0.74
    starts: int = 3
    restarts: int = 2
    maxfev: int = 6000
    penalty: float = 30.0
    safety: float = 0.05
    grid: int = 32
    refine: bool = True
    slsqp_maxiter: int = 300
    slsqp_ftol: float = 1e-8
    seed: int = 0

    def __post_init__(self) -> None:
        g = _real("gamma", self.gamma)
        if g < 0:
            raise ValueError(f"GaitDesign.gamma must be >= 0 (a speed weight), got {self.gamma!r}")
        if self.profile not in PROFILES:
            raise ValueError(f"GaitDesign.profile must be one of {PROFILES}, got {self.profile!r}")
        if self.cost is not None and self.cost not in COSTS:
            raise ValueError(f"GaitDesign.cost must be one of {COSTS} or None, got {self.cost!r}")
        t1 = _pair("T1_bounds", self.T1_bounds)
        tt = _pair("T_bounds", self.T_bounds)
        h = _real("h_min", self.h_min, lo=0.0, lo_open=True)
        if t1[0] <= 0:
            raise ValueError(f"GaitDesign.T1_bounds must be positive, got {self.T1_bounds!r}")
        if t1[0] + h > tt[1]:
            raise ValueError(
                f"GaitDesign: T1 >= T for every admissible time: T1_min + h_min = "
                f"{t1[0] + h:g} s exceeds T_max = {tt[1]:g} s"
            )
        c = _real("clearance", self.clearance, lo=0.0)
        if c >= 0.8:
            raise ValueError(
                f"GaitDesign.clearance = {c:g} m is impossible: a swing foot cannot rise by a "
                "leg length (0.8 m for Table I)"
            )
        w = _pair("clearance_window", self.clearance_window)
        if w[0] < 0 or w[1] > 1:
            raise ValueError(f"GaitDesign.clearance_window must lie in [0, 1], got {w}")
        _real("mu", self.mu, lo=0.0, lo_open=True)
        _real("normal_min", self.normal_min, lo=0.0, hi=0.99)
        _real("body_max_deg", self.body_max_deg, lo=0.0, lo_open=True, hi=180.0)
        for nm in ("knee_min", "hip_min", "knee_height_min", "lift_min", "landing_min"):
            _real(nm, getattr(self, nm))
        _real("impulse_min", self.impulse_min, lo=0.0)
        if len(tuple(self.torque_limit)) != 3:
            raise ValueError("GaitDesign.torque_limit must be (hip, knee, ankle) limits")
        for v in self.torque_limit:
            _real("torque_limit", v, lo=0.0, lo_open=True)
        if self.R is not None:
            if len(tuple(self.R)) != 6:
                raise ValueError("GaitDesign.R must be the 6 diagonal weights of R or None")
            for v in self.R:
                _real("R", v, lo=0.0)
        _real("guess_step", self.guess_step, lo=0.0, lo_open=True, hi=1.6)
        gT = _real("guess_T", self.guess_T, lo=0.0, lo_open=True)
        gT1 = _real("guess_T1", self.guess_T1, lo=0.0, lo_open=True)
        if gT1 >= gT:
            raise ValueError(
                f"GaitDesign: the guess needs T1 < T, got guess_T1 = {gT1:g} >= guess_T = {gT:g}"
            )
        _real("guess_hip", self.guess_hip, lo=0.2, hi=0.8)
        for nm in ("starts", "maxfev", "grid", "slsqp_maxiter"):
            v = getattr(self, nm)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"GaitDesign.{nm} must be a positive integer, got {v!r}")
        if self.grid < 4:
            raise ValueError(f"GaitDesign.grid must be >= 4, got {self.grid!r}")
        if isinstance(self.restarts, bool) or not isinstance(self.restarts, int):
            raise ValueError(f"GaitDesign.restarts must be an integer >= 0, got {self.restarts!r}")
        if self.restarts < 0:
            raise ValueError(f"GaitDesign.restarts must be >= 0, got {self.restarts!r}")
        _real("penalty", self.penalty, lo=0.0, lo_open=True)
        _real("safety", self.safety, lo=0.0)
        _real("slsqp_ftol", self.slsqp_ftol, lo=0.0, lo_open=True)

    @property
    def objective(self) -> str:
        """The transition cost actually optimised."""
        if self.cost is not None:
            return self.cost
        return "exact" if self.profile == "physical" else "midpoint"

    def limits(self) -> cons.Limits:
        """The constraint limits of this design."""
        return cons.Limits(
            profile=self.profile,
            mu=self.mu,
            normal_min=self.normal_min,
            knee_min=self.knee_min,
            body_max=float(np.deg2rad(self.body_max_deg)),
            hip_min=self.hip_min,
            knee_height_min=self.knee_height_min,
            clearance=self.clearance,
            clearance_window=tuple(self.clearance_window),
            lift_min=self.lift_min,
            landing_min=self.landing_min,
            impulse_min=self.impulse_min,
            torque_limit=tuple(self.torque_limit),
        )

    def to_dict(self) -> dict:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> GaitDesign:
        known = {f.name for f in fields(cls)}
        bad = set(d) - known
        if bad:
            raise ValueError(f"GaitDesign: unknown settings {sorted(bad)}")
        kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()}
        return cls(**kw)

    @classmethod
    def from_toml(cls, path) -> GaitDesign:
        """Read a design from a TOML file (keys as the fields; an optional [gait] table)."""
        import tomllib

        with open(path, "rb") as fh:
            d = tomllib.load(fh)
        return cls.from_dict(d.get("gait", d))


# ---------------------------------------------------------------------------- result types
@dataclass
class Waypoint:
    """A waypoint x = (q, q̇) with its mode."""

    q: np.ndarray
    qd: np.ndarray
    mode: str

    @property
    def x(self) -> np.ndarray:
        return np.concatenate([self.q, self.qd])

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, Waypoint)
            and self.mode == other.mode
            and np.array_equal(self.q, other.q)
            and np.array_equal(self.qd, other.qd)
        )


@dataclass
class Gait:
    """A gait cycle (or a one-waypoint stand-still motion) with its metrics.

    Attributes
    ----------
    gamma, profile, cost : the design's gamma, profile and objective transition cost.
    T1, T : float
        Times a -> b and a -> c [s] (stand-still: both the self-loop time h).
    waypoints : dict of str to Waypoint
        ``a .. f`` for a walk (modes L, L, L, R, R, R); only ``a`` for a stand-still.
    metrics : dict
        J_cycle under both costs, speed, step length, margins, ... (see :func:`evaluate_gait`).
    history : list of dict
        Optimiser stages (start, method, evaluations, objective, time, success, message).
    kind : {"walk", "stand"}
    design : dict or None
        The :class:`GaitDesign` as a dict.
    """

    gamma: float
    profile: str
    cost: str
    T1: float
    T: float
    waypoints: dict
    metrics: dict = field(default_factory=dict)
    history: list = field(default_factory=list)
    kind: str = "walk"
    design: dict | None = None

    # ---- convenience
    def x(self, name: str) -> np.ndarray:
        return self.waypoints[name].x

    @property
    def J_cycle(self) -> float:
        """J_cycle (17) under the gait's own objective cost."""
        return float(self.metrics[f"J_cycle_{self.cost}"])

    @property
    def speed(self) -> float:
        return float(self.metrics["speed"])

    @property
    def step_length(self) -> float:
        return float(self.metrics["step_length"])

    def edges(self) -> list[tuple[str, str, float, str]]:
        """Edges of the full cycle (from, to, h, mode); impacts are c => d and f => a."""
        if self.kind == "stand":
            return [("a", "a", self.T, self.waypoints["a"].mode)]
        h2 = self.T - self.T1
        return [
            ("a", "b", self.T1, "L"),
            ("b", "c", h2, "L"),
            ("d", "e", self.T1, "R"),
            ("e", "f", h2, "R"),
        ]

    def z(self, biped) -> np.ndarray:
        """The decision vector of this gait (for warm starts)."""
        if self.kind != "walk":
            raise ValueError("a stand-still motion has no gait decision vector")
        qc = self.waypoints["c"].q
        p_l, p_r = biped.ankle_positions(qc)
        z = np.zeros(NZ)
        z[0:10] = self.x("b")
        z[10:13] = qc[[0, 1, 3]]
        z[13] = p_r[0] - p_l[0]
        z[14:19] = self.waypoints["c"].qd
        z[19], z[20] = self.T1, self.T
        return z

    def sample(self, biped, n: int = 200) -> dict:
        """The full cycle sampled at ``n`` times (for plots): t, q, qd, u, force, cop, mode,
        stance_x (world x of the stance ankle; the left foot at 0 in the first half)."""
        if self.kind == "stand":
            segs = [("a", "a", self.T, self.waypoints["a"].mode, 0.0)]
        else:
            st = self.step_length if "step_length" in self.metrics else 0.0
            segs = [(a, b, h, md, 0.0 if md == "L" else st) for a, b, h, md in self.edges()]
        total = sum(sg[2] for sg in segs)
        out = {k: [] for k in ("t", "q", "qd", "u", "force", "cop", "mode", "stance_x")}
        t0 = 0.0
        for a, b, h, md, sx in segs:
            k = max(2, int(round(n * h / total)))
            ss = np.linspace(0.0, 1.0, k, endpoint=False)
            q, qd, v = cons.hermite(self.x(a), self.x(b), h, ss)
            gr = biped.ground_reaction_batch(q, qd, v, md)
            out["t"].append(t0 + ss * h)
            out["q"].append(q)
            out["qd"].append(qd)
            out["u"].append(biped.inverse_dynamics_batch(q, qd, v, md))
            out["force"].append(gr["force"])
            out["cop"].append(gr["cop"])
            out["mode"].append(np.array([md] * k))
            out["stance_x"].append(np.full(k, sx))
            t0 += h
        return {k: np.concatenate(v) for k, v in out.items()}

    def plot(self, path=None):
        """Stick figures, joint angles, torques and ground reaction (by :mod:`gbmpc.viz`)."""
        from gbmpc import viz

        return viz.plot_gait(self, path)

    # ---- JSON
    def to_dict(self) -> dict:
        return {
            "schema": SCHEMA,
            "kind": self.kind,
            "gamma": float(self.gamma),
            "profile": self.profile,
            "cost": self.cost,
            "T1": float(self.T1),
            "T": float(self.T),
            "waypoints": {
                k: {"q": [float(v) for v in w.q], "qd": [float(v) for v in w.qd], "mode": w.mode}
                for k, w in self.waypoints.items()
            },
            "metrics": _jsonable(self.metrics),
            "history": _jsonable(self.history),
            "design": _jsonable(self.design),
        }

    def to_json(self, path=None, indent: int | None = 1) -> str:
        """Serialise in the schema ``gbmpc.gait/1`` (exact round trip); write to ``path``."""
        s = json.dumps(self.to_dict(), indent=indent, allow_nan=False)
        if path is not None:
            with open(path, "w") as fh:
                fh.write(s + "\n")
        return s

    @classmethod
    def from_dict(cls, d: dict) -> Gait:
        if d.get("schema") != SCHEMA:
            raise ValueError(f"not a {SCHEMA} document (schema = {d.get('schema')!r})")
        wps = {}
        for k, w in d["waypoints"].items():
            q, qd = np.array(w["q"], dtype=float), np.array(w["qd"], dtype=float)
            if q.shape != (5,) or qd.shape != (5,) or w["mode"] not in ("L", "R"):
                raise ValueError(f"waypoint {k!r}: need q, qd of 5 floats and mode 'L' or 'R'")
            wps[k] = Waypoint(q, qd, w["mode"])
        return cls(
            gamma=float(d["gamma"]),
            profile=d["profile"],
            cost=d["cost"],
            T1=float(d["T1"]),
            T=float(d["T"]),
            waypoints=wps,
            metrics=d.get("metrics", {}),
            history=d.get("history", []),
            kind=d.get("kind", "walk"),
            design=d.get("design"),
        )

    @classmethod
    def from_json(cls, s: str) -> Gait:
        """Parse a JSON string, or read a file if ``s`` is a path."""
        text = s
        if not s.lstrip().startswith("{"):
            with open(s) as fh:
                text = fh.read()
        return cls.from_dict(json.loads(text))

    def __eq__(self, other) -> bool:
        return isinstance(other, Gait) and self.to_dict() == other.to_dict()


def _jsonable(o):
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, (bool, np.bool_)):
        return bool(o)
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (float, np.floating)):
        v = float(o)
        return v if np.isfinite(v) else None
    return o


# ---------------------------------------------------------------------------- kinematics
def leg_ik(biped, p, theta_body):
    """Two-link IK, knee flexed (theta_knee >= 0): hip-relative ankle p (..., 2) -> angles.

    Returns theta_hip, theta_knee and the reach margin ``l_thigh + l_shank - |p|`` (when
    negative the leg is clipped straight towards p).
    """
    par = biped.params
    lt, ls = par.l_thigh, par.l_shank
    p = np.asarray(p, dtype=float)
    d = np.hypot(p[..., 0], p[..., 1])
    reach = lt + ls - d
    ck = np.clip((d * d - lt * lt - ls * ls) / (2 * lt * ls), -1.0, 1.0)
    tk = np.arccos(ck)
    beta = np.arctan2(p[..., 0], -p[..., 1])
    delta = np.arctan2(ls * np.sin(tk), lt + ls * np.cos(tk))
    return beta + delta + theta_body, tk, reach


def _swing_velocity(biped, q, qd):
    """World velocity of the swing (right) ankle in mode L: (J_r - J_l) q̇, batched."""
    J_l, J_r = biped.ankle_jacobians(q)
    return np.einsum("...ij,...j->...i", J_r - J_l, qd)


def decode(biped, Z):
    """Decision vectors (M, 21) -> q_b, qd_b, q_c, qd_c, T1, T, reach margin."""
    Z = np.atleast_2d(np.asarray(Z, dtype=float))
    qb, qdb = Z[:, 0:5], Z[:, 5:10]
    tb, thl, tkl, s = Z[:, 10], Z[:, 11], Z[:, 12], Z[:, 13]
    zero = np.zeros_like(tb)
    p_l, _ = biped.ankle_positions(np.stack([tb, thl, zero, tkl, zero], axis=-1))
    p_r = p_l + np.stack([s, zero], axis=-1)
    thr, tkr, reach = leg_ik(biped, p_r, tb)
    qc = np.stack([tb, thl, thr, tkl, tkr], axis=-1)
    return qb, qdb, qc, Z[:, 14:19], Z[:, 19], Z[:, 20], reach


# ---------------------------------------------------------------------------- the problem
class CycleProblem:
    """Batched evaluation of candidate half cycles for one design.

    ``evaluate(Z)`` takes (M, 21) decision vectors and returns both J_cycle values and the
    scaled constraint vector of each (one batched dynamics call for all samples).
    """

    def __init__(self, biped, design: GaitDesign) -> None:
        self.biped = biped
        self.design = design
        self.limits = design.limits()
        if design.clearance >= biped.params.leg_length:
            raise ValueError(
                f"GaitDesign.clearance = {design.clearance:g} m is impossible for a leg of "
                f"{biped.params.leg_length:g} m"
            )
        self.R = np.ones(6) if design.R is None else np.asarray(design.R, dtype=float)
        self.sgrid = np.linspace(0.0, 1.0, design.grid + 1)
        self.path_use = cons.active_mask(self.limits, cons.PATH_CHANNELS)
        self.point_use = cons.active_mask(self.limits, cons.POINT_CHANNELS)
        self.nfev = 0
        self.eval_time = 0.0
        self.callback = None

    # -- waypoints from the decision vector
    def waypoints(self, Z):
        b = self.biped
        qb, qdb, qc, qdc, T1, T, reach = decode(b, Z)
        M = len(qb)
        qdd = np.full((M, 5), np.nan)
        imp = np.full((M, 2), np.nan)
        lift = np.full(M, np.nan)
        for i in range(M):
            if not (np.all(np.isfinite(qc[i])) and np.all(np.isfinite(qdc[i]))):
                continue
            try:
                r = b.impact(qc[i], qdc[i], "LR")
            except Exception:  # noqa: BLE001 - a singular impact is an infeasible candidate
                continue
            qdd[i], imp[i], lift[i] = r.qd_plus, r.impulse, r.lifting_ankle_velocity[1]
        xa = np.concatenate([mirror(qc), mirror(qdd)], axis=-1)
        xb = np.concatenate([qb, qdb], axis=-1)
        xc = np.concatenate([qc, qdc], axis=-1)
        vland = _swing_velocity(b, qc, qdc)[:, 1]
        return dict(
            xa=xa,
            xb=xb,
            xc=xc,
            T1=T1,
            T=T,
            reach=reach,
            impulse=imp,
            lift=lift,
            vland=vland,
            qdd=qdd,
        )

    def evaluate(self, Z):
        """Return dict with J_exact, J_midpoint, transition costs, Pr, G (M, nc)."""
        t0 = time.perf_counter()
        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        M = len(Z)
        w = self.waypoints(Z)
        T1, T = w["T1"], w["T"]
        h = np.stack([T1, T - T1], axis=-1)  # (M, 2)
        hs = np.where(h > 1e-6, h, 1e-6)
        x0 = np.stack([w["xa"], w["xb"]], axis=1)  # (M, 2, 10)
        x1 = np.stack([w["xb"], w["xc"]], axis=1)
        ng = len(self.sgrid)
        s_all = np.concatenate([self.sgrid, cons.GL_NODES])
        q, qd, v = cons.hermite(x0, x1, hs, s_all)  # (M, 2, ng + 8, 5)
        # midpoint rows: frozen q̄, q̄̇ with v*(0), v*(h)
        qbar = 0.5 * (x0[..., :5] + x1[..., :5])
        qdbar = 0.5 * (x0[..., 5:] + x1[..., 5:])
        _, _, vends = cons.hermite(x0, x1, hs, np.array([0.0, 1.0]))  # (M, 2, 2, 5)
        qm = np.repeat(qbar[:, :, None, :], 2, axis=2)
        qdm = np.repeat(qdbar[:, :, None, :], 2, axis=2)
        Q = np.concatenate([q, qm], axis=2).reshape(-1, 5)
        QD = np.concatenate([qd, qdm], axis=2).reshape(-1, 5)
        V = np.concatenate([v, vends], axis=2).reshape(-1, 5)
        bad = ~np.all(np.isfinite(Q) & np.isfinite(QD) & np.isfinite(V), axis=1)
        Q, QD, V = (np.where(bad[:, None], 0.0, A) for A in (Q, QD, V))
        U = self.biped.inverse_dynamics_batch(Q, QD, V, "L").reshape(M, 2, ng + 10, 6)
        Ug = U[:, :, :ng].reshape(-1, 6)
        phase = np.stack(
            [
                self.sgrid[None, :] * (T1 / T)[:, None],
                (T1[:, None] + self.sgrid[None, :] * (T - T1)[:, None]) / T[:, None],
            ],
            axis=1,
        )  # (M, 2, ng)
        G, _, F = cons.path_channels(
            self.biped,
            q[:, :, :ng].reshape(-1, 5),
            qd[:, :, :ng].reshape(-1, 5),
            v[:, :, :ng].reshape(-1, 5),
            phase.reshape(-1),
            self.limits,
            u=Ug,
        )
        G = G.reshape(M, 2 * ng, -1)[:, :, self.path_use]
        uR = lambda a, b: np.einsum("...j,j,...j->...", a, self.R, b)  # noqa: E731
        Uq = U[:, :, ng : ng + 8]
        exact = hs * np.einsum("mekn,k->me", Uq * Uq * self.R, cons.GL_WEIGHTS)
        u0, u1 = U[:, :, ng + 8], U[:, :, ng + 9]
        mid = hs / 3.0 * (uR(u0, u0) + uR(u0, u1) + uR(u1, u1))
        p_la, _ = self.biped.ankle_positions(w["xa"][:, :5])
        p_lc, _ = self.biped.ankle_positions(w["xc"][:, :5])
        pr = p_la[:, 0] - p_lc[:, 0]
        gam = self.design.gamma
        P = cons.point_channels(w["reach"], w["vland"], w["impulse"], w["lift"], self.limits)
        P = P[:, self.point_use]
        d = self.design
        tg = (
            np.stack(
                [
                    T1 - d.T1_bounds[0],
                    d.T1_bounds[1] - T1,
                    T - T1 - d.h_min,
                    T - d.T_bounds[0],
                    d.T_bounds[1] - T,
                ],
                axis=-1,
            )
            / 0.01
        )
        Gf = G.reshape(M, -1)
        Gf = np.where(np.isinf(Gf), 1e3, Gf)
        C = np.concatenate([Gf, P, tg], axis=1)
        C = np.where(np.isfinite(C) & ~bad.reshape(M, -1).any(axis=1)[:, None], C, -1e3)
        out = dict(
            J_exact=exact.sum(1) - gam * pr,
            J_midpoint=mid.sum(1) - gam * pr,
            exact=exact,
            midpoint=mid,
            Pr=pr,
            C=C,
            F=F.reshape(M, 2 * ng, 2),
            U=U[:, :, :ng],
            w=w,
        )
        self.nfev += M
        self.eval_time += time.perf_counter() - t0
        if self.callback is not None:
            self.callback(M)
        return out

    def objective_key(self) -> str:
        return f"J_{self.design.objective}"

    def penalised(self, z) -> float:
        r = self.evaluate(z)
        J = r[self.objective_key()][0]
        C = r["C"][0]
        viol = np.maximum(0.0, self.design.safety - C)
        val = J + self.design.penalty * float(viol @ viol)
        return float(val) if np.isfinite(val) else 1e12

    # -- a guess
    def guess(self) -> np.ndarray:
        """A plausible walking start: hip at guess_hip, steps of guess_step."""
        d, b = self.design, self.biped
        s, T, T1, y = d.guess_step, d.guess_T, d.guess_T1, d.guess_hip
        v = s / T
        tb = 0.05
        # x_c: stance ankle s/2 behind the hip, swing ankle s/2 ahead, both at -y
        thl, tkl, _ = leg_ik(b, np.array([-s / 2, -y]), tb)
        qc_params = np.array([tb, thl, tkl, s])
        qc = decode(b, np.concatenate([np.zeros(10), qc_params, np.zeros(7)])[None])[2][0]
        qdc = self._velocity(qc, v, np.array([0.1 * v, -0.3]))
        # x_b: stance ankle slightly behind the hip, swing ankle 0.08 m up, 0.05 ahead
        tb_b = tb
        hl, kl, _ = leg_ik(b, np.array([-0.05, -y]), tb_b)
        hr, kr, _ = leg_ik(b, np.array([0.05, -y + 0.08]), tb_b)
        qb = np.array([tb_b, hl, hr, kl, kr])
        qdb = self._velocity(qb, v, np.array([2.0 * v, 0.0]))
        return np.concatenate([qb, qdb, qc_params, qdc, [T1, T]])

    def _velocity(self, q, v_hip, v_swing):
        """q̇ with θ̇_body = 0, hip velocity (v_hip, 0), swing ankle world velocity v_swing."""
        J_l, J_r = self.biped.ankle_jacobians(q)
        A = np.vstack([np.eye(5)[0], -J_l, J_r - J_l])
        rhs = np.concatenate([[0.0, v_hip, 0.0], v_swing])
        return np.linalg.lstsq(A, rhs, rcond=None)[0]

    def simplex_scale(self) -> np.ndarray:
        return np.array(
            [0.05] * 5 + [0.3] * 5 + [0.05, 0.05, 0.05, 0.05] + [0.3] * 5 + [0.03, 0.05]
        )


# ---------------------------------------------------------------------------- optimiser
def _nelder_mead(problem, z0, maxfev, scale, rng=None):
    n = len(z0)
    sim = np.empty((n + 1, n))
    sim[0] = z0
    for i in range(n):
        sim[i + 1] = z0
        sim[i + 1, i] += scale[i] * (1 if rng is None else rng.choice([-1.0, 1.0]))
    r = minimize(
        problem.penalised,
        z0,
        method="Nelder-Mead",
        options={
            "maxfev": maxfev,
            "initial_simplex": sim,
            "xatol": 1e-7,
            "fatol": 1e-7,
            "adaptive": True,
        },
    )
    return r


def _slsqp(problem, z0, design):
    """SLSQP on the fixed grid, in scaled variables, Jacobian by batched forward differences.

    Variables ``y = (z - z0) / scale``; objective ``J / J_scale``; constraints are the scaled
    channels minus ``design.safety``.
    """
    key = problem.objective_key()
    scale = problem.simplex_scale()
    z0 = np.asarray(z0, dtype=float)
    J0 = float(problem.evaluate(z0)[key][0])
    jscale = max(abs(J0), 100.0)
    eps = 1e-6
    cache: dict = {}

    def both(y):
        k = y.tobytes()
        if k not in cache:
            z = z0 + y * scale
            Zs = np.vstack([z, z + np.diag(eps * scale)])
            r = problem.evaluate(Zs)
            J, C = r[key] / jscale, r["C"] - design.safety
            cache.clear()
            cache[k] = (J[0], C[0], (J[1:] - J[0]) / eps, ((C[1:] - C[0]) / eps).T)
        return cache[k]

    r = minimize(
        lambda y: both(y)[0],
        np.zeros_like(z0),
        jac=lambda y: both(y)[2],
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": lambda y: both(y)[1], "jac": lambda y: both(y)[3]}],
        options={"maxiter": design.slsqp_maxiter, "ftol": design.slsqp_ftol},
    )
    r.x = z0 + r.x * scale
    return r


def _score(problem, z):
    """(objective, worst scaled constraint) at z."""
    r = problem.evaluate(z)
    return float(r[problem.objective_key()][0]), float(np.min(r["C"][0]))


def optimize_gait(
    biped, design: GaitDesign | None = None, initial=None, progress=None, strict: bool = True
) -> Gait:
    """Optimise the gait cycle of III-D for ``design`` (multi-start NM, then SLSQP).

    Parameters
    ----------
    biped : Biped
    design : GaitDesign
    initial : Gait or array (21,) or list of them, optional
        Warm starts (continuation); the built-in guess is always one of the starts.
    progress : callable(int) or None
        Called with the number of new evaluations (e.g. a tqdm ``update``).
    strict : bool
        Raise :class:`InfeasibleGaitError` when the best gait violates a constraint.

    Returns
    -------
    Gait
    """
    design = design or GaitDesign()
    prob = CycleProblem(biped, design)
    prob.callback = progress
    rng = np.random.default_rng(design.seed)
    scale = prob.simplex_scale()
    starts = [("guess", prob.guess())]
    inits = [] if initial is None else (initial if isinstance(initial, list) else [initial])
    for k, g in enumerate(inits):
        zz = g.z(biped) if isinstance(g, Gait) else np.asarray(g, dtype=float)
        starts.insert(0, (f"warm{k}", zz))
    base = starts[-1][1]
    for k in range(len(starts), design.starts + len(inits)):
        zz = base + rng.normal(size=NZ) * scale * 0.5
        zz[19] = np.clip(zz[19], *design.T1_bounds)
        zz[20] = max(zz[20], zz[19] + design.h_min)
        starts.append((f"random{k}", zz))
    history = []
    t_start = time.perf_counter()
    best = None
    for name, z0 in starts:
        z = np.asarray(z0, dtype=float)
        for rr in range(design.restarts + 1):
            t0 = time.perf_counter()
            nf0 = prob.nfev
            r = _nelder_mead(
                prob, z, design.maxfev, scale * (1.0 if rr == 0 else 0.5), rng if rr else None
            )
            z = r.x
            J, cmin = _score(prob, z)
            history.append(
                dict(
                    start=name,
                    stage=f"nelder-mead{rr}",
                    nfev=prob.nfev - nf0,
                    penalised=float(r.fun),
                    J=J,
                    min_constraint=cmin,
                    time=time.perf_counter() - t0,
                    message=str(r.message),
                )
            )
            if best is None or r.fun < best[0]:
                best = (float(r.fun), z.copy(), name)
    nm_time = time.perf_counter() - t_start
    z_nm = best[1]
    J_nm, c_nm = _score(prob, z_nm)
    refined_ok = None
    cands = [(J_nm, c_nm, z_nm, "nelder-mead")]
    if design.refine:
        t0 = time.perf_counter()
        nf0 = prob.nfev
        r = _slsqp(prob, z_nm, design)
        J_sq, c_sq = _score(prob, r.x)
        refined_ok = bool(r.success)
        history.append(
            dict(
                start=best[2],
                stage="slsqp",
                nfev=prob.nfev - nf0,
                J=J_sq,
                min_constraint=c_sq,
                time=time.perf_counter() - t0,
                success=bool(r.success),
                message=str(r.message),
                nit=int(r.nit),
            )
        )
        cands.append((J_sq, c_sq, r.x, "slsqp"))
    # best objective among the candidates feasible on the grid, then by the dense re-check
    cands.sort(key=lambda c: (c[1] < 0.0, c[0]))
    gait = None
    chosen = cands[0][3]
    for _J, _c, z_c, stage in cands:
        chosen = stage
        gait = gait_from_z(biped, z_c, design)
        evaluate_gait(biped, gait, design)
        if gait.metrics["feasible"]:
            break
    wall = time.perf_counter() - t_start
    gait.history = history
    m = gait.metrics
    m.update(
        optimiser=dict(
            chosen=chosen,
            J_nelder_mead=J_nm,
            J_refined=history[-1]["J"] if design.refine else None,
            refined_success=refined_ok,
            refined_not_worse=bool(not design.refine or history[-1]["J"] <= J_nm or c_nm < 0.0),
            nfev=prob.nfev,
            wall_time=wall,
            nelder_mead_time=nm_time,
            evals_per_second=prob.nfev / max(prob.eval_time, 1e-9),
            starts=len(starts),
            restarts=design.restarts,
            maxfev=design.maxfev,
        )
    )
    if strict and not m["feasible"]:
        bad = {k: v for k, v in m["margins_scaled"].items() if v < -1e-6}
        raise InfeasibleGaitError(
            f"no feasible gait found for gamma = {design.gamma:g} ({design.profile} profile): "
            f"violated constraints (scaled margins) {bad}"
        )
    return gait


def gait_from_z(biped, z, design: GaitDesign) -> Gait:
    """Build the six waypoints (mirror relations and impacts) from a decision vector."""
    prob = CycleProblem(biped, design)
    w = prob.waypoints(np.asarray(z, dtype=float)[None])
    xa, xb, xc = w["xa"][0], w["xb"][0], w["xc"][0]
    res = biped.impact(xc[:5], xc[5:], "LR")
    xd = np.concatenate([xc[:5], res.qd_plus])
    wp = {
        "a": Waypoint(xa[:5].copy(), xa[5:].copy(), "L"),
        "b": Waypoint(xb[:5].copy(), xb[5:].copy(), "L"),
        "c": Waypoint(xc[:5].copy(), xc[5:].copy(), "L"),
        "d": Waypoint(xd[:5].copy(), xd[5:].copy(), "R"),
        "e": Waypoint(mirror(xb[:5]), mirror(xb[5:]), "R"),
        "f": Waypoint(mirror(xc[:5]), mirror(xc[5:]), "R"),
    }
    return Gait(
        gamma=float(design.gamma),
        profile=design.profile,
        cost=design.objective,
        T1=float(w["T1"][0]),
        T=float(w["T"][0]),
        waypoints=wp,
        design=design.to_dict(),
    )


def _design_of(gait: Gait, design: GaitDesign | None) -> GaitDesign:
    if design is not None:
        return design
    if gait.design is not None:
        return GaitDesign.from_dict(gait.design)
    return GaitDesign(gamma=gait.gamma, profile=gait.profile, cost=gait.cost)


def evaluate_gait(biped, gait: Gait, design: GaitDesign | None = None, dense: int = 400) -> dict:
    """Recompute every metric and margin of a walking gait from its waypoints (in place).

    Margins come from :func:`gbmpc.constraints.dense_margins` (dense sampling with
    refinement of local minima), the costs from both transition costs.
    """
    design = _design_of(gait, design)
    limits = design.limits()
    prob = CycleProblem(biped, replace(design, grid=max(design.grid, 64)))
    z = gait.z(biped)
    r = prob.evaluate(z)
    w = r["w"]
    xa, xb, xc = w["xa"][0], w["xb"][0], w["xc"][0]
    T1, T = gait.T1, gait.T
    edges = [(xa, xb, T1, 0.0, T1 / T), (xb, xc, T - T1, T1 / T, 1.0)]
    margins = cons.dense_margins(biped, edges, limits, n=dense, refine=True)
    pscale = {
        nm: (s if s is not None else 0.01 * biped.total_mass * biped.params.gravity)
        for nm, s, _ in cons.PATH_CHANNELS
    }
    P = cons.point_channels(w["reach"], w["vland"], w["impulse"], w["lift"], limits)[0]
    pt_use = cons.active_mask(limits, cons.POINT_CHANNELS)
    scaled = {k: v[0] for k, v in margins.items()}
    for (nm, s, _), val, u in zip(cons.POINT_CHANNELS, P, pt_use, strict=True):
        if u:
            scaled[nm] = float(val)
            pscale[nm] = s
    margins_si = {k: v * pscale[k] for k, v in scaled.items()}
    # dense profiles for the metrics
    s = np.linspace(0.0, 1.0, dense)
    W = biped.total_mass * biped.params.gravity
    prof = {}
    for key, (x0, x1, h, _, _) in zip(("ab", "bc"), edges, strict=True):
        q, qd, v = cons.hermite(x0, x1, h, s)
        gr = biped.ground_reaction_batch(q, qd, v, "L")
        u = biped.inverse_dynamics_batch(q, qd, v, "L")
        pts = biped.points(q)
        prof[key] = dict(t=s * h, q=q, qd=qd, u=u, F=gr["force"], cop=gr["cop"], pts=pts)
    cat = {k: np.concatenate([prof["ab"][k], prof["bc"][k]]) for k in ("q", "qd", "u", "F", "cop")}
    tt = np.concatenate([prof["ab"]["t"], T1 + prof["bc"]["t"]])
    # mechanical power: hips and knees on their angles, stance ankle on alpha = -phi_shank_l
    q_, qd_, u_ = cat["q"], cat["qd"], cat["u"]
    alpha_d = qd_[:, 0] - qd_[:, 1] + qd_[:, 3]
    power = (
        np.abs(u_[:, 0] * qd_[:, 1])
        + np.abs(u_[:, 1] * qd_[:, 2])
        + np.abs(u_[:, 2] * qd_[:, 3])
        + np.abs(u_[:, 3] * qd_[:, 4])
        + np.abs(u_[:, 4] * alpha_d)
    )
    work = 0.0
    for key in ("ab", "bc"):
        n0 = 0 if key == "ab" else dense
        work += float(np.trapezoid(power[n0 : n0 + dense], prof[key]["t"]))
    F = cat["F"]
    with np.errstate(divide="ignore", invalid="ignore"):
        fr = np.abs(F[:, 0]) / F[:, 1]
    clear_win = []
    lo, hi = limits.clearance_window
    for key, ph0, ph1 in (("ab", 0.0, T1 / T), ("bc", T1 / T, 1.0)):
        ph = ph0 + (ph1 - ph0) * s
        m = (ph >= lo) & (ph <= hi)
        pts = prof[key]["pts"]
        y = np.minimum(pts["toe_r"][:, 1], pts["heel_r"][:, 1]) - pts["ankle_l"][:, 1]
        clear_win.append(y[m])
    clear_win = np.concatenate(clear_win)
    imp = w["impulse"][0]
    vl = _swing_velocity(biped, xc[:5], xc[5:])
    active_tol = 0.05
    # J_cycle and mode invariance by the shared functions of gbmpc.cost / gbmpc.transition
    from gbmpc import cost as gcost
    from gbmpc import transition as tr

    xs = np.stack([xa, xb, xc])
    hs = np.array([T1, T - T1])
    Rm = np.diag(prob.R)
    c_ex, _, _ = gcost.edge_costs(biped, xs[:-1], xs[1:], hs, ["L", "L"], 0.0, "exact", R=Rm)
    c_mid, pr_e, _ = gcost.edge_costs(biped, xs[:-1], xs[1:], hs, ["L", "L"], 0.0, "midpoint", R=Rm)
    mi = tr.mode_invariance(biped, xs[:-1], xs[1:], hs, "L", pre_impact_end=[False, True])
    step = float(np.sum(pr_e))
    gm = float(gait.gamma)
    feasible = all(v >= -1e-6 for v in scaled.values()) and bool(np.all(mi.ok))
    m = gait.metrics
    m.update(
        J_cycle_exact=float(np.sum(c_ex) - gm * step),
        J_cycle_midpoint=float(np.sum(c_mid) - gm * step),
        transition_cost_exact=[float(x) for x in c_ex],
        transition_cost_midpoint=[float(x) for x in c_mid],
        exact_over_midpoint=float(np.sum(c_ex) / np.sum(c_mid)),
        mode_invariance_certified=bool(np.all(mi.ok)),
        mode_invariance_min_height=[float(x) for x in mi.min_height],
        progress=step,
        speed=step / T,
        step_length=step,
        step_period=T,
        cadence=1.0 / T,
        torque_cost_per_m=float(r["exact"][0].sum() / step) if step > 0 else None,
        cost_of_transport=work / (W * step) if step > 0 else None,
        peak_torques=[float(x) for x in np.max(np.abs(u_), axis=0)],
        min_normal_force=float(F[:, 1].min()),
        min_normal_fraction=float(F[:, 1].min() / W),
        cop_range=[float(np.nanmin(cat["cop"])), float(np.nanmax(cat["cop"]))],
        max_friction_ratio=float(np.nanmax(np.where(F[:, 1] > 0, fr, np.inf))),
        min_swing_clearance=float(clear_win.min()) if clear_win.size else None,
        hip_height_min=float(
            -np.max(
                np.concatenate(
                    [prof["ab"]["pts"]["ankle_l"][:, 1], prof["bc"]["pts"]["ankle_l"][:, 1]]
                )
            )
        ),
        impact_impulse=[float(imp[0]), float(imp[1])],
        landing_velocity=[float(vl[0]), float(vl[1])],
        lift_velocity=float(w["lift"][0]),
        margins=margins_si,
        margins_scaled=scaled,
        margin_times={k: [v[1], v[2]] for k, v in margins.items()},
        active_constraints=sorted(k for k, v in scaled.items() if v < active_tol),
        feasible=bool(feasible),
        max_abs_joint_angle=float(np.max(np.abs(q_))),
        duration=float(tt[-1]),
    )
    return m


def cycle_cost(biped, gait: Gait, gamma: float, cost: str | None = None) -> float:
    """J_cycle (17) of ``gait`` under another speed weight ``gamma`` (and cost)."""
    cost = cost or gait.cost
    key = "transition_cost_exact" if cost == "exact" else "transition_cost_midpoint"
    if key not in gait.metrics or "progress" not in gait.metrics:
        evaluate_gait(biped, gait)
    return float(sum(gait.metrics[key]) - gamma * gait.metrics["progress"])


@dataclass
class ConsistencyReport:
    """Result of :func:`consistency_check`."""

    ok: bool
    table: np.ndarray  # table[i, j] = J_cycle(g_j; gamma_i)
    violations: list  # (i, j, J_ii - J_ij)
    repairs: list = field(default_factory=list)
    gaits: list = field(default_factory=list)


def consistency_check(
    biped, gaits, repair: bool = False, tol: float = 1e-6, max_rounds: int = 3, progress=None
) -> ConsistencyReport:
    """Each gait must be at least as good under its own gamma as every other gait.

    J_cycle(g_i; gamma_i) <= J_cycle(g_j; gamma_i) for all i, j of the same profile and cost.
    With ``repair``, a violating g_i is re-optimised from the better g_j (continuation in
    gamma) until the check holds or ``max_rounds`` is reached.
    """
    gaits = list(gaits)
    repairs = []
    for _ in range(max_rounds + 1):
        n = len(gaits)
        tab = np.full((n, n), np.nan)
        for i, gi in enumerate(gaits):
            for j, gj in enumerate(gaits):
                if gi.profile == gj.profile and gi.kind == gj.kind == "walk":
                    tab[i, j] = cycle_cost(biped, gj, gi.gamma, gi.cost)
        viol = [
            (i, j, float(tab[i, i] - tab[i, j]))
            for i in range(n)
            for j in range(n)
            if np.isfinite(tab[i, j]) and tab[i, i] > tab[i, j] + tol
        ]
        if not viol or not repair:
            return ConsistencyReport(
                ok=not viol, table=tab, violations=viol, repairs=repairs, gaits=gaits
            )
        for i in sorted({v[0] for v in viol}):
            j = int(np.nanargmin(tab[i]))
            d = _design_of(gaits[i], None)
            g_new = optimize_gait(biped, d, initial=gaits[j], progress=progress)
            new_J = cycle_cost(biped, g_new, gaits[i].gamma, gaits[i].cost)
            repairs.append(dict(i=i, from_j=j, before=float(tab[i, i]), after=new_J))
            if new_J < tab[i, i]:
                gaits[i] = g_new
    return ConsistencyReport(ok=False, table=tab, violations=viol, repairs=repairs, gaits=gaits)


def gait_for_speed(
    biped,
    speed: float,
    design: GaitDesign | None = None,
    gamma_bounds=(2000.0, 20000.0),
    tol: float = 0.01,
    max_iter: int = 8,
    progress=None,
) -> Gait:
    """Find the gamma whose optimal gait walks at ``speed`` [m/s], by bisection.

    Each bisection step warm-starts from the nearest gait found so far (continuation).
    """
    if not (np.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be a positive number, got {speed!r}")
    design = design or GaitDesign()
    lo, hi = gamma_bounds
    found = {}

    def run(gm):
        warm = [found[k] for k in sorted(found, key=lambda k: abs(k - gm))[:1]]
        g = optimize_gait(
            biped, replace(design, gamma=float(gm)), initial=warm or None, progress=progress
        )
        found[gm] = g
        return g

    g_lo, g_hi = run(lo), run(hi)
    if not (g_lo.speed <= speed <= g_hi.speed):
        raise ValueError(
            f"speed {speed:g} m/s is outside [{g_lo.speed:.3f}, {g_hi.speed:.3f}] m/s "
            f"reached for gamma in [{lo:g}, {hi:g}]"
        )
    g = g_lo
    for _ in range(max_iter):
        mid = 0.5 * (lo + hi)
        g = run(mid)
        if abs(g.speed - speed) <= tol:
            break
        lo, hi = (mid, hi) if g.speed < speed else (lo, mid)
    return g


# ---------------------------------------------------------------------------- closed loop
class CycleController:
    """The real-time input of III-F along a gait cycle, for :func:`gbmpc.simulate.simulate`.

    ``u(t) = F_I(q)^-1 (v*(t) - G_I(q, q̇))`` (exact inverse dynamics on the measured state)
    with the cubic of the current edge.  The first edge of each half cycle is re-anchored at
    the measured post-impact state (``on_impact``); edges are timed from the actual
    touchdown, and the last edge of a half cycle extrapolates its cubic until the swing foot
    actually strikes.  Between impacts it is a pure function of (t, x).
    """

    def __init__(self, biped, gait: Gait, mode0: str = "L", t0: float = 0.0) -> None:
        if gait.kind != "walk":
            raise ValueError("CycleController needs a walking gait")
        self.biped, self.gait = biped, gait
        self.half = 0 if mode0 == "L" else 1
        self.t0 = float(t0)
        self.anchor = None

    def _edge(self, t):
        g = self.gait
        even = self.half % 2 == 0
        first, second = (("a", "b"), ("b", "c")) if even else (("d", "e"), ("e", "f"))
        mode = "L" if even else "R"
        tau = t - self.t0
        if tau < g.T1:
            x0 = self.anchor if self.anchor is not None else g.x(first[0])
            return x0, g.x(first[1]), g.T1, tau, mode
        return g.x(second[0]), g.x(second[1]), g.T - g.T1, tau - g.T1, mode

    def update(self, t, x):
        from gbmpc.transition import realtime_input

        x0, x1, h, tau, mode = self._edge(t)
        x = np.asarray(x, dtype=float)
        return realtime_input(self.biped, x0, x1, h, tau, x[:5], x[5:], mode)

    def on_impact(self, t, x_plus, new_mode):
        self.half += 1
        self.t0 = float(t)
        self.anchor = np.asarray(x_plus, dtype=float).copy()


# ---------------------------------------------------------------------------- stand-still
def stand_still(biped, posture=None, h: float = 0.5, knee: float = 0.1, lift: float = 0.05) -> Gait:
    """The one-waypoint stand-still motion (a self-loop of time ``h``, gamma = 0).

    Parameters
    ----------
    posture : array_like (5,), optional
        The posture q (mode L, zero velocity).  Default: upright torso, stance knee bent by
        ``knee`` rad, swing ankle ``lift`` m above the stance ankle right beside it, and the
        stance hip chosen so that the centre of mass is over the stance ankle.
    h : float
        Self-loop time [s].
    """
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"h must be a positive time, got {h!r}")
    if posture is None:

        def swing(thl):
            p_l, _ = biped.ankle_positions(np.array([0.0, thl, 0.0, knee, 0.0]))
            hr, kr, _ = leg_ik(biped, p_l + np.array([0.0, lift]), 0.0)
            return np.array([0.0, thl, hr, knee, kr])

        def f(thl):
            q = swing(thl)
            return biped.com_position(q)[0] - biped.ankle_positions(q)[0][0]

        q = swing(brentq(f, -0.5, 0.8))
    else:
        q = np.asarray(posture, dtype=float)
        if q.shape != (5,) or not np.all(np.isfinite(q)):
            raise ValueError(f"posture must be 5 finite angles, got {posture!r}")
    mode = biped.mode_of(q)
    if mode is None:
        raise ValueError("stand-still posture must have one foot lower than the other")
    qd = np.zeros(5)
    x = np.concatenate([q, qd])
    qq, qqd, v = cons.hermite(x, x, h, np.linspace(0, 1, 5))
    u = biped.inverse_dynamics_batch(qq, qqd, v, mode)
    gr = biped.ground_reaction_batch(qq, qqd, v, mode)
    W = biped.total_mass * biped.params.gravity
    uu = float(u[0] @ u[0])
    com = biped.com_position(q)
    st = biped.stance_ankle(q, mode)
    g = Gait(
        gamma=0.0,
        profile="physical",
        cost="exact",
        T1=float(h),
        T=float(h),
        waypoints={"a": Waypoint(q.copy(), qd, mode)},
        kind="stand",
    )
    g.metrics = dict(
        J_cycle_exact=uu * h,
        J_cycle_midpoint=uu * h,
        speed=0.0,
        step_length=0.0,
        progress=0.0,
        transition_cost_exact=[uu * h],
        transition_cost_midpoint=[uu * h],
        torques=[float(x) for x in u[0]],
        min_normal_fraction=float(gr["force"][0, 1] / W),
        cop=float(gr["cop"][0]),
        com_offset=float(com[0] - st[0]),
        swing_height=float(biped.swing_ankle_height(q, mode)),
    )
    return g
