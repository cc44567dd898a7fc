"""The paper's variable-speed run (Section IV) and its summary.

Start on the stand-still waypoint with the stand-still subgraph active; after ``stand_time``
switch to the first motion of ``sequence``; after every ``steps_per_phase`` touchdowns switch
to the next one (the paper: slow → fast → slow → stand still, three steps each); then keep
standing for ``settle_time``.  Switches are requests to :class:`gbmpc.controller.GraphController`
and take effect at the next waypoint.

The result holds the simulated :class:`gbmpc.simulate.Trajectory`, the motion in effect at
every sample, the controller's log and timing, and :meth:`ScenarioResult.summary` — the
``summary.json`` of ``gbmpc demo`` (schema ``gbmpc.summary/1``, documented in the README).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from gbmpc.controller import GraphController
from gbmpc.graph import Graph
from gbmpc.model import Biped
from gbmpc.plants import HybridPlant
from gbmpc.simulate import Trajectory, breakpoints

__all__ = ["PaperScenario", "ScenarioResult", "run_paper_scenario", "SUMMARY_SCHEMA"]

SUMMARY_SCHEMA = "gbmpc.summary/1"


@dataclass(frozen=True)
class PaperScenario:
    """The schedule of the paper's run.

    Attributes
    ----------
    stand_motion : str
        The stand-still motion (active at the start; its waypoint is the start state).
    sequence : tuple of str
        Motions requested in turn; the last one is normally the stand-still motion.
    steps_per_phase : int
        Touchdowns per walking phase before the next request.
    stand_time : float
        Time standing before the first request [s].
    settle_time : float
        Time simulated after the last request [s].
    law : str
        Controller feedback law ("paper" = III-F).
    rate : float or None
        Control rate [Hz] (zero-order hold); None = continuous.
    profile : str
        Simulator fall/contact profile ("physical" checks N, friction and the CoP).
    """

    stand_motion: str = "stand"
    sequence: tuple[str, ...] = ("slow", "fast", "slow", "stand")
    steps_per_phase: int = 3
    stand_time: float = 1.0
    settle_time: float = 3.0
    law: str = "paper"
    rate: float | None = 1000.0
    profile: str = "physical"

    def __post_init__(self) -> None:
        if not self.sequence:
            raise ValueError("sequence must name at least one motion")
        if not isinstance(self.steps_per_phase, int) or self.steps_per_phase < 1:
            raise ValueError(
                f"steps_per_phase must be an integer >= 1, got {self.steps_per_phase!r}"
            )
        for name in ("stand_time", "settle_time"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.rate is not None and not (np.isfinite(self.rate) and self.rate > 0):
            raise ValueError(f"rate must be > 0 or None, got {self.rate!r}")


class _Driver:
    """Wraps the controller: time/step-based motion requests and per-call timing."""

    def __init__(self, ctl: GraphController, scenario: PaperScenario, n_max: int) -> None:
        self.ctl = ctl
        self.sc = scenario
        self.walk_steps: int | None = None  # controller steps when walking was requested
        self.requests: list[tuple[float, str]] = []
        self.dt_ns = np.zeros(n_max, dtype=np.int64)
        self.decision = np.zeros(n_max, dtype=bool)
        self.n = 0

    def _request(self, t: float, name: str) -> None:
        self.ctl.set_motion(name)
        self.requests.append((float(t), name))

    def update(self, t, x):
        if self.walk_steps is None and t >= self.sc.stand_time:
            self.walk_steps = self.ctl.steps
            self._request(t, self.sc.sequence[0])
        n_log = len(self.ctl.log)
        t0 = time.perf_counter_ns()
        u = self.ctl.update(t, x)
        dt = time.perf_counter_ns() - t0
        if self.n < len(self.dt_ns):
            self.dt_ns[self.n] = dt
            self.decision[self.n] = len(self.ctl.log) != n_log
            self.n += 1
        return u

    def on_impact(self, t, x_plus, new_mode):
        self.ctl.on_impact(t, x_plus, new_mode)
        if self.walk_steps is None:
            return
        k = len(self.requests)  # requests so far; the k-th next is due after k phases
        if k < len(self.sc.sequence):
            if self.ctl.steps - self.walk_steps >= k * self.sc.steps_per_phase:
                self._request(t, self.sc.sequence[k])


@dataclass(frozen=True)
class ScenarioResult:
    """Outcome of :func:`run_paper_scenario`.

    Attributes
    ----------
    trajectory : Trajectory
        The simulated run.
    motion : ndarray (n,) of str
        Motion in effect (the controller's active subgraph) at each sample.
    requests : list of (t, motion)
        When each motion was requested.
    controller : GraphController
        The controller after the run (log, segments, reference).
    update_us : ndarray
        Wall time of every ``update`` call [µs].
    decision : ndarray of bool
        Which calls took a waypoint decision (started an edge).
    wall_time_s : float
        Wall time of the simulation [s].
    scenario : PaperScenario
    """

    trajectory: Trajectory
    motion: np.ndarray
    requests: list
    controller: GraphController
    update_us: np.ndarray
    decision: np.ndarray
    wall_time_s: float
    scenario: PaperScenario
    graph: Graph = field(repr=False)
    plant: str = "hybrid"
    plant_parameters: dict = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ metrics
    def phases(self) -> list[dict]:
        """Per contiguous block of one motion in effect: the metrics of the summary."""
        tr, lab = self.trajectory, self.motion
        out = []
        start = 0
        for i in range(1, len(lab) + 1):
            if i == len(lab) or lab[i] != lab[start]:
                out.append(_phase_metrics(tr, start, i, str(lab[start])))
                start = i
        return out

    def max_deviation(self) -> float:
        """Max |q − q*| [rad] over the run, q* the controller's (re-anchored) cubic."""
        tr, ctl = self.trajectory, self.controller
        dev = 0.0
        for i in range(len(tr.t)):
            try:
                q_ref, _, _ = ctl.reference(tr.t[i])
            except (RuntimeError, ValueError):
                continue
            dev = max(dev, float(np.max(np.abs(tr.x[i, :5] - q_ref))))
        return dev

    def summary(self) -> dict:
        """The run's summary (schema ``gbmpc.summary/1``)."""
        tr = self.trajectory
        us = self.update_us
        dec = us[self.decision] if np.any(self.decision) else np.array([np.nan])
        within = us[~self.decision] if np.any(~self.decision) else np.array([np.nan])
        g = self.graph
        extra = {"plant": self.plant}
        if self.plant_parameters:
            extra["plant_parameters"] = self.plant_parameters
        return {
            "schema": SUMMARY_SCHEMA,
            **extra,
            "scenario": {
                "sequence": list(self.scenario.sequence),
                "steps_per_phase": self.scenario.steps_per_phase,
                "law": self.scenario.law,
                "rate_hz": self.scenario.rate,
                "profile": self.scenario.profile,
                "requests": [{"t": float(t), "motion": m} for t, m in self.requests],
            },
            "phases": self.phases(),
            "run": {
                "fell": bool(tr.fell),
                "failure": tr.failure,
                "status": tr.status,
                "steps": int(tr.steps),
                "duration_s": float(tr.t[-1] - tr.t[0]),
                "distance_m": float(tr.distance),
                "torque_cost": float(tr.cost()),
                "max_deviation_rad": self.max_deviation(),
                "wall_time_s": self.wall_time_s,
                "steps_per_motion": self.controller.steps_per_motion(),
            },
            "controller": {
                "law": self.controller.law,
                "calls": int(len(us)),
                "update_us_median": float(np.median(within)),
                "update_us_p99": float(np.percentile(within, 99)),
                "update_us_max": float(np.max(within)),
                "decision_us_median": float(np.median(dec)),
                "decision_us_p99": float(np.percentile(dec, 99)),
                "decisions": int(np.count_nonzero(self.decision)),
            },
            "graph": {
                "nodes": int(g.n_nodes),
                "times": int(len(g.T)),
                "edges": int(len(g.edges)),
                "motions": {k: float(v.gamma) for k, v in g.subgraphs.items()},
                "N": int(next(iter(g.subgraphs.values())).N),
            },
        }

    # ------------------------------------------------------------------ figures
    def figures(self, out, gif: bool = True) -> dict[str, str]:
        """Write fig6_gait.png, fig7_phase.png, fig4_waypoints.png, joints.png, walk.gif."""
        from pathlib import Path

        from gbmpc import viz

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        biped = self.trajectory.biped
        files = {}
        files["fig6"] = viz.plot_stick_figures(
            biped,
            self.trajectory,
            out / "fig6_gait.png",
            every=0.1,
            motions=self.motion,
            title="Fig. 6 analogue: stand → slow → fast → slow → stand",
        )
        files["fig7"] = viz.plot_phase_portrait(
            biped, self.trajectory, out / "fig7_phase.png", motions=self.motion
        )
        g = self.graph
        groups = {m: g.states[g.motions == m] for m in dict.fromkeys(g.motions.tolist()) if m}
        files["fig4"] = viz.plot_waypoints(biped, groups, out / "fig4_waypoints.png")
        files["joints"] = viz.plot_trajectory(self.trajectory, out / "joints.png", biped=biped)
        files["fig5"] = viz.plot_graph(g, out / "fig5_graph.png", biped=biped)
        if getattr(self.trajectory, "contact", None) is not None:  # a MuJoCo run
            files["contact"] = viz.plot_contact_comparison(
                self.trajectory, out / "contact_mujoco.png", biped=biped
            )
        if gif:
            files["gif"] = viz.animate_trajectory(
                self.trajectory, out / "walk.gif", biped, fps=20, motions=self.motion
            )
        return {k: str(Path(v).name) for k, v in files.items()}


def _actuator_rates(x: np.ndarray) -> np.ndarray:
    """Rates of the six actuated angles (hips, knees, ankle dorsiflexions) (n, 6) [rad/s]."""
    qd = x[:, 5:]
    phi_shank_l = qd[:, 1] - qd[:, 0] - qd[:, 3]
    phi_shank_r = qd[:, 2] - qd[:, 0] - qd[:, 4]
    return np.column_stack([qd[:, 1], qd[:, 2], qd[:, 3], qd[:, 4], -phi_shank_l, -phi_shank_r])


def _phase_metrics(tr: Trajectory, i0: int, i1: int, motion: str) -> dict:
    t = tr.t[i0:i1]
    sl = slice(i0, i1)
    dur = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    dist = float(tr.hip[i1 - 1, 0] - tr.hip[i0, 0])
    ev = [e for e in tr.events if t[0] < e.t <= t[-1]]
    feet = [e.foothold_x for e in ev]
    prev = ([float(tr.stance_x[i0])] + feet)[: len(feet)]
    steps_len = [f - p for f, p in zip(feet, prev, strict=True)]
    u = tr.u[sl]
    power = np.sum(np.abs(u * _actuator_rates(tr.x[sl])), axis=1)
    work = float(np.trapezoid(power, t)) if len(t) > 1 else 0.0
    cost = float(np.trapezoid(np.sum(u * u, axis=1), t)) if len(t) > 1 else 0.0
    N = tr.force[sl, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        fr = np.abs(tr.force[sl, 0]) / N
    cop = tr.cop[sl]
    return {
        "motion": motion,
        "t_start_s": float(t[0]),
        "steps": len(ev),
        "duration_s": dur,
        "distance_m": dist,
        "mean_speed_mps": dist / dur if dur > 0 else 0.0,
        "step_length_m": float(np.mean(steps_len)) if steps_len else 0.0,
        "torque_cost": cost,
        "energy_per_m_J": work / dist if dist > 1e-6 else None,
        "torque_cost_per_m": cost / dist if dist > 1e-6 else None,
        "peak_torques_Nm": np.max(np.abs(u), axis=0).round(6).tolist(),
        "min_normal_force_N": float(np.nanmin(N)),
        "cop_range_m": [float(np.nanmin(cop)), float(np.nanmax(cop))],
        "max_friction_ratio": float(np.nanmax(fr)),
    }


def _effective_motion(traj: Trajectory, ctl: GraphController, first: str) -> np.ndarray:
    switches = [(d.t, d.motion) for d in ctl.log if d.event == "switch"]
    lab = np.full(len(traj.t), first, dtype=object)
    for t_sw, m in switches:
        lab[traj.t >= t_sw] = m
    return lab.astype(str)


def run_paper_scenario(
    graph: Graph,
    scenario: PaperScenario | None = None,
    *,
    biped: Biped | None = None,
    sim_biped: Biped | None = None,
    x0=None,
    pushes=(),
    t_final: float | None = None,
    plant=None,
) -> ScenarioResult:
    """Run the paper's variable-speed scenario in the hybrid simulator.

    Parameters
    ----------
    graph : Graph
        Must have the scenario's motions as subgraphs and a stand-still node of
        ``scenario.stand_motion``.
    scenario : PaperScenario, optional
    biped : Biped, optional
        The controller's model. ``sim_biped``: the simulated robot (default the same; pass a
        different one for a model error).
    x0 : array (10,), optional
        Initial state (default: exactly the stand-still node).
    pushes : sequence of gbmpc.simulate.Push
    t_final : float, optional
        Simulated time [s]; default: stand_time + 1.1 s per commanded step (plus 4 steps to
        come to rest) + settle_time.
    plant : gbmpc.plants.Plant, optional
        What the robot walks on (default: ``HybridPlant(sim_biped, profile=scenario.profile)``).
    """
    sc = scenario if scenario is not None else PaperScenario()
    missing = [m for m in (sc.stand_motion, *sc.sequence) if m not in graph.subgraphs]
    if missing:
        raise ValueError(
            f"graph has no subgraph for motion(s) {missing}; has {list(graph.subgraphs)}"
        )
    biped = biped if biped is not None else Biped()
    sim_biped = sim_biped if sim_biped is not None else biped
    stand_nodes = np.flatnonzero(graph.motions == sc.stand_motion)
    if not stand_nodes.size:
        raise ValueError(f"graph has no node of motion {sc.stand_motion!r}")
    node = int(stand_nodes[0])
    start = graph.states[node] if x0 is None else np.asarray(x0, dtype=float)
    mode0 = str(graph.modes[node])
    ctl = GraphController(graph, biped, sc.stand_motion, sc.law)
    ctl.reset(start, mode0)
    n_walk = sc.steps_per_phase * max(1, len(sc.sequence) - 1)
    tf = t_final if t_final is not None else sc.stand_time + 1.1 * (n_walk + 4) + sc.settle_time
    n_max = int((tf * (sc.rate or 2000.0)) * 1.2) + 1000
    drv = _Driver(ctl, sc, n_max)
    if sc.rate is None:
        # Continuous control: the solver may step over waypoints of a resting robot; zero
        # pushes make it stop at the planned stand-still waypoints and at the first request.
        from gbmpc.simulate import Push

        pushes = (*tuple(pushes), *breakpoints(ctl, sc.stand_time + 1.0), Push(sc.stand_time, 0.0))
    t0 = time.perf_counter()
    if plant is None:
        plant = HybridPlant(sim_biped, profile=sc.profile)
    traj = plant.simulate(drv, start, mode0, tf, rate=sc.rate, disturbances=pushes)
    wall = time.perf_counter() - t0
    motion = _effective_motion(traj, ctl, sc.stand_motion)
    return ScenarioResult(
        trajectory=traj,
        motion=motion,
        requests=list(drv.requests),
        controller=ctl,
        update_us=drv.dt_ns[: drv.n] / 1e3,
        decision=drv.decision[: drv.n],
        wall_time_s=wall,
        scenario=sc,
        graph=graph,
        plant=plant.name,
        plant_parameters=plant.parameters() if plant.name != "hybrid" else {},
    )
