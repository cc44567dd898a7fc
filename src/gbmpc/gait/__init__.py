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
Both are reported for every gait.

Profiles (see :mod:`gbmpc.constraints`): ``paper`` imposes only mode invariance (certified by
:func:`gbmpc.transition.mode_invariance`) and a physical impact, and reproduces the paper's
degeneracy ("the splits"); ``physical`` (default) adds contact, friction, CoP, knee, torso,
height, clearance, impulse and torque limits.

Optimiser: multi-start Nelder-Mead (the paper's Downhill-Simplex) on a quadratic exterior
penalty, restarts from the best point, then SLSQP with the constraint vector on the fixed grid
(re-tightened if the dense re-check with refinement finds a violation between samples); the
refinement is kept only when it is feasible and not worse.  Continuation in gamma (warm starts
from another gait) and the library consistency check are in :mod:`gbmpc.gait.optimize`.

Modules: ``design`` (GaitDesign), ``result`` (Gait, JSON schema ``gbmpc.gait/1``), ``problem``
(parameterisation, batched evaluation), ``optimize``, ``speed`` (gaits for a target speed:
speed as an equality constraint, effort per distance, continuation along speed),
``motions`` (III-F cycle controller, stand-still, the ``gbmpc gait`` entry
:func:`run_design`), ``chain`` (least-effort chains of waypoints: richer edges for a graph,
beyond the paper).

JSON schema ``gbmpc.gait/1``::

    {"schema": "gbmpc.gait/1", "kind": "walk" | "stand", "gamma", "profile", "cost", "T1", "T",
     "waypoints": {"a": {"q": [5], "qd": [5], "mode": "L" | "R"}, ..., "f": {...}},
     "metrics": {...}, "history": [...], "design": {...}}

with q in the coordinates of model.md (``kind = "stand"``: the single waypoint ``a``, and
T1 = T = the self-loop time).
"""

from __future__ import annotations

from gbmpc.gait.chain import Chain, InfeasibleChainError, least_effort_chain
from gbmpc.gait.design import (
    COSTS,
    PROFILES,
    GaitDesign,
    InfeasibleGaitError,
    StartSpec,
    read_config,
)
from gbmpc.gait.motions import CycleController, rest_posture, run_design, stand_still
from gbmpc.gait.optimize import (
    ConsistencyReport,
    consistency_check,
    cycle_cost,
    evaluate_gait,
    gait_from_z,
    optimize_gait,
)
from gbmpc.gait.problem import CycleProblem, decode, leg_ik
from gbmpc.gait.result import NZ, SCHEMA, WAYPOINTS, Gait, Waypoint
from gbmpc.gait.speed import (
    continuation_path,
    design_for_speed,
    gait_for_speed,
    speed_base,
    speed_family,
)

__all__ = [
    "GaitDesign",
    "Gait",
    "Waypoint",
    "InfeasibleGaitError",
    "CycleProblem",
    "optimize_gait",
    "stand_still",
    "rest_posture",
    "evaluate_gait",
    "cycle_cost",
    "consistency_check",
    "CycleController",
    "gait_for_speed",
    "SCHEMA",
    "COSTS",
    "PROFILES",
    "WAYPOINTS",
    "NZ",
    "ConsistencyReport",
    "decode",
    "leg_ik",
    "gait_from_z",
    "run_design",
    "StartSpec",
    "read_config",
    "continuation_path",
    "design_for_speed",
    "speed_base",
    "speed_family",
    "Chain",
    "InfeasibleChainError",
    "least_effort_chain",
]
