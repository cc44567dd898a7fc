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
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin

from gbmpc.validation import (  # noqa: F401 (check_* re-exported: gbmpc.model.check_vector)
    check_impact,
    check_mode,
    check_real_array,
    check_vector,
)

__all__ = [
    "BipedParams",
    "Biped",
    "ImpactResult",
    "GroundReaction",
    "MIRROR",
    "MODES",
    "IMPACTS",
    "mirror",
    "check_mode",
    "check_impact",
    "check_vector",
]

Mode = Literal["L", "R"]
MODES: tuple[str, str] = ("L", "R")
IMPACTS: dict[str, tuple[str, str]] = {"LR": ("L", "R"), "RL": ("R", "L")}

#: The mirror C of the paper (swaps left and right); C = C^T = C^-1.
MIRROR = np.array(
    [
        [1, 0, 0, 0, 0],
        [0, 0, 1, 0, 0],
        [0, 1, 0, 0, 0],
        [0, 0, 0, 0, 1],
        [0, 0, 0, 1, 0],
    ],
    dtype=float,
)
MIRROR.setflags(write=False)

#: Mirror of the full 6-vector of inputs (swaps l and r in each pair).
MIRROR_U = np.kron(np.eye(3), np.array([[0.0, 1.0], [1.0, 0.0]]))
MIRROR_U.setflags(write=False)

# Index of each actuator in u.
_HIP = {"l": 0, "r": 1}
_KNEE = {"l": 2, "r": 3}
_ANKLE = {"l": 4, "r": 5}
_STANCE = {"L": "l", "R": "r"}
_SWING = {"L": "r", "R": "l"}


def mirror(x: np.ndarray) -> np.ndarray:
    """Apply the mirror C to q, q̇ or a stacked state (..., 5) or (..., 10)."""
    x = check_real_array(x, "x")
    if x.shape[-1] == 5:
        return x[..., [0, 2, 1, 4, 3]]
    if x.shape[-1] == 10:
        return x[..., [0, 2, 1, 4, 3, 5, 7, 6, 9, 8]]
    raise ValueError(f"mirror: last axis must have length 5 or 10, got shape {x.shape}")


# check_mode, check_impact and check_vector live in gbmpc.validation (one validator for the
# whole package); imported here so that ``gbmpc.model.check_vector`` keeps working.


@dataclass(frozen=True)
class BipedParams:
    """Physical parameters of the planar biped (Table I and the choices of model.md).

    Every link is a rod whose centre of mass lies on its axis; by default it is uniform
    (centre of mass at mid-length, inertia ``m l^2 / 12`` about it).

    Parameters
    ----------
    m_body, m_thigh, m_shank : float
        Link masses [kg] (torso, each thigh, each shank). Table I: 20, 10, 10.
    l_body, l_thigh, l_shank : float
        Link lengths [m]. Table I: 0.5, 0.4, 0.4.
    c_body, c_thigh, c_shank : float
        Centre-of-mass position as a fraction of the link length measured from the proximal
        joint (torso: from the hip; thigh: from the hip; shank: from the knee), in (0, 1).
    I_body, I_thigh, I_shank : float or None
        Rotational inertia about the link's centre of mass [kg m^2]; None = uniform rod.
    foot_toe, foot_heel : float
        Distance from the ankle to the toe (forward) and heel (backward) along the sole [m].
    ankle_height : float
        Height of the ankle above the sole [m] (model.md: 0, ankle on the sole).
    gravity : float
        Gravitational acceleration [m/s^2], acting along -y.
    """

    m_body: float = 20.0
    m_thigh: float = 10.0
    m_shank: float = 10.0
    l_body: float = 0.5
    l_thigh: float = 0.4
    l_shank: float = 0.4
    c_body: float = 0.5
    c_thigh: float = 0.5
    c_shank: float = 0.5
    I_body: float | None = None
    I_thigh: float | None = None
    I_shank: float | None = None
    foot_toe: float = 0.15
    foot_heel: float = 0.15
    ankle_height: float = 0.0
    gravity: float = 9.81

    def __post_init__(self) -> None:
        # upper limits keep every derived quantity finite (a 1e160 m leg overflows)
        for name in ("m_body", "m_thigh", "m_shank"):
            _require(name, getattr(self, name), lo=0.0, hi=1e4, lo_open=True)
        for name in ("l_body", "l_thigh", "l_shank"):
            _require(name, getattr(self, name), lo=0.0, hi=100.0, lo_open=True)
        _require("gravity", self.gravity, lo=0.0, hi=1e3, lo_open=True)
        for name in ("c_body", "c_thigh", "c_shank"):
            _require(name, getattr(self, name), lo=0.0, hi=1.0, lo_open=True, hi_open=True)
        for name in ("I_body", "I_thigh", "I_shank"):
            if getattr(self, name) is not None:
                _require(name, getattr(self, name), lo=0.0, hi=1e6, lo_open=True)
        for name in ("foot_toe", "foot_heel", "ankle_height"):
            _require(name, getattr(self, name), lo=0.0, hi=100.0)
        if self.foot_toe + self.foot_heel <= 0.0:
            raise ValueError("foot_toe + foot_heel must be > 0 (the foot needs a support length)")

    # Derived quantities -------------------------------------------------------------
    def inertia(self, link: str) -> float:
        """Rotational inertia about the centre of mass of ``link`` in {body, thigh, shank}."""
        if link not in ("body", "thigh", "shank"):
            raise ValueError(f"link must be 'body', 'thigh' or 'shank', got {link!r}")
        given = getattr(self, f"I_{link}")
        if given is not None:
            return float(given)
        return getattr(self, f"m_{link}") * getattr(self, f"l_{link}") ** 2 / 12.0

    @property
    def total_mass(self) -> float:
        """Total mass [kg] (feet are massless)."""
        return self.m_body + 2.0 * (self.m_thigh + self.m_shank)

    @property
    def leg_length(self) -> float:
        """Hip-to-ankle length of a straight leg [m]."""
        return self.l_thigh + self.l_shank

    def to_dict(self) -> dict:
        """Parameters as a plain dict (for JSON/TOML)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _require(name, value, lo=None, hi=None, lo_open=False, hi_open=False) -> None:
    if not isinstance(value, (int, float, np.floating, np.integer)) or isinstance(value, bool):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    bad = (lo is not None and (v <= lo if lo_open else v < lo)) or (
        hi is not None and (v >= hi if hi_open else v > hi)
    )
    if bad:
        lb = "-inf" if lo is None else f"{lo:g}"
        ub = "inf" if hi is None else f"{hi:g}"
        left = "(" if lo_open or lo is None else "["
        right = ")" if hi_open or hi is None else "]"
        rng = f"{left}{lb}, {ub}{right}"
        raise ValueError(f"{name} must be in {rng}, got {value!r}")


@dataclass(frozen=True)
class ImpactResult:
    """Outcome of a foot strike (eq. 1, H_LR / H_RL).

    Attributes
    ----------
    qd_plus : ndarray (5,)
        Post-impact joint velocity [rad/s], ``H(q) qd_minus``.
    impulse : ndarray (2,)
        Ground impulse on the landing foot (Lambda_x, Lambda_y) [N s].
    new_mode : str
        Mode after the impact ("R" after "LR", "L" after "RL").
    lifting_ankle_velocity : ndarray (2,)
        Velocity of the old stance ankle just after the impact [m/s]; a physical strike
        has a positive vertical component (the foot leaves the ground).
    H : ndarray (5, 5)
        The impact map, ``qd_plus = H @ qd_minus``.
    """

    qd_plus: np.ndarray
    impulse: np.ndarray
    new_mode: str
    lifting_ankle_velocity: np.ndarray
    H: np.ndarray


@dataclass(frozen=True)
class GroundReaction:
    """Stance-foot contact wrench (beyond the paper: contact the model assumes).

    Attributes
    ----------
    force : ndarray (2,)
        Ground force on the robot (F_x, N) [N].
    cop : float
        Centre of pressure along the sole, measured forward from the stance ankle [m].
    ankle_torque : float
        Stance ankle torque [N m].
    """

    force: np.ndarray
    cop: float
    ankle_torque: float

    @property
    def normal(self) -> float:
        """Normal force N [N]."""
        return float(self.force[1])

    @property
    def friction_ratio(self) -> float:
        """|F_x| / N (inf if N <= 0)."""
        n = self.force[1]
        return float(abs(self.force[0]) / n) if n > 0 else float("inf")


@dataclass
class _ModeModel:
    """Pinocchio model of one stance mode, with the coordinate map to the paper's q."""

    model: pin.Model
    data: pin.Data
    T: np.ndarray  # q_pin = T q
    Tinv: np.ndarray
    B: np.ndarray  # (5, 5): generalised force on q from u_I
    Binv: np.ndarray
    u_index: np.ndarray  # indices of u_I in the 6-vector u
    frames: dict = field(default_factory=dict)
    P_id: np.ndarray = field(init=False)  # (6, 5): u = P_id @ tau_pin (inverse dynamics)
    P_fd: np.ndarray = field(init=False)  # (5, 6): tau_pin = P_fd @ u (forward dynamics)

    def __post_init__(self) -> None:
        n = self.T.shape[0]
        if n == 5:
            E = np.zeros((6, 5))
            E[self.u_index, np.arange(5)] = 1.0
            self.P_id = E @ self.Binv @ self.T.T
            self.P_fd = self.Tinv.T @ self.B @ E.T
        else:
            self.P_id = self.P_fd = np.eye(n)


class Biped:
    """The planar biped: kinematics, mode dynamics, impacts and contact forces.

    Parameters
    ----------
    params : BipedParams, optional
        Physical parameters; Table I by default.

    Notes
    -----
    Single-state methods call Pinocchio directly (a few microseconds each). Batched
    ``*_batch`` methods evaluate many states at once with a generated closed-form kernel that
    the tests hold to Pinocchio at 1e-12.
    """

    def __init__(self, params: BipedParams | None = None) -> None:
        self.params = params if params is not None else BipedParams()
        if not isinstance(self.params, BipedParams):
            raise ValueError(f"params must be a BipedParams, got {type(self.params).__name__}")
        self._modes = {m: self._build_stance(m) for m in MODES}
        self._float = self._build_floating()
        self.total_mass = self.params.total_mass

    # ------------------------------------------------------------------ model building
    def _inertia(self, link: str, com_y: float) -> pin.Inertia:
        p = self.params
        m = getattr(p, f"m_{link}")
        izz = p.inertia(link)
        # Planar motion about z: only Izz matters; keep the 3-D tensor positive definite.
        return pin.Inertia(m, np.array([0.0, com_y, 0.0]), np.diag([izz, 1e-6 * izz, izz]))

    def _set_gravity(self, model: pin.Model) -> None:
        model.gravity = pin.Motion(np.array([0.0, -self.params.gravity, 0.0]), np.zeros(3))

    def _add_swing_leg(self, model, parent, side, frames) -> None:
        """Add thigh and shank hanging from the hip joint frame ``parent`` (link along -y)."""
        p = self.params
        j = model.addJoint(parent, pin.JointModelRZ(), pin.SE3.Identity(), f"hip_{side}")
        model.appendBodyToJoint(
            j, self._inertia("thigh", -p.c_thigh * p.l_thigh), pin.SE3.Identity()
        )
        down = pin.SE3(np.eye(3), np.array([0.0, -p.l_thigh, 0.0]))
        k = model.addJoint(j, pin.JointModelRZ(), down, f"knee_{side}")
        model.appendBodyToJoint(
            k, self._inertia("shank", -p.c_shank * p.l_shank), pin.SE3.Identity()
        )
        frames[f"knee_{side}"] = (k, pin.SE3.Identity())
        frames[f"ankle_{side}"] = (k, pin.SE3(np.eye(3), np.array([0.0, -p.l_shank, 0.0])))

    def _build_stance(self, mode: str) -> _ModeModel:
        """Fixed-base tree rooted at the stance ankle (on the ground at y = ankle_height)."""
        p = self.params
        st, sw = _STANCE[mode], _SWING[mode]
        model = pin.Model()
        self._set_gravity(model)
        frames: dict = {}
        root = pin.SE3(np.eye(3), np.array([0.0, p.ankle_height, 0.0]))
        a = model.addJoint(0, pin.JointModelRZ(), root, f"ankle_{st}")
        model.appendBodyToJoint(
            a, self._inertia("shank", (1 - p.c_shank) * p.l_shank), pin.SE3.Identity()
        )
        frames[f"ankle_{st}"] = (a, pin.SE3.Identity())
        up_s = pin.SE3(np.eye(3), np.array([0.0, p.l_shank, 0.0]))
        k = model.addJoint(a, pin.JointModelRZ(), up_s, f"knee_{st}")
        model.appendBodyToJoint(
            k, self._inertia("thigh", (1 - p.c_thigh) * p.l_thigh), pin.SE3.Identity()
        )
        frames[f"knee_{st}"] = (k, pin.SE3.Identity())
        up_t = pin.SE3(np.eye(3), np.array([0.0, p.l_thigh, 0.0]))
        h = model.addJoint(k, pin.JointModelRZ(), up_t, f"hip_{st}")
        model.appendBodyToJoint(h, self._inertia("body", p.c_body * p.l_body), pin.SE3.Identity())
        frames["hip"] = (h, pin.SE3.Identity())
        self._add_swing_leg(model, h, sw, frames)
        # q_pin = (phi_shank_st, theta_knee_st, -theta_hip_st, theta_hip_sw, -theta_knee_sw)
        i_hst, i_hsw = 1 + (st == "r"), 1 + (sw == "r")
        i_kst, i_ksw = 3 + (st == "r"), 3 + (sw == "r")
        T = np.zeros((5, 5))
        T[0, 0], T[0, i_hst], T[0, i_kst] = -1.0, 1.0, -1.0
        T[1, i_kst] = 1.0
        T[2, i_hst] = -1.0
        T[3, i_hsw] = 1.0
        T[4, i_ksw] = -1.0
        # Virtual work of u_I on the paper's q: hips and knees on their own angle, the stance
        # ankle on alpha_st = -phi_shank_st = theta_body - theta_hip_st + theta_knee_st.
        u_index = np.array([0, 1, 2, 3, _ANKLE[st]])
        B = np.zeros((5, 5))
        B[1, 0] = B[2, 1] = B[3, 2] = B[4, 3] = 1.0
        B[:, 4] = -T[0]
        return _ModeModel(
            model=model,
            data=model.createData(),
            T=T,
            Tinv=np.linalg.inv(T),
            B=B,
            Binv=np.linalg.inv(B),
            u_index=u_index,
            frames=frames,
        )

    def _build_floating(self) -> _ModeModel:
        """Floating tree rooted at the hip: (x_hip, y_hip, -theta_body, legs)."""
        p = self.params
        model = pin.Model()
        self._set_gravity(model)
        frames: dict = {}
        jx = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "hip_x")
        jy = model.addJoint(jx, pin.JointModelPY(), pin.SE3.Identity(), "hip_y")
        jb = model.addJoint(jy, pin.JointModelRZ(), pin.SE3.Identity(), "torso")
        model.appendBodyToJoint(jb, self._inertia("body", p.c_body * p.l_body), pin.SE3.Identity())
        frames["hip"] = (jb, pin.SE3.Identity())
        self._add_swing_leg(model, jb, "l", frames)
        self._add_swing_leg(model, jb, "r", frames)
        # q_e,pin = (x, y, -theta_body, theta_hip_l, -theta_knee_l, theta_hip_r, -theta_knee_r)
        T = np.zeros((7, 7))
        T[0, 5] = T[1, 6] = 1.0  # paper-side floating state is (q, x_hip, y_hip)
        T[2, 0] = -1.0
        T[3, 1] = 1.0
        T[4, 3] = -1.0
        T[5, 2] = 1.0
        T[6, 4] = -1.0
        return _ModeModel(
            model=model,
            data=model.createData(),
            T=T,
            Tinv=np.linalg.inv(T),
            B=np.eye(7),
            Binv=np.eye(7),
            u_index=np.arange(6),
            frames=frames,
        )

    # ------------------------------------------------------------------ kinematics
    def _angles(self, q: np.ndarray):
        tb = q[..., 0]
        pt_l = q[..., 1] - tb
        pt_r = q[..., 2] - tb
        ps_l = pt_l - q[..., 3]
        ps_r = pt_r - q[..., 4]
        return tb, pt_l, pt_r, ps_l, ps_r

    def points(self, q) -> dict[str, np.ndarray]:
        """Hip-relative positions [m] of the knees, ankles, toes, heels and torso top.

        Parameters
        ----------
        q : array_like, shape (5,) or (k, 5)

        Returns
        -------
        dict of str to ndarray, each of shape (2,) or (k, 2)
            Keys ``knee_l, knee_r, ankle_l, ankle_r, toe_l, toe_r, heel_l, heel_r, head``.
            Toes and heels are on the sole of a foot held parallel to the ground.
        """
        q = check_vector(q, "q", 5, batch=True)
        p = self.params
        tb, pt_l, pt_r, ps_l, ps_r = self._angles(q)

        def e(phi):
            return np.stack([np.sin(phi), -np.cos(phi)], axis=-1)

        out = {}
        for side, pt, ps in (("l", pt_l, ps_l), ("r", pt_r, ps_r)):
            knee = p.l_thigh * e(pt)
            ankle = knee + p.l_shank * e(ps)
            sole = ankle + np.array([0.0, -p.ankle_height])
            out[f"knee_{side}"] = knee
            out[f"ankle_{side}"] = ankle
            out[f"toe_{side}"] = sole + np.array([p.foot_toe, 0.0])
            out[f"heel_{side}"] = sole + np.array([-p.foot_heel, 0.0])
        out["head"] = p.l_body * np.stack([np.sin(tb), np.cos(tb)], axis=-1)
        return out

    def ankle_positions(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Hip-relative ankle positions ``(p_l, p_r)`` [m] of eq. (4), (15).

        Parameters
        ----------
        q : array_like, shape (5,) or (k, 5)

        Returns
        -------
        p_l, p_r : ndarray, shape (2,) or (k, 2)
        """
        q = check_vector(q, "q", 5, batch=True)
        p = self.params
        _, pt_l, pt_r, ps_l, ps_r = self._angles(q)
        p_l = np.stack(
            [
                p.l_thigh * np.sin(pt_l) + p.l_shank * np.sin(ps_l),
                -p.l_thigh * np.cos(pt_l) - p.l_shank * np.cos(ps_l),
            ],
            axis=-1,
        )
        p_r = np.stack(
            [
                p.l_thigh * np.sin(pt_r) + p.l_shank * np.sin(ps_r),
                -p.l_thigh * np.cos(pt_r) - p.l_shank * np.cos(ps_r),
            ],
            axis=-1,
        )
        return p_l, p_r

    def ankle_jacobians(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians d p_l / dq, d p_r / dq of the hip-relative ankles, each (2, 5) or (k, 2, 5)."""
        q = check_vector(q, "q", 5, batch=True)
        p = self.params
        _, pt_l, pt_r, ps_l, ps_r = self._angles(q)
        shape = q.shape[:-1] + (2, 5)
        out = []
        for side, pt, ps in (("l", pt_l, ps_l), ("r", pt_r, ps_r)):
            # d phi_thigh / dq = (-1, hip_i), d phi_shank / dq = (-1, hip_i, -knee_i)
            ih, ik = (1, 3) if side == "l" else (2, 4)
            dt = np.stack([p.l_thigh * np.cos(pt), p.l_thigh * np.sin(pt)], axis=-1)
            ds = np.stack([p.l_shank * np.cos(ps), p.l_shank * np.sin(ps)], axis=-1)
            J = np.zeros(shape)
            J[..., :, 0] = -(dt + ds)
            J[..., :, ih] = dt + ds
            J[..., :, ik] = -ds
            out.append(J)
        return out[0], out[1]

    def com_position(self, q) -> np.ndarray:
        """Hip-relative centre of mass [m], shape (2,) or (k, 2)."""
        q = check_vector(q, "q", 5, batch=True)
        p = self.params
        tb, pt_l, pt_r, ps_l, ps_r = self._angles(q)

        def e(phi):
            return np.stack([np.sin(phi), -np.cos(phi)], axis=-1)

        acc = p.m_body * p.c_body * p.l_body * np.stack([np.sin(tb), np.cos(tb)], axis=-1)
        for pt, ps in ((pt_l, ps_l), (pt_r, ps_r)):
            acc = acc + p.m_thigh * p.c_thigh * p.l_thigh * e(pt)
            acc = acc + p.m_shank * (p.l_thigh * e(pt) + p.c_shank * p.l_shank * e(ps))
        return acc / self.total_mass

    def com_jacobian(self, q) -> np.ndarray:
        """Jacobian of the hip-relative centre of mass, (2, 5) or (k, 2, 5)."""
        q = check_vector(q, "q", 5, batch=True)
        p = self.params
        tb, pt_l, pt_r, ps_l, ps_r = self._angles(q)
        m = self.total_mass
        J = np.zeros(q.shape[:-1] + (2, 5))
        db = p.m_body * p.c_body * p.l_body * np.stack([np.cos(tb), -np.sin(tb)], axis=-1)
        J[..., :, 0] += db / m
        for ih, ik, pt, ps in ((1, 3, pt_l, ps_l), (2, 4, pt_r, ps_r)):
            at = (p.m_thigh * p.c_thigh + p.m_shank) * p.l_thigh / m
            as_ = p.m_shank * p.c_shank * p.l_shank / m
            dt = at * np.stack([np.cos(pt), np.sin(pt)], axis=-1)
            ds = as_ * np.stack([np.cos(ps), np.sin(ps)], axis=-1)
            J[..., :, 0] -= dt + ds
            J[..., :, ih] += dt + ds
            J[..., :, ik] -= ds
        return J

    def mode_of(self, q, tol: float = 0.0) -> str | None:
        """Mode rule (4) at one posture: "L" if the left ankle is lower, "R" if higher.

        Returns None when the ankle heights differ by no more than ``tol`` (a double-support
        posture, e.g. on S_LR); such a waypoint carries its mode explicitly.
        """
        p_l, p_r = self.ankle_positions(q)
        d = p_l[1] - p_r[1]
        if d < -tol:
            return "L"
        if d > tol:
            return "R"
        return None

    def mode_rule(self, q_k, q_k1) -> str | None:
        """Mode of an edge by eq. (4): L if p_ly(q_k) < p_ry(q_k) and p_ly(q_k1) <= p_ry(q_k1).

        Returns "L", "R", or None if the pair is uncontrollable (neither condition holds).
        """
        l0, r0 = self.ankle_positions(q_k)
        l1, r1 = self.ankle_positions(q_k1)
        if l0[1] < r0[1] and l1[1] <= r1[1]:
            return "L"
        if l0[1] > r0[1] and l1[1] >= r1[1]:
            return "R"
        return None

    def stance_ankle(self, q, mode) -> np.ndarray:
        """Hip-relative position of the stance ankle in ``mode``."""
        p_l, p_r = self.ankle_positions(q)
        return p_l if check_mode(mode) == "L" else p_r

    def swing_ankle_height(self, q, mode) -> np.ndarray:
        """Height of the swing ankle above the stance ankle [m] (0 at touchdown)."""
        p_l, p_r = self.ankle_positions(q)
        if check_mode(mode) == "L":
            return p_r[..., 1] - p_l[..., 1]
        return p_l[..., 1] - p_r[..., 1]

    def world_points(self, q, mode, stance_x: float = 0.0) -> dict[str, np.ndarray]:
        """Positions in the world frame with the stance ankle at (stance_x, ankle_height)."""
        pts = self.points(q)
        st = self.stance_ankle(q, mode)
        origin = np.array([stance_x, self.params.ankle_height]) - st
        out = {k: v + origin for k, v in pts.items()}
        out["hip"] = np.broadcast_to(origin, st.shape).copy()
        return out

    # ------------------------------------------------------------------ dynamics (single)
    def _mm(self, mode) -> _ModeModel:
        return self._modes[check_mode(mode)]

    def B(self, mode) -> np.ndarray:
        """Input matrix B_I (5, 5): generalised force on q from u_I.

        ``u_I`` is u without the swing ankle: (tau_hip_l, tau_hip_r, tau_knee_l, tau_knee_r,
        tau_ankle_stance).
        """
        return self._mm(mode).B.copy()

    def input_indices(self, mode) -> np.ndarray:
        """Indices of u_I in the 6-vector u (the swing ankle is left out)."""
        return self._mm(mode).u_index.copy()

    def mass_matrix(self, q, mode) -> np.ndarray:
        """Mass matrix M_I(q) (5, 5) in the paper's coordinates [kg m^2]."""
        mm = self._mm(mode)
        q = check_vector(q, "q", 5)
        M = pin.crba(mm.model, mm.data, mm.T @ q)
        M = np.triu(M) + np.triu(M, 1).T
        return mm.T.T @ M @ mm.T

    def bias(self, q, qd, mode) -> np.ndarray:
        """h_I(q, q̇) = Coriolis/centrifugal + gravity (5,) [N m], so that M q̈ + h = B u_I."""
        mm = self._mm(mode)
        q = check_vector(q, "q", 5)
        qd = check_vector(qd, "qd", 5)
        return mm.T.T @ pin.nonLinearEffects(mm.model, mm.data, mm.T @ q, mm.T @ qd)

    def F(self, q, mode) -> np.ndarray:
        """F_I(q) = M_I^-1 B_I (5, 5) of eq. (3)."""
        return np.linalg.solve(self.mass_matrix(q, mode), self._mm(mode).B)

    def G(self, q, qd, mode) -> np.ndarray:
        """G_I(q, q̇) = -M_I^-1 h_I (5,) of eq. (3)."""
        return -np.linalg.solve(self.mass_matrix(q, mode), self.bias(q, qd, mode))

    def u_full(self, u_I, mode) -> np.ndarray:
        """Embed u_I (5,) into the 6-vector u (swing ankle torque 0)."""
        u = np.zeros(np.shape(u_I)[:-1] + (6,))
        u[..., self._mm(mode).u_index] = u_I
        return u

    def _u_I(self, u, mode) -> np.ndarray:
        u = check_vector(u, "u", (5, 6))
        return u if u.shape[-1] == 5 else u[self._mm(mode).u_index]

    def forward_dynamics(self, q, qd, u, mode) -> np.ndarray:
        """q̈ = F_I(q) u_I + G_I(q, q̇) (eq. 3), via Pinocchio's ABA.

        Parameters
        ----------
        q, qd : array_like (5,)
        u : array_like (6,) or (5,)
            Full input (the swing-ankle entry has no effect: the foot is massless) or u_I.
        mode : {"L", "R"}
        """
        mm = self._mm(mode)
        q = check_vector(q, "q", 5)
        qd = check_vector(qd, "qd", 5)
        u = check_vector(u, "u", (5, 6))
        tau = mm.P_fd @ u if u.shape[0] == 6 else mm.Tinv.T @ (mm.B @ u)
        return mm.Tinv @ pin.aba(mm.model, mm.data, mm.T @ q, mm.T @ qd, tau)

    def inverse_dynamics(self, q, qd, v, mode) -> np.ndarray:
        """The input of eq. (5) that gives q̈ = v: u_I = B_I^-1 (M_I v + h_I), via RNEA.

        Returns
        -------
        ndarray (6,)
            Full input u with the swing-ankle torque 0 [N m].
        """
        mm = self._mm(mode)
        q = check_vector(q, "q", 5)
        qd = check_vector(qd, "qd", 5)
        v = check_vector(v, "v", 5)
        return mm.P_id @ pin.rnea(mm.model, mm.data, mm.T @ q, mm.T @ qd, mm.T @ v)

    def kinetic_energy(self, q, qd, mode) -> float:
        """Kinetic energy ½ q̇ᵀ M_I q̇ [J] (stance foot fixed)."""
        qd = check_vector(qd, "qd", 5)
        return 0.5 * float(qd @ self.mass_matrix(q, mode) @ qd)

    def potential_energy(self, q, mode) -> float:
        """Potential energy [J] with the stance ankle at height ``ankle_height``."""
        q = check_vector(q, "q", 5)
        y = self.params.ankle_height + self.com_position(q)[1] - self.stance_ankle(q, mode)[1]
        return self.total_mass * self.params.gravity * float(y)

    def total_energy(self, q, qd, mode) -> float:
        """Kinetic plus potential energy [J]."""
        return self.kinetic_energy(q, qd, mode) + self.potential_energy(q, mode)

    def ground_reaction(self, q, qd, qdd, mode) -> GroundReaction:
        """Stance-foot force and centre of pressure for a motion (q, q̇, q̈) in ``mode``.

        The force follows from the total momentum rate, F = m (a_com - g); the torque balance
        of the massless stance foot gives the centre of pressure
        ``d = -(tau_ankle + ankle_height * F_x) / N`` forward of the ankle (NaN if N = 0).
        """
        mm = self._mm(mode)
        q = check_vector(q, "q", 5)
        qd = check_vector(qd, "qd", 5)
        qdd = check_vector(qdd, "qdd", 5)
        pin.centerOfMass(mm.model, mm.data, mm.T @ q, mm.T @ qd, mm.T @ qdd)
        a = mm.data.acom[0][:2]
        F = self.total_mass * (a + np.array([0.0, self.params.gravity]))
        tau = self.inverse_dynamics(q, qd, qdd, mode)[_ANKLE[_STANCE[mode]]]
        cop = -(tau + self.params.ankle_height * F[0]) / F[1] if F[1] != 0 else float("nan")
        return GroundReaction(force=F, cop=float(cop), ankle_torque=float(tau))

    # ------------------------------------------------------------------ impacts
    def floating_velocity(self, q, qd, mode) -> np.ndarray:
        """Floating-base velocity (q̇, ẋ_hip, ẏ_hip) (7,) with the stance ankle fixed."""
        q = check_vector(q, "q", 5)
        qd = check_vector(qd, "qd", 5)
        J_l, J_r = self.ankle_jacobians(q)
        J = J_l if check_mode(mode) == "L" else J_r
        return np.concatenate([qd, -J @ qd])

    def floating_mass_matrix(self, q) -> np.ndarray:
        """Mass matrix D_e(q) (7, 7) of the floating model in (q, x_hip, y_hip)."""
        fm = self._float
        q = check_vector(q, "q", 5)
        qe = fm.T @ np.concatenate([q, [0.0, 0.0]])
        D = pin.crba(fm.model, fm.data, qe)
        D = np.triu(D) + np.triu(D, 1).T
        return fm.T.T @ D @ fm.T

    def _floating_ankle_jacobian(self, q, side: str) -> np.ndarray:
        """E(q) (2, 7): Jacobian of the world ankle position in (q, x_hip, y_hip)."""
        J_l, J_r = self.ankle_jacobians(q)
        J = J_l if side == "l" else J_r
        return np.hstack([J, np.eye(2)])

    def impact(self, q, qd_minus, kind) -> ImpactResult:
        """Rigid, perfectly inelastic strike of the swing foot (H_LR or H_RL).

        Solves ``D_e (qe⁺ - qe⁻) = Eᵀ Λ``, ``E qe⁺ = 0`` with E the Jacobian of the landing
        ankle, using Pinocchio's impulse dynamics on the floating model.

        Parameters
        ----------
        q : array_like (5,)
            Posture at impact (normally on S_LR / S_RL).
        qd_minus : array_like (5,)
            Pre-impact joint velocity [rad/s].
        kind : {"LR", "RL"}
            "LR": mode L ends, the right foot lands.

        Returns
        -------
        ImpactResult
        """
        kind = check_impact(kind, "kind")
        q = check_vector(q, "q", 5)
        qd_minus = check_vector(qd_minus, "qd_minus", 5)
        old, new = IMPACTS[kind]
        fm = self._float
        qe_minus = self.floating_velocity(q, qd_minus, old)
        E = self._floating_ankle_jacobian(q, _STANCE[new])
        qe_pin = fm.T @ np.concatenate([q, [0.0, 0.0]])
        # Pinocchio coordinates: v_pin = T v, constraint E v = E T^-1 v_pin.
        E_pin = E @ fm.Tinv
        v_after = pin.impulseDynamics(fm.model, fm.data, qe_pin, fm.T @ qe_minus, E_pin, 0.0, 0.0)
        qe_plus = fm.Tinv @ v_after
        impulse = np.array(fm.data.impulse_c, dtype=float).copy()
        # H = first five rows of the linear map qd_minus -> qe_plus
        H = self._impact_map(q, kind)
        E_old = self._floating_ankle_jacobian(q, _STANCE[old])
        return ImpactResult(
            qd_plus=qe_plus[:5].copy(),
            impulse=impulse,
            new_mode=new,
            lifting_ankle_velocity=E_old @ qe_plus,
            H=H,
        )

    def _impact_map(self, q, kind) -> np.ndarray:
        """H (5, 5) from the KKT system of the impact, in closed linear form."""
        old, new = IMPACTS[kind]
        D = self.floating_mass_matrix(q)
        E = self._floating_ankle_jacobian(q, _STANCE[new])
        J_l, J_r = self.ankle_jacobians(q)
        Jst = J_l if old == "L" else J_r
        S = np.vstack([np.eye(5), -Jst])  # qe_minus = S qd_minus
        K = np.block([[D, -E.T], [E, np.zeros((2, 2))]])
        rhs = np.vstack([D @ S, np.zeros((2, 5))])
        return np.linalg.solve(K, rhs)[:5]

    def angular_momentum(self, q, qe, point) -> float:
        """Angular momentum about a world point, for a floating velocity qe (7,) [kg m^2/s].

        The hip is at the world origin; ``point`` is hip-relative.
        """
        fm = self._float
        q = check_vector(q, "q", 5)
        qe = check_vector(qe, "qe", 7)
        qp = fm.T @ np.concatenate([q, [0.0, 0.0]])
        vp = fm.T @ qe
        pin.forwardKinematics(fm.model, fm.data, qp, vp)
        total = 0.0
        for jid in range(1, fm.model.njoints):
            oMi = fm.data.oMi[jid]
            inertia = fm.model.inertias[jid]
            v_local = fm.data.v[jid]
            h_local = inertia * v_local  # spatial momentum in the joint frame
            h_world = oMi.act(h_local)  # about the world origin
            # Shift the moment to the point: L_p = L_o - p x f
            f = h_world.linear
            L = h_world.angular[2] - (point[0] * f[1] - point[1] * f[0])
            total += L
        return float(total)

    # ------------------------------------------------------------------ dynamics (batched)
    def mass_matrix_batch(self, q, mode) -> np.ndarray:
        """M_I(q) for many postures: q (k, 5) -> (k, 5, 5). Mode R by the mirror C."""
        from gbmpc import kernels

        q = np.atleast_2d(check_vector(q, "q", 5, batch=True))
        if check_mode(mode) == "L":
            return kernels.mass_matrix_L(self, q)
        return kernels.mass_matrix_L(self, mirror(q))[:, [0, 2, 1, 4, 3]][:, :, [0, 2, 1, 4, 3]]

    def bias_batch(self, q, qd, mode) -> np.ndarray:
        """h_I(q, q̇) for many states: (k, 5), (k, 5) -> (k, 5). Mode R by the mirror C."""
        from gbmpc import kernels

        q = np.atleast_2d(check_vector(q, "q", 5, batch=True))
        qd = np.atleast_2d(check_vector(qd, "qd", 5, batch=True))
        if q.shape != qd.shape:
            raise ValueError(f"q and qd must have the same shape, got {q.shape} and {qd.shape}")
        if check_mode(mode) == "L":
            return kernels.bias_L(self, q, qd)
        return mirror(kernels.bias_L(self, mirror(q), mirror(qd)))

    def inverse_dynamics_batch(self, q, qd, v, mode) -> np.ndarray:
        """Eq. (5) for many states: (k, 5) each -> u (k, 6), swing-ankle torque 0."""
        v = np.atleast_2d(check_vector(v, "v", 5, batch=True))
        if np.shape(np.atleast_2d(q)) != v.shape:
            raise ValueError(f"v must have the shape of q {np.shape(q)}, got {v.shape}")
        M = self.mass_matrix_batch(q, mode)
        h = self.bias_batch(q, qd, mode)
        gen = np.einsum("kij,kj->ki", M, v) + h
        mm = self._mm(mode)
        u = np.zeros(gen.shape[:-1] + (6,))
        u[:, mm.u_index] = gen @ mm.Binv.T
        return u

    def _chain_terms(self, q, qd, qdd):
        """Angles, rates and accelerations of the four leg links and the torso (batched)."""
        tb, pt_l, pt_r, ps_l, ps_r = self._angles(q)
        _, dt_l, dt_r, ds_l, ds_r = self._angles(qd)
        _, at_l, at_r, as_l, as_r = self._angles(qdd)
        return (
            (tb, qd[..., 0], qdd[..., 0]),
            {
                "l": ((pt_l, dt_l, at_l), (ps_l, ds_l, as_l)),
                "r": ((pt_r, dt_r, at_r), (ps_r, ds_r, as_r)),
            },
        )

    @staticmethod
    def _e_acc(phi, dphi, ddphi):
        """d²/dt² of e(phi) = (sin phi, -cos phi)."""
        c, s = np.cos(phi), np.sin(phi)
        return np.stack([c * ddphi - s * dphi**2, s * ddphi + c * dphi**2], axis=-1)

    def com_acceleration_batch(self, q, qd, qdd, mode) -> np.ndarray:
        """World acceleration of the centre of mass [m/s^2] with the stance foot fixed, (k, 2)."""
        q = np.atleast_2d(check_vector(q, "q", 5, batch=True))
        qd = np.atleast_2d(check_vector(qd, "qd", 5, batch=True))
        qdd = np.atleast_2d(check_vector(qdd, "qdd", 5, batch=True))
        p = self.params
        (tb, db, ab), legs = self._chain_terms(q, qd, qdd)
        # torso com: c l (sin tb, cos tb) -> acceleration
        c, s = np.cos(tb), np.sin(tb)
        acc = (
            p.m_body
            * p.c_body
            * p.l_body
            * np.stack([c * ab - s * db**2, -s * ab - c * db**2], axis=-1)
        )
        ankle_acc = {}
        for side, (th, sh) in legs.items():
            et, es = self._e_acc(*th), self._e_acc(*sh)
            acc = acc + (p.m_thigh * p.c_thigh + p.m_shank) * p.l_thigh * et
            acc = acc + p.m_shank * p.c_shank * p.l_shank * es
            ankle_acc[side] = p.l_thigh * et + p.l_shank * es
        return acc / self.total_mass - ankle_acc[_STANCE[check_mode(mode)]]

    def ground_reaction_batch(self, q, qd, qdd, mode) -> dict[str, np.ndarray]:
        """Batched :meth:`ground_reaction`.

        Returns a dict with ``force`` (k, 2), ``cop`` (k,) and ``ankle_torque`` (k,).
        """
        a = self.com_acceleration_batch(q, qd, qdd, mode)
        F = self.total_mass * (a + np.array([0.0, self.params.gravity]))
        tau = self.inverse_dynamics_batch(q, qd, qdd, mode)[:, _ANKLE[_STANCE[mode]]]
        with np.errstate(divide="ignore", invalid="ignore"):
            cop = np.where(
                F[:, 1] != 0, -(tau + self.params.ankle_height * F[:, 0]) / F[:, 1], np.nan
            )
        return {"force": F, "cop": cop, "ankle_torque": tau}
