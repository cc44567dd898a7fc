"""Results of a simulated run: Trajectory, its samples, impact and push events."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from gbmpc.model import Biped
from gbmpc.simulate.disturbances import Push
from gbmpc.simulate.falls import _real

__all__ = ["ImpactEvent", "PushEvent", "Sample", "Trajectory"]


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
