"""Decision vector, exact S_LR parameterisation and batched evaluation of half cycles."""

from __future__ import annotations

import time

import numpy as np

from gbmpc import constraints as cons
from gbmpc.gait.design import GaitDesign
from gbmpc.model import mirror

__all__ = ["CycleProblem", "decode", "leg_ik"]


def leg_ik(biped, p, theta_body):
    """Two-link IK, knee flexed (theta_knee >= 0): hip-relative ankle p (..., 2) -> angles.

    Returns theta_hip, theta_knee and the reach margin ``l_thigh + l_shank - |p|`` (when
    negative the leg is clipped straight towards p).
    """
    par = biped.params
    lt, ls = par.l_thigh, par.l_shank
    p = np.asarray(p, dtype=float)
    d = np.hypot(p[..., 0], p[..., 1])
    reach = lt + ls - d
    ck = np.clip((d * d - lt * lt - ls * ls) / (2 * lt * ls), -1.0, 1.0)
    tk = np.arccos(ck)
    beta = np.arctan2(p[..., 0], -p[..., 1])
    delta = np.arctan2(ls * np.sin(tk), lt + ls * np.cos(tk))
    return beta + delta + theta_body, tk, reach


def _swing_velocity(biped, q, qd):
    """World velocity of the swing (right) ankle in mode L: (J_r - J_l) q̇, batched."""
    J_l, J_r = biped.ankle_jacobians(q)
    return np.einsum("...ij,...j->...i", J_r - J_l, qd)


def decode(biped, Z):
    """Decision vectors (M, 21) -> q_b, qd_b, q_c, qd_c, T1, T, reach margin."""
    Z = np.atleast_2d(np.asarray(Z, dtype=float))
    qb, qdb = Z[:, 0:5], Z[:, 5:10]
    tb, thl, tkl, s = Z[:, 10], Z[:, 11], Z[:, 12], Z[:, 13]
    zero = np.zeros_like(tb)
    p_l, _ = biped.ankle_positions(np.stack([tb, thl, zero, tkl, zero], axis=-1))
    p_r = p_l + np.stack([s, zero], axis=-1)
    thr, tkr, reach = leg_ik(biped, p_r, tb)
    qc = np.stack([tb, thl, thr, tkl, tkr], axis=-1)
    return qb, qdb, qc, Z[:, 14:19], Z[:, 19], Z[:, 20], reach


class CycleProblem:
    """Batched evaluation of candidate half cycles for one design.

    ``evaluate(Z)`` takes (M, 21) decision vectors and returns both J_cycle values and the
    scaled constraint vector of each (one batched dynamics call for all samples).
    """

    def __init__(self, biped, design: GaitDesign) -> None:
        self.biped = biped
        self.design = design
        self.limits = design.limits()
        if design.clearance >= biped.params.leg_length:
            raise ValueError(
                f"GaitDesign.clearance = {design.clearance:g} m is impossible for a leg of "
                f"{biped.params.leg_length:g} m"
            )
        self.R = np.ones(6) if design.R is None else np.asarray(design.R, dtype=float)
        self.sgrid = np.linspace(0.0, 1.0, design.grid + 1)
        self.path_use = cons.active_mask(self.limits, cons.PATH_CHANNELS)
        self.point_use = cons.active_mask(self.limits, cons.POINT_CHANNELS)
        # the paper profile's long, wild edges can dip between grid samples: certify them
        self.certify = self.limits.profile == "paper"
        self.nfev = 0
        self.eval_time = 0.0
        self.callback = None

    # -- waypoints from the decision vector
    def waypoints(self, Z):
        b = self.biped
        qb, qdb, qc, qdc, T1, T, reach = decode(b, Z)
        M = len(qb)
        qdd = np.full((M, 5), np.nan)
        imp = np.full((M, 2), np.nan)
        lift = np.full(M, np.nan)
        for i in range(M):
            if not (np.all(np.isfinite(qc[i])) and np.all(np.isfinite(qdc[i]))):
                continue
            try:
                r = b.impact(qc[i], qdc[i], "LR")
            except Exception:  # noqa: BLE001 - a singular impact is an infeasible candidate
                continue
            qdd[i], imp[i], lift[i] = r.qd_plus, r.impulse, r.lifting_ankle_velocity[1]
        xa = np.concatenate([mirror(qc), mirror(qdd)], axis=-1)
        xb = np.concatenate([qb, qdb], axis=-1)
        xc = np.concatenate([qc, qdc], axis=-1)
        vland = _swing_velocity(b, qc, qdc)[:, 1]
        return dict(
            xa=xa,
            xb=xb,
            xc=xc,
            T1=T1,
            T=T,
            reach=reach,
            impulse=imp,
            lift=lift,
            vland=vland,
            qdd=qdd,
        )

    def evaluate(self, Z):
        """Return dict with J_exact, J_midpoint, transition costs, Pr, G (M, nc)."""
        t0 = time.perf_counter()
        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        M = len(Z)
        w = self.waypoints(Z)
        T1, T = w["T1"], w["T"]
        h = np.stack([T1, T - T1], axis=-1)  # (M, 2)
        hs = np.where(h > 1e-6, h, 1e-6)
        x0 = np.stack([w["xa"], w["xb"]], axis=1)  # (M, 2, 10)
        x1 = np.stack([w["xb"], w["xc"]], axis=1)
        ng = len(self.sgrid)
        s_all = np.concatenate([self.sgrid, cons.GL_NODES])
        q, qd, v = cons.hermite(x0, x1, hs, s_all)  # (M, 2, ng + 8, 5)
        # midpoint rows: frozen q̄, q̄̇ with v*(0), v*(h)
        qbar = 0.5 * (x0[..., :5] + x1[..., :5])
        qdbar = 0.5 * (x0[..., 5:] + x1[..., 5:])
        _, _, vends = cons.hermite(x0, x1, hs, np.array([0.0, 1.0]))  # (M, 2, 2, 5)
        qm = np.repeat(qbar[:, :, None, :], 2, axis=2)
        qdm = np.repeat(qdbar[:, :, None, :], 2, axis=2)
        Q = np.concatenate([q, qm], axis=2).reshape(-1, 5)
        QD = np.concatenate([qd, qdm], axis=2).reshape(-1, 5)
        V = np.concatenate([v, vends], axis=2).reshape(-1, 5)
        bad = ~np.all(np.isfinite(Q) & np.isfinite(QD) & np.isfinite(V), axis=1)
        Q, QD, V = (np.where(bad[:, None], 0.0, A) for A in (Q, QD, V))
        U = self.biped.inverse_dynamics_batch(Q, QD, V, "L").reshape(M, 2, ng + 10, 6)
        Ug = U[:, :, :ng].reshape(-1, 6)
        phase = np.stack(
            [
                self.sgrid[None, :] * (T1 / T)[:, None],
                (T1[:, None] + self.sgrid[None, :] * (T - T1)[:, None]) / T[:, None],
            ],
            axis=1,
        )  # (M, 2, ng)
        G, _, F = cons.path_channels(
            self.biped,
            q[:, :, :ng].reshape(-1, 5),
            qd[:, :, :ng].reshape(-1, 5),
            v[:, :, :ng].reshape(-1, 5),
            phase.reshape(-1),
            self.limits,
            u=Ug,
        )
        G = G.reshape(M, 2 * ng, -1)[:, :, self.path_use]
        uR = lambda a, b: np.einsum("...j,j,...j->...", a, self.R, b)  # noqa: E731
        Uq = U[:, :, ng : ng + 8]
        exact = hs * np.einsum("mekn,k->me", Uq * Uq * self.R, cons.GL_WEIGHTS)
        u0, u1 = U[:, :, ng + 8], U[:, :, ng + 9]
        mid = hs / 3.0 * (uR(u0, u0) + uR(u0, u1) + uR(u1, u1))
        p_la, _ = self.biped.ankle_positions(w["xa"][:, :5])
        p_lc, _ = self.biped.ankle_positions(w["xc"][:, :5])
        pr = p_la[:, 0] - p_lc[:, 0]
        gam = self.design.gamma
        P = cons.point_channels(w["reach"], w["vland"], w["impulse"], w["lift"], self.limits)
        P = P[:, self.point_use]
        d = self.design
        tg = (
            np.stack(
                [
                    T1 - d.T1_bounds[0],
                    d.T1_bounds[1] - T1,
                    T - T1 - d.h_min,
                    T - d.T_bounds[0],
                    d.T_bounds[1] - T,
                ],
                axis=-1,
            )
            / 0.01
        )
        Gf = G.reshape(M, -1)
        Gf = np.where(np.isinf(Gf), 1e3, Gf)
        parts = [Gf, P, tg]
        if self.certify:
            parts.append(self._certified(x0, x1, hs, bad.reshape(M, -1).any(axis=1)))
        C = np.concatenate(parts, axis=1)
        C = np.where(np.isfinite(C) & ~bad.reshape(M, -1).any(axis=1)[:, None], C, -1e3)
        apr = np.maximum(np.abs(pr), 1e-3)
        vstar = self.design.speed
        out = dict(
            J_exact=exact.sum(1) - gam * pr,
            J_midpoint=mid.sum(1) - gam * pr,
            # effort per distance and the scaled speed residual (1 = 1 mm/s) of a speed design
            E_exact=exact.sum(1) / apr,
            E_midpoint=mid.sum(1) / apr,
            S=(pr / T - (0.0 if vstar is None else vstar)) / 1e-3,
            exact=exact,
            midpoint=mid,
            Pr=pr,
            C=C,
            F=F.reshape(M, 2 * ng, 2),
            U=U[:, :, :ng],
            w=w,
        )
        self.nfev += M
        self.eval_time += time.perf_counter() - t0
        if self.callback is not None:
            self.callback(M)
        return out

    def _certified(self, x0, x1, h, bad):
        """Certified mode invariance (gbmpc.transition) of both edges, scaled (M, 2).

        Positive: certified, value = smallest interior local-minimum height (capped at 10 cm);
        negative when the certificate fails.
        """
        from gbmpc.transition import mode_invariance

        M = x0.shape[0]
        out = np.full((M, 2), -10.0)
        ok = ~bad & np.all(np.isfinite(x0.reshape(M, -1)), axis=1)
        ok &= np.all(np.isfinite(x1.reshape(M, -1)), axis=1)
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return out
        pe = np.tile([False, True], idx.size)
        r = mode_invariance(
            self.biped,
            x0[idx].reshape(-1, 10),
            x1[idx].reshape(-1, 10),
            h[idx].reshape(-1),
            "L",
            pre_impact_end=pe,
        )
        mh = np.where(np.isfinite(r.min_height), r.min_height, 0.1)
        val = np.where(r.ok, np.minimum(mh, 0.1), np.minimum(mh, -1e-3)) / 0.01
        out[idx] = val.reshape(-1, 2)
        return out

    def objective_key(self) -> str:
        """``J_<cost>`` (J_cycle, eq. 17) or, for a speed design, ``E_<cost>`` (per metre)."""
        return f"{'J' if self.design.speed is None else 'E'}_{self.design.objective}"

    def penalised(self, z) -> float:
        r = self.evaluate(z)
        J = r[self.objective_key()][0]
        C = r["C"][0]
        viol = np.maximum(0.0, self.design.safety - C)
        val = J + self.design.penalty * float(viol @ viol)
        if self.design.speed is not None:
            sr = r["S"][0]
            val += self.design.penalty * float(sr * sr) if np.isfinite(sr) else 1e12
        return float(val) if np.isfinite(val) else 1e12

    # -- a guess
    def guess(self) -> np.ndarray:
        """A plausible walking start: hip at guess_hip, steps of guess_step."""
        d, b = self.design, self.biped
        s, T, T1, y = d.guess_step, d.guess_T, d.guess_T1, d.guess_hip
        if d.speed is not None:
            # the step of the guess at the target speed, backward for v* < 0 (the swing foot
            # lands behind the stance foot); T1 keeps its fraction of T
            s = float(np.sign(d.speed)) * d.guess_step
            T_new = float(np.clip(d.guess_step / abs(d.speed), T1 + d.h_min, d.T_bounds[1]))
            T1, T = T1 * T_new / T, T_new
        v = s / T
        tb = 0.05
        # x_c: stance ankle s/2 behind the hip, swing ankle s/2 ahead, both at -y
        thl, tkl, _ = leg_ik(b, np.array([-s / 2, -y]), tb)
        qc_params = np.array([tb, thl, tkl, s])
        qc = decode(b, np.concatenate([np.zeros(10), qc_params, np.zeros(7)])[None])[2][0]
        qdc = self._velocity(qc, v, np.array([0.1 * v, -0.3]))
        # x_b: stance ankle slightly behind the hip, swing ankle 0.08 m up, 0.05 ahead
        tb_b = tb
        hl, kl, _ = leg_ik(b, np.array([-0.05, -y]), tb_b)
        hr, kr, _ = leg_ik(b, np.array([0.05 * np.sign(s), -y + 0.08]), tb_b)
        qb = np.array([tb_b, hl, hr, kl, kr])
        qdb = self._velocity(qb, v, np.array([2.0 * v, 0.0]))
        return np.concatenate([qb, qdb, qc_params, qdc, [T1, T]])

    def _velocity(self, q, v_hip, v_swing):
        """q̇ with θ̇_body = 0, hip velocity (v_hip, 0), swing ankle world velocity v_swing."""
        J_l, J_r = self.biped.ankle_jacobians(q)
        A = np.vstack([np.eye(5)[0], -J_l, J_r - J_l])
        rhs = np.concatenate([[0.0, v_hip, 0.0], v_swing])
        return np.linalg.lstsq(A, rhs, rcond=None)[0]

    def simplex_scale(self) -> np.ndarray:
        return np.array(
            [0.05] * 5 + [0.3] * 5 + [0.05, 0.05, 0.05, 0.05] + [0.3] * 5 + [0.03, 0.05]
        )
