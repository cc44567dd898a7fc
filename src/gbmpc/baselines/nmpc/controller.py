"""The closed-loop NMPC controller (receding horizon, warm starts, touchdown hold)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gbmpc.baselines.nmpc.motion import Motion, to_stance
from gbmpc.baselines.nmpc.options import NMPCOptions
from gbmpc.baselines.nmpc.problem import REST, NMPCProblem
from gbmpc.model import MIRROR_U, Biped, check_mode, mirror

__all__ = ["NMPCController"]


@dataclass(frozen=True)
class _Schedule:
    """The parameters of one solve: which NLP, interval lengths, clearance phase, weights,
    γ, terminal target(s), whether the horizon ends at a touchdown, the guiding motion."""

    problem: NMPCProblem
    dts: list
    s0: list
    weights: list
    gamma: float
    target: np.ndarray
    touchdown: bool
    guide: Motion


class NMPCController:
    """Receding-horizon NMPC with the simulator's controller protocol.

    Parameters
    ----------
    biped : Biped
        The controller's model.
    motions : dict of str to Motion
        The motions (walks from gait files, and one stand-still, ``kind="stand"``).
    motion : str
        The initial motion.
    options : NMPCOptions, optional
    mode0 : {"L", "R"}
        The initial stance.
    standing : bool
        True if the robot starts at rest (a walk then begins with a full step from x0).

    Notes
    -----
    Every ``options.period`` seconds (and right after every touchdown) the NLP is solved from
    the measured state, warm-started; between solves the planned piecewise-constant inputs are
    played back. ``solves`` records every solve (time, iterations, status).
    """

    def __init__(
        self,
        biped: Biped,
        motions: dict,
        motion: str,
        options: NMPCOptions | None = None,
        mode0: str = "L",
        standing: bool = True,
    ) -> None:
        self.biped = biped
        self.options = opt = options if options is not None else NMPCOptions()
        self.motions = dict(motions)
        if not self.motions:
            raise ValueError("motions must not be empty")
        self.walk = NMPCProblem(biped, 1 + opt.steps_ahead, opt)
        self._hold: NMPCProblem | None = None
        self._mode0 = check_mode(mode0, "mode0")
        self._standing0 = bool(standing)
        self.set_motion(motion)
        self.reset()

    @property
    def hold(self) -> NMPCProblem:
        if self._hold is None:
            self._hold = NMPCProblem(self.biped, 1, self.options)
        return self._hold

    def set_motion(self, name: str) -> None:
        """Switch the requested motion (takes effect at the next solve)."""
        if name not in self.motions:
            raise ValueError(f"unknown motion {name!r}; have {sorted(self.motions)}")
        self.motion = name
        self._next_solve = -np.inf

    def reset(self, x0=None, mode: str | None = None, t0: float = 0.0) -> None:
        """Forget the plan and the warm starts; the robot is at rest if it started so."""
        self.mode = check_mode(mode, "mode") if mode is not None else self._mode0
        self.standing = self._standing0
        self.stopping = False
        self.t_step = float(t0)
        # when the robot began to stand after a walk (the rest is due T later); None: at rest
        # from the start (the horizon recedes, T long)
        self.t_stand: float | None = None
        self.steps = 0
        self._walk_motion = None
        self._raw: dict[int, dict] = {}
        self._plan: np.ndarray | None = None
        self._dt = 1.0
        self._t_plan = 0.0
        self._next_solve = -np.inf
        self._last_ok = False
        self.fallbacks = 0
        self.holds = 0
        self.solves: list[dict] = []

    def on_impact(self, t: float, x_plus, new_mode: str) -> None:
        self.mode = check_mode(new_mode, "new_mode")
        self.t_step = float(t)
        self.steps += 1
        if id(self.walk) in self._raw:
            self._raw[id(self.walk)] = self.walk.shift(self._raw[id(self.walk)])
        if self.stopping:
            self.standing, self.stopping = True, False
            self.t_stand = float(t)
        self._last_ok = False  # the old plan is in the old stance frame: never fall back to it
        self._next_solve = -np.inf

    def update(self, t: float, x) -> np.ndarray:
        if t >= self._next_solve - 1e-12 or self._plan is None:
            self._solve(float(t), np.asarray(x, dtype=float))
        s = (t - self._t_plan) / self._dt
        k = max(min(int(s + 1e-9), len(self._plan) - 1), 0)
        if self.options.apply == "id":
            tau = min(s - k, 1.0)
            dl = self.walk.dlagrange
            v = sum(dl[r](tau) * self._qd_points[k, r] for r in range(len(dl))) / self._dt
            if self.mode == "R":
                v = mirror(v)
            x = np.asarray(x, dtype=float)
            return self.biped.inverse_dynamics(x[:5], x[5:], v, self.mode)
        u_st = np.zeros(6)
        u_st[:5] = self._plan[k]
        return u_st if self.mode == "L" else MIRROR_U @ u_st

    # ------------------------------------------------------------------ one solve
    def _solve(self, t: float, x: np.ndarray) -> None:
        """One re-solve at time t from the measured state x: schedule, solve, apply."""
        opt = self.options
        m = self.motions[self.motion]
        if self._freeze_touchdown(t, m):
            # Too close to the scheduled touchdown: the current plan (which lands at the
            # scheduled time) is played back to the touchdown instead of being re-solved.
            self.holds += 1
            self._next_solve = t + opt.period
            return
        if m.kind == "walk":
            sc = self._walk_schedule(t, m)
        elif self.standing:
            sc = self._stand_schedule(t, m)
        else:
            sc = self._stop_schedule(t, m)
        res, raw, raw_prev = self._solve_warm(sc, to_stance(x, self.mode), m)
        self._apply(t, sc.problem, res, raw)

    # ---- the three horizons (each returns the solve's parameters)
    def _walk_schedule(self, t: float, m: Motion) -> _Schedule:
        """Walking: the rest of the step, then ``steps_ahead`` full steps."""
        opt = self.options
        N = opt.intervals
        if self.standing:
            self.standing = False
            self.t_step = t
        self.stopping = False
        self._walk_motion = m
        t_rem = max(m.T - (t - self.t_step), opt.t_rem_min)
        return _Schedule(
            problem=self.walk,
            dts=[t_rem / N] + [m.T / N] * opt.steps_ahead,
            s0=[1.0 - t_rem / m.T] + [0.0] * opt.steps_ahead,
            # the touchdown reference fades out as the touchdown nears (a soft reference that
            # cannot be met in the last instants must not dominate them)
            weights=[min(1.0, t_rem / m.T)] + [1.0] * opt.steps_ahead,
            gamma=m.gamma,
            target=m.x_c,
            touchdown=True,
            guide=m,
        )

    def _stand_schedule(self, t: float, m: Motion) -> _Schedule:
        """Standing: swing to the rest posture after a stop, then hold it."""
        opt = self.options
        N = opt.intervals
        if self.t_stand is not None and m.T - (t - self.t_stand) < opt.t_rem_min:
            self.t_stand = None  # the rest is reached: hold it as from the start
        t_rem, s0 = m.T, [REST]  # at rest: a receding horizon T long, the swing foot clear
        if self.t_stand is not None:
            # After a stop the trailing leg swings to the stand-still posture: the rest is
            # due at t_stand + T (the horizon shrinks to it) and the swing keeps the step's
            # clearance profile. (A target always T ahead and no clearance let the foot
            # graze the ground, the cheapest torque: a spurious touchdown, the trailing
            # foot not lifting.) Once the rest is due, the horizon recedes again (a short
            # one is too weak to hold the posture: the robot drifts over).
            t_rem = m.T - (t - self.t_stand)
            s0 = [1.0 - t_rem / m.T]
        return _Schedule(
            problem=self.hold,
            dts=[t_rem / N],
            s0=s0,
            weights=[1.0],
            gamma=0.0,
            target=m.x_c,
            touchdown=False,
            guide=m,
        )

    def _stop_schedule(self, t: float, m: Motion) -> _Schedule:
        """Stopping: finish the step, then come to rest at the stand-still posture."""
        opt = self.options
        N = opt.intervals
        self.stopping = True
        wm = self._walk_motion or next(v for v in self.motions.values() if v.kind == "walk")
        t_rem = max(wm.T - (t - self.t_step), opt.t_rem_min)
        dts = [t_rem / N] + [wm.T / N] * (opt.steps_ahead - 1) + [m.T / N]
        s0 = [1.0 - t_rem / wm.T] + [0.0] * opt.steps_ahead
        wts = [min(1.0, t_rem / wm.T)] + [1.0] * opt.steps_ahead
        if opt.steps_ahead == 0:
            dts, s0, wts = [t_rem / N], s0[:1], [1.0]
        return _Schedule(
            problem=self.walk,
            dts=dts,
            s0=s0,
            weights=wts,
            gamma=0.0,
            target=np.array([wm.x_c] * (len(dts) - 1) + [m.x_c]),
            touchdown=False,
            guide=wm,
        )

    # ---- solve and apply
    def _cold_guess(self, sc: _Schedule, z0: np.ndarray, m: Motion) -> np.ndarray:
        if sc.guide.kind == "walk":
            return sc.problem.guess(sc.guide, z0, sc.dts)
        return sc.problem.rest_guess(m)

    def _solve_warm(self, sc: _Schedule, z0: np.ndarray, m: Motion):
        """Solve warm-started from the last solution of the same problem (cold if none);
        retry cold when a warm solve fails with no valid plan to fall back on.

        Returns (result, raw solution, the previous raw solution or None).
        """
        pr = sc.problem
        args = dict(touchdown_at_end=sc.touchdown, s0=sc.s0, weights=sc.weights)
        raw_prev = self._raw.get(id(pr))
        if raw_prev is None:
            w0 = self._cold_guess(sc, z0, m)
            res, raw = pr.solve(z0, sc.dts, sc.gamma, sc.target, w0=w0, **args)
        else:
            res, raw = pr.solve(
                z0,
                sc.dts,
                sc.gamma,
                sc.target,
                w0=raw_prev["x"],
                lam_x0=raw_prev["lam_x"],
                lam_g0=raw_prev["lam_g"],
                **args,
            )
        if not res.success and not self._last_ok and raw_prev is not None:
            # No valid plan to fall back on (e.g. right after a touchdown): retry cold.
            w0 = self._cold_guess(sc, z0, m)
            res2, raw2 = pr.solve(z0, sc.dts, sc.gamma, sc.target, w0=w0, **args)
            res2.wall_time += res.wall_time
            res2.iterations += res.iterations
            res, raw = res2, raw2
        return res, raw, raw_prev

    def _apply(self, t: float, pr: NMPCProblem, res, raw: dict) -> None:
        """Record the solve; keep its solution and plan unless it failed with a valid old plan."""
        keep_old = not res.success and self._plan is not None and self._last_ok
        if np.all(np.isfinite(raw["x"])) and not keep_old:
            self._raw[id(pr)] = raw
        self.solves.append(
            {
                "t": t,
                "wall_time": res.wall_time,
                "iterations": res.iterations,
                "status": res.status,
                "success": res.success,
                "problem": "hold" if pr is self._hold else "walk",
            }
        )
        self._next_solve = t + self.options.period
        if keep_old:
            # A failed solve is not applied: the previous plan goes on (held at its end).
            self.fallbacks += 1
            return
        self._last_ok = res.success
        self._plan = res.u
        self._qd_points = res.qd_points
        self._dt = res.dt
        self._t_plan = t

    def _freeze_touchdown(self, t: float, m: Motion) -> bool:
        """True if the touchdown is less than ``t_rem_min`` ahead and the current plan of
        this step (successful, not yet played out) lands then.

        A re-solve there would have to clamp the rest of the step to ``t_rem_min`` and so
        push the touchdown ``t_rem_min`` ahead again at every re-solve: the foot never
        lands on time (the touchdown recedes) and the late impact throws the robot.
        """
        if self.standing or self._plan is None or not self._last_ok:
            return False
        wm = m if m.kind == "walk" else self._walk_motion
        if wm is None or self._t_plan < self.t_step - 1e-12:
            return False
        t_rem = wm.T - (t - self.t_step)
        t_end = self._t_plan + len(self._plan) * self._dt
        return t_rem < self.options.t_rem_min and t < t_end - 1e-9

    def solve_stats(self) -> dict:
        """Median / p99 / max solve time [µs], iterations and failures."""
        wt = np.array([s["wall_time"] for s in self.solves]) * 1e6
        if wt.size == 0:
            return {"solves": 0}
        return {
            "solves": int(wt.size),
            "median_us": float(np.median(wt)),
            "p99_us": float(np.percentile(wt, 99)),
            "max_us": float(wt.max()),
            "mean_iterations": float(np.mean([s["iterations"] for s in self.solves])),
            "failures": int(sum(not s["success"] for s in self.solves)),
            "fallbacks": int(self.fallbacks),
            "touchdown_holds": int(self.holds),
        }
