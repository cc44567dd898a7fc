"""The landing ankle's torque for the tick in which the swing foot touches down.

A controller sampled at a fixed rate holds its input until the next tick (zero-order hold).
A touchdown inside a tick therefore meets the input computed for the *old* stance: after
the impact the new stance foot gets whatever torque the old swing ankle was commanded, and
the hip and knee torques of the old stance's inverse dynamics, for the rest of the tick.
Exact inverse dynamics commands 0 at the swing ankle (the model's feet are massless: that
torque moves nothing before the touchdown), so for up to one tick the new stance foot is an
unactuated pivot.  After a push that lands the foot late or fast, the friction ratio of that
held input can leave the cone (measured on the project's simulator: fast gait, a 15 N s
backward push at 90 % of a step, ``|F_x| / N`` = 0.874 at the touchdown with the swing-ankle
torque 0, a fall; a constant +10 or +20 N m there instead: survived).

:class:`LandingPreload` chooses that free torque.  When the swing ankle is predicted to reach
the ground within ``window`` seconds (its height over the stance ankle ``y`` and rate ``ẏ``,
which the tick's compiled inverse dynamics gives at no cost: ``y ≤ −ẏ · window``,
descending), it predicts the post-impact state from the measured one
(the rigid impact map of :meth:`gbmpc.model.Biped.impact`, as if the foot touched now) and,
in the new stance, the wrench ``(F_x, N, m_a)`` of the held input as an affine function of
the new stance-ankle torque τ: the held hip and knee torques fix four of the five inputs of
the new mode, τ is the fifth, the forward dynamics ``δ = D⁻¹ (u − u₀)`` (``D`` the map from
acceleration to the actuated inputs, ``u₀`` the inputs of zero acceleration) and the wrench
map ``G`` of :class:`StanceDynamics` give ``w(τ) = w₀ + G δ(τ)``.  It returns the τ in
``[−max_torque, max_torque]`` that maximises the smallest of the contact QP's five margins
(:meth:`gbmpc.realtime.contact_qp.ContactQP.margins`: ``N − N_min``, ``μ N ∓ F_x`` and the
two CoP rows, those over the admissible foot length so that all five are forces) — the
centre of the admissible interval when there is one, the least violating torque when not.

Before the touchdown the torque has no effect on the model (a massless foot); a plant with a
real swing-foot actuator that holds the foot level (the MuJoCo plant's PD) overrides it.
Nothing is validated per call (construction did); the whole prediction is one compiled call
(:mod:`gbmpc.realtime._landing`: the new stance's maps from the tick's Newton–Euler pass, the
impact by conservation of the generalised momentum of the new stance, held to Pinocchio's
impulse dynamics by a test), only on the ticks inside the window (a few per step).
"""

from __future__ import annotations

import math

import numpy as np

from gbmpc.model import IMPACTS, Biped
from gbmpc.model.kernels import param_vector
from gbmpc.realtime import _landing
from gbmpc.realtime.contact_qp import ContactQP
from gbmpc.realtime.dynamics import StanceDynamics

__all__ = ["LandingPreload"]

_KIND = {old: kind for kind, (old, _) in IMPACTS.items()}  # the impact that ends a mode


class LandingPreload:
    """The swing-ankle torque that keeps the held input admissible after a touchdown.

    Parameters
    ----------
    biped : Biped
        The controller's model.
    dynamics : StanceDynamics
        The controller's inverse dynamics (its buffers are overwritten by :meth:`torque`).
    qp : ContactQP
        The controller's contact QP: its limits and margins are the admissible set.
    window : float
        Lead time [s] > 0: act when the swing ankle is predicted to touch down within it.
    max_torque : float
        Bound [N m] > 0 of the torque.
    """

    def __init__(
        self,
        biped: Biped,
        dynamics: StanceDynamics,
        qp: ContactQP,
        window: float = 0.002,
        max_torque: float = 200.0,
    ) -> None:
        if not isinstance(biped, Biped):
            raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
        if not isinstance(dynamics, StanceDynamics):
            raise ValueError(f"dynamics must be a StanceDynamics, got {type(dynamics).__name__}")
        if not isinstance(qp, ContactQP):
            raise ValueError(f"qp must be a ContactQP, got {type(qp).__name__}")
        for name, val in (("window", window), ("max_torque", max_torque)):
            if isinstance(val, bool) or not isinstance(val, (int, float)):
                raise ValueError(f"LandingPreload.{name} must be a number > 0, got {val!r}")
            if not (math.isfinite(val) and val > 0.0):
                raise ValueError(f"LandingPreload.{name} must be > 0, got {val!r}")
        self.biped = biped
        self.dyn = dynamics
        self.qp = qp
        self.window = float(window)
        self.max_torque = float(max_torque)
        p = biped.params
        margin = qp.limits.cop_margin
        lf = float(p.foot_toe + p.foot_heel) - 2.0 * margin  # the admissible foot length
        # the compiled kernel's constants (:mod:`gbmpc.realtime._landing`), per ending mode
        pv = np.array(param_vector(p), dtype=float)
        self._pv, self._pv0 = pv, pv.copy()
        self._pv0[-1] = 0.0  # gravity 0: the maps of the new stance
        self._geo = (float(p.ankle_height), float(p.l_thigh), float(p.l_shank))
        self._lim = np.array(
            [
                qp.limits.normal_min,
                qp.limits.mu,
                p.foot_toe - margin,
                -p.foot_heel + margin,
                1 / lf,
            ],
            dtype=float,
        )
        self._maps = {}
        for old in ("L", "R"):
            new = IMPACTS[_KIND[old]][1]
            P, T, ankle = dynamics.kernel_maps(new)
            # the new mode's actuated entries of u and the new stance ankle's place among them
            idx = np.asarray(biped.input_indices(new), dtype=np.int64)
            k = int(np.flatnonzero(idx == ankle)[0])
            self._maps[old] = (old == "L", P, T, ankle, idx, k, new)
        self._ws = np.zeros(_landing.workspace_size())
        self._piv = np.zeros(5, dtype=np.int64)
        self._wa, self._wb, self._qd = np.zeros(3), np.zeros(3), np.zeros(5)
        self._x, self._u = np.zeros(10), np.zeros(6)
        self.count = 0
        # one call now, so that no tick pays for first-call set-up (measured: 0.7-2.2 ms)
        x = np.zeros(10)
        x[1], x[2] = 0.2, -0.2
        self.torque("L", x, np.zeros(6))
        #: ticks on which a torque was computed
        self.count = 0

    def imminent(self, height: float, rate: float) -> bool:
        """Whether a swing ankle at ``height`` [m] over the stance ankle, moving at ``rate``
        [m/s], is predicted to touch down within the window: ``rate < 0`` and
        ``height ≤ −rate · window`` (both from the tick's inverse dynamics:
        :attr:`StanceDynamics.swing_height`, :attr:`StanceDynamics.swing_rate`)."""
        return rate < 0.0 and height <= -rate * self.window

    def affine_wrench(self, mode: str, x: np.ndarray, u: np.ndarray):
        """The new stance's wrench of the held input, ``w(τ) = w_a + w_b τ``.

        ``mode`` the stance before the touchdown, ``x`` (10,) the measured state (the impact
        is taken to happen at it), ``u`` (6,) the held input (its entry at the new stance
        ankle is replaced by τ).  Returns ``(w_a, w_b, new_mode)``: ``w_a`` (3,) [N, N, N m]
        and ``w_b`` (3,) its change per N m of τ [1/m, 1/m, 1] (the kernel's buffers: the
        next call overwrites them); :attr:`qd_plus` holds the predicted post-impact velocity.
        """
        left, P, T, ankle, idx, k, new = self._maps[mode]
        self._x[:] = x
        self._u[:] = u
        _landing.affine_wrench(
            self._pv, self._pv0, self._x, self._u, left, *self._geo, P, T, ankle, idx, k,
            self._ws, self._piv, self._wa, self._wb, self._qd,
        )  # fmt: skip
        return self._wa, self._wb, new

    @property
    def qd_plus(self) -> np.ndarray:
        """The post-impact velocity q̇⁺ (5,) [rad/s] of the last call (a copy)."""
        return self._qd.copy()

    def torque(self, mode: str, x: np.ndarray, u: np.ndarray) -> float:
        """The τ [N m] maximising the smallest scaled margin of ``w(τ)`` (module doc)."""
        self.count += 1
        left, P, T, ankle, idx, k, _ = self._maps[mode]
        self._x[:] = x
        self._u[:] = u
        return _landing.landing_torque(
            self._pv, self._pv0, self._x, self._u, left, *self._geo, P, T, ankle, idx, k,
            self._ws, self._piv, self._wa, self._wb, self._qd, self._lim, self.max_torque,
        )  # fmt: skip
