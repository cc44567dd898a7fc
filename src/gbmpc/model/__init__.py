"""The hybrid model of the planar 5-link flat-foot biped (paper Section II, eq. 1, 3, 4).

Conventions are those of ``shared/design/model.md`` and are repeated in the README:

* plane: x forward, y up, gravity along -y, flat ground y = 0;
* ``q = (theta_body, theta_hip_l, theta_hip_r, theta_knee_l, theta_knee_r)`` [rad];
  all zeros is standing straight and upright;
* absolute leg angles from the downward vertical, distal end forward positive:
  ``phi_thigh_i = theta_hip_i - theta_body``, ``phi_shank_i = phi_thigh_i - theta_knee_i``;
* ``u = (tau_hip_l, tau_hip_r, tau_knee_l, tau_knee_r, tau_ankle_l, tau_ankle_r)`` [N m];
  a hip or knee torque acts on its own relative angle, an ankle torque on the dorsiflexion
  ``alpha_i = -phi_shank_i``; the swing ankle torque has no effect (massless foot);
* modes ``"L"`` (left foot flat on the ground) and ``"R"``; impacts ``"LR"`` and ``"RL"``.

Pinocchio does all rigid-body work.  In mode I the robot is a fixed-base tree rooted at the
stance ankle; its joint coordinates are a constant linear map of the paper's coordinates,
``q_pin = T_I q``, so ``M_I = T_I^T M_pin T_I`` and ``h_I = T_I^T h_pin``.  Impacts use a
floating-base model rooted at the hip (hip position plus the same five angles).

A package, one concept per module, every name re-exported here:

* :mod:`~gbmpc.model.conventions` -- modes, impacts, the mirror C (:func:`mirror`);
* :mod:`~gbmpc.model.validation` -- the argument checks every layer uses
  (:func:`check_mode`, :func:`check_impact`, :func:`check_vector`, :func:`check_real`),
  delegating to the one validator :mod:`gbmpc.validation` (the layer below the model);
* :mod:`~gbmpc.model.params` -- :class:`BipedParams` (Table I);
* :mod:`~gbmpc.model.results` -- :class:`ImpactResult`, :class:`GroundReaction`;
* :mod:`~gbmpc.model.biped` -- :class:`Biped` and its per-mode :class:`StanceModel`;
* :mod:`~gbmpc.model.kinematics` -- vectorised closed-form kinematics (points, ankles, CoM) on
  (k, 5) batches, held to Pinocchio by the tests;
* :mod:`~gbmpc.model.kernels` -- the batched generated M_L, h_L (taking parameters).
"""

from gbmpc.model import kernels, kinematics
from gbmpc.model.biped import Biped, StanceModel
from gbmpc.model.conventions import IMPACTS, MIRROR, MIRROR_INDEX, MIRROR_U, MODES, Mode, mirror
from gbmpc.model.params import BipedParams
from gbmpc.model.results import GroundReaction, ImpactResult
from gbmpc.model.validation import check_impact, check_mode, check_real, check_vector

__all__ = [
    "BipedParams",
    "Biped",
    "ImpactResult",
    "GroundReaction",
    "StanceModel",
    "MIRROR",
    "MIRROR_INDEX",
    "MIRROR_U",
    "MODES",
    "IMPACTS",
    "Mode",
    "mirror",
    "check_mode",
    "check_impact",
    "check_vector",
    "check_real",
    "kernels",
    "kinematics",
]
