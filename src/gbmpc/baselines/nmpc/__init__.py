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

from gbmpc.baselines.nmpc.controller import NMPCController
from gbmpc.baselines.nmpc.model import SymbolicModel, symbolic_model
from gbmpc.baselines.nmpc.motion import Motion, load_motion, stand_motion, to_stance
from gbmpc.baselines.nmpc.motion import _stance as _stance
from gbmpc.baselines.nmpc.options import NMPCOptions, cache_dir
from gbmpc.baselines.nmpc.problem import NMPCProblem, SolveResult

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
    "to_stance",
]
