"""Fall criteria of a simulated run and the names of its failures (:class:`Failure`).

A run ends with ``Trajectory.failure`` one of :data:`FAILURES` (a :class:`Failure`, a ``str``
enum whose values are the human-readable names the summaries print) or ``None``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from gbmpc.constraints import BODY_FALL, DEFAULT_LIMITS

__all__ = [
    "Failure",
    "FallCriteria",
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


class Failure(StrEnum):
    """Why a run ended early; each value is the name printed in summaries and JSON."""

    HIP = "hip below threshold"
    BODY = "torso angle beyond limit"
    KNEE = "knee through the ground"
    SWING = "swing foot through the ground"
    NORMAL = "normal force not positive"
    COP = "CoP outside the foot"
    FRICTION = "friction cone exceeded"
    IMPACT = "non-physical impact"
    NOLIFT = "trailing foot does not lift"


FAIL_HIP = Failure.HIP
FAIL_BODY = Failure.BODY
FAIL_KNEE = Failure.KNEE
FAIL_SWING = Failure.SWING
FAIL_NORMAL = Failure.NORMAL
FAIL_COP = Failure.COP
FAIL_FRICTION = Failure.FRICTION
FAIL_IMPACT = Failure.IMPACT
FAIL_NOLIFT = Failure.NOLIFT
#: Every value ``Trajectory.failure`` can take (besides None), in the order of :class:`Failure`.
FAILURES = tuple(Failure)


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
