"""The robustness benchmark of issue 10: pushes, model errors, noise and delay, on any plant.

Protocol (per plant, per controller law; :class:`RobustnessConfig` holds every number):

* **Single push.** Each gait (``slow``, ``fast``) is started exactly on its waypoint ``a``; a
  nominal run gives the touchdown times ``t_1, t_2, ...`` (``t_0 = 0``).  One horizontal push
  ``Push(t, ±P)`` on the torso CoM comes in step ``push_step`` at ``t_s + φ (t_s+1 − t_s)``,
  φ = 10/30/50/70/90 %.  A run survives when it completes ``further_steps`` touchdowns after the
  push without a fall.  The reported value is the largest P such that *every* push on the grid
  ``step, 2·step, ..., P`` survives (:func:`grid_survival`: a grid, scanned upward and stopped
  at the first failure -- survival is not monotone in P, so a bisection would over-report).
  ``None`` when the undisturbed run already fails; the grid's cap when nothing failed.
  The hybrid simulator applies a push as a velocity jump (the limit of a 1-ms force pulse).
* **Random pushes.** Poisson pushes (rate 1 per 2 s) of uniform magnitude in ``[−P, P]``
  (:func:`poisson_pushes`), ``trials`` seeded trials of ``random_steps`` steps per P: the mean
  number of touchdowns before the fall, censored at ``random_steps``.  The same seeds for every
  law (common random numbers).
* **The paper run** (stand 1 s → slow → fast → slow → stand, 3 steps each; :class:`PaperRun`)
  on the nominal plant, with the simulated torso mass ×0.8 … ×1.2 (the controller keeps the
  nominal model), with friction μ = 0.6, with sensor noise and with a 1-ms actuation delay
  (:mod:`gbmpc.analysis.perturb`).  ``completed`` = no fall and every commanded step taken.

A controller is given by a *factory* ``f(motion) -> Controller`` (the
:class:`gbmpc.realtime.Controller` protocol; the harness calls ``reset`` on the start state),
so any law or controller can be measured; :func:`law_factory` makes one for a law of
:class:`gbmpc.controller.GraphController`.  A plant is given by a factory ``g(biped, mu) ->
plant`` with ``plant.simulate(controller, x0, mode0, t_final, *, rate, disturbances,
max_impacts)`` (default :func:`gbmpc.analysis.plant.make_plant`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from gbmpc import controller as _controller
from gbmpc.analysis.perturb import ActuationDelay, SensorNoise, scaled_torso
from gbmpc.analysis.plant import make_plant
from gbmpc.graph import Graph
from gbmpc.model import Biped
from gbmpc.simulate import Push

__all__ = [
    "SCHEMA",
    "RobustnessConfig",
    "GridResult",
    "grid_survival",
    "poisson_pushes",
    "law_factory",
    "PaperRun",
    "push_map",
    "random_pushes",
    "paper_run_conditions",
    "evaluate_law",
    "run_robustness",
    "summary_markdown",
]

SCHEMA = "gbmpc.robustness/1"


def _tuple_of(values, name: str, *, lo: float, hi: float, closed_hi: bool = True) -> tuple:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a sequence of numbers, got {values!r}") from exc
    if not out:
        raise ValueError(f"{name} must not be empty")
    for v in out:
        if not (math.isfinite(v) and lo < v and (v <= hi if closed_hi else v < hi)):
            raise ValueError(f"{name} values must be in ({lo:g}, {hi:g}], got {values!r}")
    return out


@dataclass(frozen=True)
class RobustnessConfig:
    """Every number of the protocol (defaults: issue 10).

    Attributes
    ----------
    rate : float
        Control rate [Hz] (zero-order hold).
    gaits : tuple of str
        Motions of the single-push map (each started on its node ``<gait>.a``).
    phases : tuple of float
        Push instants as fractions of the pushed step, in (0, 1).
    push_step : int
        The pushed step (0 = from the start to the first touchdown).
    further_steps : int
        Touchdowns after the push a run must complete to survive.
    grid_step, grid_step_other : float
        Push grid [N s] of the headline law and of the others.
    grid_cap : float
        Largest push tried [N s].
    random_gait : str
        Motion of the random-push trials.
    random_P : tuple of float
        Bounds P [N s] of the uniform push magnitude.
    random_rate : float
        Mean pushes per second (Poisson).
    random_trials, random_steps : int
        Trials per P; steps per trial (the censoring bound).
    mass_scales : tuple of float
        Torso-mass factors of the simulated robot for the paper run.
    mu : float
        Friction coefficient of the friction run (the nominal plant has μ = ``mu_nominal``).
    mu_nominal : float
        Friction coefficient of every other run.
    sigma_q, sigma_qd : float
        Sensor-noise standard deviations [rad], [rad/s].
    delay : float
        Actuation delay [s] (a whole number of control ticks).
    seed : int
        Base seed (random pushes, sensor noise).
    """

    rate: float = 1000.0
    gaits: tuple[str, ...] = ("slow", "fast")
    phases: tuple[float, ...] = (0.1, 0.3, 0.5, 0.7, 0.9)
    push_step: int = 1
    further_steps: int = 5
    grid_step: float = 1.0
    grid_step_other: float = 2.0
    grid_cap: float = 40.0
    random_gait: str = "slow"
    random_P: tuple[float, ...] = (2.0, 5.0, 10.0, 15.0)
    random_rate: float = 0.5
    random_trials: int = 20
    random_steps: int = 40
    mass_scales: tuple[float, ...] = (0.8, 0.9, 1.1, 1.2)
    mu: float = 0.6
    mu_nominal: float = 0.8
    sigma_q: float = 1e-3
    sigma_qd: float = 1e-2
    delay: float = 1e-3
    seed: int = 0

    def __post_init__(self) -> None:
        if not (isinstance(self.rate, int | float) and math.isfinite(self.rate) and self.rate > 0):
            raise ValueError(f"rate must be a finite number > 0 [Hz], got {self.rate!r}")
        if not self.gaits or not all(isinstance(g, str) for g in self.gaits):
            raise ValueError(f"gaits must be a non-empty tuple of motion names, got {self.gaits!r}")
        object.__setattr__(self, "gaits", tuple(self.gaits))
        object.__setattr__(
            self, "phases", _tuple_of(self.phases, "phases", lo=0.0, hi=1.0, closed_hi=False)
        )
        for name in ("push_step", "further_steps", "random_trials", "random_steps", "seed"):
            v = getattr(self, name)
            low = 0 if name in ("push_step", "seed") else 1
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
        for name in ("grid_step", "grid_step_other", "grid_cap", "random_rate"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if self.grid_cap < max(self.grid_step, self.grid_step_other):
            raise ValueError(f"grid_cap must be >= the grid steps, got {self.grid_cap!r}")
        object.__setattr__(
            self, "random_P", _tuple_of(self.random_P, "random_P", lo=0.0, hi=math.inf)
        )
        object.__setattr__(
            self, "mass_scales", _tuple_of(self.mass_scales, "mass_scales", lo=0.0, hi=10.0)
        )
        for name in ("mu", "mu_nominal", "sigma_q", "sigma_qd", "delay"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        ticks = self.delay * self.rate
        if self.delay > 0 and (abs(ticks - round(ticks)) > 1e-9 or round(ticks) < 1):
            raise ValueError(
                f"delay must be a whole number (>= 1) of control ticks 1/rate, got {self.delay!r}"
            )

    @classmethod
    def quick(cls, **overrides) -> RobustnessConfig:
        """A CI-sized protocol: the 50 % push on a 10 N s grid to 20 N s, 2 trials of 10 steps."""
        base = dict(
            phases=(0.5,),
            grid_step=10.0,
            grid_step_other=10.0,
            grid_cap=20.0,
            random_P=(5.0,),
            random_trials=2,
            random_steps=10,
            mass_scales=(1.2,),
        )
        base.update(overrides)
        return cls(**base)

    @property
    def delay_ticks(self) -> int:
        return int(round(self.delay * self.rate))


# ------------------------------------------------------------------------------- grid rule
@dataclass(frozen=True)
class GridResult:
    """Outcome of :func:`grid_survival`.

    ``P`` is the largest grid value up to which every grid push survived (0 if the first
    failed); ``censored`` is True when nothing failed up to the cap (the true P may be larger);
    ``first_failure`` the failing grid value (None if none); ``trials`` the (value, survived)
    pairs tried, in order.
    """

    P: float
    censored: bool
    first_failure: float | None
    trials: tuple[tuple[float, bool], ...]


def grid_survival(survives: Callable[[float], bool], step: float, cap: float) -> GridResult:
    """Largest P such that ``survives(p)`` for every p on the grid ``step, 2 step, ..., P``.

    The grid is scanned upward and the scan stops at the first failure (survival need not be
    monotone in p: a success above a failure does not count).

    Parameters
    ----------
    survives : callable float -> bool
    step : float
        Grid spacing (> 0).
    cap : float
        Largest grid value tried (>= step); the grid is ``k step`` for ``k = 1 .. floor(cap /
        step)``.
    """
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step must be a finite number > 0, got {step!r}")
    if not (math.isfinite(cap) and cap >= step):
        raise ValueError(f"cap must be a finite number >= step, got {cap!r}")
    n = int(math.floor(cap / step + 1e-9))
    trials = []
    last = 0.0
    for k in range(1, n + 1):
        p = k * step
        ok = bool(survives(p))
        trials.append((p, ok))
        if not ok:
            return GridResult(P=last, censored=False, first_failure=p, trials=tuple(trials))
        last = p
    return GridResult(P=last, censored=True, first_failure=None, trials=tuple(trials))


# ---------------------------------------------------------------------------- random pushes
def poisson_pushes(
    rng: np.random.Generator,
    t_final: float,
    P: float,
    rate: float = 0.5,
    point: str = "torso_com",
) -> tuple[Push, ...]:
    """Horizontal pushes at the events of a Poisson process, magnitudes uniform in [−P, P].

    Parameters
    ----------
    rng : numpy.random.Generator
    t_final : float
        Pushes are drawn on (0, t_final) [s].
    P : float
        Bound of the impulse [N s] (>= 0).
    rate : float
        Mean number of pushes per second (> 0); inter-arrival times are exponential with mean
        ``1 / rate``.
    point : str
        Where the pushes act (:class:`gbmpc.simulate.Push`).
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy Generator, got {type(rng).__name__}")
    if not (math.isfinite(t_final) and t_final > 0):
        raise ValueError(f"t_final must be a finite number > 0, got {t_final!r}")
    if not (math.isfinite(P) and P >= 0):
        raise ValueError(f"P must be a finite number >= 0, got {P!r}")
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a finite number > 0, got {rate!r}")
    out = []
    t = float(rng.exponential(1.0 / rate))
    while t < t_final:
        out.append(Push(t, float(rng.uniform(-P, P)), point))
        t += float(rng.exponential(1.0 / rate))
    return tuple(out)


# ---------------------------------------------------------------------------- controllers
ControllerFactory = Callable[[str], object]


def law_factory(graph: Graph, biped: Biped | None = None, law: str = "paper", **kwargs):
    """A factory ``f(motion) -> GraphController(graph, biped, motion, law, **kwargs)``.

    ``law`` must be in :data:`gbmpc.controller.LAWS` (read when called, so new laws count).
    """
    if law not in _controller.LAWS:
        raise ValueError(f"law must be one of {_controller.LAWS}, got {law!r}")
    biped = biped if biped is not None else Biped()

    def factory(motion: str):
        return _controller.GraphController(graph, biped, motion, law, **kwargs)

    factory.law = law
    return factory


class PaperRun:
    """Drives the paper's run: stand, then each motion of ``sequence`` for ``steps`` steps.

    Wraps a controller started in ``stand_motion``: at the first tick at or after
    ``stand_time`` it requests ``sequence[0]``; after every ``steps`` further touchdowns the
    next one (as :mod:`gbmpc.scenario` does).  Implements the controller protocol.
    """

    def __init__(
        self,
        inner,
        sequence: Sequence[str] = ("slow", "fast", "slow", "stand"),
        steps: int = 3,
        stand_time: float = 1.0,
    ) -> None:
        self.inner = inner
        self.sequence = tuple(sequence)
        if not self.sequence:
            raise ValueError("sequence must name at least one motion")
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
        self.steps = steps
        self.stand_time = float(stand_time)
        self._requests = 0
        self._walk_impacts = 0

    @property
    def walking_steps(self) -> int:
        """Steps the schedule commands (before the last motion)."""
        return self.steps * max(1, len(self.sequence) - 1)

    def t_final(self, settle: float = 3.0) -> float:
        """The scenario's default duration: stand, 1.1 s per step (+4 to rest), settle."""
        return self.stand_time + 1.1 * (self.walking_steps + 4) + settle

    def reset(self, x0, mode: str | None = None, t0: float = 0.0):
        self._requests = 0
        self._walk_impacts = 0
        return self.inner.reset(x0, mode, t0)

    def set_motion(self, name: str) -> None:
        self.inner.set_motion(name)

    def update(self, t: float, x: np.ndarray) -> np.ndarray:
        if self._requests == 0 and t >= self.stand_time:
            self.inner.set_motion(self.sequence[0])
            self._requests = 1
        return self.inner.update(t, x)

    def on_impact(self, t: float, x_plus: np.ndarray, new_mode: str) -> None:
        self.inner.on_impact(t, x_plus, new_mode)
        if self._requests == 0:
            return
        self._walk_impacts += 1
        k = self._requests
        if k < len(self.sequence) and self._walk_impacts >= k * self.steps:
            self.inner.set_motion(self.sequence[k])
            self._requests += 1


# ---------------------------------------------------------------------------- the protocol
def _node(graph: Graph, name: str) -> int:
    hit = np.flatnonzero(graph.names == name)
    if not hit.size:
        raise ValueError(f"graph has no node {name!r} (start node of a gait)")
    return int(hit[0])


def _run(plant, factory, motion, x0, mode0, t_final, rate, pushes=(), max_impacts=1000, wrap=None):
    ctl = factory(motion)
    if wrap is not None:
        ctl = wrap(ctl)
    ctl.reset(x0, mode0)
    return plant.simulate(
        ctl, x0, mode0, t_final, rate=rate, disturbances=pushes, max_impacts=max_impacts
    )


def _outcome(traj) -> dict:
    return {
        "fell": bool(traj.fell),
        "steps": int(traj.steps),
        "failure": traj.failure,
        "fail_time": None if traj.fail_time is None else float(traj.fail_time),
    }


def _key(v: float) -> str:
    return f"{v:g}"


def _tick(progress):
    if progress is not None:
        progress.update(1)


def push_map(
    graph: Graph,
    factory: ControllerFactory,
    plant,
    config: RobustnessConfig,
    grid_step: float,
    *,
    progress=None,
) -> dict:
    """The single-push map: ``{"push": {gait: {phase%: {"fwd"|"back": P}}}, ...}``.

    Also returns ``push_trials`` (per cell: [P, survived, touchdowns, failure] of every trial),
    ``push_censored`` (nothing failed up to the cap) and ``push_nominal`` (the undisturbed run:
    survived, touchdown times, mean step time).
    """
    need = config.push_step + config.further_steps  # touchdowns: the push is in step s
    out = {"push": {}, "push_trials": {}, "push_censored": {}, "push_nominal": {}}
    for gait in config.gaits:
        i = _node(graph, f"{gait}.a")
        x0, mode0 = graph.states[i], str(graph.modes[i])
        tf = 3.0 * need

        def run(pushes=(), _g=gait, _x=x0, _m=mode0, _tf=tf):
            traj = _run(plant, factory, _g, _x, _m, _tf, config.rate, pushes, max_impacts=need)
            _tick(progress)
            return traj

        nominal = run()
        times = [0.0] + [float(e.t) for e in nominal.events]
        ok0 = (not nominal.fell) and nominal.steps >= need
        out["push_nominal"][gait] = {
            **_outcome(nominal),
            "survived": ok0,
            "touchdowns_s": times[1:],
            "step_time_s": float(np.mean(np.diff(times[1:]))) if len(times) > 2 else None,
        }
        cells, trials, cens = {}, {}, {}
        for phase in config.phases:
            pk = f"{round(100 * phase):d}"
            cells[pk], trials[pk], cens[pk] = {}, {}, {}
            s = config.push_step
            for dkey, sgn in (("fwd", 1.0), ("back", -1.0)):
                if not ok0:
                    cells[pk][dkey], trials[pk][dkey], cens[pk][dkey] = None, [], False
                    continue
                t_push = times[s] + phase * (times[s + 1] - times[s])
                log = []

                def survives(p, _t=t_push, _s=sgn, _log=log):
                    traj = run((Push(_t, _s * p),))
                    # touchdowns after the push: every one of the pushed step and later
                    after = sum(1 for e in traj.events if e.t > _t)
                    ok = (not traj.fell) and after >= config.further_steps
                    _log.append([float(p), ok, int(traj.steps), traj.failure])
                    return ok

                g = grid_survival(survives, grid_step, config.grid_cap)
                cells[pk][dkey], trials[pk][dkey], cens[pk][dkey] = g.P, log, g.censored
        out["push"][gait] = cells
        out["push_trials"][gait] = trials
        out["push_censored"][gait] = cens
    return out


def _trial_seed(config: RobustnessConfig, P: float, trial: int) -> np.random.Generator:
    return np.random.default_rng([config.seed, 1, int(round(1000 * P)), trial])


def random_pushes(
    graph: Graph,
    factory: ControllerFactory,
    plant,
    config: RobustnessConfig,
    step_time: float | None = None,
    *,
    progress=None,
) -> dict:
    """Poisson pushes: ``{"random": {P: {"mean_steps", "steps", "completed", ...}}}``.

    Each trial runs the gait ``config.random_gait`` from its node ``a`` for at most
    ``random_steps`` touchdowns (``t_final`` = 1.5 ``random_steps`` ``step_time``, default
    1 s per step); its score is the number of touchdowns before the fall
    (``random_steps`` if it does not fall).
    """
    gait = config.random_gait
    i = _node(graph, f"{gait}.a")
    x0, mode0 = graph.states[i], str(graph.modes[i])
    n = config.random_steps
    tf = 1.5 * n * (step_time if step_time else 1.0)
    out = {}
    for P in config.random_P:
        steps, fails = [], {}
        for trial in range(config.random_trials):
            pushes = poisson_pushes(_trial_seed(config, P, trial), tf, P, config.random_rate)
            traj = _run(plant, factory, gait, x0, mode0, tf, config.rate, pushes, max_impacts=n)
            _tick(progress)
            steps.append(min(int(traj.steps), n))
            if traj.fell:
                fails[traj.failure] = fails.get(traj.failure, 0) + 1
        out[_key(P)] = {
            "mean_steps": float(np.mean(steps)),
            "steps": steps,
            "completed": int(sum(1 for s in steps if s >= n)),
            "trials": config.random_trials,
            "failures": fails,
        }
    return {"random": out, "random_gait": gait, "random_t_final_s": tf}


def paper_run_conditions(
    graph: Graph,
    factory: ControllerFactory,
    plant_factory: Callable,
    biped: Biped,
    config: RobustnessConfig,
    *,
    progress=None,
) -> dict:
    """The paper run nominal, with torso mass ×s, μ = ``config.mu``, sensor noise, delay.

    Returns ``{"nominal": {...}, "mass": {s: {...}}, "mu06": {...}, "noise": {...},
    "delay": {...}}``, each with ``completed`` (no fall and every commanded step), steps,
    distance [m] and the failure.
    """
    stand = _stand_motion(graph)
    i = int(np.flatnonzero(graph.motions == stand)[0])
    x0, mode0 = graph.states[i], str(graph.modes[i])

    def run(plant, wrap=None):
        def wrapped(ctl):
            ctl = wrap(ctl) if wrap is not None else ctl
            return PaperRun(ctl)

        probe = PaperRun(None)
        traj = _run(plant, factory, stand, x0, mode0, probe.t_final(), config.rate, wrap=wrapped)
        _tick(progress)
        res = _outcome(traj)
        res["distance_m"] = float(traj.distance)
        res["completed"] = (not traj.fell) and traj.steps >= probe.walking_steps
        return res

    nominal_plant = plant_factory(biped, config.mu_nominal)
    out = {"nominal": run(nominal_plant), "mass": {}}
    for s in config.mass_scales:
        out["mass"][_key(s)] = run(plant_factory(scaled_torso(biped, s), config.mu_nominal))
    out["mu06"] = run(plant_factory(biped, config.mu))
    seed = config.seed
    out["noise"] = run(
        nominal_plant, lambda c: SensorNoise(c, config.sigma_q, config.sigma_qd, seed=seed)
    )
    if config.delay > 0:
        out["delay"] = run(nominal_plant, lambda c: ActuationDelay(c, config.delay_ticks))
    else:
        out["delay"] = dict(out["nominal"])
    return out


def _stand_motion(graph: Graph) -> str:
    if "stand" in graph.subgraphs:
        return "stand"
    raise ValueError("graph needs a 'stand' motion for the paper run")


def evaluate_law(
    graph: Graph,
    factory: ControllerFactory,
    config: RobustnessConfig,
    *,
    biped: Biped | None = None,
    plant_factory: Callable | None = None,
    grid_step: float | None = None,
    sections: Iterable[str] = ("push", "random", "paper_run"),
    progress=None,
) -> dict:
    """Every section of the protocol for one controller factory on one kind of plant.

    ``plant_factory(biped, mu) -> plant`` (default: the hybrid simulator,
    :func:`gbmpc.analysis.plant.make_plant`); ``grid_step`` defaults to ``config.grid_step``.
    Returns the ``plants.<plant>.laws.<law>`` dict of the JSON (plus per-section wall times).
    """
    biped = biped if biped is not None else Biped()
    plant_factory = plant_factory or (lambda b, mu: make_plant("sim", b, mu=mu))
    sections = tuple(sections)
    for s in sections:
        if s not in ("push", "random", "paper_run"):
            raise ValueError(f"sections must be among push, random, paper_run; got {s!r}")
    step = config.grid_step if grid_step is None else float(grid_step)
    plant = plant_factory(biped, config.mu_nominal)
    out: dict = {"grid_step_Ns": step, "wall_time_s": {}}
    if "push" in sections:
        t0 = time.perf_counter()
        out.update(push_map(graph, factory, plant, config, step, progress=progress))
        out["wall_time_s"]["push"] = time.perf_counter() - t0
    if "random" in sections:
        t0 = time.perf_counter()
        out.update(random_pushes(graph, factory, plant, config, progress=progress))
        out["wall_time_s"]["random"] = time.perf_counter() - t0
    if "paper_run" in sections:
        t0 = time.perf_counter()
        out.update(
            paper_run_conditions(graph, factory, plant_factory, biped, config, progress=progress)
        )
        out["wall_time_s"]["paper_run"] = time.perf_counter() - t0
    return out


def run_robustness(
    graph: Graph,
    laws: Mapping[str, ControllerFactory] | Sequence[str],
    *,
    plant: str = "sim",
    config: RobustnessConfig | None = None,
    headline_law: str | None = None,
    biped: Biped | None = None,
    plant_factory: Callable | None = None,
    sections: Iterable[str] = ("push", "random", "paper_run"),
    progress=None,
) -> dict:
    """The ``plants.<plant>`` part of ``robustness.json`` for every law.

    Parameters
    ----------
    laws : sequence of law names (of :data:`gbmpc.controller.LAWS`) or mapping name -> factory
    plant : {"sim", "mujoco"}
        Which plant (ignored when ``plant_factory`` is given, except as the JSON key).
    headline_law : str, optional
        The law measured on the fine grid (``config.grid_step``); the others use
        ``config.grid_step_other``.  Default: the first law.
    """
    config = config if config is not None else RobustnessConfig()
    biped = biped if biped is not None else Biped()
    if isinstance(laws, Mapping):
        factories = dict(laws)
    else:
        factories = {name: law_factory(graph, biped, name) for name in laws}
    if not factories:
        raise ValueError("laws must name at least one law")
    headline = headline_law if headline_law is not None else next(iter(factories))
    if headline not in factories:
        raise ValueError(f"headline_law must be one of {list(factories)}, got {headline!r}")
    if plant_factory is None:
        make_plant(plant, biped)  # validates the name (and that the plant exists)

        def plant_factory(b, mu, _kind=plant):
            return make_plant(_kind, b, mu=mu)

    laws_out = {}
    for name, factory in factories.items():
        step = config.grid_step if name == headline else config.grid_step_other
        laws_out[name] = evaluate_law(
            graph,
            factory,
            config,
            biped=biped,
            plant_factory=plant_factory,
            grid_step=step,
            sections=sections,
            progress=progress,
        )
    return {"plant": plant, "headline_law": headline, "config": asdict(config), "laws": laws_out}


# ---------------------------------------------------------------------------- report
def _fmt(v) -> str:
    if v is None:
        return "—"
    return f"{v:g}"


def summary_markdown(doc: Mapping, plant: str = "sim") -> str:
    """README tables (markdown) of one plant of a ``gbmpc.robustness/1`` document.

    One table of the single-push map (fwd / back [N s] per gait and phase, ``≥`` when
    nothing failed up to the cap, "—" when the undisturbed run already fails), one of the
    random pushes (mean steps until fall) and one of the paper run under model errors.
    """
    if doc.get("schema") != SCHEMA:
        raise ValueError(f"doc must be a {SCHEMA} document, got schema {doc.get('schema')!r}")
    if plant not in doc.get("plants", {}):
        raise ValueError(f"plant must be one of {list(doc.get('plants', {}))}, got {plant!r}")
    entry = doc["plants"][plant]
    laws = entry["laws"]
    lines = []
    push_laws = [k for k, v in laws.items() if "push" in v]
    if push_laws:
        first = laws[push_laws[0]]["push"]
        phases = sorted({p for g in first.values() for p in g}, key=float)
        lines.append("| law, gait (grid) | " + " | ".join(f"{p} %" for p in phases) + " |")
        lines.append("|---" * (len(phases) + 1) + "|")
        for law in push_laws:
            d = laws[law]
            for gait, cells in d["push"].items():
                cens = d.get("push_censored", {}).get(gait, {})
                row = []
                for p in phases:
                    c = cells.get(p, {})
                    pair = []
                    for k in ("fwd", "back"):
                        ge = "≥ " if cens.get(p, {}).get(k) else ""
                        pair.append(ge + _fmt(c.get(k)))
                    row.append(" / ".join(pair))
                step = _fmt(d.get("grid_step_Ns"))
                lines.append(f"| `{law}`, {gait} ({step} N s) | " + " | ".join(row) + " |")
        lines.append("")
    rnd_laws = [k for k, v in laws.items() if "random" in v]
    if rnd_laws:
        # every bound any law was run at, in increasing order (a law may lack some: "—")
        Ps = sorted({P for k in rnd_laws for P in laws[k]["random"]}, key=float)
        n = laws[rnd_laws[0]]["random"][next(iter(laws[rnd_laws[0]]["random"]))]
        lines.append(
            f"| law (random pushes, {n['trials']} trials) | "
            + " | ".join(f"P = {P} N s" for P in Ps)
            + " |"
        )
        lines.append("|---" * (len(Ps) + 1) + "|")
        for law in rnd_laws:
            r = laws[law]["random"]
            lines.append(
                f"| `{law}` | "
                + " | ".join(
                    f"{r[P]['mean_steps']:.1f} ({r[P]['completed']})" if P in r else "—" for P in Ps
                )
                + " |"
            )
        lines.append("")
    run_laws = [k for k, v in laws.items() if "mass" in v]
    if run_laws:
        scales = list(laws[run_laws[0]]["mass"])
        cols = ["nominal", *[f"torso ×{s}" for s in scales], "μ = 0.6", "noise", "1 ms delay"]
        lines.append("| law (paper run) | " + " | ".join(cols) + " |")
        lines.append("|---" * (len(cols) + 1) + "|")

        def cell(res) -> str:
            if res["completed"]:
                return "completes"
            t = res.get("fail_time")
            at = f" at {t:.2f} s" if t is not None else ""
            return f"falls{at} ({res['steps']} steps)"

        for law in run_laws:
            d = laws[law]
            vals = [d["nominal"], *[d["mass"][s] for s in scales], d["mu06"], d["noise"]]
            vals.append(d["delay"])
            lines.append(f"| `{law}` | " + " | ".join(cell(v) for v in vals) + " |")
    return "\n".join(lines) + "\n"
