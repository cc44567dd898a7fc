"""An independent physics check of the model with MuJoCo (real rigid contact).

The biped of :mod:`gbmpc.model` is rebuilt as an MJCF model and simulated by MuJoCo, which
knows nothing of our equations: it has its own rigid-body algorithms and its own contact
solver. Two things are checked.

1. **Dynamics.** With the stance foot welded to the ground (``fixed_stance=True``) MuJoCo's
   joint-space mass matrix (``mj_fullM``) and bias (``qfrc_bias``), mapped to the paper's
   coordinates, agree with :meth:`Biped.mass_matrix` and :meth:`Biped.bias`
   (:func:`compare_dynamics`).
2. **Contact.** The free robot stands on one flat foot on a plane with Coulomb friction and is
   driven by our inverse-dynamics torques; MuJoCo's contact force and centre of pressure are
   compared with :meth:`Biped.ground_reaction`, and whether the foot stays flat and does not
   slip is measured (:func:`validate_contact`). When our model's centre of pressure leaves the
   foot, MuJoCo's foot tips: the flat-foot assumption of the paper is not free.

Coordinate map (model.md: our x forward, y up, angles counter-clockwise about z out of the
page). MuJoCo is z-up, so our plane (x, y) is MuJoCo's (x, z) and our y is MuJoCo's z.
Our out-of-plane axis z = x × y maps to x × z = −y in MuJoCo, so every hinge has axis
``0 -1 0``: a positive MuJoCo hinge angle is a counter-clockwise rotation in our plane.
With that, each hinge measures (all counter-clockwise):

* free robot: root ``slide x``, ``slide z`` at the hip, hinge ``torso`` = −θ_body; hinge
  ``hip_i`` = θ_hip_i (thigh relative to torso), ``knee_i`` = −θ_knee_i (shank relative to
  thigh), ``ankle_i`` = α_i = −φ_shank_i + (foot angle) (foot relative to shank);
* fixed stance (tree rooted at the stance ankle, the stance foot is the ground):
  ``ankle_st`` = φ_shank_st, ``knee_st`` = θ_knee_st, ``hip_st`` = −θ_hip_st, ``hip_sw`` =
  θ_hip_sw, ``knee_sw`` = −θ_knee_sw, ``ankle_sw`` = α_sw. The first five are the coordinates
  of our Pinocchio stance model; holding the swing foot parallel to the ground means
  α_sw = −φ_shank_sw, so ``qpos = T6 q`` with a constant 6×5 matrix (:func:`fixed_map`).

Motors act on hips, knees and ankles with gears that make ``ctrl = u`` (our 6-vector of
inputs): gear +1 on hips and ankles, −1 on knees (free robot). Link geoms (capsules) do not
collide; only the feet (boxes of length foot_heel + foot_toe, the ankle on the sole, i.e.
``ankle_height`` above the bottom face) touch the plane.

MuJoCo does not allow massless moving bodies, so each foot has a small mass ``foot_mass``
(default 1e-4 kg, 1.7e-6 of the robot's 60 kg) at the centre of its box. This is the only
physical difference from the model and explains the residual of check 1, which shrinks
proportionally with ``foot_mass``. The feet's rotational inertia (``foot_inertia``,
default 1e-4 kg m²) does not enter at all while a foot keeps its absolute angle — the stance
foot is flat, the swing foot is held level, and in the fixed-stance check the swing foot's
absolute angle is held at zero by the map T6 — so it is chosen for MuJoCo's sake: a foot of
1e-4 kg with its box's own inertia (~1e-6 kg m²) between a 100 N m ankle motor and a soft
contact makes the simulation blow up whenever the contact is incomplete. (While a foot tips,
the extra inertia costs ~1e-4 × 100 rad/s² = 0.01 N m.) The swing foot is held level by a weak
PD on its ankle (~60 rad/s on the foot's inertia, torques ~1e-3 N m).

Contact: elliptic friction cone with coefficient ``mu``, ``solref = (timeconst, 1)`` with a
stiff 1 ms time constant and ``solimp = (0.99, 0.999, 0.5 mm)``, step 0.25 ms, the
``implicitfast`` integrator. The box on the plane gives four corner contacts; MuJoCo's CoP is
the normal-force-weighted mean of their x positions, measured from the simulated ankle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gbmpc.model import Biped, BipedParams, check_mode

try:  # MuJoCo is an optional dependency (extra "mujoco").
    import mujoco
except ImportError:  # pragma: no cover - exercised only without mujoco
    mujoco = None

__all__ = [
    "FOOT_INERTIA",
    "FOOT_MASS",
    "FOOT_THICKNESS",
    "FOOT_WIDTH",
    "ContactValidation",
    "DynamicsCheck",
    "compare_dynamics",
    "cubic_reference",
    "fixed_map",
    "free_state",
    "mjcf",
    "validate_contact",
]

#: Mass given to each (in the model massless) foot [kg].
FOOT_MASS = 1e-4
#: Rotational inertia of each foot [kg m^2] (irrelevant while the foot keeps its angle).
FOOT_INERTIA = 1e-4
#: Foot box thickness (above the sole) [m] and width (out of the plane) [m].
FOOT_THICKNESS = 0.02
FOOT_WIDTH = 0.1

_SIDES = ("l", "r")
_ST = {"L": "l", "R": "r"}
_SW = {"L": "r", "R": "l"}
# Index in our q of each side's hip and knee, in u of hip, knee, ankle.
_QI = {"l": (1, 3), "r": (2, 4)}
_UI = {"l": (0, 2, 4), "r": (1, 3, 5)}


def require_mujoco():
    if mujoco is None:  # pragma: no cover
        raise ImportError("gbmpc.validate.mujoco_check needs MuJoCo: pip install 'gbmpc[mujoco]'")
    return mujoco


# ----------------------------------------------------------------------------- MJCF
def _f(x: float) -> str:
    return f"{float(x):.17g}"


def _vec(*xs) -> str:
    return " ".join(_f(x) for x in xs)


def _rod_inertial(m: float, izz: float, com_z: float) -> str:
    """Inertial of a rod along the body's z axis; our I about z is MuJoCo's I about y."""
    return (
        f'<inertial pos="{_vec(0, 0, com_z)}" mass="{_f(m)}" '
        f'diaginertia="{_vec(izz, izz, 1e-6 * izz)}"/>'
    )


def _foot_box(p: BipedParams, foot_mass: float, foot_inertia: float, name: str, mu: float) -> str:
    """Inertial and box geom of a foot whose body frame is at the ankle (sole 'ankle_height'
    below it, toe forward)."""
    L = p.foot_toe + p.foot_heel
    cx = 0.5 * (p.foot_toe - p.foot_heel)
    cz = -p.ankle_height + 0.5 * FOOT_THICKNESS
    inertia = (foot_inertia, foot_inertia, foot_inertia)
    return (
        f'<inertial pos="{_vec(cx, 0, cz)}" mass="{_f(foot_mass)}" '
        f'diaginertia="{_vec(*inertia)}"/>\n'
        f'<geom name="{name}" type="box" pos="{_vec(cx, 0, cz)}" '
        f'size="{_vec(L / 2, FOOT_WIDTH / 2, FOOT_THICKNESS / 2)}" contype="1" conaffinity="0" '
        f'friction="{_vec(mu, 0.005, 0.0001)}" rgba="0.3 0.3 0.8 1"/>'
    )


def _capsule(z0: float, z1: float, contype: int = 0, name: str = "") -> str:
    nm = f'name="{name}" ' if name else ""
    return (
        f'<geom {nm}type="capsule" fromto="{_vec(0, 0, z0, 0, 0, z1)}" size="0.02" '
        f'contype="{contype}" conaffinity="0" rgba="0.7 0.5 0.3 1"/>'
    )


def _hinge(name: str, damping: float = 0.0) -> str:
    d = f' damping="{_f(damping)}"' if damping else ""
    return f'<joint name="{name}" type="hinge" axis="0 -1 0"{d}/>'


def mjcf(
    params: BipedParams | None = None,
    mode: str = "L",
    fixed_stance: bool = False,
    *,
    foot_mass: float = FOOT_MASS,
    foot_inertia: float = FOOT_INERTIA,
    mu: float = 0.8,
    timestep: float = 2.5e-4,
    timeconst: float = 0.001,
    dampratio: float = 1.0,
    noslip_iterations: int = 0,
    solimp: tuple[float, ...] = (0.99, 0.999, 0.0005, 0.5, 2.0),
    ankle_damping: float | None = None,
    link_contact: bool = False,
) -> str:
    """MJCF text of the planar biped (see the module docstring for the coordinate map).

    Parameters
    ----------
    params : BipedParams, optional
        Physical parameters (Table I by default). Masses, centre-of-mass positions and
        inertias about the out-of-plane axis are those of ``params`` exactly.
    mode : {"L", "R"}
        Stance side: for ``fixed_stance`` the tree is rooted at this ankle; for the free robot
        the stance ankle's damping-free motor carries the weight, the swing ankle gets a tiny
        joint damping (1e-6 N m s, implicit) that stabilises its level-holding PD.
    fixed_stance : bool
        True: stance foot welded to the ground, 6 hinges (stance ankle, knee, hip, swing hip,
        knee, ankle), no contact. False: free planar robot (slide x, slide z, torso hinge and
        three hinges per leg, 9 DOFs) on a ground plane.
    foot_mass : float
        Mass of each foot [kg] (MuJoCo needs it > 0).
    foot_inertia : float
        Rotational inertia of each foot about its centre of mass [kg m²] (see the module
        docstring: it does not enter while the foot keeps its angle).
    mu : float
        Coulomb friction coefficient of foot and ground.
    timestep : float
        Integration step [s] (implicitfast integrator).
    timeconst, dampratio : float
        Contact ``solref`` (stiff: a 1 ms time constant, critically damped; MuJoCo needs
        ``timeconst >= 2 timestep``).
    noslip_iterations : int
        MuJoCo's post-solve no-slip iterations (0 = off).
    solimp : tuple of 5 floats
        Contact ``solimp`` (d0, dwidth, width [m], midpoint, power).
    ankle_damping : float or None
        Joint damping of both ankles [N m s] (free robot; None: 1e-6 on the swing ankle only).
    link_contact : bool
        Free robot: give the links (torso, thighs, shanks down to 5 cm above the ankle) collision
        geoms named ``link_*`` that touch the ground (to detect a fall), contype 2.
    """
    p = params if params is not None else BipedParams()
    mode = check_mode(mode)
    if not foot_mass > 0:
        raise ValueError(f"foot_mass must be > 0 (MuJoCo bodies need mass), got {foot_mass!r}")
    if not foot_inertia > 0:
        raise ValueError(f"foot_inertia must be > 0, got {foot_inertia!r}")
    st, sw = _ST[mode], _SW[mode]
    Ib, It, Is = p.inertia("body"), p.inertia("thigh"), p.inertia("shank")
    if ankle_damping is None:
        damp = {st: 0.0, sw: 1e-6}
    else:
        if not ankle_damping >= 0:
            raise ValueError(f"ankle_damping must be >= 0, got {ankle_damping!r}")
        damp = {"l": float(ankle_damping), "r": float(ankle_damping)}
    if len(solimp) != 5:
        raise ValueError(f"solimp must have 5 entries, got {solimp!r}")

    lc = 2 if link_contact else 0
    shank_end = -max(0.0, p.l_shank - 0.05) if link_contact else -p.l_shank

    def swing_leg(side: str, damping: float) -> str:
        return f"""
        <body name="thigh_{side}">
          {_hinge(f"hip_{side}")}
          {_rod_inertial(p.m_thigh, It, -p.c_thigh * p.l_thigh)}
          {_capsule(0, -p.l_thigh, lc, f"link_thigh_{side}" if lc else "")}
          <body name="shank_{side}" pos="{_vec(0, 0, -p.l_thigh)}">
            {_hinge(f"knee_{side}")}
            {_rod_inertial(p.m_shank, Is, -p.c_shank * p.l_shank)}
            {_capsule(0, shank_end, lc, f"link_shank_{side}" if lc else "")}
            <body name="foot_{side}" pos="{_vec(0, 0, -p.l_shank)}">
              {_hinge(f"ankle_{side}", damping)}
              <site name="ankle_{side}" pos="0 0 0"/>
              {_foot_box(p, foot_mass, foot_inertia, f"foot_{side}", mu)}
            </body>
          </body>
        </body>"""

    header = f"""<mujoco model="gbmpc_biped_{mode}{"_fixed" if fixed_stance else ""}">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(timestep)}" gravity="{_vec(0, 0, -p.gravity)}" integrator="implicitfast"
          cone="elliptic" noslip_iterations="{int(noslip_iterations)}"/>
  <default><geom solref="{_vec(timeconst, dampratio)}" solimp="{_vec(*solimp)}"/></default>
  <worldbody>"""
    if fixed_stance:
        body = f"""
    <geom name="foot_{st}" type="box" pos="{
            _vec(0.5 * (p.foot_toe - p.foot_heel), 0, 0.5 * FOOT_THICKNESS)
        }" size="{
            _vec((p.foot_toe + p.foot_heel) / 2, FOOT_WIDTH / 2, FOOT_THICKNESS / 2)
        }" contype="0" conaffinity="0"/>
    <body name="shank_{st}" pos="{_vec(0, 0, p.ankle_height)}">
      {_hinge(f"ankle_{st}")}
      <site name="ankle_{st}" pos="0 0 0"/>
      {_rod_inertial(p.m_shank, Is, (1 - p.c_shank) * p.l_shank)}
      {_capsule(0, p.l_shank)}
      <body name="thigh_{st}" pos="{_vec(0, 0, p.l_shank)}">
        {_hinge(f"knee_{st}")}
        {_rod_inertial(p.m_thigh, It, (1 - p.c_thigh) * p.l_thigh)}
        {_capsule(0, p.l_thigh)}
        <body name="torso" pos="{_vec(0, 0, p.l_thigh)}">
          {_hinge(f"hip_{st}")}
          <site name="hip" pos="0 0 0"/>
          {_rod_inertial(p.m_body, Ib, p.c_body * p.l_body)}
          {_capsule(0, p.l_body)}
          {swing_leg(sw, 0.0)}
        </body>
      </body>
    </body>
  </worldbody>"""
        # gears so that ctrl = u: generalised force on (phi_sh_st, th_k_st, -th_h_st, ...)
        gears = {
            f"hip_{st}": -1,
            f"hip_{sw}": 1,
            f"knee_{st}": 1,
            f"knee_{sw}": -1,
            f"ankle_{st}": -1,
            f"ankle_{sw}": 1,
        }
    else:
        body = f"""
    <geom name="ground" type="plane" size="50 1 0.1" contype="1" conaffinity="{1 | lc}"
          friction="{_vec(mu, 0.005, 0.0001)}"/>
    <body name="torso" pos="0 0 0">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_z" type="slide" axis="0 0 1"/>
      {_hinge("torso")}
      <site name="hip" pos="0 0 0"/>
      {_rod_inertial(p.m_body, Ib, p.c_body * p.l_body)}
      {_capsule(0, p.l_body, lc, "link_torso" if lc else "")}
      {swing_leg("l", damp["l"])}
      {swing_leg("r", damp["r"])}
    </body>
  </worldbody>"""
        gears = {f"hip_{s}": 1 for s in _SIDES}
        gears.update({f"knee_{s}": -1 for s in _SIDES})
        gears.update({f"ankle_{s}": 1 for s in _SIDES})
    order = ("hip_l", "hip_r", "knee_l", "knee_r", "ankle_l", "ankle_r")  # = our u
    acts = "\n".join(f'    <motor name="m_{j}" joint="{j}" gear="{gears[j]}"/>' for j in order)
    return f"{header}{body}\n  <actuator>\n{acts}\n  </actuator>\n</mujoco>\n"


# ----------------------------------------------------------------------------- maps
def fixed_map(mode: str) -> np.ndarray:
    """T6 (6, 5): qpos of the fixed-stance MuJoCo model = T6 q (swing foot level)."""
    st, sw = _ST[check_mode(mode)], _SW[mode]
    (hs, ks), (hw, kw) = _QI[st], _QI[sw]
    T = np.zeros((6, 5))
    T[0, 0], T[0, hs], T[0, ks] = -1.0, 1.0, -1.0  # phi_shank_st
    T[1, ks] = 1.0
    T[2, hs] = -1.0
    T[3, hw] = 1.0
    T[4, kw] = -1.0
    T[5, 0], T[5, hw], T[5, kw] = 1.0, -1.0, 1.0  # alpha_sw = -phi_shank_sw
    return T


def joint_id(m, name: str) -> int:
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)


def _fixed_index(m, mode: str) -> np.ndarray:
    st, sw = _ST[mode], _SW[mode]
    names = (f"ankle_{st}", f"knee_{st}", f"hip_{st}", f"hip_{sw}", f"knee_{sw}", f"ankle_{sw}")
    return np.array([m.jnt_dofadr[joint_id(m, n)] for n in names])


@dataclass(frozen=True)
class DynamicsCheck:
    """MuJoCo (fixed stance) against :meth:`Biped.mass_matrix`, :meth:`Biped.bias` and B.

    Attributes
    ----------
    M_mujoco, M_model : ndarray (5, 5)
        Mass matrices in our coordinates (MuJoCo's reduced with the swing foot held level).
    h_mujoco, h_model : ndarray (5,)
        Bias vectors (Coriolis/centrifugal + gravity).
    B_mujoco, B_model : ndarray (5, 5)
        Generalised force on q per unit u_I.
    M_rel_err, h_rel_err, B_err : float
        ``max|ΔM| / max|M|``, ``max|Δh| / max|h|`` and ``max|ΔB|``.
    """

    M_mujoco: np.ndarray
    M_model: np.ndarray
    h_mujoco: np.ndarray
    h_model: np.ndarray
    B_mujoco: np.ndarray
    B_model: np.ndarray
    M_rel_err: float
    h_rel_err: float
    B_err: float


def compare_dynamics(
    biped: Biped, q, qd, mode: str = "L", foot_mass: float = FOOT_MASS, model=None
) -> DynamicsCheck:
    """Compare M, h and B of MuJoCo's fixed-stance model with ours at one state.

    ``model`` may be a compiled ``mujoco.MjModel`` of ``mjcf(biped.params, mode, True)`` to
    avoid recompiling.
    """
    mj = require_mujoco()
    mode = check_mode(mode)
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    m = (
        model
        if model is not None
        else mj.MjModel.from_xml_string(mjcf(biped.params, mode, True, foot_mass=foot_mass))
    )
    d = mj.MjData(m)
    T = fixed_map(mode)
    idx = _fixed_index(m, mode)  # hinge-only model: qpos address = dof address
    d.qpos[idx] = T @ q
    d.qvel[idx] = T @ qd
    mj.mj_forward(m, d)
    Mf = np.zeros((m.nv, m.nv))
    mj.mj_fullM(m, d, Mf)
    Mf = Mf[np.ix_(idx, idx)]
    M_mj = T.T @ Mf @ T
    h_mj = T.T @ d.qfrc_bias[idx]
    # Actuation: qfrc_actuator for unit controls (u_I = hips, knees, stance ankle).
    ui = biped.input_indices(mode)
    B_mj = np.zeros((5, 5))
    for k, a in enumerate(ui):
        d.ctrl[:] = 0.0
        d.ctrl[a] = 1.0
        mj.mj_fwdActuation(m, d)
        B_mj[:, k] = T.T @ d.qfrc_actuator[idx]
    M = biped.mass_matrix(q, mode)
    h = biped.bias(q, qd, mode)
    B = biped.B(mode)
    return DynamicsCheck(
        M_mujoco=M_mj,
        M_model=M,
        h_mujoco=h_mj,
        h_model=h,
        B_mujoco=B_mj,
        B_model=B,
        M_rel_err=float(np.max(np.abs(M_mj - M)) / np.max(np.abs(M))),
        h_rel_err=float(np.max(np.abs(h_mj - h)) / np.max(np.abs(h))),
        B_err=float(np.max(np.abs(B_mj - B))),
    )


def free_state(biped: Biped, q, qd, mode: str, ankle=(0.0, None), m=None):
    """(qpos, qvel) of the free MuJoCo robot for our (q, q̇) with the stance foot flat and its
    ankle at world ``ankle = (x, z)`` (z defaults to ``ankle_height``), the swing foot level."""
    p = biped.params
    mode = check_mode(mode)
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    ax = float(ankle[0])
    az = p.ankle_height if ankle[1] is None else float(ankle[1])
    st = biped.stance_ankle(q, mode)
    qe = biped.floating_velocity(q, qd, mode)  # (qd, hip velocity)
    qpos = np.zeros(m.nq)
    qvel = np.zeros(m.nv)

    def put(name, pos, vel):
        j = joint_id(m, name)
        qpos[m.jnt_qposadr[j]] = pos
        qvel[m.jnt_dofadr[j]] = vel

    put("root_x", ax - st[0], qe[5])
    put("root_z", az - st[1], qe[6])
    put("torso", -q[0], -qd[0])
    for s in _SIDES:
        ih, ik = _QI[s]
        phi = q[ih] - q[0] - q[ik]
        dphi = qd[ih] - qd[0] - qd[ik]
        put(f"hip_{s}", q[ih], qd[ih])
        put(f"knee_{s}", -q[ik], -qd[ik])
        put(f"ankle_{s}", -phi, -dphi)
    return qpos, qvel


class FreeRobot:
    """Index bookkeeping for reading our coordinates off the free MuJoCo robot."""

    def __init__(self, m, mode: str) -> None:
        self.m, self.mode = m, mode
        self.st, self.sw = _ST[mode], _SW[mode]

        def ad(name):
            j = joint_id(m, name)
            return m.jnt_qposadr[j], m.jnt_dofadr[j]

        self.torso = ad("torso")
        self.hip = {s: ad(f"hip_{s}") for s in _SIDES}
        self.knee = {s: ad(f"knee_{s}") for s in _SIDES}
        self.ankle = {s: ad(f"ankle_{s}") for s in _SIDES}
        self.foot_geom = {
            s: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{s}") for s in _SIDES
        }
        self.foot_body = {
            s: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"foot_{s}") for s in _SIDES
        }

    def paper_state(self, d):
        """Our (q, q̇) from the MuJoCo state (θ_body from the torso's absolute angle)."""
        q = np.empty(5)
        qd = np.empty(5)
        q[0], qd[0] = -d.qpos[self.torso[0]], -d.qvel[self.torso[1]]
        for s in _SIDES:
            ih, ik = _QI[s]
            q[ih], qd[ih] = d.qpos[self.hip[s][0]], d.qvel[self.hip[s][1]]
            q[ik], qd[ik] = -d.qpos[self.knee[s][0]], -d.qvel[self.knee[s][1]]
        return q, qd

    def foot_angle(self, d, s: str):
        """Absolute counter-clockwise angle and rate of foot ``s`` (0 = flat)."""
        a = d.qpos[self.torso[0]] + d.qpos[self.hip[s][0]] + d.qpos[self.knee[s][0]]
        a += d.qpos[self.ankle[s][0]]
        w = d.qvel[self.torso[1]] + d.qvel[self.hip[s][1]] + d.qvel[self.knee[s][1]]
        w += d.qvel[self.ankle[s][1]]
        return float(a), float(w)

    def ground_force(self, d, s: str):
        """Total contact force of the ground on foot ``s`` (world x, z) and its CoP x (world)."""
        g = self.foot_geom[s]
        F = np.zeros(2)
        mom = 0.0
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 != g and c.geom2 != g:
                continue
            mujoco.mj_contactForce(self.m, d, i, f6)
            fw = c.frame.reshape(3, 3).T @ f6[:3]  # force of geom1 on geom2, world frame
            if c.geom1 == g:
                fw = -fw
            F += fw[[0, 2]]
            mom += fw[2] * c.pos[0]
        cop = mom / F[1] if F[1] > 0 else float("nan")
        return F, cop


# ----------------------------------------------------------------------------- contact
@dataclass(frozen=True)
class ContactValidation:
    """MuJoCo's ground reaction along a motion, against :meth:`Biped.ground_reaction`.

    Series have one entry per reference sample (time ``t``). CoPs are measured forward from
    the stance ankle (MuJoCo: from its simulated ankle). After the foot first leaves the flat,
    non-slipping contact (rotation or slip over the thresholds) the comparison is meaningless,
    and so it is where our model's reaction is infeasible (MuJoCo cannot follow it): the error
    summaries cover only samples that are both held and feasible (``compared``).

    Attributes
    ----------
    t : ndarray (k,)
    force_mujoco, force_model : ndarray (k, 2)
        Ground force on the robot (F_x, N) [N].
    cop_mujoco, cop_model : ndarray (k,)
        Centre of pressure [m].
    foot_rotation : ndarray (k,)
        Absolute angle of the stance foot [rad] (0 = flat; > 0 = toe up / heel down).
    foot_slip : ndarray (k,)
        Horizontal displacement of the stance ankle from its start [m].
    foot_lift : ndarray (k,)
        Vertical displacement of the stance ankle from its start [m].
    tracking_error : ndarray (k,)
        max |q_mujoco − q_ref| [rad].
    held : ndarray of bool (k,)
        True while the foot is flat and has not slipped (all earlier samples too).
    model_feasible : ndarray of bool (k,)
        Where our model's ground reaction is physical: N > 0, |F_x| ≤ μ N, CoP on the sole.
    compared : ndarray of bool (k,)
        ``held & model_feasible`` and ``t >= skip``: the samples the error summaries cover.
    flat_foot_held : bool
        Whether ``held`` is True throughout.
    t_model_violation, t_tipped : float or None
        First time our model's reaction is infeasible, and first time MuJoCo's foot is no
        longer held (None if never).
    max_force_err, rms_force_err : float
        Max and RMS of |F_mujoco − F_model| (Euclidean) over compared samples [N].
    max_normal_err : float
        Max |N_mujoco − N_model| over compared samples [N].
    max_cop_err, rms_cop_err : float
        Max and RMS CoP difference over compared samples [m].
    max_rotation, max_slip : float
        Max |foot_rotation| and |foot_slip| over the whole run.
    model_cop_outside : bool
        Whether the model's CoP leaves [−foot_heel, foot_toe] anywhere (or N ≤ 0).
    model_max_friction_ratio : float
        Max |F_x| / N of the model.
    """

    t: np.ndarray
    force_mujoco: np.ndarray
    force_model: np.ndarray
    cop_mujoco: np.ndarray
    cop_model: np.ndarray
    foot_rotation: np.ndarray
    foot_slip: np.ndarray
    foot_lift: np.ndarray
    tracking_error: np.ndarray
    held: np.ndarray
    model_feasible: np.ndarray
    compared: np.ndarray
    flat_foot_held: bool
    t_model_violation: float | None
    t_tipped: float | None
    max_force_err: float
    rms_force_err: float
    max_normal_err: float
    max_cop_err: float
    rms_cop_err: float
    max_rotation: float
    max_slip: float
    model_cop_outside: bool
    model_max_friction_ratio: float

    def summary(self) -> str:
        """One-line human-readable summary."""
        return (
            f"flat_foot_held={self.flat_foot_held} rot_max={self.max_rotation:.2e} rad "
            f"slip_max={self.max_slip:.2e} m |dF|max={self.max_force_err:.3g} N "
            f"rms={self.rms_force_err:.3g} N |dCoP|max={1e3 * self.max_cop_err:.3g} mm "
            f"rms={1e3 * self.rms_cop_err:.3g} mm model_cop_outside={self.model_cop_outside}"
        )


def cubic_reference(q0, qd0, q1, qd1, h: float, t):
    """Cubic Hermite q*(t) through (q0, q̇0) at 0 and (q1, q̇1) at h: (q, q̇, q̈), each (k, 5).

    Outside [0, h] the reference continues at constant velocity (q̈ = 0).
    """
    q0, qd0, q1, qd1 = (np.asarray(a, dtype=float) for a in (q0, qd0, q1, qd1))
    t = np.asarray(t, dtype=float)[:, None]
    s = np.clip(t / h, 0.0, 1.0)
    dq = q1 - q0
    a2 = 3 * dq - (2 * qd0 + qd1) * h
    a3 = -2 * dq + (qd0 + qd1) * h
    q = q0 + qd0 * h * s + a2 * s**2 + a3 * s**3
    qd = qd0 + (2 * a2 * s + 3 * a3 * s**2) / h
    qdd = (2 * a2 + 6 * a3 * s) / h**2
    before, after = t < 0, t > h
    q = np.where(before, q0 + qd0 * t, np.where(after, q1 + qd1 * (t - h), q))
    qd = np.where(before, qd0, np.where(after, qd1, qd))
    qdd = np.where(before | after, 0.0, qdd)
    return q, qd, qdd


def validate_contact(
    biped: Biped,
    q_traj,
    qd_traj,
    qdd_traj,
    mode: str,
    dt: float,
    mu: float = 0.8,
    *,
    timestep: float = 2.5e-4,
    kp: float = 100.0,
    kd: float = 20.0,
    rotation_tol: float = 0.01,
    slip_tol: float = 0.005,
    settle: float = 0.2,
    foot_mass: float = FOOT_MASS,
    foot_inertia: float = FOOT_INERTIA,
    timeconst: float = 0.001,
    noslip_iterations: int = 0,
    stop_rotation: float = 0.3,
    skip: float = 0.0,
) -> ContactValidation:
    """Drive the free MuJoCo robot along a reference and compare its ground reaction with ours.

    The input is our inverse dynamics with a small computed-torque PD on MuJoCo's measured
    joint state (q, q̇), ``u = ID(q, q̇, q̈* + kp (q* − q) + kd (q̇* − q̇))`` — the real-time law
    of III-F; on the reference it is ``ID(q*, q̇*, q̈*)``. (Evaluating ID at q* instead leaves
    the gravity stiffness uncompensated, which the weak default PD cannot stabilise.) The
    swing ankle holds its foot level with a weak PD. The robot starts on a flat stance
    foot with the ankle at x = 0, after ``settle`` seconds of standing still in the initial
    posture (which preloads the contact); the reference's velocity is then imposed.

    Parameters
    ----------
    biped : Biped
    q_traj, qd_traj, qdd_traj : array_like (k, 5)
        Reference samples at times ``0, dt, 2 dt, ...`` (mode invariant: stance foot flat).
    mode : {"L", "R"}
        Stance side.
    dt : float
        Sample spacing [s]; the reference is interpolated linearly between samples on
        MuJoCo's finer ``timestep``.
    mu : float
        Friction coefficient.
    kp, kd : float
        PD gains on q̈ [1/s², 1/s] (ωn = 10 rad/s by default).
    rotation_tol, slip_tol : float
        Thresholds of 'flat foot held' on |foot rotation| [rad] and |ankle slip| [m].
    stop_rotation : float
        Stop simulating (NaN afterwards) once the foot has rotated this much [rad].
    skip : float
        Leave the first ``skip`` seconds out of the error summaries (the soft contact needs a
        few time constants to answer a jump of q̈ at the start).
    timeconst : float
        Contact time constant [s] (``solref``; at least 2 ``timestep``).

    Returns
    -------
    ContactValidation
    """
    mj = require_mujoco()
    mode = check_mode(mode)
    Q = np.atleast_2d(np.asarray(q_traj, dtype=float))
    QD = np.atleast_2d(np.asarray(qd_traj, dtype=float))
    QDD = np.atleast_2d(np.asarray(qdd_traj, dtype=float))
    if Q.shape != QD.shape or Q.shape != QDD.shape or Q.shape[-1] != 5:
        raise ValueError(
            f"q, qd, qdd must share a shape (k, 5), got {Q.shape}, {QD.shape}, {QDD.shape}"
        )
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt!r}")
    k = Q.shape[0]
    p = biped.params
    nsub = max(1, int(np.ceil(dt / timestep - 1e-9)))
    h = dt / nsub
    m = mj.MjModel.from_xml_string(
        mjcf(
            p,
            mode,
            False,
            foot_mass=foot_mass,
            foot_inertia=foot_inertia,
            mu=mu,
            timestep=h,
            timeconst=timeconst,
            noslip_iterations=noslip_iterations,
        )
    )
    d = mj.MjData(m)
    rob = FreeRobot(m, mode)
    st, sw = rob.st, rob.sw
    # Swing-foot level PD: about 60 rad/s on the foot's inertia about its ankle.
    cx, cz = 0.5 * (p.foot_toe - p.foot_heel), -p.ankle_height + 0.5 * FOOT_THICKNESS
    I_foot = foot_inertia + foot_mass * (cx * cx + cz * cz)
    kp_f, kd_f = I_foot * 60.0**2, 2 * I_foot * 60.0
    a_sw = _UI[sw][2]

    def control(q_ref, qd_ref, qdd_ref, kp=kp, kd=kd):
        q, qd = rob.paper_state(d)
        v = qdd_ref + kp * (q_ref - q) + kd * (qd_ref - qd)
        u = biped.inverse_dynamics(q, qd, v, mode)
        ang, w = rob.foot_angle(d, sw)
        u[a_sw] = -kp_f * ang - kd_f * w
        d.ctrl[:] = u
        return q

    # Settle standing still in the initial posture, then impose the initial velocity.
    # Start 0.1 mm into the ground so that the contact exists from the first step.
    qpos, qvel = free_state(biped, Q[0], np.zeros(5), mode, ankle=(0.0, p.ankle_height - 1e-4), m=m)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mj.mj_forward(m, d)
    zero = np.zeros(5)
    for _ in range(int(round(settle / h))):
        control(Q[0], zero, zero, kp=1600.0, kd=80.0)  # stiff (40 rad/s): settles fast
        mj.mj_step(m, d)
    # Keep the settled positions (contact preloaded), impose the reference velocity.
    fb = rob.foot_body[st]
    d.qvel[:] = free_state(biped, Q[0], QD[0], mode, m=m)[1]
    mj.mj_forward(m, d)
    a0 = d.xpos[fb][[0, 2]].copy()

    nan2 = np.full((k, 2), np.nan)
    F_mj, cop_mj = nan2.copy(), np.full(k, np.nan)
    rot, slip, lift, trk = (np.full(k, np.nan) for _ in range(4))
    gr = biped.ground_reaction_batch(Q, QD, QDD, mode)
    F_model, cop_model = gr["force"], gr["cop"]
    for i in range(k):
        # measure at the sample time, with the input of the sample
        control(Q[i], QD[i], QDD[i])
        mj.mj_forward(m, d)
        F, cop_w = rob.ground_force(d, st)
        ankle = d.xpos[fb]
        F_mj[i] = F
        cop_mj[i] = cop_w - ankle[0]
        rot[i] = rob.foot_angle(d, st)[0]
        slip[i] = ankle[0] - a0[0]
        lift[i] = ankle[2] - a0[1]
        q_now, _ = rob.paper_state(d)
        trk[i] = np.max(np.abs(q_now - Q[i]))
        if abs(rot[i]) > stop_rotation or not np.all(np.isfinite(d.qpos)) or i == k - 1:
            break
        for j in range(nsub):
            s = j / nsub
            control(
                (1 - s) * Q[i] + s * Q[i + 1],
                (1 - s) * QD[i] + s * QD[i + 1],
                (1 - s) * QDD[i] + s * QDD[i + 1],
            )
            mj.mj_step(m, d)

    ok = (np.abs(rot) <= rotation_tol) & (np.abs(slip) <= slip_tol)
    held = np.logical_and.accumulate(ok)
    N = F_model[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        fr = np.where(N > 0, np.abs(F_model[:, 0]) / N, np.inf)
        feasible = (N > 0) & (cop_model <= p.foot_toe) & (cop_model >= -p.foot_heel)
    feasible &= fr <= mu
    t = np.arange(k) * dt
    compared = held & feasible & (t >= skip - 1e-12)
    dF = np.linalg.norm(F_mj - F_model, axis=1)
    dN = np.abs(F_mj[:, 1] - F_model[:, 1])
    dc = np.abs(cop_mj - cop_model)

    def mx(x):
        x = x[compared]
        return float(np.max(x)) if x.size else float("nan")

    def rms(x):
        x = x[compared]
        return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")

    outside = bool(
        np.any(N <= 0) or np.any(cop_model > p.foot_toe) or np.any(cop_model < -p.foot_heel)
    )
    return ContactValidation(
        t=t,
        force_mujoco=F_mj,
        force_model=F_model,
        cop_mujoco=cop_mj,
        cop_model=cop_model,
        foot_rotation=rot,
        foot_slip=slip,
        foot_lift=lift,
        tracking_error=trk,
        held=held,
        model_feasible=feasible,
        compared=compared,
        flat_foot_held=bool(np.all(held)),
        t_model_violation=float(t[np.argmin(feasible)]) if not feasible.all() else None,
        t_tipped=float(t[np.argmin(held)]) if not held.all() else None,
        max_force_err=mx(dF),
        rms_force_err=rms(dF),
        max_normal_err=mx(dN),
        max_cop_err=mx(dc),
        rms_cop_err=rms(dc),
        max_rotation=float(np.nanmax(np.abs(rot))),
        max_slip=float(np.nanmax(np.abs(slip))),
        model_cop_outside=outside,
        model_max_friction_ratio=float(np.max(fr)),
    )
