"""Options of the NMPC baseline and the cache of its compiled NLPs."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from gbmpc.constraints import DEFAULT_LIMITS

__all__ = ["NMPCOptions", "cache_dir"]


def cache_dir() -> Path:
    """Directory of the compiled NLPs: ``$GBMPC_CACHE/nmpc`` or ``~/.cache/gbmpc/nmpc``."""
    base = os.environ.get("GBMPC_CACHE")
    root = Path(base) if base else Path.home() / ".cache" / "gbmpc"
    return root / "nmpc"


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
        Swing clearance [m]: the swing toe and heel at least this high above the stance sole
        while the step fraction s is inside ``clearance_window``, above it elsewhere -- the
        gaits' constraint (``gbmpc.constraints.Limits``).
    clearance_window : (float, float)
        Step fractions over which ``clearance`` applies.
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
    clearance: float = DEFAULT_LIMITS.clearance
    clearance_window: tuple[float, float] = DEFAULT_LIMITS.clearance_window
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
        lo, hi = self.clearance_window
        if not (0.0 <= lo <= hi <= 1.0):
            raise ValueError(
                f"clearance_window must be (lo, hi) with 0 <= lo <= hi <= 1, got "
                f"{self.clearance_window!r}"
            )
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
