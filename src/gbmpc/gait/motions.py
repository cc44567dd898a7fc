"""The III-F controller along a cycle, and the designer's stand-still motion and posture."""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq, minimize

from gbmpc import constraints as cons
from gbmpc.gait.problem import leg_ik
from gbmpc.gait.result import Gait, Waypoint
from gbmpc.validation import check_real

__all__ = ["CycleController", "rest_posture", "stand_still", "run_design"]


class CycleController:
    """The real-time input of III-F along a gait cycle, for :func:`gbmpc.simulate.simulate`.

    ``u(t) = F_I(q)^-1 (v*(t) - G_I(q, q̇))`` (exact inverse dynamics on the measured state)
    with the cubic of the current edge.  The first edge of each half cycle is re-anchored at
    the measured post-impact state (``on_impact``); edges are timed from the actual
    touchdown, and the last edge of a half cycle extrapolates its cubic until the swing foot
    actually strikes.  Between impacts it is a pure function of (t, x).
    """

    def __init__(self, biped, gait: Gait, mode0: str = "L", t0: float = 0.0) -> None:
        if gait.kind != "walk":
            raise ValueError("CycleController needs a walking gait")
        self.biped, self.gait = biped, gait
        self.half = 0 if mode0 == "L" else 1
        self.t0 = float(t0)
        self.anchor = None

    def _edge(self, t):
        g = self.gait
        even = self.half % 2 == 0
        first, second = (("a", "b"), ("b", "c")) if even else (("d", "e"), ("e", "f"))
        mode = "L" if even else "R"
        tau = t - self.t0
        if tau < g.T1:
            x0 = self.anchor if self.anchor is not None else g.x(first[0])
            return x0, g.x(first[1]), g.T1, tau, mode
        return g.x(second[0]), g.x(second[1]), g.T - g.T1, tau - g.T1, mode

    def update(self, t, x):
        from gbmpc.transition import realtime_input

        x0, x1, h, tau, mode = self._edge(t)
        x = np.asarray(x, dtype=float)
        return realtime_input(self.biped, x0, x1, h, tau, x[:5], x[5:], mode)

    def on_impact(self, t, x_plus, new_mode):
        self.half += 1
        self.t0 = float(t)
        self.anchor = np.asarray(x_plus, dtype=float).copy()


def stand_still(biped, posture=None, h: float = 0.5, knee: float = 0.1, lift: float = 0.05) -> Gait:
    """The one-waypoint stand-still motion (a self-loop of time ``h``, gamma = 0).

    Parameters
    ----------
    posture : array_like (5,), optional
        The posture q (mode L, zero velocity).  Default: upright torso, stance knee bent by
        ``knee`` rad, swing ankle ``lift`` m above the stance ankle right beside it, and the
        stance hip chosen so that the centre of mass is over the stance ankle.
    h : float
        Self-loop time [s].
    """
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"h must be a positive time, got {h!r}")
    if posture is None:

        def swing(thl):
            p_l, _ = biped.ankle_positions(np.array([0.0, thl, 0.0, knee, 0.0]))
            hr, kr, _ = leg_ik(biped, p_l + np.array([0.0, lift]), 0.0)
            return np.array([0.0, thl, hr, knee, kr])

        def f(thl):
            q = swing(thl)
            return biped.com_position(q)[0] - biped.ankle_positions(q)[0][0]

        q = swing(brentq(f, -0.5, 0.8))
    else:
        q = np.asarray(posture, dtype=float)
        if q.shape != (5,) or not np.all(np.isfinite(q)):
            raise ValueError(f"posture must be 5 finite angles, got {posture!r}")
    mode = biped.mode_of(q)
    if mode is None:
        raise ValueError("stand-still posture must have one foot lower than the other")
    qd = np.zeros(5)
    x = np.concatenate([q, qd])
    qq, qqd, v = cons.hermite(x, x, h, np.linspace(0, 1, 5))
    u = biped.inverse_dynamics_batch(qq, qqd, v, mode)
    gr = biped.ground_reaction_batch(qq, qqd, v, mode)
    W = biped.total_mass * biped.params.gravity
    uu = float(u[0] @ u[0])
    com = biped.com_position(q)
    st = biped.stance_ankle(q, mode)
    g = Gait(
        gamma=0.0,
        profile="physical",
        cost="exact",
        T1=float(h),
        T=float(h),
        waypoints={"a": Waypoint(q.copy(), qd, mode)},
        kind="stand",
    )
    g.metrics = dict(
        J_cycle_exact=uu * h,
        J_cycle_midpoint=uu * h,
        speed=0.0,
        step_length=0.0,
        progress=0.0,
        transition_cost_exact=[uu * h],
        transition_cost_midpoint=[uu * h],
        torques=[float(x) for x in u[0]],
        min_normal_fraction=float(gr["force"][0, 1] / W),
        cop=float(gr["cop"][0]),
        com_offset=float(com[0] - st[0]),
        swing_height=float(biped.swing_ankle_height(q, mode)),
    )
    return g


def _rest_constraints(biped, q, lift, reach, com_window, knee, torso_max):
    """Inequalities (≥ 0) of :func:`rest_posture` at q (mode L, at rest)."""
    p_l, p_r = biped.ankle_positions(q)
    dy = p_r[1] - p_l[1]
    return np.array(
        [
            dy - lift[0],
            lift[1] - dy,
            reach - abs(p_r[0] - p_l[0]),
            com_window - abs(biped.com_position(q)[0] - p_l[0]),
            q[3] - knee,
            q[4],
            torso_max - abs(q[0]),
        ]
    )


def rest_posture(
    biped,
    lift: tuple[float, float] = (0.05, 0.08),
    reach: float = 0.10,
    com_window: float = 0.01,
    knee: float = 0.1,
    torso_max: float = float(np.deg2rad(45.0)),
) -> np.ndarray:
    """The stand-still posture (mode L, q̇ = 0) of least holding effort ``uᵀu`` [N² m²].

    At rest the input is the gravity torque of the posture; minimised (SLSQP from four starts:
    :func:`stand_still`'s default posture and three with the swing foot behind, beside and
    ahead) subject to: the swing ankle ``lift`` [m] (min, max) above the stance ankle and at
    most ``reach`` [m] from it horizontally, the centre of mass within ``com_window`` [m] of
    the stance ankle horizontally (the static CoP), the stance knee bent ≥ ``knee`` [rad], no
    swing-knee hyperextension, ``|θ_body| ≤ torso_max`` [rad] (each to 1e-6 m or rad).  Raises
    ``ValueError`` if no start reaches a feasible posture.

    Returns
    -------
    ndarray (5,)
        The posture q [rad].
    """
    lo, hi = (
        check_real(v, f"lift[{i}]", 0.0, None, lo_open=True, unit="m") for i, v in enumerate(lift)
    )
    if lo > hi:
        raise ValueError(f"lift must be (min, max) with min <= max [m], got {lift!r}")
    reach = check_real(reach, "reach", 0.0, None, lo_open=True, unit="m")
    com_window = check_real(com_window, "com_window", 0.0, None, lo_open=True, unit="m")
    torso_max = check_real(torso_max, "torso_max", 0.0, None, lo_open=True, unit="rad")
    knee = check_real(knee, "knee", 0.0, None, unit="rad")
    zero = np.zeros(5)

    def effort(q):
        u = biped.inverse_dynamics(q, zero, zero, "L")
        return float(u @ u)

    def ineq(q):
        return _rest_constraints(biped, q, (lo, hi), reach, com_window, knee, torso_max)

    starts = [stand_still(biped, knee=max(knee, 0.1), lift=lo).waypoints["a"].q]
    for thr, kr in ((-0.3, 0.9), (0.1, 0.7), (0.4, 1.0)):
        q0 = starts[0].copy()
        q0[2], q0[4] = thr, kr
        starts.append(q0)
    best = None
    for q0 in starts:
        r = minimize(
            effort,
            q0,
            method="SLSQP",
            constraints=[{"type": "ineq", "fun": ineq}],
            bounds=[(-torso_max, torso_max), (-1.0, 1.5), (-1.0, 1.5), (0.0, 2.0), (0.0, 2.0)],
            options={"maxiter": 500, "ftol": 1e-12},
        )
        if np.all(ineq(r.x) >= -1e-6) and (best is None or r.fun < best.fun):
            best = r
    if best is None:
        raise ValueError(
            "rest_posture: no feasible posture found (lift, reach, com_window, knee, torso_max)"
        )
    return np.asarray(best.x, dtype=float)


def run_design(
    gamma: float | None = None,
    profile: str | None = None,
    out=None,
    speed: float | None = None,
    config=None,
    progress: bool = True,
    biped=None,
    cost: str | None = None,
    seed: int | None = None,
) -> Gait:
    """What ``gbmpc gait`` does: read the config, optimise, write the JSON atomically.

    The design comes from ``config`` (TOML, :func:`gbmpc.gait.design.read_config`: its
    ``[start]`` table names warm starts, e.g. the shipped gait the config reproduces) or the
    defaults; ``gamma``, ``profile``, ``cost``, ``seed`` override it.  With ``speed`` the
    gait is the speed family's gait at that speed (:func:`gbmpc.gait.speed.design_for_speed`:
    the continuation chain from its anchor), on the physical design of ``config`` or, without
    one, :func:`gbmpc.gait.speed.speed_base`.
    """
    import os
    import tempfile
    from dataclasses import replace
    from pathlib import Path

    from gbmpc.gait.design import GaitDesign, StartSpec, read_config
    from gbmpc.gait.optimize import optimize_gait
    from gbmpc.gait.speed import design_for_speed, speed_base
    from gbmpc.model import Biped

    biped = biped or Biped()
    if config is not None:
        d, start = read_config(config)
    else:
        d, start = (speed_base() if speed is not None else GaitDesign()), StartSpec()
    if profile is not None and profile != d.profile:
        d = replace(d, profile=profile, cost=None)
    over = {k: v for k, v in (("gamma", gamma), ("cost", cost), ("seed", seed)) if v is not None}
    d = replace(d, **over)
    bar = None
    if progress:
        from tqdm import tqdm

        total = None if speed is not None else d.starts * (d.restarts + 1) * (d.maxfev + 1)
        desc = f"gait v*={speed:+g} m/s" if speed is not None else f"gait gamma={d.gamma:g}"
        bar = tqdm(total=total, desc=desc, unit="eval", smoothing=0.05)
    try:
        cb = bar.update if bar is not None else None
        if speed is not None:
            g = design_for_speed(biped, speed, d, progress=cb)
        else:
            g = optimize_gait(
                biped,
                d,
                initial=start.initial() or None,
                include_guess=start.include_guess,
                progress=cb,
            )
            if start.found_by:
                g.metrics["found_by"] = start.found_by
    finally:
        if bar is not None:
            bar.close()
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp")
        os.close(fd)
        try:
            g.to_json(tmp)
            os.replace(tmp, out)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return g
