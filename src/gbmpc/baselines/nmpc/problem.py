"""The NLP of one NMPC horizon: Radau collocation, touchdown reset maps, warm starts."""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from gbmpc.baselines.nmpc.model import symbolic_model
from gbmpc.baselines.nmpc.motion import Motion
from gbmpc.baselines.nmpc.options import NMPCOptions, cache_dir
from gbmpc.fileio import cache_file_ok, record_cache_digest
from gbmpc.model import MIRROR, Biped

__all__ = ["REST", "SolveResult", "NMPCProblem"]

#: Step fraction ``s0`` of a horizon standing at rest: the swing clearance applies throughout.
REST = 2.0

_C = np.asarray(MIRROR)


@dataclass
class SolveResult:
    """One NMPC solve.

    Attributes
    ----------
    success : bool
        IPOPT reported success (or an acceptable level).
    status : str
        The solver's return status.
    iterations : int
    wall_time : float
        Wall time of the solver call [s] (including CasADi's overhead).
    u : ndarray (n, 6)
        Planned inputs of the first phase (actual, not stance, coordinates are made by the
        controller), stance frame 6-vectors with the swing ankle 0.
    dt : float
        Interval length of the first phase [s].
    cost : float
        Objective value.
    dyn_residual : float
        Max |M q̈ + h − B u| over all collocation points [N m].
    x : ndarray
        The primal solution (for inspection).
    """

    success: bool
    status: str
    iterations: int
    wall_time: float
    u: np.ndarray
    dt: float
    cost: float
    dyn_residual: float
    x: np.ndarray = field(repr=False)
    qd_points: np.ndarray | None = field(default=None, repr=False)


def _gbmpc_version() -> str:
    from gbmpc import __version__

    return str(__version__)


class NMPCProblem:
    """The NLP of one horizon: ``phases`` phases of ``intervals`` Radau intervals each,
    separated by touchdowns (impact reset maps), in stance coordinates.

    Parameters (runtime) of the NLP: the initial state z0 (10), the duration of each phase,
    γ, the terminal target (10) and whether the last phase ends at a touchdown.

    Parameters
    ----------
    biped : Biped
        The controller's model.
    phases : int
        Number of phases (>= 1). ``phases = 1`` with no final touchdown is the stand-still
        problem.
    options : NMPCOptions
    """

    def __init__(self, biped: Biped, phases: int, options: NMPCOptions | None = None) -> None:
        if not isinstance(biped, Biped):
            raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
        self.biped = biped
        self.options = opt = options if options is not None else NMPCOptions()
        if isinstance(phases, bool) or not isinstance(phases, int) or phases < 1:
            raise ValueError(f"phases must be an int >= 1, got {phases!r}")
        self.phases = phases
        self.model = sm = symbolic_model(biped)
        p = biped.params
        N, d = opt.intervals, opt.degree
        tau = np.array([0.0] + list(ca.collocation_points(d, "radau")))
        Cm = np.zeros((d + 1, d + 1))  # Cm[r, j] = dL_r/dtau (tau_j)
        for r in range(d + 1):
            coeff = np.poly1d([1.0])
            for s in range(d + 1):
                if s != r:
                    coeff *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
            Cm[r] = np.polyder(coeff)(tau)
        self.tau = tau
        #: dL_r/dtau as polynomials (for the planned acceleration inside an interval)
        self.dlagrange = []
        for r in range(d + 1):
            coeff = np.poly1d([1.0])
            for s_ in range(d + 1):
                if s_ != r:
                    coeff *= np.poly1d([1.0, -tau[s_]]) / (tau[r] - tau[s_])
            self.dlagrange.append(np.polyder(coeff))
        weight = p.gravity * biped.total_mass
        toe, heel = p.foot_toe - opt.cop_margin, p.foot_heel - opt.cop_margin
        mu = opt.mu

        lo_w, hi_w = opt.clearance_window

        def clear(s):
            # the gaits' swing clearance (``constraints.Limits``): toe and heel -- on the sole
            # of a level foot, so at the ankle's height -- at least ``clearance`` above the
            # stance sole over the window of the step, above it elsewhere; s is a parameter.
            # s > 1: standing at rest on one foot (``solve(s0=REST)``): ``clearance`` too
            # (without it the cheapest rest lowers the swing foot onto the ground)
            inwin = ca.logic_or(ca.logic_and(s >= lo_w, s <= hi_w), s > 1.0)
            return ca.if_else(inwin, opt.clearance, 0.0)

        # One collocation interval as an SX function (called N x phases times).
        sX0 = ca.SX.sym("X0", 10)
        sXc = ca.SX.sym("Xc", 10, d)
        sU = ca.SX.sym("U", 5)
        sh = ca.SX.sym("h")
        s_a, s_b = ca.SX.sym("s_a"), ca.SX.sym("s_b")  # step fraction at the interval ends
        Xs = [sX0] + [sXc[:, j] for j in range(d)]
        gi = []
        for j in range(1, d + 1):
            dq = sum(Cm[r, j] * Xs[r][:5] for r in range(d + 1))
            dqd = sum(Cm[r, j] * Xs[r][5:] for r in range(d + 1))
            qj, qdj = Xs[j][:5], Xs[j][5:]
            qdd = dqd / sh
            a_l, a_r = sm.ankles(qj)
            F = sm.grf(qj, qdj, qdd)
            sj = s_a + tau[j] * (s_b - s_a)
            gi += [
                dq - sh * qdj,
                sm.inv_dyn(qj, qdj, qdd) - sm.B @ sU,
                a_r[1] - a_l[1] - clear(sj),
                F[1] / weight,
                (mu * F[1] - F[0]) / weight,
                (mu * F[1] + F[0]) / weight,
                (sU[4] + toe * F[1]) / weight,
                (heel * F[1] - sU[4]) / weight,
            ]
        interval = ca.Function(
            "interval", [sX0, sXc, sU, sh, s_a, s_b], [ca.vertcat(*gi), sh * ca.dot(sU, sU)]
        )
        per_point = 16
        lo_pt = np.r_[np.zeros(11), opt.normal_min, np.zeros(4)]
        hi_pt = np.r_[np.zeros(10), np.full(6, np.inf)]
        # The touchdown as an SX function.
        zq, zqd, sV = ca.SX.sym("zq", 5), ca.SX.sym("zqd", 5), ca.SX.sym("V", 5)
        res, lam, lift = sm.impact(zq, zqd, sV)
        vl, vr = sm.ankle_vel(zq, zqd)
        touchdown = ca.Function(
            "touchdown",
            [zq, zqd, sV],
            [
                ca.vertcat(
                    res,
                    lam[1],
                    mu * lam[1] - lam[0],
                    mu * lam[1] + lam[0],
                    lift[1],
                    vr[1] - vl[1],
                )
            ],
        )
        lo_td = np.r_[np.zeros(5), opt.impulse_min, 0.0, 0.0, opt.lift_min, -np.inf]
        hi_td = np.r_[np.zeros(5), np.inf, np.inf, np.inf, np.inf, -opt.landing_min]
        px_l = ca.Function("px_l", [zq], [sm.ankles(zq)[0][0]])

        P_z0 = ca.MX.sym("z0", 10)
        P_dt = ca.MX.sym("dt", phases)
        P_s0 = ca.MX.sym("s0", phases)  # step fraction at the start of each phase
        P_gamma = ca.MX.sym("gamma")
        P_target = ca.MX.sym("target", 10, phases)  # the state at the end of each phase
        P_wt = ca.MX.sym("wt", phases)  # weight factor of each phase's end penalty
        params = ca.vertcat(P_z0, P_dt, P_s0, P_gamma, ca.vec(P_target), P_wt)
        self.n_params = params.shape[0]

        w, lbw, ubw = [], [], []
        g, lbg, ubg = [], [], []
        self._x_blocks: list[tuple[int, int]] = []  # per phase
        self._v_blocks: list[tuple[int, int]] = []  # per impact
        self._g_blocks: list[tuple[int, int]] = []
        self._u_index: list[np.ndarray] = []  # per phase: indices of U in w, (N, 5)
        self._z_index: list[np.ndarray] = []  # per phase: (N, d, 10)
        nw = [0]
        ng = [0]
        dyn_g: list[int] = []

        def add_w(sym, lo, hi):
            w.append(ca.vec(sym))
            n = sym.numel()
            lbw.extend(np.broadcast_to(lo, n).tolist())
            ubw.extend(np.broadcast_to(hi, n).tolist())
            start = nw[0]
            nw[0] += n
            return np.arange(start, nw[0])

        def add_g(expr, lo, hi):
            g.append(expr)
            n = expr.shape[0]
            lbg.extend(np.broadcast_to(lo, n).tolist())
            ubg.extend(np.broadcast_to(hi, n).tolist())
            start = ng[0]
            ng[0] += n
            return np.arange(start, ng[0])

        umax = np.array([opt.u_max[0]] * 2 + [opt.u_max[1]] * 2 + [opt.u_max[2]])
        qlo = np.array([-opt.body_max, -np.pi, -np.pi, opt.knee_min, opt.knee_min])
        qhi = np.array([opt.body_max, np.pi, np.pi, 2.8, 2.8])
        xlo = np.concatenate([qlo, np.full(5, -opt.qd_max)])
        xhi = np.concatenate([qhi, np.full(5, opt.qd_max)])

        J = 0
        progress = 0
        z_start = P_z0
        self._touchdown_g = None
        for ph in range(phases):
            h = P_dt[ph]
            x0b, g0b = nw[0], ng[0]
            uidx = np.zeros((N, 5), dtype=int)
            zidx = np.zeros((N, d, 10), dtype=int)
            Xk = z_start
            for k in range(N):
                U = ca.MX.sym(f"U{ph}_{k}", 5)
                uidx[k] = add_w(U, -umax, umax)
                Xc = ca.MX.sym(f"X{ph}_{k}", 10, d)
                zidx[k] = add_w(Xc, np.tile(xlo, d), np.tile(xhi, d)).reshape(d, 10)
                sa = P_s0[ph] + (1.0 - P_s0[ph]) * (k / N)
                sb = P_s0[ph] + (1.0 - P_s0[ph]) * ((k + 1) / N)
                gk, Jk = interval(Xk, Xc, U, h, sa, sb)
                lo, hi = np.tile(lo_pt, d), np.tile(hi_pt, d)
                if k == N - 1:  # touchdown at the end of the phase: height = 0
                    hi = hi.copy()
                    hi[per_point * (d - 1) + 10] = 0.0
                idx = add_g(gk, lo, hi)
                for j in range(d):
                    dyn_g.extend(idx[per_point * j + 5 : per_point * j + 10].tolist())
                if k == N - 1 and ph == phases - 1:
                    self._touchdown_g = int(idx[per_point * (d - 1) + 10])
                J += Jk
                Xk = Xc[:, d - 1]
            self._u_index.append(uidx)
            self._z_index.append(zidx)
            self._x_blocks.append((x0b, nw[0]))
            self._g_blocks.append((g0b, ng[0]))
            progress += px_l(z_start[:5]) - px_l(Xk[:5])
            err = Xk - P_target[:, ph]
            J += P_wt[ph] * (opt.w_q * ca.sumsqr(err[:5]) + opt.w_qd * ca.sumsqr(err[5:]))
            if ph < phases - 1:  # touchdown: reset map to the next stance frame
                v0 = nw[0]
                V = ca.MX.sym(f"V{ph}", 5)
                add_w(V, -opt.qd_max, opt.qd_max)
                add_g(touchdown(Xk[:5], Xk[5:], V), lo_td, hi_td)
                self._v_blocks.append((v0, nw[0]))
                z_start = ca.vertcat(_C @ Xk[:5], _C @ V)
        J += -P_gamma * progress
        self.n_w, self.n_g = nw[0], ng[0]
        self.lbw, self.ubw = np.array(lbw), np.array(ubw)
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self._dyn_g = np.array(dyn_g)
        self._w = ca.vertcat(*w)
        self._g = ca.vertcat(*g)
        self._J = J
        self._p = params
        self.progress_fn = ca.Function("progress", [self._w, params], [progress])
        self.g_fn = ca.Function("g", [self._w, params], [self._g])
        self.solver = self._make_solver()

    # ------------------------------------------------------------------ solver
    def problem_hash(self) -> str:
        """Hash of everything the compiled NLP depends on."""
        key = {
            "params": self.biped.params.to_dict(),
            "options": self.options.key(),
            "phases": self.phases,
            "casadi": ca.__version__,
            "gbmpc": _gbmpc_version(),
            "version": 8,
        }
        return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]

    def _make_solver(self) -> ca.Function:
        opt = self.options
        nlp = {"x": self._w, "p": self._p, "f": self._J, "g": self._g}
        # The MX graph (one interval function called N times) is expanded to SX: the fastest
        # for CasADi's virtual machine, and for the generated C (measured: the MX graph's
        # Hessian costs ~3x more, compiled or not).
        s_opts: dict = {
            "print_time": False,
            "error_on_fail": False,
            "expand": not opt.jit,  # a compiled library is loaded as is
        }
        if opt.solver == "ipopt":
            s_opts["ipopt"] = {
                "print_level": 0,
                "max_iter": opt.max_iter,
                "tol": opt.tol,
                "acceptable_tol": 1e-4,
                "acceptable_iter": 5,
                "mu_strategy": "adaptive",
                "linear_solver": "mumps",
                "sb": "yes",
            }
        else:
            s_opts["fatrop"] = {"print_level": 0, "max_iter": opt.max_iter, "tol": opt.tol}
            s_opts["structure_detection"] = "auto"
        w_opts = {k: (dict(v) if isinstance(v, dict) else v) for k, v in s_opts.items()}
        if opt.solver == "ipopt":
            w_opts["ipopt"].update(
                {
                    "warm_start_init_point": "yes",
                    "warm_start_bound_push": 1e-6,
                    "warm_start_slack_bound_push": 1e-6,
                    "warm_start_mult_bound_push": 1e-6,
                    "mu_strategy": "monotone",
                    "mu_init": 1e-4,
                }
            )
        if not opt.jit:
            self.compiled = None
            source = nlp
        else:  # C code of the NLP functions, compiled once with gcc, cached by hash
            self.compiled = source = str(self._compile(nlp))
        self.cold_solver = ca.nlpsol("nmpc_cold", opt.solver, source, s_opts)
        return ca.nlpsol("nmpc_warm", opt.solver, source, w_opts)

    def _compile(self, nlp) -> Path:
        import subprocess

        opt = self.options
        d = cache_dir()
        d.mkdir(parents=True, exist_ok=True)
        tag = f"nmpc_{self.problem_hash()}"
        lib = d / f"{tag}.so"
        if cache_file_ok(lib):  # SHA-256 recorded at compile time; else compile again
            return lib
        import shutil

        tmp = d / f"{tag}_{os.getpid()}"
        tmp.mkdir(exist_ok=True)
        probe = ca.nlpsol("probe", opt.solver, nlp, {"print_time": False, "expand": True})
        cname = f"{tag}.c"
        cwd = os.getcwd()
        try:  # generate_dependencies writes into the working directory
            os.chdir(tmp)
            probe.generate_dependencies(cname)
        finally:
            os.chdir(cwd)
        src = tmp / cname
        out = tmp / f"{tag}.so"
        cmd = ["gcc", "-fPIC", "-shared", *opt.jit_flags.split(), str(src), "-o", str(out), "-lm"]
        subprocess.run(cmd, check=True, capture_output=True)
        os.replace(out, lib)
        record_cache_digest(lib)
        shutil.rmtree(tmp, ignore_errors=True)
        return lib

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        z0,
        dt,
        gamma,
        target,
        touchdown_at_end=True,
        w0=None,
        lam_x0=None,
        lam_g0=None,
        s0=None,
        weights=None,
    ) -> tuple[SolveResult, dict]:
        """Solve once. Returns the result and the raw solution (for the next warm start).

        ``z0`` initial state (stance coordinates), ``dt`` interval length of each phase,
        ``gamma``, ``target`` terminal state, ``s0`` step fraction at the start of each phase
        (default 0: the swing clearance window is a fraction of the step from its start;
        :data:`REST` = 2: standing at rest, the clearance applies over the whole horizon but
        its last point, where s reaches 1),
        ``weights`` factor of each phase's end penalty (default 1).
        """
        wt = np.ones(self.phases) if weights is None else np.asarray(weights, float)
        s0 = np.zeros(self.phases) if s0 is None else np.asarray(s0, float)
        p = np.concatenate(
            [
                np.asarray(z0, float),
                np.asarray(dt, float),
                s0,
                [float(gamma)],
                np.broadcast_to(np.asarray(target, float), (self.phases, 10)).ravel(),
                wt,
            ]
        )
        ubg = self.ubg
        if self._touchdown_g is not None and not touchdown_at_end:
            ubg = ubg.copy()
            ubg[self._touchdown_g] = np.inf
        args = {"p": p, "lbx": self.lbw, "ubx": self.ubw, "lbg": self.lbg, "ubg": ubg}
        if w0 is not None:
            args["x0"] = np.clip(w0, self.lbw, self.ubw)
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        solver = self.solver if lam_g0 is not None else self.cold_solver
        t0 = time.perf_counter()
        sol = solver(**args)
        wall = time.perf_counter() - t0
        st = solver.stats()
        x = np.array(sol["x"]).ravel()
        gval = np.array(sol["g"]).ravel()
        status = str(st.get("return_status", st.get("return_status", "?")))
        ok = bool(st.get("success", False)) or status == "Solved_To_Acceptable_Level"
        U = x[self._u_index[0]]
        Z = x[self._z_index[0]]  # (N, d, 10)
        starts = np.concatenate([np.asarray(z0, float)[None, 5:], Z[:-1, -1, 5:]], axis=0)
        qd_points = np.concatenate([starts[:, None, :], Z[:, :, 5:]], axis=1)
        res = SolveResult(
            success=ok,
            status=status,
            iterations=int(st.get("iter_count", -1)),
            wall_time=wall,
            u=U,
            dt=float(np.asarray(dt, float)[0]),
            cost=float(sol["f"]),
            dyn_residual=float(np.abs(gval[self._dyn_g]).max()),
            x=x,
            qd_points=qd_points,
        )
        raw = {
            "x": x,
            "lam_x": np.array(sol["lam_x"]).ravel(),
            "lam_g": np.array(sol["lam_g"]).ravel(),
        }
        return res, raw

    # ------------------------------------------------------------------ warm starts
    def shift(self, raw: dict) -> dict:
        """Shift a solution by one phase (after a touchdown): phase i <- phase i+1, the last
        phase and impact repeated."""
        out = {k: v.copy() for k, v in raw.items()}
        if self.phases < 2:
            return out
        for key, blocks in (
            ("x", self._x_blocks),
            ("lam_x", self._x_blocks),
            ("lam_g", self._g_blocks),
        ):
            v = raw[key]
            for i in range(self.phases - 1):
                a0, a1 = blocks[i]
                b0, b1 = blocks[i + 1]
                out[key][a0:a1] = v[b0:b1]
        return out

    def guess(self, motion: Motion, z0, dts) -> np.ndarray:
        """Initial primal guess: each phase follows the motion's half cycle (time-scaled),
        inputs by inverse dynamics."""
        w = np.zeros(self.n_w)
        for ph in range(self.phases):
            h = float(dts[ph])
            T = h * self.options.intervals
            for k in range(self.options.intervals):
                for j in range(self.options.degree):
                    t = (k + self.tau[j + 1]) * h
                    s = t / T * motion.T
                    q, qd, _ = motion.half_cycle(np.array([s]))
                    w[self._z_index[ph][k, j]] = np.concatenate([q[0], qd[0] * motion.T / T])
                s = (k + 0.5) * h / T * motion.T
                q, qd, qdd = motion.half_cycle(np.array([s]))
                sc = motion.T / T
                tau_ = self.model.inv_dyn(q[0], qd[0] * sc, qdd[0] * sc**2)
                w[self._u_index[ph][k]] = np.linalg.solve(self.model.B, np.array(tau_).ravel())
            if ph < self.phases - 1:
                v0, v1 = self._v_blocks[ph]
                w[v0:v1] = _C @ (motion.x_a[5:] if motion.x_a is not None else np.zeros(5))
        return np.clip(w, self.lbw, self.ubw)

    def rest_guess(self, motion: Motion) -> np.ndarray:
        """Initial primal guess at rest: every state at ``motion.x_c``, the inputs that hold it
        (inverse dynamics with q̇ = q̈ = 0)."""
        w = np.zeros(self.n_w)
        xc = motion.x_c
        u = np.linalg.solve(self.model.B, np.array(self.model.inv_dyn(xc[:5], 0, 0)).ravel())
        for ph in range(self.phases):
            w[self._z_index[ph]] = xc
            w[self._u_index[ph]] = u
        return np.clip(w, self.lbw, self.ubw)

    @property
    def z_index(self) -> list[np.ndarray]:
        """Per phase: indices (intervals, degree, 10) of the collocation states in w."""
        return self._z_index

    @property
    def u_index(self) -> list[np.ndarray]:
        """Per phase: indices (intervals, 5) of the interval inputs in w."""
        return self._u_index
