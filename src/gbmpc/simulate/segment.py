"""One integration segment of the hybrid simulator: right-hand side, geometry and event functions.

Also the controller adapter and the fast forward-dynamics function (used by :mod:`.engine`).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np

from gbmpc.model import Biped, BipedParams
from gbmpc.simulate.falls import (
    FAIL_BODY,
    FAIL_COP,
    FAIL_FRICTION,
    FAIL_HIP,
    FAIL_KNEE,
    FAIL_NOLIFT,
    FAIL_NORMAL,
    FAIL_SWING,
)

_OTHER = {"L": "R", "R": "L"}
_ANKLE_U = {"L": 4, "R": 5}  # index of the stance ankle torque in u
_SIDE = {"L": "l", "R": "r"}
_METHODS = ("DOP853", "Radau", "RK45", "RK23", "BDF", "LSODA")
_PROFILES = ("physical", "paper")
_MAX_STEP = 2e-3  # [s] largest solver step (continuous control, events)
_ON_GROUND = 1e-9  # a swing ankle this close to the ground counts as on it (no touchdown yet)
_NOLIFT_TOL = 1e-12  # below the ground by this much before the foot has lifted: no lift


# ---------------------------------------------------------------------- controller
class ControllerAdapter:
    """Uniform ``__call__(t, x, mode) -> u`` and ``on_impact`` over both controller kinds.

    ``controller`` is an object with ``update(t, x)`` (and optionally ``on_impact(t, x_plus,
    new_mode)``; :class:`gbmpc.realtime.Controller`) or a callable ``f(t, x, mode)``.  Each call
    passes a copy of ``x`` and returns a fresh, validated (6,) copy of ``u`` (the controller's
    buffer is reused).  Every plant (the hybrid engine, :mod:`gbmpc.plants`) drives its
    controller through this one adapter.
    """

    def __init__(self, controller) -> None:
        update = getattr(controller, "update", None)
        if callable(update):
            self._update = update
            self._plain = None
            on_impact = getattr(controller, "on_impact", None)
            self.on_impact = on_impact if callable(on_impact) else None
        elif callable(controller):
            self._update = None
            self._plain = controller
            self.on_impact = None
        else:
            raise ValueError(
                "controller must have update(t, x) or be a callable f(t, x, mode), "
                f"got {type(controller).__name__}"
            )

    def __call__(self, t: float, x: np.ndarray, mode: str) -> np.ndarray:
        if self._plain is not None:
            u = self._plain(t, x.copy(), mode)
        else:
            u = self._update(t, x.copy())
        u = np.array(u, dtype=float)  # a copy: the controller's buffer is reused
        if u.shape != (6,) or not np.all(np.isfinite(u)):
            raise ValueError(f"controller output u must be finite with shape (6,), got {u!r}")
        return u


def _forward_dynamics_fn(biped: Biped, mode: str) -> Callable:
    """``fd(q, qd, u) -> q̈`` for one mode: Biped.forward_dynamics without argument checks.

    Uses the same Pinocchio ABA as :meth:`Biped.forward_dynamics` (paper coordinates mapped by
    the mode's constant T); it is checked against the public method at construction and the
    public method is used instead if the model's internals differ.
    """
    import pinocchio as pin

    def public(q, qd, u):
        return biped.forward_dynamics(q, qd, u, mode)

    try:
        mm = biped.stance_model(mode)
        model, data, T, Tinv = mm.model, mm.data, mm.T, mm.Tinv
        TinvT_B = Tinv.T @ mm.B
        idx = np.asarray(mm.u_index)

        def fast(q, qd, u):
            return Tinv @ pin.aba(model, data, T @ q, T @ qd, TinvT_B @ u[idx])

        rng = np.random.default_rng(0)
        for _ in range(2):
            q, qd, u = rng.normal(size=5), rng.normal(size=5), rng.normal(size=6) * 10
            ref = public(q, qd, u)
            if not np.allclose(fast(q, qd, u), ref, rtol=1e-12, atol=1e-10):
                return public
        return fast
    except Exception:  # noqa: BLE001 - any change of the internals: use the public API
        return public


@lru_cache(maxsize=8)
def _biped_of(params: BipedParams) -> Biped:
    return Biped(params)


def _geometry(biped, q: np.ndarray, mode: str, data=None) -> np.ndarray:
    """(swing sole height, hip height, knee_l height, knee_r height, |θ_body|) above ground.

    The heights by Pinocchio (:meth:`Biped.stance_heights`, forward kinematics of the stance
    model); ``biped`` is a Biped or its BipedParams, ``q`` the first 5 entries of a state,
    ``data`` an optional Pinocchio workspace of the stance model.  The tests hold it to an
    independent closed form.
    """
    b = biped if isinstance(biped, Biped) else _biped_of(biped)
    out = np.empty(5)
    out[:4] = b.stance_heights(q[:5], mode, data)
    out[4] = abs(q[0])
    return out


def _effective(u: np.ndarray, mode: str) -> np.ndarray:
    """u with the (ineffective) swing-ankle torque set to 0."""
    u = np.array(u, dtype=float)
    u[_ANKLE_U[_OTHER[mode]]] = 0.0
    return u


# ---------------------------------------------------------------------- one segment
class _Segment:
    """Right-hand side and event functions for one mode and one input law.

    ``ufun(t, x)`` gives the input. Geometry and contact values are cached on (t, y) so that
    the many event functions of one solver step share one evaluation.
    """

    def __init__(self, sim, mode: str, ufun: Callable, armed: bool) -> None:
        self.sim = sim
        self.biped = sim.biped
        self.mode = mode
        self.ufun = ufun
        self.armed = armed
        self._gkey = None
        self._g = None
        self._ckey = None
        self._c = None
        self.fd = sim.fd[mode]

    def rhs(self, t, y):
        qdd = self.fd(y[:5], y[5:], self.ufun(t, y))
        return np.concatenate([y[5:], qdd])

    # geometry: swing sole height, hip height, body margin, knee heights
    def geometry(self, t, y) -> np.ndarray:
        key = (t, y.tobytes())
        if key != self._gkey:
            self._g = _geometry(self.biped, y, self.mode, self.sim.kin_data[self.mode])
            self._gkey = key
        return self._g

    def contact(self, t, y) -> np.ndarray:
        """(N - normal_min, toe margin, heel margin, friction margin), each >= 0 when fine."""
        key = (t, y.tobytes())
        if key != self._ckey:
            u = self.ufun(t, y)
            self._c = self.sim.contact_margins(y, u, self.mode)[0]
            self._ckey = key
        return self._c

    def events(self) -> list[tuple[Callable, str, str | None]]:
        """List of (event function, role, failure name)."""
        sim, fc = self.sim, self.sim.fall
        out: list[tuple[Callable, str, str | None]] = []

        def make(fn, direction, role, name):
            fn.terminal = True
            fn.direction = direction
            out.append((fn, role, name))

        if sim.events_on:
            if self.armed:
                make(lambda t, y: self.geometry(t, y)[0], -1.0, "touchdown", None)
            else:
                clearance = sim.lift_clearance
                make(lambda t, y: self.geometry(t, y)[0] - clearance, 1.0, "arm", None)
                make(lambda t, y: self.geometry(t, y)[0] + _NOLIFT_TOL, -1.0, "fail", FAIL_NOLIFT)
        if fc is None:
            return out
        if fc.hip_min is not None:
            hip_min = fc.hip_min
            make(lambda t, y: self.geometry(t, y)[1] - hip_min, -1.0, "fail", FAIL_HIP)
        if fc.body_max is not None:
            body_max = fc.body_max
            make(lambda t, y: body_max - self.geometry(t, y)[4], -1.0, "fail", FAIL_BODY)
        tol = fc.ground_tol
        if fc.knees:
            make(lambda t, y: self.geometry(t, y)[2] + tol, -1.0, "fail", FAIL_KNEE)
            make(lambda t, y: self.geometry(t, y)[3] + tol, -1.0, "fail", FAIL_KNEE)
        if fc.swing_foot:
            make(lambda t, y: self.geometry(t, y)[0] + tol, -1.0, "fail", FAIL_SWING)
        if sim.physical and fc.contact:
            make(lambda t, y: self.contact(t, y)[0], -1.0, "fail", FAIL_NORMAL)
            make(lambda t, y: self.contact(t, y)[1], -1.0, "fail", FAIL_COP)
            make(lambda t, y: self.contact(t, y)[2], -1.0, "fail", FAIL_COP)
            make(lambda t, y: self.contact(t, y)[3], -1.0, "fail", FAIL_FRICTION)
        return out
