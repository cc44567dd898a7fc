"""The CasADi model of the biped in stance coordinates (mode L): Lagrangian + AD."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gbmpc.model import Biped, BipedParams

__all__ = ["SymbolicModel", "symbolic_model"]


@dataclass(frozen=True)
class SymbolicModel:
    """CasADi functions of the mode-L model (stance coordinates), all SX.

    Attributes
    ----------
    inv_dyn : Function (q, qd, qdd) -> M_L(q) qdd + h_L(q, qd)  (5)
    ankles : Function (q) -> (p_l, p_r), hip-relative ankle positions (2 each)
    ankle_vel : Function (q, qd) -> (v_l, v_r), hip-relative ankle velocities
    grf : Function (q, qd, qdd) -> ground force on the stance foot (F_x, N) (2)
    impact : Function (q, qd_minus, v) -> (residual (5), impulse Λ (2), lift velocity (2))
        residual = S_rᵀ D_e (S_r v − S_l qd_minus); zero when v = H_LR(q) qd_minus.
    B : ndarray (5, 5), the constant input matrix B_L.
    """

    inv_dyn: ca.Function
    ankles: ca.Function
    ankle_vel: ca.Function
    grf: ca.Function
    impact: ca.Function
    B: np.ndarray


def symbolic_model(biped: Biped) -> SymbolicModel:
    """Build the mode-L model of ``biped`` as CasADi SX functions (Lagrangian + AD)."""
    p: BipedParams = biped.params
    q = ca.SX.sym("q", 5)
    qd = ca.SX.sym("qd", 5)
    qdd = ca.SX.sym("qdd", 5)
    vh = ca.SX.sym("vh", 2)  # hip velocity (floating model)
    tb = q[0]
    pt_l, pt_r = q[1] - tb, q[2] - tb
    ps_l, ps_r = pt_l - q[3], pt_r - q[4]

    def e(phi):
        return ca.vertcat(ca.sin(phi), -ca.cos(phi))

    knee_l, knee_r = p.l_thigh * e(pt_l), p.l_thigh * e(pt_r)
    ank_l = knee_l + p.l_shank * e(ps_l)
    ank_r = knee_r + p.l_shank * e(ps_r)
    bodies = [  # (mass, inertia, hip-relative COM, absolute angle)
        (p.m_body, p.inertia("body"), p.c_body * p.l_body * ca.vertcat(ca.sin(tb), ca.cos(tb)), tb),
        (p.m_thigh, p.inertia("thigh"), p.c_thigh * p.l_thigh * e(pt_l), pt_l),
        (p.m_shank, p.inertia("shank"), knee_l + p.c_shank * p.l_shank * e(ps_l), ps_l),
        (p.m_thigh, p.inertia("thigh"), p.c_thigh * p.l_thigh * e(pt_r), pt_r),
        (p.m_shank, p.inertia("shank"), knee_r + p.c_shank * p.l_shank * e(ps_r), ps_r),
    ]
    m_tot = biped.total_mass
    com = sum(m * c for m, _, c, _ in bodies) / m_tot
    J_l = ca.jacobian(ank_l, q)
    J_r = ca.jacobian(ank_r, q)

    def kinetic(q_dot, v_hip):
        T = 0
        for m, inertia, c, ang in bodies:
            v = v_hip + ca.jtimes(c, q, q_dot)
            w = ca.jtimes(ang, q, q_dot)
            T += 0.5 * m * ca.dot(v, v) + 0.5 * inertia * w**2
        return T

    # mode L: the hip moves about the fixed left ankle, v_hip = -J_l qd
    T_L = kinetic(qd, -J_l @ qd)
    V_L = m_tot * p.gravity * (com[1] - ank_l[1])
    dTdqd = ca.gradient(T_L, qd)
    inv_dyn = (
        ca.jtimes(dTdqd, q, qd)
        + ca.jtimes(dTdqd, qd, qdd)
        - ca.gradient(T_L, q)
        + ca.gradient(V_L, q)
    )
    # stance-ankle-relative COM: acceleration -> ground force F = m (a + g)
    c_rel = com - ank_l
    vel = ca.jtimes(c_rel, q, qd)
    acc = ca.jtimes(vel, q, qd) + ca.jtimes(vel, qd, qdd)
    F = m_tot * (acc + ca.vertcat(0.0, p.gravity))
    # floating model: D_e = Hessian of T in (qd, v_hip)
    ve = ca.vertcat(qd, vh)
    D = ca.hessian(kinetic(qd, vh), ve)[0]
    D = ca.substitute(D, ve, ca.DM.zeros(7))  # D_e depends on q only
    v = ca.SX.sym("v", 5)
    S_l = ca.vertcat(ca.SX.eye(5), -J_l)
    S_r = ca.vertcat(ca.SX.eye(5), -J_r)
    dqe = S_r @ v - S_l @ qd
    res = S_r.T @ (D @ dqe)
    impulse = (D @ dqe)[5:7]
    lift = (J_l - J_r) @ v  # world velocity of the old stance (left) ankle after the strike
    B = np.asarray(biped.B("L"), dtype=float)
    return SymbolicModel(
        inv_dyn=ca.Function("inv_dyn_L", [q, qd, qdd], [inv_dyn]),
        ankles=ca.Function("ankles", [q], [ank_l, ank_r]),
        ankle_vel=ca.Function("ankle_vel", [q, qd], [J_l @ qd, J_r @ qd]),
        grf=ca.Function("grf_L", [q, qd, qdd], [F]),
        impact=ca.Function("impact_LR", [q, qd, v], [res, impulse, lift]),
        B=B,
    )
