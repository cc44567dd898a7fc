"""The hybrid integrator: mode dynamics, touchdown events, impacts, pushes, fall checks.

See :mod:`gbmpc.simulate` for the controller protocol and the failure criteria.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from scipy.integrate import solve_ivp

from gbmpc.constraints import DEFAULT_LIMITS
from gbmpc.model import Biped, check_mode, check_vector
from gbmpc.simulate.disturbances import Push, apply_push
from gbmpc.simulate.falls import (
    FAIL_BODY,
    FAIL_COP,
    FAIL_FRICTION,
    FAIL_HIP,
    FAIL_IMPACT,
    FAIL_KNEE,
    FAIL_NOLIFT,
    FAIL_NORMAL,
    FAIL_SWING,
    FallCriteria,
    _real,
)
from gbmpc.simulate.result import ImpactEvent, PushEvent, Trajectory
from gbmpc.simulate.segment import (
    _MAX_STEP,
    _METHODS,
    _ON_GROUND,
    _OTHER,
    _PROFILES,
    ControllerAdapter,
    _effective,
    _forward_dynamics_fn,
    _geometry,
    _Segment,
)

__all__ = ["simulate"]


# ---------------------------------------------------------------------- the simulator
class _Sim:
    def __init__(self, biped, ctl, fall, profile, events_on, lift_clearance, method, rtol, atol):
        self.biped = biped
        # own Pinocchio workspaces for the geometry (Model/Data: the biped's data is untouched)
        self.kin_data = {m: biped.stance_model(m).create_data() for m in ("L", "R")}
        self.ctl = ctl
        self.fall = fall
        self.physical = profile == "physical"
        self.events_on = events_on
        self.lift_clearance = lift_clearance
        self.method = method
        self.rtol = rtol
        self.atol = atol
        self.rec: dict[str, list] = {k: [] for k in ("t", "x", "u", "mode", "sx", "F", "cop")}
        self.h_last: float | None = None
        self.fd = {m: _forward_dynamics_fn(biped, m) for m in ("L", "R")}
        self.nfev = 0

    # contact -------------------------------------------------------------------------
    def contact_margins(self, x, u, mode):
        """Margins (N, toe, heel, friction) and the GroundReaction for state x and input u."""
        b = self.biped
        q, qd = x[:5], x[5:]
        qdd = self.fd[mode](q, qd, u)
        gr = b.ground_reaction(q, qd, qdd, mode)
        Fx, N = float(gr.force[0]), float(gr.force[1])
        p = b.params
        m = gr.ankle_torque + p.ankle_height * Fx  # cop = -m / N
        fc = self.fall
        nmin = fc.normal_min if fc is not None else 0.0
        mu = fc.mu if fc is not None else DEFAULT_LIMITS.mu
        margins = np.array([N - nmin, p.foot_toe * N + m, p.foot_heel * N - m, mu * N - abs(Fx)])
        return margins, gr

    # recording ------------------------------------------------------------------------
    def record(self, t, x, u, mode, sx):
        """Record a sample; return the failure (name, detail) found at it, or None."""
        margins, gr = self.contact_margins(x, u, mode)
        r = self.rec
        r["t"].append(float(t))
        r["x"].append(np.array(x, dtype=float))
        r["u"].append(_effective(u, mode))
        r["mode"].append(mode)
        r["sx"].append(float(sx))
        r["F"].append(np.array(gr.force, dtype=float))
        r["cop"].append(gr.cop)
        return self.check_state(x, mode, margins, gr)

    def check_state(self, x, mode, margins, gr):
        fc = self.fall
        if fc is None:
            return None
        sw_h, hip_y, knee_l, knee_r, body = _geometry(self.biped, x, mode, self.kin_data[mode])
        if fc.hip_min is not None and hip_y < fc.hip_min:
            return FAIL_HIP, f"hip at {hip_y:.4g} m < hip_min = {fc.hip_min:g} m"
        if fc.body_max is not None and body > fc.body_max:
            return FAIL_BODY, f"|theta_body| = {body:.4g} rad > {fc.body_max:g} rad"
        if fc.knees:
            for side, y in (("l", knee_l), ("r", knee_r)):
                if y < -fc.ground_tol:
                    return FAIL_KNEE, f"knee_{side} at height {y:.3g} m"
        if fc.swing_foot and sw_h < -fc.ground_tol:
            return FAIL_SWING, f"swing sole at height {sw_h:.3g} m"
        if self.physical and fc.contact:
            return self._contact_failure(margins, gr)
        return None

    def _contact_failure(self, margins, gr):
        Fx, N = gr.force
        if margins[0] <= 0.0:
            return FAIL_NORMAL, f"N = {N:.4g} N"
        if margins[1] < 0.0 or margins[2] < 0.0:
            p = self.biped.params
            return FAIL_COP, f"CoP = {gr.cop:.4g} m outside [{-p.foot_heel:g}, {p.foot_toe:g}]"
        if margins[3] < 0.0:
            return FAIL_FRICTION, f"|F_x| / N = {abs(Fx) / N:.4g} > mu = {self.fall.mu:g}"
        return None

    def event_failure(self, name, t, y, mode, seg):
        """Detail string for a failure found by an event."""
        g = seg.geometry(t, y)
        if name == FAIL_HIP:
            return f"hip reached {g[1]:.4g} m (hip_min = {self.fall.hip_min:g} m)"
        if name == FAIL_BODY:
            return f"|theta_body| reached {g[4]:.4g} rad"
        if name == FAIL_KNEE:
            side = "l" if g[2] <= g[3] else "r"
            return f"knee_{side} went below the ground"
        if name == FAIL_SWING:
            return "swing sole went below the ground"
        if name == FAIL_NOLIFT:
            return "the trailing foot returned to the ground before lifting"
        margins, gr = self.contact_margins(y, seg.ufun(t, y), mode)
        Fx, N = gr.force
        if name == FAIL_NORMAL:
            return f"N reached {N:.4g} N"
        if name == FAIL_COP:
            p = self.biped.params
            return f"CoP reached {gr.cop:.4g} m (foot [{-p.foot_heel:g}, {p.foot_toe:g}])"
        return f"|F_x| / N reached {abs(Fx) / N:.4g} (mu = {self.fall.mu:g})"

    # run state ------------------------------------------------------------------------
    def start(self, x0, mode, sx, armed, max_impacts):
        self.x = np.array(x0, dtype=float)
        self.mode = mode
        self.sx = float(sx)
        self.armed = bool(armed)
        self.max_impacts = int(max_impacts)
        self.impacts: list[ImpactEvent] = []
        self.pushes: list[PushEvent] = []
        self.footholds = [float(sx)]
        self.failure: str | None = None
        self.detail: str | None = None
        self.fail_time: float | None = None
        self.status = "completed"

    def fail(self, found, when) -> bool:
        """Register ``found`` = (name, detail) if not None; return True if the run stops."""
        if found is None:
            return False
        self.failure, self.detail = found
        self.fail_time = float(when)
        self.status = "fell"
        return True

    def do_push(self, p: Push) -> None:
        x, mode = self.x, self.mode
        qd_plus, imp = apply_push(self.biped, x[:5], x[5:], mode, p)
        self.pushes.append(PushEvent(float(p.t), p, mode, x[5:].copy(), qd_plus, imp))
        self.x = np.concatenate([x[:5], qd_plus])

    def do_impact(self, te: float, xe: np.ndarray) -> bool:
        """Touchdown at (te, xe): impact map, checks, mode switch. False if the run stops."""
        b, mode = self.biped, self.mode
        if len(self.impacts) >= self.max_impacts:
            self.status = "max_impacts"
            return False
        kind = mode + _OTHER[mode]
        q, qd = xe[:5], xe[5:]
        res = b.impact(q, qd, kind)
        p_l, p_r = b.ankle_positions(q)
        p_st, p_sw = (p_l, p_r) if mode == "L" else (p_r, p_l)
        foothold = self.sx + float(p_sw[0] - p_st[0])
        lift = np.array(res.lifting_ankle_velocity, dtype=float)
        impulse = np.array(res.impulse, dtype=float)
        self.impacts.append(
            ImpactEvent(
                t=float(te),
                kind=kind,
                q=q.copy(),
                qd_minus=qd.copy(),
                qd_plus=np.array(res.qd_plus, dtype=float),
                impulse=impulse,
                foothold_x=foothold,
                lifting_ankle_velocity=lift,
            )
        )
        self.footholds.append(foothold)
        if lift[1] <= 0.0:
            det = f"trailing ankle velocity after {kind} is {lift[1]:.3g} m/s (not up)"
            return not self.fail((FAIL_NOLIFT, det), te)
        fc = self.fall
        if self.physical and fc is not None and fc.impact:
            lam_x, lam_y = impulse
            if lam_y <= 0.0:
                return not self.fail((FAIL_IMPACT, f"Lambda_y = {lam_y:.4g} N s <= 0"), te)
            if abs(lam_x) > fc.mu * lam_y:
                det = f"|Lambda_x| / Lambda_y = {abs(lam_x) / lam_y:.4g} > mu = {fc.mu:g}"
                return not self.fail((FAIL_IMPACT, det), te)
        self.x = np.concatenate([q, res.qd_plus])
        self.mode = res.new_mode
        self.sx = foothold
        self.armed = False
        if self.ctl.on_impact is not None:
            self.ctl.on_impact(float(te), self.x.copy(), self.mode)
        return True

    def handle_hit(self, hit, seg, u) -> tuple[bool, np.ndarray | None]:
        """React to a terminal event. Returns (stop, u_after) (u_after None: keep the input)."""
        role, name, te, xe = hit
        if role == "arm":
            self.t, self.x, self.armed = te, xe, True
            return False, None
        if role == "fail":
            self.t, self.x = te, xe
            self.record(te, xe, u, self.mode, self.sx)
            return self.fail((name, self.event_failure(name, te, xe, self.mode, seg)), te), None
        # touchdown
        self.record(te, xe, u, self.mode, self.sx)
        self.t, self.x = te, xe
        if not self.do_impact(te, xe):
            return True, None
        return False, None

    def run_zoh(self, t_final, rate, pushes, resample) -> None:
        ctl = self.ctl
        self.t = 0.0
        pi = 0
        while pi < len(pushes) and pushes[pi].t <= 0.0:
            self.do_push(pushes[pi])
            pi += 1
        u = ctl(0.0, self.x, self.mode)
        if self.fail(self.record(0.0, self.x, u, self.mode, self.sx), 0.0):
            return
        n_int = max(1, math.ceil(t_final * rate - 1e-9))
        k = 0
        while True:
            t_next = t_final if k + 1 >= n_int else (k + 1) / rate
            push_here = pi < len(pushes) and pushes[pi].t < t_next
            t_stop = pushes[pi].t if push_here else t_next
            if t_stop > self.t:
                u_hold = u
                seg = _Segment(self, self.mode, lambda t, y, _u=u_hold: _u, self.armed)
                sol, hit = self.integrate(seg, self.t, t_stop, self.x)
                if hit is not None:
                    stop, _ = self.handle_hit(hit, seg, u)
                    if stop:
                        return
                    if hit[0] == "touchdown":
                        if resample:
                            u = ctl(self.t, self.x, self.mode)
                        if self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t):
                            return
                    continue
                self.t, self.x = t_stop, np.array(sol.y[:, -1], dtype=float)
            if push_here:
                self.record(self.t, self.x, u, self.mode, self.sx)
                self.do_push(pushes[pi])
                pi += 1
                if self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t):
                    return
                continue
            # a sample instant
            k += 1
            self.t = t_next
            if pi < len(pushes) and pushes[pi].t <= t_next:
                self.record(self.t, self.x, u, self.mode, self.sx)
                while pi < len(pushes) and pushes[pi].t <= t_next:
                    self.do_push(pushes[pi])
                    pi += 1
            if k >= n_int:
                self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t)
                return
            u = ctl(self.t, self.x, self.mode)
            if self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t):
                return

    def run_continuous(self, t_final, record_rate, pushes) -> None:
        ctl = self.ctl
        self.t = 0.0
        pi = 0
        while pi < len(pushes) and pushes[pi].t <= 0.0:
            self.do_push(pushes[pi])
            pi += 1
        u = ctl(0.0, self.x, self.mode)
        if self.fail(self.record(0.0, self.x, u, self.mode, self.sx), 0.0):
            return
        while self.t < t_final:
            push_here = pi < len(pushes)
            t_stop = pushes[pi].t if push_here else t_final
            if t_stop > self.t:
                mode = self.mode

                def ufun(t, y, _m=mode):
                    return ctl(t, y, _m)

                j0 = math.floor(self.t * record_rate) + 1
                j1 = math.floor(t_stop * record_rate)
                grid = np.arange(j0, j1 + 1) / record_rate
                grid = grid[(grid > self.t) & (grid < t_stop)]
                t_eval = np.append(grid, t_stop)
                seg = _Segment(self, mode, ufun, self.armed)
                sol, hit = self.integrate(seg, self.t, t_stop, self.x, t_eval=t_eval)
                # solve_ivp returns y as an empty list when a terminal event precedes t_eval
                ys = np.reshape(np.asarray(sol.y, dtype=float), (len(self.x), -1))
                for ti, yi in zip(sol.t, ys.T, strict=True):
                    yi = np.array(yi, dtype=float)
                    if self.fail(self.record(ti, yi, ufun(ti, yi), mode, self.sx), ti):
                        return
                if hit is not None:
                    te, xe = hit[2], hit[3]
                    stop, _ = self.handle_hit(hit, seg, ufun(te, xe))
                    if stop:
                        return
                    if hit[0] == "touchdown":
                        u = ctl(self.t, self.x, self.mode)
                        if self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t):
                            return
                    continue
                self.t, self.x = t_stop, np.array(sol.y[:, -1], dtype=float)
            if push_here:
                self.do_push(pushes[pi])
                pi += 1
                u = ctl(self.t, self.x, self.mode)
                if self.fail(self.record(self.t, self.x, u, self.mode, self.sx), self.t):
                    return

    def finish(self, t_final, rate, profile) -> Trajectory:
        b = self.biped
        r = self.rec
        t = np.array(r["t"], dtype=float)
        x = np.array(r["x"], dtype=float).reshape(-1, 10)
        modes = np.array(r["mode"], dtype="<U1")
        sx = np.array(r["sx"], dtype=float)
        q, qd = x[:, :5], x[:, 5:]
        p_l, p_r = b.ankle_positions(q)
        is_l = (modes == "L")[:, None]
        st = np.where(is_l, p_l, p_r)
        h0 = b.params.ankle_height
        hip = np.stack([sx - st[:, 0], h0 - st[:, 1]], axis=-1)
        energy = np.empty(len(t))
        com_y = b.com_position(q)[:, 1]
        for m in ("L", "R"):
            sel = modes == m
            if np.any(sel):
                ke = [b.kinetic_energy(a, v, m) for a, v in zip(q[sel], qd[sel], strict=True)]
                pe = b.total_mass * b.params.gravity * (h0 + com_y[sel] - st[sel, 1])
                energy[sel] = ke + pe
        return Trajectory(
            t=t,
            x=x,
            u=np.array(r["u"], dtype=float).reshape(-1, 6),
            mode=modes,
            force=np.array(r["F"], dtype=float).reshape(-1, 2),
            cop=np.array(r["cop"], dtype=float),
            hip=hip,
            stance_x=sx,
            energy=energy,
            events=tuple(self.impacts),
            pushes=tuple(self.pushes),
            footholds=np.array(self.footholds, dtype=float),
            fell=self.failure is not None,
            failure=self.failure,
            fail_time=self.fail_time,
            failure_detail=self.detail,
            status=self.status,
            rate=rate,
            profile=profile,
            t_final=float(t_final),
            biped=b,
        )

    # integration ----------------------------------------------------------------------
    def integrate(self, seg: _Segment, t0, t1, x0, t_eval=None):
        """Integrate one segment. Returns (sol, (role, name) of the terminal event or None)."""
        evs = seg.events()
        fns = [e[0] for e in evs]
        kw = {}
        if self.method not in ("LSODA",) and self.h_last is not None:
            kw["first_step"] = min(self.h_last, t1 - t0, _MAX_STEP)
        # A high-order solver takes 0.1-s steps along a tracked cubic; bounded steps keep the
        # event functions (touchdown, falls) sampled finely enough for a controller whose law
        # changes at waypoint times (a sign change across one huge step was seen missed).
        kw["max_step"] = _MAX_STEP
        sol = solve_ivp(
            seg.rhs,
            (t0, t1),
            x0,
            method=self.method,
            rtol=self.rtol,
            atol=self.atol,
            events=fns or None,
            t_eval=t_eval,
            **kw,
        )
        self.nfev += sol.nfev
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp failed at t = {sol.t[-1]:.6g}: {sol.message}")
        if t_eval is None and len(sol.t) >= 2:
            # the largest accepted step, allowed to grow: saves the step-size search
            self.h_last = 2.0 * float(np.max(np.diff(sol.t)))
        hit = None
        if sol.status == 1:
            best = None
            for i, (_, role, name) in enumerate(evs):
                if len(sol.t_events[i]):
                    te = sol.t_events[i][-1]
                    if best is None or te < best[0]:
                        best = (te, i, role, name)
            assert best is not None
            te, i, role, name = best
            hit = (role, name, float(te), np.array(sol.y_events[i][-1], dtype=float))
        return sol, hit


def simulate(
    biped: Biped,
    controller,
    x0,
    mode0: str,
    t_final: float,
    *,
    rate: float | None = 1000.0,
    stance_x0: float = 0.0,
    events: bool = True,
    disturbances: Iterable[Push] = (),
    fall: FallCriteria | None = FallCriteria(),  # noqa: B008 (frozen, immutable)
    profile: str = "physical",
    rtol: float = 1e-10,
    atol: float = 1e-10,
    method: str = "DOP853",
    max_impacts: int = 1000,
    lift_clearance: float = 1e-4,
    resample_on_impact: bool = False,
    record_rate: float = 1000.0,
) -> Trajectory:
    """Simulate the hybrid biped under ``controller`` from ``(x0, mode0)`` for ``t_final`` s.

    Parameters
    ----------
    biped : Biped
        The true robot (may differ from the controller's model: model error).
    controller : object with ``update(t, x)`` [and ``on_impact(t, x_plus, new_mode)``], or a
        callable ``f(t, x, mode)``; see the module docstring.
    x0 : array_like (10,)
        Initial state (q, q̇). The swing ankle must not be below the ground.
    mode0 : {"L", "R"}
        Initial stance.
    t_final : float
        Duration [s] (> 0); time starts at 0.
    rate : float or None
        Control rate [Hz] (zero-order hold), or None for continuous control.
    stance_x0 : float
        World x of the initial stance ankle [m].
    events : bool
        Detect touchdowns (swing ankle height crossing 0 downwards) and apply impacts. False
        integrates the mode dynamics through the ground (for tests).
    disturbances : iterable of Push
    fall : FallCriteria or None
        None (or ``FallCriteria.disabled()``) checks nothing.
    profile : {"physical", "paper"}
        "paper" drops the contact and impulse criteria (the paper assumes the foot stays
        flat and never slips); "physical" keeps them.
    rtol, atol : float
        Tolerances of ``solve_ivp``.
    method : str
        ``solve_ivp`` method (DOP853 or Radau recommended).
    max_impacts : int
        Stop (status "max_impacts", not a fall) after this many touchdowns.
    lift_clearance : float
        Height [m] the trailing foot must reach before a new touchdown is detected.
    resample_on_impact : bool
        Sample the controller right after a touchdown instead of holding the previous
        input to the next sample instant (ZOH only).
    record_rate : float
        Sample rate [Hz] of the record in continuous mode (``rate=None``).

    Returns
    -------
    Trajectory

    Raises
    ------
    ValueError
        On bad input; the message names the argument.
    """
    if not isinstance(biped, Biped):
        raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
    ctl = ControllerAdapter(controller)
    x0 = check_vector(x0, "x0", 10).copy()
    if not isinstance(mode0, str):
        raise ValueError(f"mode0 must be 'L' or 'R', got {mode0!r}")
    mode = check_mode(mode0, "mode0")
    t_final = _real(t_final, "t_final", positive=True)
    if rate is not None:
        rate = _real(rate, "rate", positive=True)
    stance_x0 = _real(stance_x0, "stance_x0")
    if not isinstance(events, bool):
        raise ValueError(f"events must be a bool, got {events!r}")
    try:
        pushes = sorted(disturbances, key=lambda p: p.t)
    except (TypeError, AttributeError) as exc:
        raise ValueError("disturbances must be an iterable of Push") from exc
    if not all(isinstance(p, Push) for p in pushes):
        raise ValueError("disturbances must be an iterable of Push")
    pushes = [p for p in pushes if p.t < t_final]
    if fall is not None and not isinstance(fall, FallCriteria):
        raise ValueError(f"fall must be a FallCriteria or None, got {type(fall).__name__}")
    if profile not in _PROFILES:
        raise ValueError(f"profile must be 'physical' or 'paper', got {profile!r}")
    rtol = _real(rtol, "rtol", positive=True)
    atol = _real(atol, "atol", positive=True)
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    if isinstance(max_impacts, bool) or not isinstance(max_impacts, (int, np.integer)):
        raise ValueError(f"max_impacts must be an int, got {max_impacts!r}")
    if max_impacts < 0:
        raise ValueError(f"max_impacts must be >= 0, got {max_impacts!r}")
    lift_clearance = _real(lift_clearance, "lift_clearance", positive=True)
    record_rate = _real(record_rate, "record_rate", positive=True)
    h_sw0 = float(biped.swing_ankle_height(x0[:5], mode))
    if events and h_sw0 < -_ON_GROUND:
        raise ValueError(f"x0: the swing ankle is {-h_sw0:.3g} m below the ground")

    sim = _Sim(biped, ctl, fall, profile, events, lift_clearance, method, rtol, atol)
    sim.start(x0, mode, stance_x0, armed=h_sw0 > _ON_GROUND, max_impacts=max_impacts)
    if rate is not None:
        sim.run_zoh(t_final, rate, pushes, resample_on_impact)
    else:
        sim.run_continuous(t_final, record_rate, pushes)
    return sim.finish(t_final, rate, profile)
