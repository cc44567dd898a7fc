"""Gaits for a target speed: speed as an equality constraint, continuation along speed.

A speed design (:attr:`GaitDesign.speed` = v*) fixes the walking speed ``step / T = v*`` and
minimises the effort per distance ``E / |step|`` (E: the exact transition cost of the half
cycle, ∫ uᵀRu dt); at a fixed speed this equals the effort per time divided by ``|v*|``, so
both normalisations have the same optimum, and unlike γ (eq. 14) the speed is a knob that
cannot plateau or jump between local optima.  Negative v* walks backward: nothing in the
constraints assumes a direction (mode invariance, clearance, friction, CoP, impact and lift
are stated on heights, vertical velocities and |F_x| ≤ μN), so nothing is mirrored; the
robot's own asymmetries (knees that bend one way, heel 0.05 m and toe 0.15 m from the
ankle) are physical and stay.

The family is defined by a deterministic continuation so that one gait can be reproduced
alone: forward speeds start at ``ANCHOR_FORWARD`` (from the built-in guess, multi-start
Nelder-Mead then SLSQP), backward speeds at ``ANCHOR_BACKWARD``; every other speed is reached
by steps of ``STEP`` (0.1 m/s) from its anchor, each warm-started from the previous gait
(a short Nelder-Mead on the penalty, then SLSQP with the speed equality).  The gait at v* is
the end of the chain anchor → ... → v*, whichever call computes it.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from gbmpc.gait.design import GaitDesign, InfeasibleGaitError
from gbmpc.gait.optimize import optimize_gait
from gbmpc.gait.result import Gait

__all__ = [
    "gait_for_speed",
    "ANCHOR_FORWARD",
    "ANCHOR_BACKWARD",
    "STEP",
    "speed_base",
    "speed_design",
    "continuation_path",
    "gait_at_speed",
    "design_for_speed",
    "speed_family",
]

#: First forward speed of the family, optimised from the built-in guess [m/s].
ANCHOR_FORWARD = 0.5
#: First backward speed of the family, optimised from the built-in guess [m/s].
ANCHOR_BACKWARD = -0.3
#: Continuation step along speed [m/s].
STEP = 0.1


def speed_base() -> GaitDesign:
    """The physical design of the speed family (the margins of ``configs/gait_slow.toml``).

    Both edges of at least 0.2 s (``T1 >= 0.2`` by ``T1_bounds``, ``T - T1 >= h_min``), CoP
    3 cm inside heel and toe, swing clearance 2 cm over the middle half of the swing,
    μ = 0.8, N >= 5 % of the weight, torques <= 200 N m.
    """
    return GaitDesign(
        gamma=0.0,
        profile="physical",
        cost="exact",
        T1_bounds=(0.2, 1.5),
        h_min=0.2,
        clearance=0.02,
        clearance_window=(0.25, 0.75),
        mu=0.8,
        normal_min=0.05,
        knee_min=0.0,
        body_max_deg=45.0,
        torque_limit=(200.0, 200.0, 200.0),
        cop_margin=0.03,
        maxfev=5000,
    )


def speed_design(base: GaitDesign, speed: float) -> GaitDesign:
    """``base`` as a design for the target speed ``speed`` [m/s] (γ = 0, unused)."""
    return replace(base, speed=float(speed), gamma=0.0)


def _anchor(speed: float) -> float:
    return ANCHOR_FORWARD if speed > 0 else ANCHOR_BACKWARD


def continuation_path(speed: float, step: float = STEP) -> list[float]:
    """Speeds of the chain from the anchor of ``speed``'s direction to ``speed`` [m/s].

    The grid points ``anchor + k·step`` strictly between the anchor and ``speed``, then
    ``speed`` itself (rounded to 1e-9 so that the family grid and a single call agree).
    """
    v = float(speed)
    if not np.isfinite(v) or abs(v) < 0.02:
        raise ValueError(f"speed must be a finite number with |speed| >= 0.02 m/s, got {speed!r}")
    a = _anchor(v)
    d = v - a
    n = int(np.floor(abs(d) / step + 1e-9))
    path = [round(a + np.sign(d) * k * step, 9) for k in range(n + 1)]
    if abs(path[-1] - v) > 1e-9:
        path.append(round(v, 9))
    return path


def _anchor_stage(d: GaitDesign) -> GaitDesign:
    return replace(d, starts=1, restarts=1, maxfev=3000)


def _continuation_stage(d: GaitDesign) -> GaitDesign:
    return replace(d, starts=1, restarts=0, maxfev=400)


def gait_at_speed(
    biped,
    speed: float,
    base: GaitDesign | None = None,
    initial: Gait | None = None,
    progress=None,
    strict: bool = True,
) -> Gait:
    """One gait at ``speed`` [m/s]: from ``initial`` (continuation) or from the guess.

    Raises :class:`InfeasibleGaitError` (naming the violated constraints) when ``strict`` and
    the best gait found violates one.
    """
    d = speed_design(base or GaitDesign(), speed)
    t0 = time.perf_counter()
    if initial is None:
        g = optimize_gait(biped, _anchor_stage(d), progress=progress, strict=strict)
    else:
        g = optimize_gait(
            biped,
            _continuation_stage(d),
            initial=initial,
            include_guess=False,
            progress=progress,
            strict=strict,
        )
    # the gait is a gait of the design (not of the optimiser's stage settings)
    g.design = d.to_dict()
    g.metrics["continuation_from"] = None if initial is None else float(initial.speed)
    g.metrics["wall_time_total"] = time.perf_counter() - t0
    return g


def design_for_speed(
    biped, speed: float, base: GaitDesign | None = None, progress=None, on_gait=None
) -> Gait:
    """The family's gait at ``speed`` [m/s]: replays the chain :func:`continuation_path`.

    ``on_gait(v, gait)`` is called after every gait of the chain.
    """
    g = None
    for v in continuation_path(speed):
        g = gait_at_speed(biped, v, base, initial=g, progress=progress)
        if on_gait is not None:
            on_gait(v, g)
    return g


def speed_family(biped, speeds, base: GaitDesign | None = None, progress=None, on_gait=None):
    """Gaits for every speed of ``speeds`` (each a point of the continuation grid).

    Forward and backward chains run from their anchors outward; a chain stops at its first
    infeasible speed.  Returns ``{v: Gait or InfeasibleGaitError}`` (the speeds beyond the
    first infeasible one of a chain are left out).  ``on_gait(v, gait_or_error)`` is called as
    each speed is done.
    """
    speeds = sorted({round(float(v), 9) for v in speeds})
    out: dict = {}
    for sign in (1.0, -1.0):
        mine = [v for v in speeds if np.sign(v) == sign]
        if not mine:
            continue
        a = _anchor(sign)
        # inward (towards 0) then outward from the anchor, each from its neighbour
        for side in ([v for v in mine if abs(v) < abs(a)], [v for v in mine if abs(v) >= abs(a)]):
            g = None
            targets = sorted(side, key=lambda v: abs(v - a))
            if not targets:
                continue
            chain = continuation_path(targets[-1])
            for v in chain:
                try:
                    g = gait_at_speed(biped, v, base, initial=g, progress=progress)
                except InfeasibleGaitError as exc:
                    if v in targets:
                        out[v] = exc
                        if on_gait is not None:
                            on_gait(v, exc)
                    break
                if v in targets:
                    out[v] = g
                    if on_gait is not None:
                        on_gait(v, g)
    return out


def gait_for_speed(biped, speed: float, design: GaitDesign | None = None, progress=None) -> Gait:
    """The gait designed for ``speed`` [m/s] (negative: backward).

    Speed is a constraint of the design and effort per distance is minimised
    (:func:`gbmpc.gait.speed.design_for_speed`: the family's continuation chain).  This
    replaces the former bisection on γ, which assumed the optimal speed to be continuous and
    monotone in γ: it is not (plateaus near 0.72 m/s for γ 8000-20000, then a jump to
    1.67 m/s), so a bisection could return a gait far from the asked speed.
    """
    v = float(speed) if isinstance(speed, (int, float)) else float("nan")
    if not np.isfinite(v) or abs(v) < 0.02:
        raise ValueError(f"speed must be a finite number with |speed| >= 0.02 m/s, got {speed!r}")
    return design_for_speed(biped, v, design or speed_base(), progress=progress)
