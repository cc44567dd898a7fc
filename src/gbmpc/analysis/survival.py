"""Survival sweeps: the largest push and torso-mass error a law survives, by bisection.

Moved from :mod:`gbmpc.controller` (the analysis layer sits above the controller and the
plants).  :func:`run_scenario` simulates one motion on its own cycle under a law of
:class:`gbmpc.controller.GraphController`; :func:`survival_sweep` bisects the largest horizontal
push and torso-mass error with which the run completes its touchdowns.  Bisection assumes
survival is monotone in the size of the disturbance, which it need not be: the grid rule of
:mod:`gbmpc.analysis.robustness` does not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from gbmpc.controller import LAWS, GraphController
from gbmpc.graph import Graph
from gbmpc.model import Biped
from gbmpc.simulate import Push, simulate

__all__ = ["Scenario", "SurvivalResult", "run_scenario", "survival_sweep"]


@dataclass(frozen=True)
class Scenario:
    """A run for :func:`survival_sweep`.

    Attributes
    ----------
    motion : str
        The active motion (no switching).
    start : int or str
        Start node (index or name); the run starts exactly on it.
    steps : int
        The run must complete this many touchdowns without falling to survive.
    push_step : int
        The push comes during this step (0 = the first edge sequence up to the first
        touchdown, 1 = between the first and second touchdown, ...).
    push_phase : float
        Where in that step, as a fraction in [0, 1) of the nominal step duration.
    push_point : str
        Where the push acts (a :class:`gbmpc.simulate.Push` point).
    rate : float or None
        Control rate [Hz] (None = continuous).
    profile : str
        Simulator profile ("physical" or "paper").
    mass_param : str
        The :class:`BipedParams` field scaled by the mass error (torso by default).
    controller : dict
        Extra keyword arguments of :class:`GraphController`.
    """

    motion: str
    start: int | str
    steps: int = 4
    push_step: int = 1
    push_phase: float = 0.5
    push_point: str = "torso_com"
    rate: float | None = 1000.0
    profile: str = "physical"
    mass_param: str = "m_body"
    controller: dict = field(default_factory=dict)


@dataclass(frozen=True)
class SurvivalResult:
    """Per law: the largest forward and backward pushes [N s] and torso mass errors survived.

    ``push_forward`` / ``push_backward`` are the largest impulses (horizontal, at the scenario's
    phase) with which the run still completes ``steps`` touchdowns, to the bisection's
    resolution (``nan`` if the undisturbed run already fails); ``mass_up`` / ``mass_down`` the
    largest relative mass errors (+/-) of ``mass_param`` in the simulated robot.  ``sims``: number
    of simulations; ``nominal_steps``: touchdowns of the undisturbed run; ``detail``: per trial
    (kind, value, survived, steps, failure).
    """

    law: str
    push_forward: float
    push_backward: float
    mass_up: float
    mass_down: float
    nominal_survives: bool
    nominal_steps: int
    push_time: float
    sims: int
    detail: tuple = ()


def _node_index(graph: Graph, start) -> int:
    if isinstance(start, str):
        hit = np.flatnonzero(graph.names == start)
        if not hit.size:
            raise ValueError(f"start must be a node name of the graph, got {start!r}")
        return int(hit[0])
    i = int(start)
    if not 0 <= i < graph.n_nodes:
        raise ValueError(f"start must be a node index in [0, {graph.n_nodes}), got {start!r}")
    return i


def run_scenario(
    graph: Graph,
    scenario: Scenario,
    law: str,
    *,
    biped=None,
    sim_biped=None,
    pushes=(),
    t_final=None,
):
    """Simulate ``scenario`` under ``law``; returns (Trajectory, GraphController).

    ``biped`` is the controller's model, ``sim_biped`` the simulated robot (default: the same).
    The run stops after ``scenario.steps`` touchdowns (``max_impacts``) or at ``t_final``
    (default: ``steps`` times 3 s).
    """
    biped = biped if biped is not None else Biped()
    sim_biped = sim_biped if sim_biped is not None else biped
    node = _node_index(graph, scenario.start)
    ctl = GraphController(graph, biped, scenario.motion, law, **scenario.controller)
    x0 = graph.states[node]
    mode0 = str(graph.modes[node])
    ctl.reset(x0, mode0)
    tf = float(t_final) if t_final is not None else 3.0 * scenario.steps
    traj = simulate(
        sim_biped,
        ctl,
        x0,
        mode0,
        tf,
        rate=scenario.rate,
        disturbances=pushes,
        profile=scenario.profile,
        max_impacts=scenario.steps,
    )
    return traj, ctl


def _survives(traj, steps: int) -> bool:
    return (not traj.fell) and len(traj.events) >= steps


def _bisect(ok_at, hi: float, iters: int) -> float:
    """Largest value in [0, hi] with ok_at(value) (assumed monotone), by bisection."""
    if ok_at(hi):
        return hi
    lo = 0.0
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if ok_at(mid):
            lo = mid
        else:
            hi = mid
    return lo


def survival_sweep(
    graph: Graph,
    scenario: Scenario,
    laws=LAWS,
    *,
    biped: Biped | None = None,
    push_max: float = 40.0,
    mass_max: float = 0.5,
    iters: int = 5,
    directions=("forward", "backward"),
    mass_signs=("up", "down"),
) -> dict[str, SurvivalResult]:
    """Per law, the largest horizontal push and torso mass error the scenario survives.

    The nominal run (no disturbance) gives the touchdown times; the push (``Push`` at
    ``scenario.push_point``) comes at ``t_i + push_phase (t_i+1 - t_i)`` with ``t_i`` the
    ``push_step``-th touchdown (``t_0 = 0``).  Survival = ``scenario.steps`` touchdowns without a
    fall.  Each quantity is bisected on [0, push_max] N s or [0, mass_max] (relative mass error
    of ``scenario.mass_param`` in the simulated robot only) with ``iters`` halvings (resolution
    ``max / 2**iters``), assuming survival is monotone in the size of the disturbance (it need
    not be; the trials are in ``detail``).

    Returns
    -------
    dict law -> SurvivalResult
    """
    biped = biped if biped is not None else Biped()
    for law in laws:
        if law not in LAWS:
            raise ValueError(f"laws must be a subset of {LAWS}, got {law!r}")
    if not 0.0 <= scenario.push_phase < 1.0:
        raise ValueError(f"scenario.push_phase must be in [0, 1), got {scenario.push_phase!r}")
    out = {}
    for law in laws:
        out[law] = _sweep_law(
            graph, scenario, law, biped, push_max, mass_max, iters, directions, mass_signs
        )
    return out


def _sweep_law(graph, scenario, law, biped, push_max, mass_max, iters, directions, mass_signs):
    trials = []

    def run(kind, value, pushes=(), sim_biped=None):
        traj, _ = run_scenario(
            graph, scenario, law, biped=biped, sim_biped=sim_biped, pushes=pushes
        )
        ok = _survives(traj, scenario.steps)
        trials.append((kind, float(value), ok, len(traj.events), traj.failure))
        return traj, ok

    nominal, nom_ok = run("nominal", 0.0)
    times = [0.0] + [e.t for e in nominal.events]
    i = scenario.push_step
    if nom_ok and i + 1 < len(times):
        t_push = times[i] + scenario.push_phase * (times[i + 1] - times[i])
    else:
        t_push = math.nan
    res = {
        "push_forward": math.nan,
        "push_backward": math.nan,
        "mass_up": math.nan,
        "mass_down": math.nan,
    }
    if nom_ok:
        for direction in directions:
            sgn = 1.0 if direction == "forward" else -1.0
            res[f"push_{direction}"] = _bisect(
                lambda p, s=sgn, d=direction: run(
                    f"push_{d}", p, (Push(t_push, s * p, scenario.push_point),)
                )[1],
                push_max,
                iters,
            )
        base = biped.params
        m0 = getattr(base, scenario.mass_param)
        for sign in mass_signs:
            sgn = 1.0 if sign == "up" else -1.0
            hi = mass_max if sgn > 0 else min(mass_max, 0.9)
            res[f"mass_{sign}"] = _bisect(
                lambda r, s=sgn, k=sign: run(
                    f"mass_{k}",
                    r,
                    sim_biped=Biped(replace(base, **{scenario.mass_param: m0 * (1.0 + s * r)})),
                )[1],
                hi,
                iters,
            )
    return SurvivalResult(
        law=law,
        nominal_survives=nom_ok,
        nominal_steps=len(nominal.events),
        push_time=t_push,
        sims=len(trials),
        detail=tuple(trials),
        **res,
    )
