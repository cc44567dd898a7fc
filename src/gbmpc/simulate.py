"""Hybrid simulation of the biped under any controller (touchdowns, falls, pushes).

The simulator knows nothing of a controller's internals. It integrates the mode dynamics
``M_I(q) q̈ + h_I(q, q̇) = B_I u_I`` of :class:`gbmpc.model.Biped` with
:func:`scipy.integrate.solve_ivp`, detects touchdown when the swing ankle's height crosses 0
downwards (an event, never assumed at a planned time), applies the impact map, moves the world
stance foot, applies pushes, and stops when the robot falls or the contact the model assumes
breaks.

Controller protocol
-------------------
``controller`` is either

* an object with ``update(t, x) -> u`` (``x`` (10,) = (q, q̇), ``u`` (6,) =
  (τ_hip_l, τ_hip_r, τ_knee_l, τ_knee_r, τ_ankle_l, τ_ankle_r) [N m]) and, optionally,
  ``on_impact(t, x_plus, new_mode)``, called right after every touchdown with the
  post-impact state and the new mode ("L" or "R") so that the controller can re-enter its
  plan. Such a controller is told the mode *only* through ``on_impact``: it must know the
  initial mode ``mode0`` itself;
* or a plain callable ``f(t, x, mode) -> u``.

With ``rate`` (Hz) the controller is sampled at ``t = k / rate`` (k = 0, 1, ...) and its output
held (zero-order hold) until the next sample, also across a touchdown or a push (unless
``resample_on_impact``). With ``rate=None`` the controller is evaluated inside the ODE
right-hand side (continuous control) and also by the event functions and at the recorded
samples, at arbitrary trial points: it must then be a pure function of ``(t, x)``.
The swing-ankle entry of ``u`` has no effect (the foot is massless); the recorded ``u`` has it
set to 0.

Model error
-----------
The simulator uses the Biped it is given as "the real robot". To simulate a model error, give
the controller one Biped and the simulator another, e.g.
``simulate(Biped(BipedParams(m_body=22.0)), controller_built_on_Biped(), ...)``; all contact
and fall checks then use the true robot's parameters. An initial-state error is just ``x0``.

Failure criteria (:class:`FallCriteria`)
----------------------------------------
Geometric, in both profiles: hip below ``hip_min``, ``|θ_body| > body_max``, a knee or the
swing foot's sole (toe/heel) more than ``ground_tol`` below the ground. Contact, only with
``profile="physical"``: normal force ``N <= normal_min``, centre of pressure outside
``[-foot_heel, foot_toe]``, ``|F_x| > mu N``, and at a touchdown ``Λ_y <= 0`` or
``|Λ_x| > mu Λ_y``. Always (a condition of the model itself, not a fall criterion): after a
touchdown the trailing foot must lift; if its ankle does not move up, or comes back to the ground
before rising ``lift_clearance``, the run fails with "trailing foot does not lift". Crossings
inside a hold interval are located by terminal events, so ``fail_time`` is exact to the solver
tolerance; contact criteria are also checked at every sample, where the held input jumps.

Samples are recorded at every hold instant (ZOH) or at ``k / record_rate`` (continuous), at
the start and end, and on both sides of every touchdown and push (equal times, pre-event sample
first).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from gbmpc.constraints import BODY_FALL, DEFAULT_LIMITS
from gbmpc.model import Biped, check_mode, check_vector

__all__ = [
    "FallCriteria",
    "Push",
    "ImpactEvent",
    "PushEvent",
    "Sample",
    "Trajectory",
    "simulate",
    "push_jacobian",
    "apply_push",
    "FAILURES",
    "FAIL_HIP",
    "FAIL_BODY",
    "FAIL_KNEE",
    "FAIL_SWING",
    "FAIL_NORMAL",
    "FAIL_COP",
    "FAIL_FRICTION",
    "FAIL_IMPACT",
    "FAIL_NOLIFT",
]

FAIL_HIP = "hip below threshold"
FAIL_BODY = "torso angle beyond limit"
FAIL_KNEE = "knee through the ground"
FAIL_SWING = "swing foot through the ground"
FAIL_NORMAL = "normal force not positive"
FAIL_COP = "CoP outside the foot"
FAIL_FRICTION = "friction cone exceeded"
FAIL_IMPACT = "non-physical impact"
FAIL_NOLIFT = "trailing foot does not lift"
#: Every value ``Trajectory.failure`` can take (besides None).
FAILURES = (
    FAIL_HIP,
    FAIL_BODY,
    FAIL_KNEE,
    FAIL_SWING,
    FAIL_NORMAL,
    FAIL_COP,
    FAIL_FRICTION,
    FAIL_IMPACT,
    FAIL_NOLIFT,
)

_OTHER = {"L": "R", "R": "L"}
_ANKLE_U = {"L": 4, "R": 5}  # index of the stance ankle torque in u
_SIDE = {"L": "l", "R": "r"}
_METHODS = ("DOP853", "Radau", "RK45", "RK23", "BDF", "LSODA")
_PROFILES = ("physical", "paper")
_MAX_STEP = 2e-3  # [s] largest solver step (continuous control, events)
_ON_GROUND = 1e-9  # a swing ankle this close to the ground counts as on it (no touchdown yet)
_NOLIFT_TOL = 1e-12  # below the ground by this much before the foot has lifted: no lift


def _real(value, name: str, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if positive and v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    if nonneg and v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


@dataclass(frozen=True)
class FallCriteria:
    """Thresholds that end a run (see the module docstring).

    Parameters
    ----------
    hip_min : float or None
        Minimum hip height above the ground [m] (None: not checked). Standing straight: 0.8.
    body_max : float or None
        Maximum ``|θ_body|`` [rad] (None: not checked).
    ground_tol : float
        How far a knee or the swing sole may be below the ground before it counts [m].
    knees, swing_foot : bool
        Check the knees / the swing foot's toe and heel against the ground. (The swing sole is
        flat, so with touchdown events on it reaches the ground exactly at touchdown; the check
        matters with ``events=False``.)
    contact : bool
        Check the stance contact: ``N > normal_min``, CoP in ``[-foot_heel, foot_toe]``,
        ``|F_x| <= mu N`` (only with ``profile="physical"``).
    impact : bool
        Check each touchdown impulse: ``Λ_y > 0`` and ``|Λ_x| <= mu Λ_y`` (physical profile).
    mu : float
        Friction coefficient.
    normal_min : float
        Smallest acceptable normal force [N].
    """

    hip_min: float | None = 0.4
    body_max: float | None = BODY_FALL
    ground_tol: float = 1e-6
    knees: bool = True
    swing_foot: bool = True
    contact: bool = True
    impact: bool = True
    mu: float = DEFAULT_LIMITS.mu
    normal_min: float = 0.0

    def __post_init__(self) -> None:
        if self.hip_min is not None:
            _real(self.hip_min, "hip_min")
        if self.body_max is not None:
            _real(self.body_max, "body_max", positive=True)
        _real(self.ground_tol, "ground_tol", nonneg=True)
        _real(self.mu, "mu", nonneg=True)
        _real(self.normal_min, "normal_min", nonneg=True)
        for name in ("knees", "swing_foot", "contact", "impact"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")

    @classmethod
    def disabled(cls) -> FallCriteria:
        """No fall or contact criterion at all (the no-lift guard stays, it is the model's)."""
        return cls(
            hip_min=None,
            body_max=None,
            knees=False,
            swing_foot=False,
            contact=False,
            impact=False,
        )


@dataclass(frozen=True)
class Push:
    """A horizontal impulse on the torso at time ``t``, applied as a velocity jump.

    Parameters
    ----------
    t : float
        Time [s] (>= 0; pushes at or after ``t_final`` are ignored).
    impulse_x : float
        Horizontal impulse [N s], positive forward.
    point : {"torso_com", "hip"}
        Where it acts.
    impulse_y : float
        Optional vertical impulse [N s] (0 for a push).
    """

    t: float
    impulse_x: float
    point: str = "torso_com"
    impulse_y: float = 0.0

    def __post_init__(self) -> None:
        _real(self.t, "push t", nonneg=True)
        _real(self.impulse_x, "impulse_x")
        _real(self.impulse_y, "impulse_y")
        if self.point not in ("torso_com", "hip"):
            raise ValueError(f"point must be 'torso_com' or 'hip', got {self.point!r}")

    @property
    def impulse(self) -> np.ndarray:
        return np.array([float(self.impulse_x), float(self.impulse_y)])


@dataclass(frozen=True, eq=False)
class ImpactEvent:
    """One touchdown.

    Attributes
    ----------
    t : float
        Time of touchdown [s].
    kind : str
        "LR" (left stance ends, right foot lands) or "RL".
    q, qd_minus, qd_plus : ndarray (5,)
        Posture and joint velocities before/after.
    impulse : ndarray (2,)
        Ground impulse on the landing foot (Λ_x, Λ_y) [N s].
    foothold_x : float
        World x of the landing ankle [m].
    lifting_ankle_velocity : ndarray (2,)
        Velocity of the trailing ankle just after [m/s].
    """

    t: float
    kind: str
    q: np.ndarray
    qd_minus: np.ndarray
    qd_plus: np.ndarray
    impulse: np.ndarray
    foothold_x: float
    lifting_ankle_velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @property
    def new_mode(self) -> str:
        return self.kind[1]


@dataclass(frozen=True, eq=False)
class PushEvent:
    """One applied push: the disturbance and the stance foot's impulsive reaction.

    ``stance_impulse`` is the ground's impulse on the stance foot that keeps it fixed,
    ``m Δv_com - push.impulse`` [N s].
    """

    t: float
    push: Push
    mode: str
    qd_minus: np.ndarray
    qd_plus: np.ndarray
    stance_impulse: np.ndarray


class Sample(NamedTuple):
    """One recorded sample of a :class:`Trajectory` (see :meth:`Trajectory.at`)."""

    index: int
    t: float
    x: np.ndarray
    u: np.ndarray
    mode: str
    stance_x: float
    hip: np.ndarray
    force: np.ndarray
    cop: float
    energy: float


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated run. Arrays are read-only; ``n`` samples.

    Attributes
    ----------
    t : (n,) times [s], non-decreasing (equal times on both sides of an event).
    x : (n, 10) states (q, q̇).
    u : (n, 6) input applied from that sample on (swing-ankle entry 0) [N m].
    mode : (n,) str, "L" or "R".
    force : (n, 2) stance ground force (F_x, N) [N] for that state and input.
    cop : (n,) centre of pressure forward of the stance ankle [m] (NaN if N = 0).
    hip : (n, 2) world hip position [m].
    stance_x : (n,) world x of the stance ankle [m].
    energy : (n,) total energy [J] (potential zero at ground level).
    events : touchdowns, in order. pushes : applied pushes.
    footholds : (steps + 1,) world x of every stance ankle, the initial one first.
    fell, failure, fail_time, failure_detail : whether and why/when the run failed
        (``failure`` is one of :data:`FAILURES`).
    status : "completed", "fell" or "max_impacts".
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    mode: np.ndarray
    force: np.ndarray
    cop: np.ndarray
    hip: np.ndarray
    stance_x: np.ndarray
    energy: np.ndarray
    events: tuple[ImpactEvent, ...]
    pushes: tuple[PushEvent, ...]
    footholds: np.ndarray
    fell: bool
    failure: str | None
    fail_time: float | None
    failure_detail: str | None
    status: str
    rate: float | None
    profile: str
    t_final: float
    biped: Biped = field(repr=False)

    def __post_init__(self) -> None:
        for name in ("t", "x", "u", "mode", "force", "cop", "hip", "stance_x", "energy"):
            getattr(self, name).setflags(write=False)
        self.footholds.setflags(write=False)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def q(self) -> np.ndarray:
        return self.x[:, :5]

    @property
    def qd(self) -> np.ndarray:
        return self.x[:, 5:]

    @property
    def contact_force(self) -> np.ndarray:
        """Alias of ``force``."""
        return self.force

    @property
    def steps(self) -> int:
        """Number of touchdowns."""
        return len(self.events)

    @property
    def distance(self) -> float:
        """Forward travel of the hip [m]."""
        return float(self.hip[-1, 0] - self.hip[0, 0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def cost(self, R=None) -> float:
        """∫ uᵀ R u dt by the trapezoid rule on the samples (R: None = I, scalar, (6,), (6, 6))."""
        if R is None:
            w = np.einsum("ni,ni->n", self.u, self.u)
        else:
            R = np.asarray(R, dtype=float)
            if R.ndim == 0:
                w = float(R) * np.einsum("ni,ni->n", self.u, self.u)
            elif R.shape == (6,):
                w = np.einsum("ni,i,ni->n", self.u, R, self.u)
            elif R.shape == (6, 6):
                w = np.einsum("ni,ij,nj->n", self.u, R, self.u)
            else:
                raise ValueError(f"R must be a scalar, (6,) or (6, 6), got shape {R.shape}")
        return float(np.trapezoid(w, self.t))

    def index(self, t: float) -> int:
        """Index of the sample nearest to ``t`` (the later one at an event)."""
        t = _real(t, "t")
        i = int(np.searchsorted(self.t, t, side="right"))
        if i == 0:
            return 0
        if i >= len(self.t):
            return len(self.t) - 1
        return i if self.t[i] - t < t - self.t[i - 1] else i - 1

    def at(self, t: float) -> Sample:
        """The sample nearest to ``t``."""
        i = self.index(t)
        return Sample(
            index=i,
            t=float(self.t[i]),
            x=self.x[i],
            u=self.u[i],
            mode=str(self.mode[i]),
            stance_x=float(self.stance_x[i]),
            hip=self.hip[i],
            force=self.force[i],
            cop=float(self.cop[i]),
            energy=float(self.energy[i]),
        )

    def summary(self) -> dict[str, Any]:
        """Scalar results as a plain dict (JSON-ready)."""
        return {
            "duration": self.duration,
            "steps": self.steps,
            "distance": self.distance,
            "fell": self.fell,
            "failure": self.failure,
            "fail_time": self.fail_time,
            "failure_detail": self.failure_detail,
            "status": self.status,
            "cost": self.cost(),
            "footholds": self.footholds.tolist(),
        }

    def plot(self, path=None):
        """Figure of the run (delegates to :func:`gbmpc.viz.plot_trajectory`)."""
        from gbmpc import viz

        return viz.plot_trajectory(self, path, biped=self.biped)

    def animate(self, path, fps: int = 25):
        """GIF of the run (delegates to :func:`gbmpc.viz.animate_trajectory`)."""
        from gbmpc import viz

        return viz.animate_trajectory(self, path, self.biped, fps=fps)


# ---------------------------------------------------------------------- pushes
def push_jacobian(biped: Biped, q, mode: str, point: str = "torso_com") -> np.ndarray:
    """J_p (2, 5): Jacobian of the push point's world position with the stance ankle fixed.

    World point = hip-relative point - hip-relative stance ankle.
    """
    q = check_vector(q, "q", 5)
    mode = check_mode(mode)
    J_l, J_r = biped.ankle_jacobians(q)
    J = -(J_l if mode == "L" else J_r)
    if point == "torso_com":
        p = biped.params
        r = p.c_body * p.l_body
        J[:, 0] += r * np.array([math.cos(q[0]), -math.sin(q[0])])
    elif point != "hip":
        raise ValueError(f"point must be 'torso_com' or 'hip', got {point!r}")
    return J


def apply_push(biped: Biped, q, qd, mode: str, push: Push) -> tuple[np.ndarray, np.ndarray]:
    """Velocity jump of a push with the stance foot fixed: q̇⁺ = q̇ + M⁻¹ J_pᵀ P.

    Returns
    -------
    qd_plus : ndarray (5,)
    stance_impulse : ndarray (2,)
        Ground impulse on the stance foot, ``m Δv_com - P`` [N s].
    """
    q = check_vector(q, "q", 5)
    qd = check_vector(qd, "qd", 5)
    J = push_jacobian(biped, q, mode, push.point)
    M = biped.mass_matrix(q, mode)
    dqd = np.linalg.solve(M, J.T @ push.impulse)
    J_l, J_r = biped.ankle_jacobians(q)
    J_com = biped.com_jacobian(q) - (J_l if mode == "L" else J_r)
    stance_impulse = biped.total_mass * (J_com @ dqd) - push.impulse
    return qd + dqd, stance_impulse


# ---------------------------------------------------------------------- controller
class _Controller:
    def __init__(self, controller) -> None:
        update = getattr(controller, "update", None)
        if callable(update):
            self._update = update
            self._plain = None
            on_impact = getattr(controller, "on_impact", None)
            self.on_impact = on_impact if callable(on_impact) else None
        elif callable(controller):
            self._update = None
            self._plain = controller
            self.on_impact = None
        else:
            raise ValueError(
                "controller must have update(t, x) or be a callable f(t, x, mode), "
                f"got {type(controller).__name__}"
            )

    def __call__(self, t: float, x: np.ndarray, mode: str) -> np.ndarray:
        if self._plain is not None:
            u = self._plain(t, x.copy(), mode)
        else:
            u = self._update(t, x.copy())
        u = np.asarray(u, dtype=float)
        if u.shape != (6,) or not np.all(np.isfinite(u)):
            raise ValueError(f"controller output u must be finite with shape (6,), got {u!r}")
        return u


def _forward_dynamics_fn(biped: Biped, mode: str) -> Callable:
    """``fd(q, qd, u) -> q̈`` for one mode: Biped.forward_dynamics without argument checks.

    Uses the same Pinocchio ABA as :meth:`Biped.forward_dynamics` (paper coordinates mapped by
    the mode's constant T); it is checked against the public method at construction and the
    public method is used instead if the model's internals differ.
    """
    import pinocchio as pin

    def public(q, qd, u):
        return biped.forward_dynamics(q, qd, u, mode)

    try:
        mm = biped._modes[mode]
        model, data, T, Tinv = mm.model, mm.data, mm.T, mm.Tinv
        TinvT_B = Tinv.T @ mm.B
        idx = np.asarray(mm.u_index)

        def fast(q, qd, u):
            return Tinv @ pin.aba(model, data, T @ q, T @ qd, TinvT_B @ u[idx])

        rng = np.random.default_rng(0)
        for _ in range(2):
            q, qd, u = rng.normal(size=5), rng.normal(size=5), rng.normal(size=6) * 10
            ref = public(q, qd, u)
            if not np.allclose(fast(q, qd, u), ref, rtol=1e-12, atol=1e-10):
                return public
        return fast
    except Exception:  # noqa: BLE001 - any change of the internals: use the public API
        return public


def _geometry(p, q: np.ndarray, mode: str) -> np.ndarray:
    """(swing sole height, hip height, knee_l height, knee_r height, |θ_body|) above ground.

    Scalar closed form of :meth:`Biped.points` (model.md kinematics); the tests hold it to
    Biped.points.
    """
    tb = q[0]
    pt_l, pt_r = q[1] - tb, q[2] - tb
    ps_l, ps_r = pt_l - q[3], pt_r - q[4]
    kl = -p.l_thigh * math.cos(pt_l)
    kr = -p.l_thigh * math.cos(pt_r)
    al = kl - p.l_shank * math.cos(ps_l)
    ar = kr - p.l_shank * math.cos(ps_r)
    st, sw = (al, ar) if mode == "L" else (ar, al)
    h0 = p.ankle_height
    return np.array([sw - st, h0 - st, kl - st + h0, kr - st + h0, abs(tb)])


def _effective(u: np.ndarray, mode: str) -> np.ndarray:
    """u with the (ineffective) swing-ankle torque set to 0."""
    u = np.array(u, dtype=float)
    u[_ANKLE_U[_OTHER[mode]]] = 0.0
    return u


# ---------------------------------------------------------------------- one segment
class _Segment:
    """Right-hand side and event functions for one mode and one input law.

    ``ufun(t, x)`` gives the input. Geometry and contact values are cached on (t, y) so that
    the many event functions of one solver step share one evaluation.
    """

    def __init__(self, sim: _Sim, mode: str, ufun: Callable, armed: bool) -> None:
        self.sim = sim
        self.biped = sim.biped
        self.mode = mode
        self.ufun = ufun
        self.armed = armed
        self._gkey = None
        self._g = None
        self._ckey = None
        self._c = None
        self.fd = sim.fd[mode]

    def rhs(self, t, y):
        qdd = self.fd(y[:5], y[5:], self.ufun(t, y))
        return np.concatenate([y[5:], qdd])

    # geometry: swing sole height, hip height, body margin, knee heights
    def geometry(self, t, y) -> np.ndarray:
        key = (t, y.tobytes())
        if key != self._gkey:
            self._g = _geometry(self.biped.params, y, self.mode)
            self._gkey = key
        return self._g

    def contact(self, t, y) -> np.ndarray:
        """(N - normal_min, toe margin, heel margin, friction margin), each >= 0 when fine."""
        key = (t, y.tobytes())
        if key != self._ckey:
            u = self.ufun(t, y)
            self._c = self.sim.contact_margins(y, u, self.mode)[0]
            self._ckey = key
        return self._c

    def events(self) -> list[tuple[Callable, str, str | None]]:
        """List of (event function, role, failure name)."""
        sim, fc = self.sim, self.sim.fall
        out: list[tuple[Callable, str, str | None]] = []

        def make(fn, direction, role, name):
            fn.terminal = True
            fn.direction = direction
            out.append((fn, role, name))

        if sim.events_on:
            if self.armed:
                make(lambda t, y: self.geometry(t, y)[0], -1.0, "touchdown", None)
            else:
                clearance = sim.lift_clearance
                make(lambda t, y: self.geometry(t, y)[0] - clearance, 1.0, "arm", None)
                make(lambda t, y: self.geometry(t, y)[0] + _NOLIFT_TOL, -1.0, "fail", FAIL_NOLIFT)
        if fc is None:
            return out
        if fc.hip_min is not None:
            hip_min = fc.hip_min
            make(lambda t, y: self.geometry(t, y)[1] - hip_min, -1.0, "fail", FAIL_HIP)
        if fc.body_max is not None:
            body_max = fc.body_max
            make(lambda t, y: body_max - self.geometry(t, y)[4], -1.0, "fail", FAIL_BODY)
        tol = fc.ground_tol
        if fc.knees:
            make(lambda t, y: self.geometry(t, y)[2] + tol, -1.0, "fail", FAIL_KNEE)
            make(lambda t, y: self.geometry(t, y)[3] + tol, -1.0, "fail", FAIL_KNEE)
        if fc.swing_foot:
            make(lambda t, y: self.geometry(t, y)[0] + tol, -1.0, "fail", FAIL_SWING)
        if sim.physical and fc.contact:
            make(lambda t, y: self.contact(t, y)[0], -1.0, "fail", FAIL_NORMAL)
            make(lambda t, y: self.contact(t, y)[1], -1.0, "fail", FAIL_COP)
            make(lambda t, y: self.contact(t, y)[2], -1.0, "fail", FAIL_COP)
            make(lambda t, y: self.contact(t, y)[3], -1.0, "fail", FAIL_FRICTION)
        return out


# ---------------------------------------------------------------------- the simulator
class _Sim:
    def __init__(self, biped, ctl, fall, profile, events_on, lift_clearance, method, rtol, atol):
        self.biped = biped
        self.ctl = ctl
        self.fall = fall
        self.physical = profile == "physical"
        self.events_on = events_on
        self.lift_clearance = lift_clearance
        self.method = method
        self.rtol = rtol
        self.atol = atol
        self.rec: dict[str, list] = {k: [] for k in ("t", "x", "u", "mode", "sx", "F", "cop")}
        self.h_last: float | None = None
        self.fd = {m: _forward_dynamics_fn(biped, m) for m in ("L", "R")}
        self.nfev = 0

    # contact -------------------------------------------------------------------------
    def contact_margins(self, x, u, mode):
        """Margins (N, toe, heel, friction) and the GroundReaction for state x and input u."""
        b = self.biped
        q, qd = x[:5], x[5:]
        qdd = self.fd[mode](q, qd, u)
        gr = b.ground_reaction(q, qd, qdd, mode)
        Fx, N = float(gr.force[0]), float(gr.force[1])
        p = b.params
        m = gr.ankle_torque + p.ankle_height * Fx  # cop = -m / N
        fc = self.fall
        nmin = fc.normal_min if fc is not None else 0.0
        mu = fc.mu if fc is not None else DEFAULT_LIMITS.mu
        margins = np.array([N - nmin, p.foot_toe * N + m, p.foot_heel * N - m, mu * N - abs(Fx)])
        return margins, gr

    # recording ------------------------------------------------------------------------
    def record(self, t, x, u, mode, sx):
        """Record a sample; return the failure (name, detail) found at it, or None."""
        margins, gr = self.contact_margins(x, u, mode)
        r = self.rec
        r["t"].append(float(t))
        r["x"].append(np.array(x, dtype=float))
        r["u"].append(_effective(u, mode))
        r["mode"].append(mode)
        r["sx"].append(float(sx))
        r["F"].append(np.array(gr.force, dtype=float))
        r["cop"].append(gr.cop)
        return self.check_state(x, mode, margins, gr)

    def check_state(self, x, mode, margins, gr):
        fc = self.fall
        if fc is None:
            return None
        sw_h, hip_y, knee_l, knee_r, body = _geometry(self.biped.params, x, mode)
        if fc.hip_min is not None and hip_y < fc.hip_min:
            return FAIL_HIP, f"hip at {hip_y:.4g} m < hip_min = {fc.hip_min:g} m"
        if fc.body_max is not None and body > fc.body_max:
            return FAIL_BODY, f"|theta_body| = {body:.4g} rad > {fc.body_max:g} rad"
        if fc.knees:
            for side, y in (("l", knee_l), ("r", knee_r)):
                if y < -fc.ground_tol:
                    return FAIL_KNEE, f"knee_{side} at height {y:.3g} m"
        if fc.swing_foot and sw_h < -fc.ground_tol:
            return FAIL_SWING, f"swing sole at height {sw_h:.3g} m"
        if self.physical and fc.contact:
            return self._contact_failure(margins, gr)
        return None

    def _contact_failure(self, margins, gr):
        Fx, N = gr.force
        if margins[0] <= 0.0:
            return FAIL_NORMAL, f"N = {N:.4g} N"
        if margins[1] < 0.0 or margins[2] < 0.0:
            p = self.biped.params
            return FAIL_COP, f"CoP = {gr.cop:.4g} m outside [{-p.foot_heel:g}, {p.foot_toe:g}]"
        if margins[3] < 0.0:
            return FAIL_FRICTION, f"|F_x| / N = {abs(Fx) / N:.4g} > mu = {self.fall.mu:g}"
        return None

    def event_failure(self, name, t, y, mode, seg):
        """Detail string for a failure found by an event."""
        g = seg.geometry(t, y)
        if name == FAIL_HIP:
            return f"hip reached {g[1]:.4g} m (hip_min = {self.fall.hip_min:g} m)"
        if name == FAIL_BODY:
            return f"|theta_body| reached {g[4]:.4g} rad"
        if name == FAIL_KNEE:
            side = "l" if g[2] <= g[3] else "r"
            return f"knee_{side} went below the ground"
        if name == FAIL_SWING:
            return "swing sole went below the ground"
        if name == FAIL_NOLIFT:
            return "the trailing foot returned to the ground before lifting"
        margins, gr = self.contact_margins(y, seg.ufun(t, y), mode)
        Fx, N = gr.force
        if name == FAIL_NORMAL:
            return f"N reached {N:.4g} N"
        if name == FAIL_COP:
            p = self.biped.params
            return f"CoP reached {gr.cop:.4g} m (foot [{-p.foot_heel:g}, {p.foot_toe:g}])"
        return f"|F_x| / N reached {abs(Fx) / N:.4g} (mu = {self.fall.mu:g})"

    # run state ------------------------------------------------------------------------
    def start(self, x0, mode, sx, armed, max_impacts):
        self.x = np.array(x0, dtype=float)
        self.mode = mode
        self.sx = float(sx)
        self.armed = bool(armed)
        self.max_impacts = int(max_impacts)
        self.impacts: list[ImpactEvent] = []
        self.pushes: list[PushEvent] = []
        self.footholds = [float(sx)]
        self.failure: str | None = None
        self.detail: str | None = None
        self.fail_time: float | None = None
        self.status = "completed"

    def fail(self, found, when) -> bool:
        """Register ``found`` = (name, detail) if not None; return True if the run stops."""
        if found is None:
            return False
        self.failure, self.detail = found
        self.fail_time = float(when)
        self.status = "fell"
        return True

    def do_push(self, p: Push) -> None:
        x, mode = self.x, self.mode
        qd_plus, imp = apply_push(self.biped, x[:5], x[5:], mode, p)
        self.pushes.append(PushEvent(float(p.t), p, mode, x[5:].copy(), qd_plus, imp))
        self.x = np.concatenate([x[:5], qd_plus])

    def do_impact(self, te: float, xe: np.ndarray) -> bool:
        """Touchdown at (te, xe): impact map, checks, mode switch. False if the run stops."""
        b, mode = self.biped, self.mode
        if len(self.impacts) >= self.max_impacts:
            self.status = "max_impacts"
            return False
        kind = mode + _OTHER[mode]
        q, qd = xe[:5], xe[5:]
        res = b.impact(q, qd, kind)
        p_l, p_r = b.ankle_positions(q)
        p_st, p_sw = (p_l, p_r) if mode == "L" else (p_r, p_l)
        foothold = self.sx + float(p_sw[0] - p_st[0])
        lift = np.array(res.lifting_ankle_velocity, dtype=float)
        impulse = np.array(res.impulse, dtype=float)
        self.impacts.append(
            ImpactEvent(
                t=float(te),
                kind=kind,
                q=q.copy(),
                qd_minus=qd.copy(),
                qd_plus=np.array(res.qd_plus, dtype=float),
                impulse=impulse,
                foothold_x=foothold,
                lifting_ankle_velocity=lift,
            )
        )
        self.footholds.append(foothold)
        if lift[1] <= 0.0:
            det = f"trailing ankle velocity after {kind} is {lift[1]:.3g} m/s (not up)"
            return not self.fail((FAIL_NOLIFT, det), te)
        fc = self.fall
        if self.physical and fc is not None and fc.impact:
            lam_x, lam_y = impulse
            if lam_y <= 0.0:
                return not self.fail((FAIL_IMPACT, f"Lambda_y = {lam_y:.4g} N s <= 0"), te)
            if abs(lam_x) > fc.mu * lam_y:
                det = f"|Lambda_x| / Lambda_y = {abs(lam_x) / lam_y:.4g} > mu = {fc.mu:g}"
                return not self.fail((FAIL_IMPACT, det), te)
        self.x = np.concatenate([q, res.qd_plus])
        self.mode = res.new_mode
        self.sx = foothold
        self.armed = False
        if self.ctl.on_impact is not None:
            self.ctl.on_impact(float(te), self.x.copy(), self.mode)
        return True

    def handle_hit(self, hit, seg, u) -> tuple[bool, np.ndarray | None]:
        """React to a terminal event. Returns (stop, u_after) (u_after None: keep the input)."""
        role, name, te, xe = hit
        if role == "arm":
            self.t, self.x, self.armed = te, xe, True
            return False, None
        if role == "fail":
            self.t, self.x = te, xe
            self.record(te, xe, u, self.mode, self.sx)
            return self.fail((name, self.event_failure(name, te, xe, self.mode, seg)), te), None
        # touchdown
        self.record(te, xe, u, self.mode, self.sx)
        self.t, self.x = te, xe
        if not self.do_impact(te, xe):
            return True, None
        return False, None

    def run_zoh(self, t_final, rate, pushes, resample) -> None:
        ctl = self.ctl
        self.t = 0.0
        pi = 0
        while pi < len(pushes) and pushes[pi].t <= 0.0:
            self.do_push(pushes[pi])
            pi += 1
        u = ctl(0.0, self.x, self.mode)
        if self.fail(self.record(0.0, self.x, u, self.mode, self.sx), 0.0):
            return
        n_int = max(1, math.ceil(t_final * rate - 1e-9))
        k = 0
        while True:
            t_next = t_final if k + 1 >= n_int else (k + 1) / rate
            push_here = pi < len(pushes) and pushes[pi].t < t_next
            t_stop = pushes[pi].t if push_here else t_next
            if t_stop > self.t:
                u_hold = u
                seg = _Segment(self, self.mode, lambda t, y, _u=u_hold: _u, self.armed)
                sol, hit = self.integrate(seg, self.t, t_stop, self.x)
                if hit is not None:
                    stop, _ = self.handle_hit(hit, seg, u)
                    if stop:
                        return
                    if hit[0] == "touchdown":
                        if resample:
                            u = ctl(self.t, self.x, self.mode)
                        if self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t):
                            return
                    continue
                self.t, self.x = t_stop, np.array(sol.y[:, -1], dtype=float)
            if push_here:
                self.record(self.t, self.x, u, self.mode, self.sx)
                self.do_push(pushes[pi])
                pi += 1
                if self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t):
                    return
                continue
            # a sample instant
            k += 1
            self.t = t_next
            if pi < len(pushes) and pushes[pi].t <= t_next:
                self.record(self.t, self.x, u, self.mode, self.sx)
                while pi < len(pushes) and pushes[pi].t <= t_next:
                    self.do_push(pushes[pi])
                    pi += 1
            if k >= n_int:
                self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t)
                return
            u = ctl(self.t, self.x, self.mode)
            if self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t):
                return

    def run_continuous(self, t_final, record_rate, pushes) -> None:
        ctl = self.ctl
        self.t = 0.0
        pi = 0
        while pi < len(pushes) and pushes[pi].t <= 0.0:
            self.do_push(pushes[pi])
            pi += 1
        u = ctl(0.0, self.x, self.mode)
        if self.fail(self.record(0.0, self.x, u, self.mode, self.sx), 0.0):
            return
        while self.t < t_final:
            push_here = pi < len(pushes)
            t_stop = pushes[pi].t if push_here else t_final
            if t_stop > self.t:
                mode = self.mode

                def ufun(t, y, _m=mode):
                    return ctl(t, y, _m)

                j0 = math.floor(self.t * record_rate) + 1
                j1 = math.floor(t_stop * record_rate)
                grid = np.arange(j0, j1 + 1) / record_rate
                grid = grid[(grid > self.t) & (grid < t_stop)]
                t_eval = np.append(grid, t_stop)
                seg = _Segment(self, mode, ufun, self.armed)
                sol, hit = self.integrate(seg, self.t, t_stop, self.x, t_eval=t_eval)
                # solve_ivp returns y as an empty list when a terminal event precedes t_eval
                ys = np.reshape(np.asarray(sol.y, dtype=float), (len(self.x), -1))
                for ti, yi in zip(sol.t, ys.T, strict=True):
                    yi = np.array(yi, dtype=float)
                    if self.fail(self.record(ti, yi, ufun(ti, yi), mode, self.sx), ti):
                        return
                if hit is not None:
                    te, xe = hit[2], hit[3]
                    stop, _ = self.handle_hit(hit, seg, ufun(te, xe))
                    if stop:
                        return
                    if hit[0] == "touchdown":
                        u = ctl(self.t, self.x, self.mode)
                        if self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t):
                            return
                    continue
                self.t, self.x = t_stop, np.array(sol.y[:, -1], dtype=float)
            if push_here:
                self.do_push(pushes[pi])
                pi += 1
                u = ctl(self.t, self.x, self.mode)
                if self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t):
                    return

    def finish(self, t_final, rate, profile) -> Trajectory:
        b = self.biped
        r = self.rec
        t = np.array(r["t"], dtype=float)
        x = np.array(r["x"], dtype=float).reshape(-1, 10)
        modes = np.array(r["mode"], dtype="<U1")
        sx = np.array(r["sx"], dtype=float)
        q, qd = x[:, :5], x[:, 5:]
        p_l, p_r = b.ankle_positions(q)
        is_l = (modes == "L")[:, None]
        st = np.where(is_l, p_l, p_r)
        h0 = b.params.ankle_height
        hip = np.stack([sx - st[:, 0], h0 - st[:, 1]], axis=-1)
        energy = np.empty(len(t))
        com_y = b.com_position(q)[:, 1]
        for m in ("L", "R"):
            sel = modes == m
            if np.any(sel):
                ke = [b.kinetic_energy(a, v, m) for a, v in zip(q[sel], qd[sel], strict=True)]
                pe = b.total_mass * b.params.gravity * (h0 + com_y[sel] - st[sel, 1])
                energy[sel] = ke + pe
        return Trajectory(
            t=t,
            x=x,
            u=np.array(r["u"], dtype=float).reshape(-1, 6),
            mode=modes,
            force=np.array(r["F"], dtype=float).reshape(-1, 2),
            cop=np.array(r["cop"], dtype=float),
            hip=hip,
            stance_x=sx,
            energy=energy,
            events=tuple(self.impacts),
            pushes=tuple(self.pushes),
            footholds=np.array(self.footholds, dtype=float),
            fell=self.failure is not None,
            failure=self.failure,
            fail_time=self.fail_time,
            failure_detail=self.detail,
            status=self.status,
            rate=rate,
            profile=profile,
            t_final=float(t_final),
            biped=b,
        )

    # integration ----------------------------------------------------------------------
    def integrate(self, seg: _Segment, t0, t1, x0, t_eval=None):
        """Integrate one segment. Returns (sol, (role, name) of the terminal event or None)."""
        evs = seg.events()
        fns = [e[0] for e in evs]
        kw = {}
        if self.method not in ("LSODA",) and self.h_last is not None:
            kw["first_step"] = min(self.h_last, t1 - t0, _MAX_STEP)
        # A high-order solver takes 0.1-s steps along a tracked cubic; bounded steps keep the
        # event functions (touchdown, falls) sampled finely enough for a controller whose law
        # changes at waypoint times (a sign change across one huge step was seen missed).
        kw["max_step"] = _MAX_STEP
        sol = solve_ivp(
            seg.rhs,
            (t0, t1),
            x0,
            method=self.method,
            rtol=self.rtol,
            atol=self.atol,
            events=fns or None,
            t_eval=t_eval,
            **kw,
        )
        self.nfev += sol.nfev
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp failed at t = {sol.t[-1]:.6g}: {sol.message}")
        if t_eval is None and len(sol.t) >= 2:
            # the largest accepted step, allowed to grow: saves the step-size search
            self.h_last = 2.0 * float(np.max(np.diff(sol.t)))
        hit = None
        if sol.status == 1:
            best = None
            for i, (_, role, name) in enumerate(evs):
                if len(sol.t_events[i]):
                    te = sol.t_events[i][-1]
                    if best is None or te < best[0]:
                        best = (te, i, role, name)
            assert best is not None
            te, i, role, name = best
            hit = (role, name, float(te), np.array(sol.y_events[i][-1], dtype=float))
        return sol, hit


def simulate(
    biped: Biped,
    controller,
    x0,
    mode0: str,
    t_final: float,
    *,
    rate: float | None = 1000.0,
    stance_x0: float = 0.0,
    events: bool = True,
    disturbances: Iterable[Push] = (),
    fall: FallCriteria | None = FallCriteria(),  # noqa: B008 (frozen, immutable)
    profile: str = "physical",
    rtol: float = 1e-10,
    atol: float = 1e-10,
    method: str = "DOP853",
    max_impacts: int = 1000,
    lift_clearance: float = 1e-4,
    resample_on_impact: bool = False,
    record_rate: float = 1000.0,
) -> Trajectory:
    """Simulate the hybrid biped under ``controller`` from ``(x0, mode0)`` for ``t_final`` s.

    Parameters
    ----------
    biped : Biped
        The true robot (may differ from the controller's model: model error).
    controller : object with ``update(t, x)`` [and ``on_impact(t, x_plus, new_mode)``], or a
        callable ``f(t, x, mode)``; see the module docstring.
    x0 : array_like (10,)
        Initial state (q, q̇). The swing ankle must not be below the ground.
    mode0 : {"L", "R"}
        Initial stance.
    t_final : float
        Duration [s] (> 0); time starts at 0.
    rate : float or None
        Control rate [Hz] (zero-order hold), or None for continuous control.
    stance_x0 : float
        World x of the initial stance ankle [m].
    events : bool
        Detect touchdowns (swing ankle height crossing 0 downwards) and apply impacts. False
        integrates the mode dynamics through the ground (for tests).
    disturbances : iterable of Push
    fall : FallCriteria or None
        None (or ``FallCriteria.disabled()``) checks nothing.
    profile : {"physical", "paper"}
        "paper" drops the contact and impulse criteria (the paper assumes the foot stays
        flat and never slips); "physical" keeps them.
    rtol, atol : float
        Tolerances of ``solve_ivp``.
    method : str
        ``solve_ivp`` method (DOP853 or Radau recommended).
    max_impacts : int
        Stop (status "max_impacts", not a fall) after this many touchdowns.
    lift_clearance : float
        Height [m] the trailing foot must reach before a new touchdown is detected.
    resample_on_impact : bool
        Sample the controller right after a touchdown instead of holding the previous
        input to the next sample instant (ZOH only).
    record_rate : float
        Sample rate [Hz] of the record in continuous mode (``rate=None``).

    Returns
    -------
    Trajectory

    Raises
    ------
    ValueError
        On bad input; the message names the argument.
    """
    if not isinstance(biped, Biped):
        raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
    ctl = _Controller(controller)
    x0 = check_vector(x0, "x0", 10).copy()
    if not isinstance(mode0, str):
        raise ValueError(f"mode0 must be 'L' or 'R', got {mode0!r}")
    mode = check_mode(mode0, "mode0")
    t_final = _real(t_final, "t_final", positive=True)
    if rate is not None:
        rate = _real(rate, "rate", positive=True)
    stance_x0 = _real(stance_x0, "stance_x0")
    if not isinstance(events, bool):
        raise ValueError(f"events must be a bool, got {events!r}")
    try:
        pushes = sorted(disturbances, key=lambda p: p.t)
    except (TypeError, AttributeError) as exc:
        raise ValueError("disturbances must be an iterable of Push") from exc
    if not all(isinstance(p, Push) for p in pushes):
        raise ValueError("disturbances must be an iterable of Push")
    pushes = [p for p in pushes if p.t < t_final]
    if fall is not None and not isinstance(fall, FallCriteria):
        raise ValueError(f"fall must be a FallCriteria or None, got {type(fall).__name__}")
    if profile not in _PROFILES:
        raise ValueError(f"profile must be 'physical' or 'paper', got {profile!r}")
    rtol = _real(rtol, "rtol", positive=True)
    atol = _real(atol, "atol", positive=True)
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    if isinstance(max_impacts, bool) or not isinstance(max_impacts, (int, np.integer)):
        raise ValueError(f"max_impacts must be an int, got {max_impacts!r}")
    if max_impacts < 0:
        raise ValueError(f"max_impacts must be >= 0, got {max_impacts!r}")
    lift_clearance = _real(lift_clearance, "lift_clearance", positive=True)
    record_rate = _real(record_rate, "record_rate", positive=True)
    h_sw0 = float(biped.swing_ankle_height(x0[:5], mode))
    if events and h_sw0 < -_ON_GROUND:
        raise ValueError(f"x0: the swing ankle is {-h_sw0:.3g} m below the ground")

    sim = _Sim(biped, ctl, fall, profile, events, lift_clearance, method, rtol, atol)
    sim.start(x0, mode, stance_x0, armed=h_sw0 > _ON_GROUND, max_impacts=max_impacts)
    if rate is not None:
        sim.run_zoh(t_final, rate, pushes, resample_on_impact)
    else:
        sim.run_continuous(t_final, record_rate, pushes)
    return sim.finish(t_final, rate, profile)
