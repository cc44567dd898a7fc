"""Tests of gbmpc.analysis: perturbation wrappers, grid rule, Poisson pushes, survival.

Seeded randomness throughout; statistical tolerances are several standard errors wide and
stated per test.  No test asserts on timings.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gbmpc.analysis.perturb import ActuationDelay, SensorNoise, friction, scaled_torso
from gbmpc.analysis.plant import make_plant
from gbmpc.analysis.robustness import (
    PaperRun,
    RobustnessConfig,
    grid_survival,
    law_factory,
    poisson_pushes,
    push_map,
)
from gbmpc.analysis.survival import Scenario, run_scenario, survival_sweep
from gbmpc.model import Biped, BipedParams
from gbmpc.plants import HybridPlant
from gbmpc.simulate import FallCriteria, Push, simulate

ROOT = Path(__file__).resolve().parents[1]
BIPED = Biped()


class _Recorder:
    """A controller that records what it sees and returns u_k = (k, 2k, ..., 6k) at call k."""

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []
        self.impacts: list[np.ndarray] = []
        self.resets: list[np.ndarray] = []
        self.motion = None
        self.k = 0
        self._u = np.zeros(6)

    def reset(self, x0, mode=None, t0=0.0):
        self.resets.append(np.array(x0, dtype=float))
        self.k = 0

    def set_motion(self, name):
        self.motion = name

    def update(self, t, x):
        self.seen.append(np.array(x, dtype=float))
        self._u[:] = self.k * np.arange(1.0, 7.0)
        self.k += 1
        return self._u  # a reused buffer, as the real controllers do

    def on_impact(self, t, x_plus, new_mode):
        self.impacts.append(np.array(x_plus, dtype=float))


@pytest.fixture(scope="module")
def graph():
    from gbmpc.graph import GraphSpec, build_graph

    return build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper.toml"), BIPED)


# ----------------------------------------------------------------------------- sensor noise
def test_sensor_noise_has_the_stated_sigma():
    """Sample std within 5 % of σ (std error of a std: σ/√(2n) = 0.8 % at n = 8000)."""
    rec = _Recorder()
    ctl = SensorNoise(rec, sigma_q=1e-3, sigma_qd=1e-2, seed=3)
    x = np.linspace(-1.0, 1.0, 10)
    ctl.reset(x, "L")
    n = 8000
    for k in range(n):
        ctl.update(k * 1e-3, x)
    w = np.array(rec.seen) - x
    sigma = np.r_[np.full(5, 1e-3), np.full(5, 1e-2)]
    np.testing.assert_allclose(w.std(axis=0), sigma, rtol=0.05)
    assert np.all(np.abs(w.mean(axis=0)) < 5 * sigma / math.sqrt(n))  # unbiased
    corr = np.corrcoef(w.T)
    assert np.max(np.abs(corr - np.eye(10))) < 0.06  # independent joints (5/√n = 0.056)
    lag = np.array([np.corrcoef(w[:-1, j], w[1:, j])[0, 1] for j in range(10)])
    assert np.max(np.abs(lag)) < 0.06  # white in time
    np.testing.assert_array_equal(rec.resets[0], x)  # reset sees the true state


def test_sensor_noise_on_impact_and_seed():
    a, b = _Recorder(), _Recorder()
    ca, cb = SensorNoise(a, seed=7), SensorNoise(b, seed=7)
    x = np.zeros(10)
    for c in (ca, cb):
        c.update(0.0, x)
        c.on_impact(0.1, x, "R")
    np.testing.assert_array_equal(a.seen[0], b.seen[0])  # same seed, same draws
    np.testing.assert_array_equal(a.impacts[0], b.impacts[0])
    assert np.all(a.impacts[0] != 0.0)  # the touchdown state is measured with noise too
    assert not np.array_equal(a.seen[0], a.impacts[0])  # a fresh draw per call
    other = _Recorder()
    SensorNoise(other, seed=8).update(0.0, x)
    assert not np.array_equal(other.seen[0], a.seen[0])


def test_sensor_noise_validation():
    with pytest.raises(ValueError, match="sigma_q"):
        SensorNoise(_Recorder(), sigma_q=-1.0)
    with pytest.raises(ValueError, match="seed"):
        SensorNoise(_Recorder(), seed=1.5)
    with pytest.raises(ValueError, match="Controller protocol"):
        SensorNoise(object())


# ---------------------------------------------------------------------------- actuation delay
@pytest.mark.parametrize("ticks", [1, 3])
def test_delay_shifts_the_input_by_whole_ticks(ticks):
    rec = _Recorder()
    ctl = ActuationDelay(rec, ticks=ticks)
    ctl.reset(np.zeros(10), "L")
    out = [ctl.update(k * 1e-3, np.zeros(10)).copy() for k in range(12)]
    base = np.arange(1.0, 7.0)
    for k, u in enumerate(out):  # call k returns u_{k - ticks} (u_0 before the line fills)
        np.testing.assert_array_equal(u, max(k - ticks, 0) * base)
    ctl.reset(np.zeros(10), "L")  # reset empties the delay line
    np.testing.assert_array_equal(ctl.update(0.0, np.zeros(10)), 0.0 * base)


def test_delay_in_the_simulator_is_one_sample():
    """Recorded input of the delayed run at sample k = undelayed input at sample k − 1."""
    from gbmpc.gait import stand_still

    x0 = stand_still(BIPED).x("a")

    class OpenLoop:  # u depends on t only, so the state differences do not matter
        def __init__(self):
            self._u = np.zeros(6)

        def reset(self, x0, mode=None, t0=0.0):
            pass

        def update(self, t, x):
            self._u[:] = np.sin(200.0 * t + np.arange(6))
            return self._u

        def on_impact(self, t, x_plus, new_mode):
            pass

    kw = dict(rate=1000.0, fall=None, events=False)
    ref = simulate(BIPED, OpenLoop(), x0, "L", 0.02, **kw)
    dly = simulate(BIPED, ActuationDelay(OpenLoop(), 1), x0, "L", 0.02, **kw)
    np.testing.assert_allclose(ref.t, np.arange(21) / 1000.0, atol=1e-12)
    np.testing.assert_array_equal(dly.u[1:-1, :5], ref.u[:-2, :5])
    np.testing.assert_array_equal(dly.u[0, :5], ref.u[0, :5])
    assert np.max(np.abs(ref.u[1:-1] - ref.u[:-2])) > 0.1  # the shift is visible


def test_delay_validation():
    with pytest.raises(ValueError, match="ticks"):
        ActuationDelay(_Recorder(), ticks=0)


# ------------------------------------------------------------------------------ model errors
def test_scaled_torso_and_friction():
    b = scaled_torso(BIPED, 1.2)
    assert b.params.m_body == pytest.approx(1.2 * BIPED.params.m_body, rel=1e-15)
    assert b.total_mass == pytest.approx(BIPED.total_mass + 0.2 * BIPED.params.m_body)
    assert b.params.m_thigh == BIPED.params.m_thigh
    assert friction(0.6).mu == 0.6
    assert friction(0.6, FallCriteria(hip_min=0.3)).hip_min == 0.3
    with pytest.raises(ValueError, match="scale"):
        scaled_torso(BIPED, 0.0)
    with pytest.raises(ValueError, match="mu"):
        friction(-0.1)
    assert make_plant("sim", b, mu=0.6).fall.mu == 0.6
    with pytest.raises(ValueError, match="plant"):
        make_plant("bullet")


# --------------------------------------------------------------------------------- grid rule
def test_grid_rule_with_a_hole():
    """Survival with a hole at 8 N s: P = 7 on the 1 N s grid although 9..15 survive."""
    calls = []

    def survives(p):
        calls.append(p)
        return p <= 15.0 and abs(p - 8.0) > 1e-9

    g = grid_survival(survives, 1.0, 40.0)
    assert g.P == 7.0 and g.first_failure == 8.0 and not g.censored
    assert calls == [float(k) for k in range(1, 9)]  # stopped at the first failure
    assert grid_survival(survives, 2.0, 40.0).P == 6.0  # 2, 4, 6 then the hole
    assert grid_survival(survives, 3.0, 40.0).P == 15.0  # 3, 6, ..., 15; 18 fails
    top = grid_survival(lambda p: True, 2.5, 10.0)
    assert top.P == 10.0 and top.censored and top.first_failure is None
    assert len(top.trials) == 4
    none = grid_survival(lambda p: False, 1.0, 5.0)
    assert none.P == 0.0 and none.first_failure == 1.0


@settings(max_examples=60, deadline=None)
@given(
    fails=st.sets(st.integers(1, 30), max_size=6),
    step=st.sampled_from([1.0, 2.0, 0.5]),
)
def test_grid_rule_is_the_first_failure_minus_one_step(fails, step):
    cap = 20.0
    g = grid_survival(lambda p: round(p / step) not in fails, step, cap)
    n = int(cap / step)
    first = min((k for k in fails if k <= n), default=None)
    if first is None:
        assert g.P == n * step and g.censored
    else:
        assert g.P == (first - 1) * step and g.first_failure == first * step


def test_grid_rule_validation():
    with pytest.raises(ValueError, match="step"):
        grid_survival(lambda p: True, 0.0, 1.0)
    with pytest.raises(ValueError, match="cap"):
        grid_survival(lambda p: True, 2.0, 1.0)


# ---------------------------------------------------------------------------- Poisson pushes
def test_poisson_pushes_statistics():
    """Rate 0.5 /s over 20000 s: n ≈ 10000 ± 4√n; gaps exponential (mean 2 s, CV 1); U(−P, P)."""
    P, rate, T = 5.0, 0.5, 20000.0
    pushes = poisson_pushes(np.random.default_rng(11), T, P, rate)
    n = len(pushes)
    assert abs(n - rate * T) < 4 * math.sqrt(rate * T)
    t = np.array([p.t for p in pushes])
    assert np.all(np.diff(t) > 0) and t[0] > 0 and t[-1] < T
    gaps = np.diff(t)
    assert abs(gaps.mean() - 1 / rate) < 4 * (1 / rate) / math.sqrt(n)
    assert abs(gaps.std() / gaps.mean() - 1.0) < 0.05  # exponential: CV = 1
    assert abs(np.mean(gaps < 2.0) - (1 - math.exp(-1.0))) < 0.02  # P(gap < 1/rate)
    imp = np.array([p.impulse_x for p in pushes])
    assert np.all(np.abs(imp) <= P)
    assert abs(imp.mean()) < 4 * P / math.sqrt(3 * n)
    assert imp.var() == pytest.approx(P**2 / 3, rel=0.05)
    assert all(p.point == "torso_com" and p.impulse_y == 0.0 for p in pushes)
    again = poisson_pushes(np.random.default_rng(11), T, P, rate)
    assert again == pushes  # seeded


def test_poisson_pushes_validation():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="P must"):
        poisson_pushes(rng, 10.0, -1.0)
    with pytest.raises(ValueError, match="rate"):
        poisson_pushes(rng, 10.0, 1.0, rate=0.0)
    with pytest.raises(ValueError, match="t_final"):
        poisson_pushes(rng, 0.0, 1.0)


# ------------------------------------------------------------------------------- config
def test_config_validation():
    with pytest.raises(ValueError, match="phases"):
        RobustnessConfig(phases=(0.5, 1.0))
    with pytest.raises(ValueError, match="delay"):
        RobustnessConfig(delay=1.5e-3)
    with pytest.raises(ValueError, match="random_trials"):
        RobustnessConfig(random_trials=0)
    with pytest.raises(ValueError, match="grid_cap"):
        RobustnessConfig(grid_cap=0.5)
    assert RobustnessConfig().delay_ticks == 1
    assert RobustnessConfig(rate=2000.0, delay=1e-3).delay_ticks == 2


def test_law_factory_takes_the_laws_of_the_controller(graph):
    from gbmpc.controller import LAWS

    for law in LAWS:
        assert law_factory(graph, BIPED, law)("slow").law == law
    with pytest.raises(ValueError, match="law must be one of"):
        law_factory(graph, BIPED, "nope")


# ------------------------------------------------------------------------ the push protocol
def test_a_large_push_tips_the_paper_law_a_small_one_does_not(graph):
    """`paper`, slow gait, push at 50 % of the first step, one touchdown after it.

    0.1 N s changes the torso speed by ~2 mm/s (the nominal keeps the CoP 6+ cm inside the
    foot, so continuity keeps it there); 30 N s (≈ 0.5 m/s on 60 kg) tips the foot.
    """
    cfg = RobustnessConfig(gaits=("slow",), phases=(0.5,), push_step=0, further_steps=1)
    plant = HybridPlant(BIPED)
    fac = law_factory(graph, BIPED, "paper")
    small = push_map(
        graph, fac, plant, replace(cfg, grid_step=0.1, grid_step_other=0.1, grid_cap=0.1), 0.1
    )
    assert small["push_nominal"]["slow"]["survived"]
    assert small["push"]["slow"]["50"] == {"fwd": 0.1, "back": 0.1}
    big = push_map(
        graph, fac, plant, replace(cfg, grid_step=30.0, grid_step_other=30.0, grid_cap=30.0), 30.0
    )
    for d in ("fwd", "back"):
        assert big["push"]["slow"]["50"][d] == 0.0
        (p, ok, steps, failure) = big["push_trials"]["slow"]["50"][d][0]
        assert p == 30.0 and not ok and failure is not None


@pytest.mark.slow
def test_paper_run_driver_matches_the_scenario(graph):
    """PaperRun on the plant reproduces gbmpc.scenario's paper run (touchdowns to 1e-9 s)."""
    from gbmpc.scenario import PaperScenario, run_paper_scenario

    ref = run_paper_scenario(graph, PaperScenario(law="reanchor"), biped=BIPED).trajectory
    i = int(np.flatnonzero(graph.motions == "stand")[0])
    drv = PaperRun(law_factory(graph, BIPED, "reanchor")("stand"))
    drv.reset(graph.states[i], str(graph.modes[i]))
    traj = HybridPlant(BIPED).simulate(drv, graph.states[i], str(graph.modes[i]), drv.t_final())
    assert traj.steps == ref.steps == 10 and not traj.fell
    np.testing.assert_allclose([e.t for e in traj.events], [e.t for e in ref.events], atol=1e-9)


# ------------------------------------------------------------------------------ survival sweep
@pytest.mark.slow
def test_survival_sweep_smoke(graph):
    sc = Scenario(
        motion="slow", start="slow.a", steps=2, push_step=1, push_phase=0.3, profile="paper"
    )
    res = survival_sweep(
        graph,
        sc,
        laws=("pd",),
        push_max=20.0,
        mass_max=0.2,
        iters=1,
        directions=("forward",),
        mass_signs=("up",),
    )
    r = res["pd"]
    assert r.nominal_survives and r.nominal_steps == 2
    # one halving: the result is on the grid {0, max/2, max}
    assert r.push_forward in (0.0, 10.0, 20.0) and r.mass_up in (0.0, 0.1, 0.2)
    # re-derived by direct simulation (run_scenario, not the sweep): the push time from the
    # nominal touchdowns, then the bisection's verdicts
    nominal, _ = run_scenario(graph, sc, "pd")
    t = [0.0] + [e.t for e in nominal.events]
    assert r.push_time == pytest.approx(t[1] + 0.3 * (t[2] - t[1]), abs=1e-12)

    def survives(push=0.0, mass=0.0):
        real = Biped(BipedParams(m_body=BIPED.params.m_body * (1.0 + mass)))
        pushes = (Push(r.push_time, push, sc.push_point),) if push else ()
        tr, _ = run_scenario(graph, sc, "pd", sim_biped=real, pushes=pushes)
        return not tr.fell and len(tr.events) >= sc.steps

    # the same one-halving bisection, done here by direct simulation
    def expected(ok, hi):
        return hi if ok(hi) else (hi / 2 if ok(hi / 2) else 0.0)

    assert r.push_forward == expected(lambda v: survives(push=v), 20.0)
    assert r.mass_up == expected(lambda v: survives(mass=v), 0.2)
    # the trials: nominal, then per quantity the maximum and (if it fails) the midpoint
    assert (
        r.sims
        == len(r.detail)
        == 1 + sum(1 if v == m else 2 for v, m in ((r.push_forward, 20.0), (r.mass_up, 0.2)))
    )


# ---------------------------------------------------------------------------------- report
def _doc():
    """A synthetic robustness document: one law, one gait, two phases, a 2 N s grid to 10."""
    trials = {
        "10": {"fwd": [[2.0, True, 6, None], [4.0, False, 2, "CoP outside the foot"]], "back": []},
        "50": {
            "fwd": [[p, True, 6, None] for p in (2.0, 4.0, 6.0, 8.0, 10.0)],
            "back": [[2.0, False, 1, "x"]],
        },
    }
    law = {
        "grid_step_Ns": 2.0,
        "push": {"slow": {"10": {"fwd": 2.0, "back": 0.0}, "50": {"fwd": 10.0, "back": 0.0}}},
        "push_trials": {"slow": trials},
        "push_censored": {"slow": {"10": {"fwd": False, "back": False}, "50": {"fwd": True}}},
        "random": {"5": {"mean_steps": 12.5, "completed": 3, "trials": 20}},
    }
    return {
        "schema": "gbmpc.robustness/1",
        "plants": {"sim": {"laws": {"x": law}, "config": {"grid_cap": 10.0}}},
    }


def test_heat_map_cells_follow_the_trials():
    from gbmpc.viz import plot_robustness_map

    fig = plot_robustness_map(_doc(), plant="sim")
    img = np.asarray(fig.axes[0].images[0].get_array())
    assert img.shape == (11, 2)  # −10..10 N s in 2 N s cells, two phases
    n = 5  # row of the undisturbed run
    assert img[n, 0] == 2 and img[n + 1, 0] == 2 and img[n + 2, 0] == 1  # 2 ok, 4 fell
    assert np.all(img[n + 3 :, 0] == 0) and np.all(img[:n, 0] == 0)  # not tried
    assert np.all(img[n : n + 6, 1] == 2) and img[n - 1, 1] == 1  # all forward ok, −2 fell
    with pytest.raises(ValueError, match="laws"):
        plot_robustness_map(_doc(), plant="sim", laws=["nope"])


def test_summary_markdown_marks_censored_cells():
    from gbmpc.analysis.robustness import summary_markdown

    text = summary_markdown(_doc(), "sim")
    assert "| `x`, slow (2 N s) | 2 / 0 | ≥ 10 / 0 |" in text
    assert "| `x` | 12.5 (3) |" in text
    with pytest.raises(ValueError, match="plant"):
        summary_markdown(_doc(), "mujoco")


def test_summary_markdown_random_table_spans_every_bound_run():
    """Two laws run at different bounds P: one column per bound, '—' where a law was not run."""
    from gbmpc.analysis.robustness import summary_markdown

    doc = _doc()
    other = {"random": {"2": {"mean_steps": 30.0, "completed": 9, "trials": 20}}}
    doc["plants"]["sim"]["laws"]["y"] = other
    text = summary_markdown(doc, "sim")
    assert "| P = 2 N s | P = 5 N s |" in text
    assert "| `x` | — | 12.5 (3) |" in text
    assert "| `y` | 30.0 (9) | — |" in text
