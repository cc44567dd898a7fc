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

from gbmpc.simulate.disturbances import Push, apply_push, breakpoints, push_jacobian
from gbmpc.simulate.engine import simulate
from gbmpc.simulate.falls import (
    FAIL_BODY,
    FAIL_COP,
    FAIL_FRICTION,
    FAIL_HIP,
    FAIL_IMPACT,
    FAIL_KNEE,
    FAIL_NOLIFT,
    FAIL_NORMAL,
    FAIL_SWING,
    FAILURES,
    Failure,
    FallCriteria,
)
from gbmpc.simulate.result import ImpactEvent, PushEvent, Sample, Trajectory
from gbmpc.simulate.segment import _forward_dynamics_fn as _forward_dynamics_fn
from gbmpc.simulate.segment import _geometry as _geometry

__all__ = [
    "FallCriteria",
    "Failure",
    "Push",
    "breakpoints",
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
