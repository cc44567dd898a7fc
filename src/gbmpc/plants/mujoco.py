"""MuJoCo as a plant: the robot of :class:`gbmpc.model.BipedParams` on real rigid contact.

The robot is the free planar MJCF model of :func:`gbmpc.validate.mujoco_check.mjcf` (root at
the hip: slide x, slide z, torso hinge; hip, knee and ankle hinges per leg; feet as boxes with
the ankle on the sole, toe and heel from the parameters) on a ground plane with Coulomb
friction. It assumes none of the model's simplifications: the feet have mass, the stance foot
may tip or slip, touchdown is a soft-constraint collision lasting a few ms, double support
exists.

Each control tick (``t = k / rate``)
------------------------------------
1. MuJoCo's state is mapped to the paper's ``x = (q, q̇)``: θ_body from the torso's absolute
   angle, hips and knees from their hinges (:meth:`MujocoPlant.measure`). These coordinates do
   not depend on the feet, so they are the same with either foot as base; the stance side is
   the plant's declared ``mode``.
2. Fall criteria (:class:`MujocoFall`) are checked on the measured state and contacts.
3. Touchdown: armed once the swing sole has risen above ``MujocoContact.arm_clearance``; the
   armed swing foot's first contact (positive normal force) starts it; it is declared at the
   first tick at which MuJoCo's impact is over (the landing foot's normal force has risen
   above ``impact_ratio`` times the weight and fallen back below it, typically 2 ms after
   first contact) or ``touchdown_debounce`` s after first contact, whichever comes first.
   Then the mode switches and ``on_impact(t, x_plus, new_mode)`` gets the measured state.
   (At first contact MuJoCo's rates are still pre-impact; the controller re-anchored there
   tips the new stance foot.)
4. ``u = controller(t, x)``; MuJoCo's motors get ``u`` (stance ankle included); the swing
   ankle's motor gets instead a PD holding that foot level (the model's swing foot is
   massless and level). The PD is evaluated at every MuJoCo step.
5. MuJoCo steps ``rate``-times-per-second ticks at its own timestep (``u`` held, ZOH).

Pushes (:class:`gbmpc.simulate.Push`) are a constant force ``impulse / push_duration`` on the
torso at the push point (``xfrc_applied``) over ``push_duration`` s (1 ms).

The recorded force and CoP are MuJoCo's contact forces on the stance foot, averaged over the
tick that follows the sample (the force of that state and held input); the model's prediction
for the same state and input (:meth:`gbmpc.model.Biped.ground_reaction` of the forward
dynamics) is in :attr:`MujocoTrajectory.contact`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field

import numpy as np

from gbmpc.model import Biped, BipedParams, check_mode, check_vector
from gbmpc.plants.base import as_controller
from gbmpc.simulate import (
    FAIL_BODY,
    FAIL_HIP,
    FallCriteria,
    ImpactEvent,
    Push,
    PushEvent,
    Trajectory,
)
from gbmpc.validate import mujoco_check as mc

__all__ = [
    "MujocoContact",
    "MujocoFall",
    "MujocoPlant",
    "MujocoRecord",
    "MujocoTrajectory",
    "MUJOCO_FAILURES",
    "FAIL_TIP",
    "FAIL_SLIP",
    "FAIL_LINK",
    "FAIL_FLIGHT",
    "FAIL_UNSTABLE",
]

FAIL_TIP = "stance foot tipped"
FAIL_SLIP = "stance foot slipped"
FAIL_LINK = "non-foot geometry touched the ground"
FAIL_FLIGHT = "no foot on the ground"
FAIL_UNSTABLE = "simulation diverged"
#: Every value ``failure`` can take on this plant (besides None).
MUJOCO_FAILURES = (FAIL_TIP, FAIL_SLIP, FAIL_LINK, FAIL_HIP, FAIL_BODY, FAIL_FLIGHT, FAIL_UNSTABLE)

_OTHER = {"L": "R", "R": "L"}
_SIDE = {"L": "l", "R": "r"}
_ANKLE_U = {"L": 4, "R": 5}
_MU_DEFAULT = FallCriteria().mu  # the model's friction limit


def _num(v, name: str, lo: float, hi: float = math.inf, lo_open=True) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {v!r}")
    v = float(v)
    ok = (v > lo if lo_open else v >= lo) and v <= hi and math.isfinite(v)
    if not ok:
        left = "(" if lo_open else "["
        raise ValueError(f"{name} must be in {left}{lo:g}, {hi:g}], got {v!r}")
    return v


@dataclass(frozen=True)
class MujocoContact:
    """Contact and foot model of :class:`MujocoPlant` (the reasons are in docs/notes).

    Parameters
    ----------
    mu : float
        Coulomb friction of foot and ground (default: the model's limit, 0.8).
    timestep : float
        MuJoCo's integration step [s] (implicitfast); a control tick must be a whole number
        of steps (the plant rounds ``1 / (rate timestep)`` up and shortens the step).
    timeconst, dampratio : float
        Contact ``solref``: time constant [s] (>= 2 timestep) and damping ratio.
    solimp : tuple of 5 floats
        Contact ``solimp`` (d0, dwidth, width [m], midpoint, power): impedance 0.99 → 0.999
        over 0.5 mm of penetration.
    foot_mass : float
        Mass of each foot [kg] (the model's feet are massless; MuJoCo needs mass).
    foot_inertia : float
        Rotational inertia of each foot about its centre of mass [kg m²]. It does not enter
        while a foot keeps its absolute angle (stance flat, swing level); it slows a genuine
        tip and keeps the stance foot from rocking between heel and toe corner contacts.
    swing_omega : float
        Bandwidth [rad/s] of the swing-ankle PD holding the swing foot level:
        ``τ = -I ω² a - 2 I ω ȧ`` with ``I`` the foot's inertia about its ankle, ``a`` its
        absolute angle.
    touchdown_debounce : float
        Longest wait [s]: the touchdown is declared this long after the armed swing foot's
        first contact with the ground (positive normal force; a bounce does not restart it),
        ...
    impact_ratio : float
        ... or earlier, at the first tick at which the impact is over: the landing foot's
        normal force has exceeded ``impact_ratio`` times the robot's weight and fallen back
        below it (MuJoCo's impact lasts 1-2 ms; before its end the rates are pre-impact).
    arm_clearance : float
        Height [m] the swing sole's lowest corner must reach before a touchdown can happen
        (after the previous one).
    push_duration : float
        Duration [s] of the constant force that applies a Push's impulse.
    """

    mu: float = _MU_DEFAULT
    timestep: float = 2.5e-4
    timeconst: float = 1e-3
    dampratio: float = 1.0
    solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 5e-4, 0.5, 2.0)
    foot_mass: float = 0.05
    foot_inertia: float = 1.0
    swing_omega: float = 60.0
    touchdown_debounce: float = 3e-3
    impact_ratio: float = 3.0
    arm_clearance: float = 2e-3
    push_duration: float = 1e-3

    def __post_init__(self) -> None:
        _num(self.mu, "mu", 0.0, 10.0)
        _num(self.timestep, "timestep", 0.0, 0.01)
        _num(self.timeconst, "timeconst", 0.0, 1.0)
        if self.timeconst < 2 * self.timestep - 1e-15:
            raise ValueError(
                f"timeconst must be >= 2 timestep = {2 * self.timestep:g} s, got {self.timeconst!r}"
            )
        _num(self.dampratio, "dampratio", 0.0, 100.0)
        s = tuple(self.solimp)
        if len(s) != 5:
            raise ValueError(f"solimp must have 5 entries, got {self.solimp!r}")
        if not (0 < s[0] <= s[1] < 1 and s[2] > 0 and 0 < s[3] < 1 and s[4] >= 1):
            raise ValueError(
                "solimp must satisfy 0 < d0 <= dwidth < 1, width > 0, 0 < midpoint < 1, "
                f"power >= 1, got {self.solimp!r}"
            )
        object.__setattr__(self, "solimp", tuple(float(v) for v in s))
        _num(self.foot_mass, "foot_mass", 0.0, 10.0)
        _num(self.foot_inertia, "foot_inertia", 0.0, 100.0)
        _num(self.swing_omega, "swing_omega", 0.0, 1e4)
        _num(self.touchdown_debounce, "touchdown_debounce", 0.0, 0.1, lo_open=False)
        _num(self.impact_ratio, "impact_ratio", 0.0, 1e3)
        _num(self.arm_clearance, "arm_clearance", 0.0, 0.1)
        _num(self.push_duration, "push_duration", 0.0, 0.1)

    def to_dict(self) -> dict:
        """JSON-ready dict of the parameters."""
        d = asdict(self)
        d["solimp"] = list(self.solimp)
        return d


@dataclass(frozen=True)
class MujocoFall:
    """Fall criteria on real contact; each failure is named (:data:`MUJOCO_FAILURES`).

    Parameters
    ----------
    tip_max : float
        Largest |absolute angle| of the stance foot [rad] (5°).
    slip_max : float
        Largest horizontal travel of the stance ankle since its touchdown [m] (2 cm).
    hip_min : float or None
        Lowest hip height [m] (None: not checked).
    body_max : float or None
        Largest |θ_body| [rad] (None: not checked).
    links : bool
        Fail when any non-foot geometry (torso, thighs, shanks) touches the ground.
    flight_max : float
        Longest time [s] with no foot on the ground (the stance foot may lose contact for a
        few ms late in single support; that is no fall).
    """

    tip_max: float = math.radians(5.0)
    slip_max: float = 0.02
    hip_min: float | None = FallCriteria().hip_min
    body_max: float | None = FallCriteria().body_max
    links: bool = True
    flight_max: float = 0.03

    def __post_init__(self) -> None:
        _num(self.tip_max, "tip_max", 0.0, math.pi)
        _num(self.slip_max, "slip_max", 0.0, 10.0)
        if self.hip_min is not None:
            _num(self.hip_min, "hip_min", -10.0, 10.0)
        if self.body_max is not None:
            _num(self.body_max, "body_max", 0.0, math.pi)
        if not isinstance(self.links, bool):
            raise ValueError(f"links must be a bool, got {self.links!r}")
        _num(self.flight_max, "flight_max", 0.0, 10.0)


@dataclass(frozen=True, eq=False)
class MujocoRecord:
    """Per-sample extras of a MuJoCo run (aligned with the Trajectory's samples).

    Attributes
    ----------
    force_model : (n, 2) the model's stance ground force for the sample's state and input [N].
    cop_model : (n,) the model's CoP forward of the stance ankle [m].
    foot_tip : (n,) absolute angle of the stance foot [rad] (0 flat, > 0 toe up).
    slip : (n,) stance ankle travel since its touchdown [m].
    swing_force : (n, 2) contact force on the swing foot [N] (double support, landing).
    swing_torque : (n,) swing-ankle PD torque at the sample [N m].
    contacts : (n,) number of stance-foot contact points at the sample.
    first_contact : (steps,) time of the first contact of each landing foot [s].
    """

    force_model: np.ndarray
    cop_model: np.ndarray
    foot_tip: np.ndarray
    slip: np.ndarray
    swing_force: np.ndarray
    swing_torque: np.ndarray
    contacts: np.ndarray
    first_contact: np.ndarray

    def flat(self, tol: float = 1e-3) -> np.ndarray:
        """Samples with the stance foot flat (|tip| <= tol rad), resting on >= 2 corners and
        the swing foot off the ground."""
        return (np.abs(self.foot_tip) <= tol) & (self.contacts >= 2) & (self.swing_force[:, 1] == 0)


@dataclass(frozen=True, eq=False)
class MujocoTrajectory(Trajectory):
    """A :class:`Trajectory` of MuJoCo's measured values, plus :class:`MujocoRecord` extras."""

    contact: MujocoRecord | None = field(default=None, repr=False)
    parameters: dict = field(default_factory=dict, repr=False)


class MujocoPlant:
    """The biped in MuJoCo (see the module docstring).

    Parameters
    ----------
    params : BipedParams or Biped, optional
        The robot (the ``[robot]`` table; Table I by default). A Biped is used for the
        model-side comparison (its forward dynamics and ground reaction).
    contact : MujocoContact
    fall : MujocoFall
    """

    name = "mujoco"

    def __init__(
        self,
        params: BipedParams | Biped | None = None,
        contact: MujocoContact = MujocoContact(),  # noqa: B008 (frozen)
        fall: MujocoFall = MujocoFall(),  # noqa: B008 (frozen)
    ) -> None:
        mj = mc.require_mujoco()
        if isinstance(params, Biped):
            biped = params
        elif params is None or isinstance(params, BipedParams):
            biped = Biped(params)
        else:
            raise ValueError(f"params must be a BipedParams or Biped, got {type(params).__name__}")
        if not isinstance(contact, MujocoContact):
            raise ValueError(f"contact must be a MujocoContact, got {type(contact).__name__}")
        if not isinstance(fall, MujocoFall):
            raise ValueError(f"fall must be a MujocoFall, got {type(fall).__name__}")
        self.mj = mj
        self.biped = biped
        self.params = biped.params
        self.contact = contact
        self.fall = fall

    def parameters(self) -> dict:
        """Contact parameters and fall thresholds (JSON-ready)."""
        return {"contact": self.contact.to_dict(), "fall": asdict(self.fall)}

    # ------------------------------------------------------------------ model
    def build(self, rate: float):
        """Compiled ``(MjModel, MjData, substeps per tick)`` for control rate ``rate`` [Hz]."""
        c = self.contact
        nsub = max(1, math.ceil(1.0 / (rate * c.timestep) - 1e-9))
        h = 1.0 / (rate * nsub)
        xml = mc.mjcf(
            self.params,
            "L",
            False,
            foot_mass=c.foot_mass,
            foot_inertia=c.foot_inertia,
            mu=c.mu,
            timestep=h,
            timeconst=max(c.timeconst, 2 * h),
            dampratio=c.dampratio,
            solimp=c.solimp,
            ankle_damping=0.0,
            link_contact=self.fall.links,
        )
        m = self.mj.MjModel.from_xml_string(xml)
        m.opt.enableflags |= int(self.mj.mjtEnableBit.mjENBL_ENERGY)
        return m, self.mj.MjData(m), nsub

    def initial_state(self, m, x0, mode: str, stance_x0: float = 0.0):
        """(qpos, qvel) for the paper's state ``x0`` with the stance foot flat at
        ``stance_x0`` (on the ground), the swing foot level."""
        x0 = check_vector(x0, "x0", 10)
        return mc.free_state(
            self.biped, x0[:5], x0[5:], mode, ankle=(stance_x0, self.params.ankle_height), m=m
        )

    @staticmethod
    def measure(rob, d) -> np.ndarray:
        """The paper's state x (10,) from MuJoCo's (``rob`` the index helper)."""
        q, qd = rob.paper_state(d)
        return np.concatenate([q, qd])

    # ------------------------------------------------------------------ run
    def simulate(
        self,
        controller,
        x0,
        mode0: str,
        t_final: float,
        *,
        rate: float | None = 1000.0,
        disturbances: Iterable[Push] = (),
        max_impacts: int = 1000,
        stance_x0: float = 0.0,
    ) -> MujocoTrajectory:
        """Run ``controller`` on MuJoCo (see :class:`gbmpc.plants.Plant`).

        ``rate=None`` is not supported (MuJoCo is a sampled plant): ValueError.
        """
        if rate is None:
            raise ValueError("rate must be a number of Hz for MujocoPlant (None not supported)")
        rate = _num(rate, "rate", 0.0, 1e5)
        t_final = _num(t_final, "t_final", 0.0, 1e5)
        mode = check_mode(mode0, "mode0")
        stance_x0 = _num(stance_x0, "stance_x0", -math.inf, math.inf, lo_open=False)
        if isinstance(max_impacts, bool) or not isinstance(max_impacts, (int, np.integer)):
            raise ValueError(f"max_impacts must be an int, got {max_impacts!r}")
        if max_impacts < 0:
            raise ValueError(f"max_impacts must be >= 0, got {max_impacts!r}")
        try:
            pushes = sorted(disturbances, key=lambda p: p.t)
        except (TypeError, AttributeError) as exc:
            raise ValueError("disturbances must be an iterable of Push") from exc
        if not all(isinstance(p, Push) for p in pushes):
            raise ValueError("disturbances must be an iterable of Push")
        x0 = check_vector(x0, "x0", 10).copy()
        run = _Run(self, as_controller(controller), rate, t_final, mode, stance_x0, x0)
        run.pushes_todo = [p for p in pushes if p.t < t_final]
        run.max_impacts = int(max_impacts)
        run.loop()
        return run.finish()


class _Run:
    """One MuJoCo run (state of the touchdown logic, records)."""

    def __init__(self, plant: MujocoPlant, ctl, rate, t_final, mode, stance_x0, x0) -> None:
        self.plant, self.ctl, self.rate, self.t_final = plant, ctl, rate, t_final
        self.mj = plant.mj
        m, d, nsub = plant.build(rate)
        self.m, self.d, self.nsub = m, d, nsub
        self.h = 1.0 / (rate * nsub)
        self.rob = mc.FreeRobot(m, "L")
        p = plant.params
        c = plant.contact
        cx, cz = 0.5 * (p.foot_toe - p.foot_heel), -p.ankle_height + 0.5 * mc.FOOT_THICKNESS
        I_foot = c.foot_inertia + c.foot_mass * (cx * cx + cz * cz)
        self.kp_f, self.kd_f = I_foot * c.swing_omega**2, 2 * I_foot * c.swing_omega
        qpos, qvel = plant.initial_state(m, x0, mode, stance_x0)
        d.qpos[:], d.qvel[:] = qpos, qvel
        self.mj.mj_forward(m, d)
        self.mode = mode
        self.torso = self.mj.mj_name2id(m, self.mj.mjtObj.mjOBJ_BODY, "torso")
        self.link_geoms = {
            i
            for i in range(m.ngeom)
            if (self.mj.mj_id2name(m, self.mj.mjtObj.mjOBJ_GEOM, i) or "").startswith("link_")
        }
        self.foot_geom = {s: self.rob.foot_geom[s] for s in ("l", "r")}
        self.geom_side = {g: s for s, g in self.foot_geom.items()}
        self.anchor = self.ankle(_SIDE[mode])[0]
        self.armed = self.sole_height(_SIDE[_OTHER[mode]]) > c.arm_clearance
        self.first_contact: float | None = None  # swing foot's contact start (armed)
        self.x_first: np.ndarray | None = None
        self.impulse_acc = np.zeros(2)
        self.peak_sw = 0.0  # largest normal force on the landing foot since first contact
        self.weight = float(m.body_subtreemass[0]) * p.gravity
        self.last_ground = 0.0  # last time any foot touched the ground
        self.impacts: list[ImpactEvent] = []
        self.push_events: list[PushEvent] = []
        self.footholds = [float(self.anchor)]
        self.first_contacts: list[float] = []
        self.failure = self.detail = None
        self.fail_time: float | None = None
        self.status = "completed"
        self.rec: dict[str, list] = {
            k: []
            for k in ("t", "x", "u", "mode", "sx", "hip", "F", "cop", "E", "tip", "slip")
            + ("Fsw", "tsw", "nc")
        }
        # contact state of the last MuJoCo step: per side (force (2,), x-moment, n points)
        self.cf = {"l": (np.zeros(2), 0.0, 0), "r": (np.zeros(2), 0.0, 0)}
        self.link_hit = False
        self._f6 = np.zeros(6)

    # ---------------------------------------------------------------- geometry
    def ankle(self, s: str) -> np.ndarray:
        return self.d.xpos[self.rob.foot_body[s]][[0, 2]]

    def sole_height(self, s: str) -> float:
        p = self.plant.params
        a, _ = self.rob.foot_angle(self.d, s)
        az = self.ankle(s)[1]
        base = az - p.ankle_height * math.cos(a)
        return float(min(base + p.foot_toe * math.sin(a), base - p.foot_heel * math.sin(a)))

    def contacts(self) -> None:
        """Per-foot contact force of the current d.contact (world x, z), CoP moment, count."""
        mj, m, d = self.mj, self.m, self.d
        acc = {"l": [np.zeros(2), 0.0, 0], "r": [np.zeros(2), 0.0, 0]}
        self.link_hit = False
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = c.geom1, c.geom2
            if g1 in self.link_geoms or g2 in self.link_geoms:
                self.link_hit = True
                continue
            s = self.geom_side.get(g1) or self.geom_side.get(g2)
            if s is None:
                continue
            mj.mj_contactForce(m, d, i, self._f6)
            fw = c.frame.reshape(3, 3).T @ self._f6[:3]  # force of geom1 on geom2
            if g1 == self.foot_geom[s]:
                fw = -fw
            a = acc[s]
            a[0] = a[0] + fw[[0, 2]]
            a[1] += fw[2] * c.pos[0]
            if fw[2] > 0.0:
                a[2] += 1
        self.cf = {s: (v[0], v[1], v[2]) for s, v in acc.items()}

    # ---------------------------------------------------------------- loop
    def fail(self, name: str, detail: str, t: float) -> None:
        self.failure, self.detail, self.fail_time, self.status = name, detail, float(t), "fell"

    def check(self, t: float, x: np.ndarray) -> bool:
        """Fall criteria at tick t; True if the run stops."""
        fc = self.plant.fall
        st = _SIDE[self.mode]
        d = self.d
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            self.fail(FAIL_UNSTABLE, "MuJoCo state is not finite", t)
            return True
        tip = self.rob.foot_angle(d, st)[0]
        if abs(tip) > fc.tip_max:
            self.fail(FAIL_TIP, f"stance foot at {math.degrees(tip):.3g} deg", t)
            return True
        slip = self.ankle(st)[0] - self.anchor
        if abs(slip) > fc.slip_max:
            self.fail(FAIL_SLIP, f"stance ankle moved {1e3 * slip:.3g} mm", t)
            return True
        if self.link_hit:
            self.fail(FAIL_LINK, "a link (torso, thigh or shank) touches the ground", t)
            return True
        hip_z = float(d.qpos[self.rob.m.jnt_qposadr[mc.joint_id(self.m, "root_z")]])
        if fc.hip_min is not None and hip_z < fc.hip_min:
            self.fail(FAIL_HIP, f"hip at {hip_z:.4g} m < hip_min = {fc.hip_min:g} m", t)
            return True
        if fc.body_max is not None and abs(x[0]) > fc.body_max:
            self.fail(FAIL_BODY, f"|theta_body| = {abs(x[0]):.4g} rad > {fc.body_max:g}", t)
            return True
        if t - self.last_ground > fc.flight_max:
            self.fail(FAIL_FLIGHT, f"no foot on the ground since t = {self.last_ground:.4g} s", t)
            return True
        return False

    def touchdown(self, t: float, x: np.ndarray) -> bool:
        """Touchdown logic at tick t; True if a touchdown is declared now."""
        c = self.plant.contact
        sw = _SIDE[_OTHER[self.mode]]
        if not self.armed:
            if self.sole_height(sw) > c.arm_clearance:
                self.armed = True
            return False
        if self.first_contact is None:
            return False
        if t - self.first_contact >= c.touchdown_debounce - 1e-9:
            return True
        limit = c.impact_ratio * self.weight
        return self.peak_sw > limit and self.cf[sw][0][1] <= limit

    def ankle_velocity(self, s: str) -> np.ndarray:
        """World (x, z) velocity of ankle ``s`` [m/s]."""
        v6 = np.zeros(6)
        body = self.rob.foot_body[s]
        self.mj.mj_objectVelocity(self.m, self.d, self.mj.mjtObj.mjOBJ_XBODY, body, v6, 0)
        return v6[[3, 5]]

    def declare(self, t: float, x: np.ndarray) -> bool:
        """Switch stance at tick t; False if the run stops (max_impacts)."""
        if len(self.impacts) >= self.max_impacts:
            self.status = "max_impacts"
            return False
        old, new = self.mode, _OTHER[self.mode]
        foothold = float(self.ankle(_SIDE[new])[0])
        xm = self.x_first if self.x_first is not None else x
        self.impacts.append(
            ImpactEvent(
                t=float(t),
                kind=old + new,
                q=xm[:5].copy(),
                qd_minus=xm[5:].copy(),
                qd_plus=x[5:].copy(),
                impulse=self.impulse_acc.copy(),
                foothold_x=foothold,
                lifting_ankle_velocity=self.ankle_velocity(_SIDE[old]),
            )
        )
        self.first_contacts.append(float(self.first_contact))
        self.footholds.append(foothold)
        self.mode = new
        self.anchor = foothold
        self.armed = False
        self.first_contact = None
        self.x_first = None
        self.impulse_acc = np.zeros(2)
        if self.ctl.on_impact is not None:
            self.ctl.on_impact(float(t), x.copy(), new)
        return True

    def swing_torque(self) -> float:
        a, w = self.rob.foot_angle(self.d, _SIDE[_OTHER[self.mode]])
        return -self.kp_f * a - self.kd_f * w

    def record(self, t, x, u, F, cop, Fsw, tsw, nc) -> None:
        r, d = self.rec, self.d
        st = _SIDE[self.mode]
        ue = np.array(u, dtype=float)
        ue[_ANKLE_U[_OTHER[self.mode]]] = 0.0
        r["t"].append(float(t))
        r["x"].append(np.array(x, dtype=float))
        r["u"].append(ue)
        r["mode"].append(self.mode)
        r["sx"].append(float(self.ankle(st)[0]))
        r["hip"].append(d.qpos[[0, 1]].copy())
        r["F"].append(F)
        r["cop"].append(cop)
        r["E"].append(float(d.energy[0] + d.energy[1]))
        r["tip"].append(self.rob.foot_angle(d, st)[0])
        r["slip"].append(float(self.ankle(st)[0] - self.anchor))
        r["Fsw"].append(Fsw)
        r["tsw"].append(tsw)
        r["nc"].append(nc)

    def loop(self) -> None:
        mj, m, d = self.mj, self.m, self.d
        n_ticks = max(1, math.ceil(self.t_final * self.rate - 1e-9))
        c = self.plant.contact
        a_idx = {"l": 4, "r": 5}
        self.contacts()
        if any(self.cf[s][2] for s in ("l", "r")):
            self.last_ground = 0.0
        # active pushes: [push, qd_minus, mode, ground impulse accumulated (2,)]
        pending: list[list] = []
        weight = float(self.m.body_subtreemass[0]) * self.plant.params.gravity
        for k in range(n_ticks + 1):
            t = k / self.rate if k < n_ticks else self.t_final
            mj.mj_forward(m, d)  # positions and velocities of the tick's state
            x = self.plant.measure(self.rob, d)
            if self.check(t, x):
                self.record(t, x, np.zeros(6), *self._nan_tick())
                return
            if self.touchdown(t, x) and not self.declare(t, x):
                self.record(t, x, np.zeros(6), *self._nan_tick())
                return
            u = self.ctl(t, x, self.mode)
            if k == n_ticks:
                self.record(t, x, u, *self._nan_tick())
                return
            st, sw = _SIDE[self.mode], _SIDE[_OTHER[self.mode]]
            d.ctrl[:] = u
            tsw0 = self.swing_torque()
            Fs, Ms, Fw = np.zeros(2), 0.0, np.zeros(2)
            nc0 = self.cf[st][2]
            for j in range(self.nsub):
                ts = t + j * self.h
                d.xfrc_applied[self.torso] = 0.0
                active = []
                for p in self.pushes_todo:
                    if p.t - 1e-12 <= ts < p.t + c.push_duration - 1e-12:
                        self._push_force(p)
                        active.append(p)
                        if not any(e[0] is p for e in pending):
                            pending.append([p, x[5:].copy(), self.mode, np.zeros(2)])
                d.ctrl[a_idx[sw]] = self.swing_torque()
                mj.mj_step(m, d)
                self.contacts()
                Fst, Mst, _ = self.cf[st]
                Fs += Fst
                Ms += Mst
                Fw += self.cf[sw][0]
                for e in pending:
                    if e[0] in active:
                        e[3] += (Fst + self.cf[sw][0] - np.array([0.0, weight])) * self.h
                if self.cf[st][2] or self.cf[sw][2]:
                    self.last_ground = ts + self.h
                # swing-foot contact (armed): debounce start / reset, impulse of the landing
                if self.armed:
                    if self.cf[sw][2]:
                        if self.first_contact is None:
                            self.first_contact = ts
                            self.x_first = x.copy()
                            self.peak_sw = 0.0
                        self.impulse_acc += self.cf[sw][0] * self.h
                        self.peak_sw = max(self.peak_sw, float(self.cf[sw][0][1]))
            Fs, Ms, Fw = Fs / self.nsub, Ms / self.nsub, Fw / self.nsub
            ax = float(self.ankle(st)[0])
            cop = Ms / Fs[1] - ax if Fs[1] > 0 else float("nan")
            self.record(t, x, u, Fs, cop, Fw, tsw0, nc0)
            self._finish_pushes(pending, t + 1.0 / self.rate)

    def _nan_tick(self):
        return np.full(2, np.nan), float("nan"), np.full(2, np.nan), float("nan"), 0

    def _push_force(self, p: Push) -> None:
        d, c = self.d, self.plant.contact
        F = np.array([p.impulse_x, 0.0, p.impulse_y]) / c.push_duration
        if p.point == "hip":
            r = d.xpos[self.torso] - d.xipos[self.torso]
        else:
            r = np.zeros(3)
        d.xfrc_applied[self.torso, :3] = F
        d.xfrc_applied[self.torso, 3:] = np.cross(r, F)

    def _finish_pushes(self, pending, t_now: float) -> None:
        c = self.plant.contact
        done = [e for e in pending if e[0].t + c.push_duration <= t_now + 1e-12]
        if not done:
            return
        x = self.plant.measure(self.rob, self.d)
        for e in done:
            p, qd_minus, mode, ground = e
            # the ground's impulse over the push minus the weight's: m Δv_com - P
            self.push_events.append(
                PushEvent(float(p.t), p, mode, qd_minus, x[5:].copy(), ground.copy())
            )
            pending.remove(e)
            self.pushes_todo.remove(p)

    # ---------------------------------------------------------------- result
    def finish(self) -> MujocoTrajectory:
        r = self.rec
        b = self.plant.biped
        t = np.array(r["t"], dtype=float)
        x = np.array(r["x"], dtype=float).reshape(-1, 10)
        u = np.array(r["u"], dtype=float).reshape(-1, 6)
        modes = np.array(r["mode"], dtype="<U1")
        F_model = np.full((len(t), 2), np.nan)
        cop_model = np.full(len(t), np.nan)
        for mo in ("L", "R"):
            sel = np.flatnonzero(modes == mo)
            if not sel.size:
                continue
            qdd = np.array([b.forward_dynamics(x[i, :5], x[i, 5:], u[i], mo) for i in sel])
            gr = b.ground_reaction_batch(x[sel, :5], x[sel, 5:], qdd, mo)
            F_model[sel] = gr["force"]
            cop_model[sel] = gr["cop"]
        extra = MujocoRecord(
            force_model=F_model,
            cop_model=cop_model,
            foot_tip=np.array(r["tip"], dtype=float),
            slip=np.array(r["slip"], dtype=float),
            swing_force=np.array(r["Fsw"], dtype=float).reshape(-1, 2),
            swing_torque=np.array(r["tsw"], dtype=float),
            contacts=np.array(r["nc"], dtype=int),
            first_contact=np.array(self.first_contacts, dtype=float),
        )
        return MujocoTrajectory(
            t=t,
            x=x,
            u=u,
            mode=modes,
            force=np.array(r["F"], dtype=float).reshape(-1, 2),
            cop=np.array(r["cop"], dtype=float),
            hip=np.array(r["hip"], dtype=float).reshape(-1, 2),
            stance_x=np.array(r["sx"], dtype=float),
            energy=np.array(r["E"], dtype=float),
            events=tuple(self.impacts),
            pushes=tuple(self.push_events),
            footholds=np.array(self.footholds, dtype=float),
            fell=self.failure is not None,
            failure=self.failure,
            fail_time=self.fail_time,
            failure_detail=self.detail,
            status=self.status,
            rate=self.rate,
            profile="mujoco",
            t_final=float(self.t_final),
            biped=b,
            contact=extra,
            parameters=self.plant.parameters(),
        )
