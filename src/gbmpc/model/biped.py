"""The biped: Pinocchio stance and floating models, kinematics, dynamics, impacts, contact."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from gbmpc.model import kernels, kinematics
from gbmpc.model.conventions import (
    _ANKLE,
    _STANCE,
    _SWING,
    IMPACTS,
    MIRROR_INDEX,
    MODES,
    mirror,
)
from gbmpc.model.params import BipedParams
from gbmpc.model.results import GroundReaction, ImpactResult
from gbmpc.model.validation import check_impact, check_mode, check_vector

__all__ = ["Biped", "StanceModel"]


@dataclass
class StanceModel:
    """Pinocchio model of one stance mode, with the coordinate map to the paper's q.

    Public per-mode model of :meth:`Biped.stance_model` (Pinocchio's Model/Data split:
    ``data`` is the biped's own workspace; a caller that keeps state between calls, such as a
    real-time law or an integrator, takes its own with :meth:`create_data`).

    Attributes
    ----------
    model : pinocchio.Model
        Fixed-base tree rooted at the stance ankle (5 joints), or the floating model (7).
    data : pinocchio.Data
        The biped's workspace for ``model``.
    T, Tinv : ndarray (n, n)
        ``q_pin = T q`` and its inverse.
    B, Binv : ndarray (5, 5)
        Generalised force on q from the 5 active inputs u_I, and its inverse.
    u_index : ndarray (5,)
        Indices of u_I in the 6-vector u.
    """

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

    def create_data(self) -> pin.Data:
        """A fresh Pinocchio workspace for :attr:`model`."""
        return self.model.createData()


#: Former private name of :class:`StanceModel`.
_ModeModel = StanceModel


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
        self._param_vector = None  # kernels.param_vector(params), on first use
        self._float = self._build_floating()
        self.total_mass = self.params.total_mass
        # per mode: (swing-ankle joint, its offset, hip, knee_l, knee_r) for stance_heights
        self._height_joints = {}
        for m, mm in self._modes.items():
            j_sw, M_sw = mm.frames[f"ankle_{_SWING[m]}"]
            self._height_joints[m] = (
                j_sw,
                np.array(M_sw.translation),
                mm.frames["hip"][0],
                mm.frames["knee_l"][0],
                mm.frames["knee_r"][0],
            )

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

    def _build_stance(self, mode: str) -> StanceModel:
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
        return StanceModel(
            model=model,
            data=model.createData(),
            T=T,
            Tinv=np.linalg.inv(T),
            B=B,
            Binv=np.linalg.inv(B),
            u_index=u_index,
            frames=frames,
        )

    def _build_floating(self) -> StanceModel:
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
        return StanceModel(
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
        return kinematics.points(self.params, check_vector(q, "q", 5, batch=True))

    def ankle_positions(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Hip-relative ankle positions ``(p_l, p_r)`` [m] of eq. (4), (15).

        Parameters
        ----------
        q : array_like, shape (5,) or (k, 5)

        Returns
        -------
        p_l, p_r : ndarray, shape (2,) or (k, 2)
        """
        return kinematics.ankle_positions(self.params, check_vector(q, "q", 5, batch=True))

    def ankle_jacobians(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians d p_l / dq, d p_r / dq of the hip-relative ankles, each (2, 5) or (k, 2, 5)."""
        return kinematics.ankle_jacobians(self.params, check_vector(q, "q", 5, batch=True))

    def com_position(self, q) -> np.ndarray:
        """Hip-relative centre of mass [m], shape (2,) or (k, 2)."""
        return kinematics.com_position(self.params, check_vector(q, "q", 5, batch=True))

    def com_jacobian(self, q) -> np.ndarray:
        """Jacobian of the hip-relative centre of mass, (2, 5) or (k, 2, 5)."""
        return kinematics.com_jacobian(self.params, check_vector(q, "q", 5, batch=True))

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

    def stance_heights(self, q, mode, data: pin.Data | None = None) -> np.ndarray:
        """Heights above the ground [m] of (swing sole, hip, knee_l, knee_r) in ``mode``.

        Pinocchio forward kinematics of the stance model (rooted at the stance ankle, which is
        ``ankle_height`` above the ground), so the swing sole's height is the swing ankle's
        height above the stance ankle (the soles are flat).  One state, q (5,) [rad]; shape
        (4,).  ``data``: a workspace of ``stance_model(mode).create_data()`` (default the
        biped's own); q is not validated (the simulator's hot path).
        """
        mm = self._modes[mode]
        data = mm.data if data is None else data
        pin.forwardKinematics(mm.model, data, mm.T @ q)
        oMi = data.oMi
        j_sw, p_sw, j_h, j_kl, j_kr = self._height_joints[mode]
        out = np.empty(4)
        out[0] = oMi[j_sw].act(p_sw)[1] - self.params.ankle_height
        out[1] = oMi[j_h].translation[1]
        out[2] = oMi[j_kl].translation[1]
        out[3] = oMi[j_kr].translation[1]
        return out

    def world_points(self, q, mode, stance_x: float = 0.0) -> dict[str, np.ndarray]:
        """Positions in the world frame with the stance ankle at (stance_x, ankle_height)."""
        pts = self.points(q)
        st = self.stance_ankle(q, mode)
        origin = np.array([stance_x, self.params.ankle_height]) - st
        out = {k: v + origin for k, v in pts.items()}
        out["hip"] = np.broadcast_to(origin, st.shape).copy()
        return out

    # ------------------------------------------------------------------ dynamics (single)
    def stance_model(self, mode) -> StanceModel:
        """The Pinocchio model of stance mode ``mode`` ("L" or "R") and its map to q."""
        return self._modes[check_mode(mode)]

    def _mm(self, mode) -> StanceModel:
        return self.stance_model(mode)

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
        mm = self._mm(mode)  # rooted at the stance ankle, ankle_height above the ground
        return float(pin.computePotentialEnergy(mm.model, mm.data, mm.T @ q))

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
        J = self._floating_ankle_jacobian(q, _STANCE[check_mode(mode)])[:, :5]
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
        """E(q) (2, 7): Jacobian of the world ankle position in (q, x_hip, y_hip).

        Pinocchio's frame Jacobian of the ankle on the floating model (world-aligned), mapped
        to the paper's coordinates by ``v_pin = T v``.
        """
        fm = self._float
        qe = fm.T @ np.concatenate([q, [0.0, 0.0]])
        pin.computeJointJacobians(fm.model, fm.data, qe)
        return self._ankle_rows(fm.data, side)

    def _ankle_rows(self, data: pin.Data, side: str) -> np.ndarray:
        """E (2, 7) of the ``side`` ankle from ``data`` after ``computeJointJacobians``.

        The joint Jacobian shifted to the ankle point (world-aligned axes): the rows x, y of
        ``v_p = v_o + ω × r``, written out (``np.cross`` costs ~30 µs here), in the paper's
        coordinates by ``v_pin = T v``.
        """
        fm = self._float
        j, M = fm.frames[f"ankle_{side}"]
        J6 = pin.getJointJacobian(fm.model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        r = data.oMi[j].rotation @ M.translation  # joint origin -> ankle, world axes
        Jxy = np.vstack([J6[0] + J6[4] * r[2] - J6[5] * r[1], J6[1] + J6[5] * r[0] - J6[3] * r[2]])
        return Jxy @ fm.T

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

    def floating_data(self) -> pin.Data:
        """A fresh Pinocchio workspace of the floating model (for :meth:`post_impact_velocity`)."""
        return self._float.create_data()

    def post_impact_velocity(self, q, qd_minus, kind: str, data: pin.Data | None = None):
        """``q̇⁺`` (5,) of :meth:`impact` alone, for float (5,) arrays, not validated.

        The same impulse dynamics (Pinocchio's ``impulseDynamics`` on the floating model) with
        one joint-Jacobian pass for both ankles, none of the other results: for callers that
        checked their inputs (~tens of µs; the controller's landing torque uses a compiled
        closed form that a test holds to this).  ``data``: the caller's own workspace
        (:meth:`floating_data`), else the biped's.
        """
        fm = self._float
        data = fm.data if data is None else data
        old, new = IMPACTS[kind]
        qe = fm.T @ np.concatenate([q, [0.0, 0.0]])
        pin.computeJointJacobians(fm.model, data, qe)
        E_old, E_new = self._ankle_rows(data, _STANCE[old]), self._ankle_rows(data, _STANCE[new])
        qe_minus = np.concatenate([qd_minus, -E_old[:, :5] @ qd_minus])
        E_pin = E_new @ fm.Tinv
        v_after = pin.impulseDynamics(fm.model, data, qe, fm.T @ qe_minus, E_pin, 0.0, 0.0)
        return (fm.Tinv @ v_after)[:5]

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
        hg = pin.computeCentroidalMomentum(fm.model, fm.data, qp, vp)  # about the CoM
        c = fm.data.com[0]
        f = hg.linear  # m v_com
        # L_p = L_com + (c - p) × m v_com
        return float(hg.angular[2] + (c[0] - point[0]) * f[1] - (c[1] - point[1]) * f[0])

    # ------------------------------------------------------------------ dynamics (batched)
    def mass_matrix_batch(self, q, mode) -> np.ndarray:
        """M_I(q) for many postures: q (k, 5) -> (k, 5, 5). Mode R by the mirror C."""

        q = np.atleast_2d(check_vector(q, "q", 5, batch=True))
        if check_mode(mode) == "L":
            return kernels.mass_matrix_L(self.params, q)
        idx = list(MIRROR_INDEX)
        return kernels.mass_matrix_L(self.params, mirror(q))[:, idx][:, :, idx]

    def bias_batch(self, q, qd, mode) -> np.ndarray:
        """h_I(q, q̇) for many states: (k, 5), (k, 5) -> (k, 5). Mode R by the mirror C."""

        q = np.atleast_2d(check_vector(q, "q", 5, batch=True))
        qd = np.atleast_2d(check_vector(qd, "qd", 5, batch=True))
        if q.shape != qd.shape:
            raise ValueError(f"q and qd must have the same shape, got {q.shape} and {qd.shape}")
        if check_mode(mode) == "L":
            return kernels.bias_L(self.params, q, qd)
        return mirror(kernels.bias_L(self.params, mirror(q), mirror(qd)))

    def inverse_dynamics_batch(self, q, qd, v, mode) -> np.ndarray:
        """Eq. (5) for many states: (k, 5) each -> u (k, 6), swing-ankle torque 0."""
        v = np.atleast_2d(check_vector(v, "v", 5, batch=True))
        if np.shape(np.atleast_2d(q)) != v.shape:
            raise ValueError(f"v must have the shape of q {np.shape(q)}, got {v.shape}")
        q = np.atleast_2d(check_vector(q, "q", 5, batch=True))
        mode = check_mode(mode)
        qd = np.atleast_2d(check_vector(qd, "qd", 5, batch=True))
        if q.shape != qd.shape:
            raise ValueError(f"q and qd must have the same shape, got {q.shape} and {qd.shape}")
        return self._inverse_dynamics(q, qd, v, mode)

    def _inverse_dynamics(self, q, qd, v, mode: str) -> np.ndarray:
        """Eq. (5) on checked float (k, 5) arrays: M_I v + h_I (mode R by the mirror C) -> u."""
        pv = self._param_vector
        if pv is None:
            pv = self._param_vector = kernels.param_vector(self.params)
        if mode == "L":
            M, h = kernels.stance_terms_L(pv, q, qd)
        else:
            idx = list(MIRROR_INDEX)
            M, h = kernels.stance_terms_L(pv, q[:, idx], qd[:, idx])
            M, h = M[:, idx][:, :, idx], h[:, idx]
        gen = np.einsum("kij,kj->ki", M, v) + h
        mm = self._mm(mode)
        u = np.zeros(gen.shape[:-1] + (6,))
        u[:, mm.u_index] = gen @ mm.Binv.T
        return u

    def stance_batch(self, q, qd, v, mode: str) -> tuple[np.ndarray, np.ndarray]:
        """u (k, 6) of eq. (5) and the CoM acceleration (k, 2) for many states, unvalidated.

        The same quantities as :meth:`inverse_dynamics_batch` and
        :meth:`com_acceleration_batch` for float (k, 5) arrays and ``mode`` "L" or "R",
        without the input checks (the measured-state planner calls it at run time).
        """
        return self._inverse_dynamics(q, qd, v, mode), kinematics.com_acceleration(
            self.params, q, qd, v, mode
        )

    def com_acceleration_batch(self, q, qd, qdd, mode) -> np.ndarray:
        """World acceleration of the centre of mass [m/s^2] with the stance foot fixed, (k, 2)."""
        q = np.atleast_2d(check_vector(q, "q", 5, batch=True))
        qd = np.atleast_2d(check_vector(qd, "qd", 5, batch=True))
        qdd = np.atleast_2d(check_vector(qdd, "qdd", 5, batch=True))
        return kinematics.com_acceleration(self.params, q, qd, qdd, check_mode(mode))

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
