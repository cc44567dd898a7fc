"""The gait design (what an optimisation is asked to do), validated with clear errors."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from gbmpc import constraints as cons
from gbmpc import validation as val

__all__ = ["GaitDesign", "StartSpec", "read_config", "InfeasibleGaitError", "PROFILES", "COSTS"]

PROFILES = ("paper", "physical")
#: Allowed ranges of the integer settings (sizes bound the memory and time of one run).
LIMITS = {
    "starts": (1, 1000),
    "restarts": (0, 100),
    "maxfev": (1, 10**6),
    "grid": (4, 4096),
    "slsqp_maxiter": (1, 10**5),
    "seed": (0, 2**32 - 1),
}
#: The one definition of the contact and posture limits (defaults of the fields below).
_L = cons.DEFAULT_LIMITS
#: Largest allowed speed weight γ (the shipped sweep reaches 20 000).
GAMMA_MAX = 1e6
COSTS = ("exact", "midpoint")


class InfeasibleGaitError(RuntimeError):
    """The optimiser found no gait that meets the design's constraints.

    Attributes (set by :func:`gbmpc.gait.optimize_gait`): ``violated`` (``{channel: scaled
    margin}`` of the violated constraints) and ``gait`` (the best gait found).
    """

    violated: dict = {}
    gait = None


def _real(name, v, lo=None, hi=None, lo_open=False):
    return val.check_real(v, f"GaitDesign.{name}", lo, hi, lo_open)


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
    impulse_min, torque_limit, cop_margin :
        Constraint limits (see :class:`gbmpc.constraints.Limits`); ``cop_margin`` [m] keeps
        the centre of pressure that far inside heel and toe.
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
    speed : float or None
        Target speed v* [m/s] (negative: walking backward).  None: the paper's objective
        J_cycle (17) with weight ``gamma``.  Set: the speed ``step / T`` is an equality
        constraint (within ``speed_tol``) and the objective is the effort per distance
        ``E / |step|`` with ``E`` the transition cost of the half cycle (``gamma`` unused);
        at a fixed speed this is the effort per time divided by ``|v*|``, so both choices
        have the same optimum.
    speed_tol : float
        Accepted ``|step / T - v*|`` of a speed design [m/s] (the optimiser holds it as an
        equality; this is the re-check's tolerance).
    """

    gamma: float = 6000.0
    profile: str = "physical"
    cost: str | None = None
    T1_bounds: tuple[float, float] = (0.05, 1.5)
    T_bounds: tuple[float, float] = (0.15, 3.0)
    h_min: float = 0.05
    clearance: float = 0.02
    clearance_window: tuple[float, float] = (0.25, 0.75)
    mu: float = _L.mu
    normal_min: float = _L.normal_min
    knee_min: float = _L.knee_min
    body_max_deg: float = float(np.rad2deg(_L.body_max))
    hip_min: float = _L.hip_min
    knee_height_min: float = _L.knee_height_min
    lift_min: float = _L.lift_min
    landing_min: float = _L.landing_min
    impulse_min: float = _L.impulse_min
    torque_limit: tuple[float, float, float] = _L.torque_limit
    cop_margin: float = _L.cop_margin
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
    speed: float | None = None
    speed_tol: float = 1e-4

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
        if not isinstance(self.torque_limit, tuple | list) or len(self.torque_limit) != 3:
            raise ValueError(
                "GaitDesign.torque_limit must be a list of 3 limits [hip, knee, ankle] in N m "
                f"(allowed: each > 0), got {self.torque_limit!r}"
            )
        for v in self.torque_limit:
            _real("torque_limit", v, lo=0.0, lo_open=True)
        # CoP margin: inside heel and toe, so below half the Table I foot (0.15 m; the robot's
        # own foot is checked by check_robot)
        _real("cop_margin", self.cop_margin, lo=0.0, hi=0.149)
        if self.R is not None:
            if not isinstance(self.R, tuple | list) or len(self.R) != 6:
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
        for nm, (lo, hi) in LIMITS.items():
            val.check_int(getattr(self, nm), f"GaitDesign.{nm}", lo, hi)
        if self.gamma > GAMMA_MAX:
            raise ValueError(
                f"GaitDesign.gamma must be <= {GAMMA_MAX:g} (allowed: [0, 1e6]), got {self.gamma!r}"
            )
        val.check_bool(self.refine, "GaitDesign.refine")
        _real("penalty", self.penalty, lo=0.0, lo_open=True)
        _real("safety", self.safety, lo=0.0)
        _real("slsqp_ftol", self.slsqp_ftol, lo=0.0, lo_open=True)
        if self.speed is not None:
            v = _real("speed", self.speed, lo=-2.0, hi=3.0)
            if abs(v) < 0.02:
                raise ValueError(
                    f"GaitDesign.speed must satisfy |speed| >= 0.02 m/s (stand still is the "
                    f"stand-still motion), got {self.speed!r}"
                )
        _real("speed_tol", self.speed_tol, lo=0.0, lo_open=True, hi=0.05)

    def check_robot(self, params) -> None:
        """Refuse settings this robot cannot meet (CoP margin wider than half its foot)."""
        half = 0.5 * (params.foot_toe + params.foot_heel)
        if self.cop_margin >= half:
            raise ValueError(
                f"GaitDesign.cop_margin must be < half the foot length {half:g} m (allowed: "
                f"[0, {half:g})), got {self.cop_margin!r}"
            )
        if self.clearance >= params.leg_length:
            raise ValueError(
                f"GaitDesign.clearance must be < the leg length {params.leg_length:g} m, "
                f"got {self.clearance!r}"
            )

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
            cop_margin=float(self.cop_margin),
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
        if "gait" not in d:
            d = {k: v for k, v in d.items() if k != "start"}
        return cls.from_dict(d.get("gait", d))


@dataclass(frozen=True)
class StartSpec:
    """Where an optimisation starts (the ``[start]`` table of a gait config).

    Parameters
    ----------
    warm_start : tuple of str
        Gait JSON files to start from (continuation), absolute or as resolved relative to the
        config file.
    include_guess : bool
        Also start from the built-in guess.
    found_by : str
        How the gait this config reproduces was found (documentation, echoed by the CLI).
    """

    warm_start: tuple[str, ...] = ()
    include_guess: bool = True
    found_by: str = ""

    def __post_init__(self) -> None:
        if isinstance(self.warm_start, str) or not all(isinstance(p, str) for p in self.warm_start):
            raise ValueError(
                f"StartSpec.warm_start must be a list of gait JSON paths, got {self.warm_start!r}"
            )
        if not isinstance(self.include_guess, bool):
            raise ValueError(
                f"StartSpec.include_guess must be true or false, got {self.include_guess!r}"
            )
        if not self.warm_start and not self.include_guess:
            raise ValueError("StartSpec.include_guess = false needs at least one warm_start")

    def initial(self):
        """The warm-start gaits (list of :class:`gbmpc.gait.Gait`), read from their files."""
        from gbmpc.gait.result import Gait

        return [Gait.from_json(p) for p in self.warm_start]


def read_config(path) -> tuple[GaitDesign, StartSpec]:
    """A gait config: the design (``[gait]``) and where to start (``[start]``, optional).

    ``[start] warm_start`` (a path or a list of paths) is resolved relative to the config
    file, so ``configs/gait_slow.toml`` can name ``../gaits/slow.json``.
    """
    import tomllib
    from pathlib import Path

    path = Path(path)
    with open(path, "rb") as fh:
        d = tomllib.load(fh)
    st = dict(d.get("start", {}))
    bad = set(st) - {"warm_start", "include_guess", "found_by"}
    if bad:
        raise ValueError(f"{path}: unknown [start] settings {sorted(bad)}")
    ws = st.get("warm_start", [])
    ws = [ws] if isinstance(ws, str) else list(ws)
    if not all(isinstance(p, str) for p in ws):
        raise ValueError(f"{path}: [start] warm_start must be a path or a list of paths")
    resolved = tuple(str((path.parent / p).resolve()) for p in ws)
    for p in resolved:
        if not Path(p).is_file():
            raise ValueError(f"{path}: [start] warm_start file {p} does not exist")
    spec = StartSpec(
        warm_start=resolved,
        include_guess=st.get("include_guess", True),
        found_by=str(st.get("found_by", "")),
    )
    return GaitDesign.from_toml(path), spec
