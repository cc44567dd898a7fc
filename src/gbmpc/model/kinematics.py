"""Vectorised closed-form kinematics of the biped (hip-relative points, ankles, CoM).

Functions of the parameters and of q of shape (5,) or (k, 5), with no Python loop over states:
the graph build, the gait optimiser and the costs call them on large batches, which Pinocchio's
Python API would evaluate one state at a time (~20x slower per state).  They are the same kind
of object as the generated dynamics kernels (:mod:`gbmpc.model.kernels`): :class:`Biped`
exposes them as methods (validating q), and the tests hold them to Pinocchio's frames, centre of
mass and its Jacobian.  Arguments are not validated here.

Conventions (docs/model.md): absolute leg angles from the downward vertical,
``phi_thigh = theta_hip - theta_body``, ``phi_shank = phi_thigh - theta_knee``; a point at
distance s along a leg link is s (sin phi, -cos phi) from the link's top; the torso points up
at theta_body forward of the vertical.
"""

from __future__ import annotations

import numpy as np

from gbmpc.model.conventions import _STANCE
from gbmpc.model.params import BipedParams

__all__ = [
    "LINK_MAP",
    "link_lengths",
    "link_angles",
    "points",
    "ankle_positions",
    "ankle_jacobians",
    "com_position",
    "com_jacobian",
    "com_acceleration",
]


#: The leg-link angles (phi_thigh_l, phi_shank_l, phi_thigh_r, phi_shank_r) [rad] as a linear
#: map of q: ``phi = q @ LINK_MAP.T`` (used where the angles of a cubic are needed as cubics).
LINK_MAP = np.array(
    [
        [-1.0, 1.0, 0.0, 0.0, 0.0],
        [-1.0, 1.0, 0.0, -1.0, 0.0],
        [-1.0, 0.0, 1.0, 0.0, 0.0],
        [-1.0, 0.0, 1.0, 0.0, -1.0],
    ]
)
LINK_MAP.setflags(write=False)


def link_lengths(p: BipedParams) -> np.ndarray:
    """Lengths [m] of the links of :data:`LINK_MAP`: (l_thigh, l_shank, l_thigh, l_shank)."""
    return np.array([p.l_thigh, p.l_shank, p.l_thigh, p.l_shank])


def link_angles(q: np.ndarray):
    """(theta_body, phi_thigh_l, phi_thigh_r, phi_shank_l, phi_shank_r) of q (..., 5) [rad]."""
    tb = q[..., 0]
    pt_l = q[..., 1] - tb
    pt_r = q[..., 2] - tb
    ps_l = pt_l - q[..., 3]
    ps_r = pt_r - q[..., 4]
    return tb, pt_l, pt_r, ps_l, ps_r


def points(p: BipedParams, q: np.ndarray) -> dict[str, np.ndarray]:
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
    tb, pt_l, pt_r, ps_l, ps_r = link_angles(q)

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


def ankle_positions(p: BipedParams, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hip-relative ankle positions ``(p_l, p_r)`` [m] of eq. (4), (15).

    Parameters
    ----------
    q : array_like, shape (5,) or (k, 5)

    Returns
    -------
    p_l, p_r : ndarray, shape (2,) or (k, 2)
    """
    _, pt_l, pt_r, ps_l, ps_r = link_angles(q)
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


def ankle_jacobians(p: BipedParams, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians d p_l / dq, d p_r / dq of the hip-relative ankles, each (2, 5) or (k, 2, 5)."""
    _, pt_l, pt_r, ps_l, ps_r = link_angles(q)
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


def com_position(p: BipedParams, q: np.ndarray) -> np.ndarray:
    """Hip-relative centre of mass [m], shape (2,) or (k, 2)."""
    tb, pt_l, pt_r, ps_l, ps_r = link_angles(q)

    def e(phi):
        return np.stack([np.sin(phi), -np.cos(phi)], axis=-1)

    acc = p.m_body * p.c_body * p.l_body * np.stack([np.sin(tb), np.cos(tb)], axis=-1)
    for pt, ps in ((pt_l, ps_l), (pt_r, ps_r)):
        acc = acc + p.m_thigh * p.c_thigh * p.l_thigh * e(pt)
        acc = acc + p.m_shank * (p.l_thigh * e(pt) + p.c_shank * p.l_shank * e(ps))
    return acc / p.total_mass


def com_jacobian(p: BipedParams, q: np.ndarray) -> np.ndarray:
    """Jacobian of the hip-relative centre of mass, (2, 5) or (k, 2, 5)."""
    tb, pt_l, pt_r, ps_l, ps_r = link_angles(q)
    m = p.total_mass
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


def _chain_terms(q, qd, qdd):
    """Angles, rates and accelerations of the four leg links and the torso (batched)."""
    tb, pt_l, pt_r, ps_l, ps_r = link_angles(q)
    _, dt_l, dt_r, ds_l, ds_r = link_angles(qd)
    _, at_l, at_r, as_l, as_r = link_angles(qdd)
    return (
        (tb, qd[..., 0], qdd[..., 0]),
        {
            "l": ((pt_l, dt_l, at_l), (ps_l, ds_l, as_l)),
            "r": ((pt_r, dt_r, at_r), (ps_r, ds_r, as_r)),
        },
    )


def _e_acc(phi, dphi, ddphi):
    """d²/dt² of e(phi) = (sin phi, -cos phi)."""
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([c * ddphi - s * dphi**2, s * ddphi + c * dphi**2], axis=-1)


def com_acceleration(p: BipedParams, q, qd, qdd, mode: str) -> np.ndarray:
    """World acceleration of the centre of mass [m/s^2] with the stance foot fixed, (k, 2)."""
    (tb, db, ab), legs = _chain_terms(q, qd, qdd)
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
        et, es = _e_acc(*th), _e_acc(*sh)
        acc = acc + (p.m_thigh * p.c_thigh + p.m_shank) * p.l_thigh * et
        acc = acc + p.m_shank * p.c_shank * p.l_shank * es
        ankle_acc[side] = p.l_thigh * et + p.l_shank * es
    return acc / p.total_mass - ankle_acc[_STANCE[mode]]
