"""The speed-ramp run: stand → accelerate in steps to the top speed → slow down → walk
backward → stop, a few steps per commanded speed, on the speed-family graph.

The graph (``configs/speeds.toml``) has one motion per speed of the gait family
(gaits/speeds/) plus stand-still, each with the cost (S1) of :mod:`gbmpc.graph.speeds`
(fitted γ, price of time γ v*) and its commanded speed stored in its subgraph.  A commanded
speed is mapped to the motion whose commanded speed is nearest
(:func:`motion_for_speed`, the same rule as ``GraphController.set_speed``); the run itself is
:func:`gbmpc.scenario.run_paper_scenario` with that sequence of motions (requests take
effect at the next waypoint, ``steps_per_phase`` touchdowns per speed).

The achieved speed of a phase is measured over its steps after the first (the first step
of a phase is the switch): hip progress between the phase's first and last touchdown over
the time between them.  The run passes when every walking phase is within 5 % or 0.03 m/s
of its command, whichever is larger, and the robot does not fall.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "SpeedRamp",
    "SpeedRampResult",
    "motion_for_speed",
    "motion_speeds",
    "run_speed_ramp",
    "SPEED_TOL_REL",
    "SPEED_TOL_ABS",
]

SPEED_TOL_REL = 0.05
SPEED_TOL_ABS = 0.03


def motion_speeds(graph) -> dict[str, float]:
    """Commanded speed [m/s] of every speed motion of ``graph`` (subgraphs with a speed)."""
    return {k: float(s.speed) for k, s in graph.subgraphs.items() if s.speed is not None}


def motion_for_speed(graph, speed: float) -> str:
    """The motion whose commanded speed is nearest ``speed`` (ties: the slower one)."""
    sp = motion_speeds(graph)
    if not sp:
        raise ValueError("graph has no speed motions (subgraphs with a commanded speed)")
    if not np.isfinite(speed):
        raise ValueError(f"speed must be finite, got {speed!r}")
    return min(sp, key=lambda k: (abs(sp[k] - speed), abs(sp[k])))


@dataclass(frozen=True)
class SpeedRamp:
    """The schedule of the speed-ramp run.

    Attributes
    ----------
    speeds : tuple of float
        Commanded speeds in turn [m/s] (0 = stop: the stand-still motion); the last is
        normally 0.  The default steps by 0.1 m/s, the family's spacing: a switch to a
        neighbouring speed takes one half cycle in the graph (3 edges, ``Graph.check``), so
        each phase's first step is the switch and the others walk at the new speed.  The
        reversal 0.1 → -0.2 m/s is the quickest in the graph (4 edges; 0.1 → -0.1 takes 7)
        and is held for two phases: a speed repeated is one phase of twice the steps (the
        controller sees no switch).
    steps_per_phase : int
        Touchdowns per commanded speed.
    stand_time, settle_time : float
        Standing before the first command and simulated after the last [s].
    law : str
        Controller feedback law.
    rate : float or None
        Control rate [Hz].
    """

    speeds: tuple[float, ...] = (
        *(0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0),
        *(0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1),
        *(-0.2, -0.2, -0.3, -0.4, -0.5, 0.0),
    )
    steps_per_phase: int = 4
    stand_time: float = 1.0
    settle_time: float = 3.0
    law: str = "reanchor"
    rate: float | None = 1000.0

    def __post_init__(self) -> None:
        if not self.speeds:
            raise ValueError("SpeedRamp.speeds must name at least one speed")
        for v in self.speeds:
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
                raise ValueError(f"SpeedRamp.speeds must be finite numbers [m/s], got {v!r}")
        if isinstance(self.steps_per_phase, bool) or not isinstance(self.steps_per_phase, int):
            raise ValueError(
                f"SpeedRamp.steps_per_phase must be an integer >= 2, got {self.steps_per_phase!r}"
            )
        if self.steps_per_phase < 2:
            raise ValueError(
                f"SpeedRamp.steps_per_phase must be >= 2 (the first step of a phase is the "
                f"switch), got {self.steps_per_phase!r}"
            )


@dataclass(frozen=True)
class SpeedRampResult:
    """Outcome of :func:`run_speed_ramp`: the scenario result and the per-phase speeds."""

    scenario: object  # gbmpc.scenario.ScenarioResult
    ramp: SpeedRamp
    motions: tuple[str, ...]
    commanded: dict  # motion -> commanded speed

    def phases(self) -> list[dict]:
        """The summary phases with ``commanded_speed_mps``, the achieved speed over the
        steps after the first, its error and whether it is within tolerance."""
        res = self.scenario
        tr = res.trajectory
        out = []
        for ph in res.phases():
            v = self.commanded.get(ph["motion"])
            ph = dict(ph)
            ph["commanded_speed_mps"] = v
            t0, t1 = ph["t_start_s"], ph["t_start_s"] + ph["duration_s"]
            ev = [e for e in tr.events if t0 < e.t <= t1 + 1e-12]
            ach = None
            if len(ev) >= 3 and v is not None and v != 0.0:
                # from the first touchdown of the phase (the switch step done) to the last
                i0 = int(np.searchsorted(tr.t, ev[0].t))
                i1 = int(np.searchsorted(tr.t, ev[-1].t))
                dt = tr.t[i1] - tr.t[i0]
                ach = float((tr.hip[i1, 0] - tr.hip[i0, 0]) / dt) if dt > 0 else None
            ph["achieved_speed_mps"] = ach
            ph["speed_steps"] = max(len(ev) - 1, 0)
            if ach is not None:
                tol = max(SPEED_TOL_REL * abs(v), SPEED_TOL_ABS)
                ph["speed_error_mps"] = ach - v
                ph["speed_ok"] = bool(abs(ach - v) <= tol)
            out.append(ph)
        return out

    @property
    def ok(self) -> bool:
        ph = self.phases()
        walking = [p for p in ph if p["commanded_speed_mps"] not in (None, 0.0)]
        return (
            not self.scenario.trajectory.fell
            and bool(walking)
            and all(p.get("speed_ok", False) for p in walking)
        )

    def speed_trace(self, window: int = 2):
        """(t, commanded, achieved) at every touchdown: the command in effect and the hip
        speed over the last ``window`` steps [s, m/s, m/s]."""
        res = self.scenario
        tr = res.trajectory
        t_ev = np.array([e.t for e in tr.events])
        idx = np.searchsorted(tr.t, t_ev)
        hip = tr.hip[np.minimum(idx, len(tr.t) - 1), 0]
        ach = np.full(len(t_ev), np.nan)
        for k in range(window, len(t_ev)):
            ach[k] = (hip[k] - hip[k - window]) / (t_ev[k] - t_ev[k - window])
        lab = res.motion[np.minimum(idx, len(tr.t) - 1)]
        com = np.array([self.commanded.get(str(m), np.nan) for m in lab])
        return t_ev, com, ach

    def summary(self) -> dict:
        s = self.scenario.summary()
        s["scenario"]["name"] = "speed-ramp"
        s["scenario"]["speeds_mps"] = list(self.ramp.speeds)
        s["scenario"]["motions"] = list(self.motions)
        s["phases"] = self.phases()
        s["speed_tracking"] = {
            "ok": self.ok,
            "tolerance": f"max({SPEED_TOL_REL:g} * |v|, {SPEED_TOL_ABS:g} m/s)",
            "commanded_speeds_mps": self.commanded,
        }
        return s


def run_speed_ramp(
    graph, ramp: SpeedRamp | None = None, *, biped=None, plant=None
) -> SpeedRampResult:
    """Run the speed ramp on a speed-family graph in the hybrid simulator."""
    from gbmpc.scenario import PaperScenario, run_paper_scenario

    ramp = ramp or SpeedRamp()
    names = tuple(motion_for_speed(graph, v) for v in ramp.speeds)
    sp = motion_speeds(graph)
    stand = motion_for_speed(graph, 0.0)
    if sp[stand] != 0.0:
        raise ValueError("the speed graph needs a stand-still motion with speed = 0")
    sc = PaperScenario(
        stand_motion=stand,
        sequence=names,
        steps_per_phase=ramp.steps_per_phase,
        stand_time=ramp.stand_time,
        settle_time=ramp.settle_time,
        law=ramp.law,
        rate=ramp.rate,
    )
    # the family's half cycles last at most 0.6 s: the default budget of the paper's run
    # (1.1 s per step) would simulate a minute of standing after the last step
    n_steps = ramp.steps_per_phase * max(1, len(names) - 1)
    t_final = ramp.stand_time + 0.65 * (n_steps + 4) + ramp.settle_time
    res = run_paper_scenario(graph, sc, biped=biped, t_final=t_final, plant=plant)
    return SpeedRampResult(res, ramp, names, {k: sp[k] for k in dict.fromkeys(names)})
