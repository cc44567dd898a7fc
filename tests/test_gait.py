"""Tests of gbmpc.gait and gbmpc.constraints (III-D gait design).

The shipped gaits (gaits/*.json) are loaded, never re-optimised here, except in the tests
marked ``slow`` (tiny budgets).
"""

from __future__ import annotations

import copy
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import oracle
from gbmpc import constraints as cons
from gbmpc.gait import (
    SCHEMA,
    CycleController,
    CycleProblem,
    Gait,
    GaitDesign,
    InfeasibleGaitError,
    consistency_check,
    cycle_cost,
    decode,
    evaluate_gait,
    optimize_gait,
    rest_posture,
    stand_still,
)
from gbmpc.model import MIRROR, Biped

ROOT = Path(__file__).resolve().parents[1]
GAITS = ROOT / "gaits"


@pytest.fixture(scope="module")
def biped():
    return Biped()


def _load(name):
    """A shipped gait; a missing file is a packaging bug and fails (no skip)."""
    return Gait.from_json(str(GAITS / f"{name}.json"))


@pytest.fixture(scope="module")
def slow():
    return _load("slow")


@pytest.fixture(scope="module")
def fast():
    return _load("fast")


@pytest.fixture(scope="module")
def evaluated(biped, slow, fast):
    """Metrics recomputed from the waypoints (dense checks), not read from the JSON."""
    out = {}
    for name, g in (("slow", slow), ("fast", fast)):
        g2 = copy.deepcopy(g)
        g2.metrics = {}
        evaluate_gait(biped, g2)
        out[name] = g2
    return out


# ---------------------------------------------------------------------------- design
@pytest.mark.parametrize(
    "kw, msg",
    [
        (dict(gamma=-1.0), "gamma must be >= 0"),
        (dict(gamma=float("nan")), "gamma must be finite"),
        (dict(guess_T1=0.7, guess_T=0.6), "T1 < T"),
        (dict(T1_bounds=(1.0, 2.0), T_bounds=(0.2, 0.9)), "T1 >= T"),
        (dict(T1_bounds=(0.5, 0.2)), "lo < hi"),
        (dict(clearance=0.9), "impossible"),
        (dict(clearance=-0.01), "clearance must be >= 0"),
        (dict(profile="fancy"), "profile must be one of"),
        (dict(cost="trapezoid"), "cost must be one of"),
        (dict(mu=0.0), "mu must be >"),
        (dict(torque_limit=(1.0, 2.0)), "torque_limit"),
        (dict(starts=0), "starts must be >= 1"),
        (dict(restarts=-1), "restarts must be >= 0"),
        (dict(clearance_window=(0.2, 1.5)), "clearance_window"),
    ],
)
def test_bad_designs_give_clear_errors(kw, msg):
    with pytest.raises(ValueError, match=msg):
        GaitDesign(**kw)


def test_design_defaults_and_toml():
    d = GaitDesign()
    assert d.profile == "physical" and d.objective == "exact"
    assert GaitDesign(profile="paper").objective == "midpoint"
    for name in ("slow", "fast", "slow_paper", "fast_paper"):
        dd = GaitDesign.from_toml(ROOT / "configs" / f"gait_{name}.toml")
        assert dd.gamma == (6000.0 if name.startswith("slow") else 12000.0)
        assert dd.profile == ("paper" if "paper" in name else "physical")
        assert GaitDesign.from_dict(dd.to_dict()) == dd
    with pytest.raises(ValueError, match="unknown settings"):
        GaitDesign.from_dict({"gama": 1.0})


def test_clearance_impossible_for_the_robot():
    from gbmpc.model import BipedParams

    short = Biped(BipedParams(l_thigh=0.2, l_shank=0.2))
    with pytest.raises(ValueError, match="impossible"):
        CycleProblem(short, GaitDesign(clearance=0.5))


def test_infeasible_design_says_so(biped):
    d = GaitDesign(torque_limit=(1.0, 1.0, 1.0), starts=1, restarts=0, maxfev=60, refine=False)
    with pytest.raises(InfeasibleGaitError, match="no feasible gait"):
        optimize_gait(biped, d)


# ---------------------------------------------------------------------------- parameterisation
def test_x_c_lies_exactly_on_S_LR(biped):
    rng = np.random.default_rng(1)
    prob = CycleProblem(biped, GaitDesign())
    Z = prob.guess() + rng.normal(size=(50, 21)) * prob.simplex_scale()
    _, _, qc, _, _, _, reach = decode(biped, Z)
    p_l, p_r = biped.ankle_positions(qc)
    ok = reach >= 0
    assert ok.sum() > 10
    np.testing.assert_allclose(p_l[ok, 1], p_r[ok, 1], atol=1e-12)
    np.testing.assert_allclose(p_r[ok, 0] - p_l[ok, 0], Z[ok, 13], atol=1e-12)
    assert np.all(qc[ok, 4] >= 0)  # swing knee flexed by construction


def test_mirror_relations(biped, slow, fast):
    for g in (slow, fast):
        w = g.waypoints
        assert [w[k].mode for k in "abcdef"] == list("LLLRRR")
        np.testing.assert_allclose(
            w["d"].x, np.concatenate([MIRROR @ w["a"].q, MIRROR @ w["a"].qd]), atol=1e-12
        )
        np.testing.assert_allclose(w["e"].q, MIRROR @ w["b"].q, atol=1e-12)
        np.testing.assert_allclose(w["e"].qd, MIRROR @ w["b"].qd, atol=1e-12)
        np.testing.assert_allclose(w["f"].q, MIRROR @ w["c"].q, atol=1e-12)
        np.testing.assert_allclose(w["f"].qd, MIRROR @ w["c"].qd, atol=1e-12)
        np.testing.assert_allclose(w["d"].q, w["c"].q, atol=0)
        r_lr = biped.impact(w["c"].q, w["c"].qd, "LR")
        np.testing.assert_allclose(w["d"].qd, r_lr.qd_plus, atol=1e-12)
        r_rl = biped.impact(w["f"].q, w["f"].qd, "RL")
        np.testing.assert_allclose(w["a"].q, w["f"].q, atol=0)
        np.testing.assert_allclose(w["a"].qd, r_rl.qd_plus, atol=1e-12)
        p_l, p_r = biped.ankle_positions(w["c"].q)
        assert abs(p_l[1] - p_r[1]) < 1e-12


# ---------------------------------------------------------------------------- costs
def test_batched_costs_equal_the_shared_ones(biped, slow):
    from gbmpc.cost import path_cost

    d = GaitDesign.from_dict(slow.design)
    r = CycleProblem(biped, d).evaluate(slow.z(biped))
    xs = np.stack([slow.x("a"), slow.x("b"), slow.x("c")])
    hs = [slow.T1, slow.T - slow.T1]
    for cost in ("exact", "midpoint"):
        ref = path_cost(biped, xs, hs, ["L", "L"], slow.gamma, cost=cost)
        assert r[f"J_{cost}"][0] == pytest.approx(ref, rel=1e-10, abs=1e-8)


@pytest.mark.parametrize("name", ["slow", "fast", "slow_paper", "fast_paper"])
def test_J_cycle_and_speed_from_the_waypoints(biped, name):
    """The stored J_cycle (17) and speed, re-derived from the waypoints by the oracle.

    J_cycle = Σ over the half cycle a -(T1)-> b -(T-T1)-> c of (transition cost - γ Pr), with
    the transition cost and Pr from tests/oracle.py (hand-written dynamics and kinematics; the
    exact cost with the library's 8 Gauss-Legendre nodes, the midpoint cost exactly).  Speed =
    step length / half-cycle time, the step length being p_r - p_l at the pre-impact waypoint c
    (both feet on the ground).
    """
    g = _load(name)
    p = biped.params
    xs = [g.x("a"), g.x("b"), g.x("c")]
    hs = [g.T1, g.T - g.T1]
    pr = sum(oracle.progress(p, x0[:5], x1[:5], "L") for x0, x1 in zip(xs, xs[1:], strict=False))
    for cost, fn in (("exact", oracle.exact_cost), ("midpoint", oracle.midpoint_cost)):
        c = sum(fn(p, x0, x1, h, "L") for x0, x1, h in zip(xs, xs[1:], hs, strict=False))
        assert g.metrics[f"J_cycle_{cost}"] == pytest.approx(c - g.gamma * pr, rel=1e-8)
    p_l, p_r = oracle.ankle_positions(p, g.waypoints["c"].q)
    assert abs(p_l[1] - p_r[1]) < 1e-12
    step = p_r[0] - p_l[0]
    assert g.step_length == pytest.approx(step, abs=1e-12)
    # the hip travels one step per half cycle: Pr over a -> c is the step length too
    assert pr == pytest.approx(step, abs=1e-12)
    assert g.speed == pytest.approx(step / g.T, rel=1e-12)
    assert g.metrics["speed"] == pytest.approx(step / g.T, rel=1e-12)


# ---------------------------------------------------------------------------- physical margins
def test_physical_margins_hold(biped, evaluated):
    for g in evaluated.values():
        m = g.metrics
        assert m["feasible"], {k: v for k, v in m["margins_scaled"].items() if v < 0}
        assert m["mode_invariance_certified"]
        assert all(v >= -1e-6 for v in m["margins_scaled"].values())


def test_physical_margins_by_brute_force(biped, evaluated):
    """Independent of gbmpc.constraints: 20000 samples per edge of the model's own functions."""
    W = biped.total_mass * biped.params.gravity
    for g in evaluated.values():
        T1, T = g.T1, g.T
        for (a, b, h, mode), ph in zip(g.edges()[:2], ((0.0, T1 / T), (T1 / T, 1.0)), strict=True):
            from gbmpc.transition import cubic

            t = np.linspace(0.0, h, 20001)
            q, qd, v = cubic(g.x(a), g.x(b), h, t)
            gr = biped.ground_reaction_batch(q, qd, v, mode)
            N, Fx, cop = gr["force"][:, 1], gr["force"][:, 0], gr["cop"]
            assert N.min() >= 0.05 * W - 1e-6
            assert np.all(np.abs(Fx) <= 0.8 * N + 1e-6)
            # the README's design margin: the CoP stays 3 cm inside heel and toe
            heel, toe = biped.params.foot_heel, biped.params.foot_toe
            assert cop.min() >= -heel + 0.03 - 1e-9 and cop.max() <= toe - 0.03 + 1e-9
            assert q[:, 3].min() >= -1e-9 and q[:, 4].min() >= -1e-9
            assert np.abs(q[:, 0]).max() <= np.deg2rad(45) + 1e-9
            u = biped.inverse_dynamics_batch(q, qd, v, mode)
            assert np.abs(u).max() <= 200.0 + 1e-6
            pts = biped.points(q)
            st = pts["ankle_l"][:, 1]
            assert (-st).min() > 0.05 - 1e-9
            assert (pts["knee_r"][:, 1] - st).min() >= 0.02 - 1e-9
            sw = pts["ankle_r"][:, 1] - st
            assert sw[1:-1].min() > 0.0
            phase = ph[0] + (ph[1] - ph[0]) * t / h
            win = (phase >= 0.25) & (phase <= 0.75)
            for key in ("toe_r", "heel_r"):
                if win.any():
                    assert (pts[key][win, 1] - st[win]).min() >= 0.02 - 1e-6
        imp = biped.impact(g.waypoints["c"].q, g.waypoints["c"].qd, "LR")
        assert imp.impulse[1] > 0 and abs(imp.impulse[0]) <= 0.8 * imp.impulse[1]
        assert imp.lifting_ankle_velocity[1] > 0


def test_dense_margins_match_brute_force_on_random_edges(biped, slow):
    """dense_margins (coarse grid + Brent refinement) finds the brute-force minimum."""
    rng = np.random.default_rng(7)
    lim = GaitDesign().limits()
    names = [c[0] for c in cons.PATH_CHANNELS]
    for _ in range(4):
        x0 = slow.x("b") + rng.normal(size=10) * np.r_[[0.05] * 5, [0.3] * 5]
        x1 = slow.x("c") + rng.normal(size=10) * np.r_[[0.05] * 5, [0.3] * 5]
        h = float(rng.uniform(0.1, 0.5))
        got = cons.dense_margins(biped, [(x0, x1, h, 0.3, 0.9)], lim, n=25, refine=True)
        s = np.linspace(0, 1, 40001)
        q, qd, v = cons.hermite(x0, x1, h, s)
        G = cons.path_channels(biped, q, qd, v, 0.3 + 0.6 * s, lim)[0]
        for j, nm in enumerate(names):
            if nm not in got:
                continue
            brute = G[:, j].min()
            # never above the brute-force minimum (it is a sampled minimum, up to its own
            # grid error), and never far below it (a true minimum)
            assert got[nm][0] <= brute + 1e-6 * max(1.0, abs(brute)), nm
            assert got[nm][0] >= brute - 1e-3 * max(1.0, abs(brute)), nm


# ---------------------------------------------------------------------------- library
def test_fast_gait_is_faster(slow, fast):
    assert fast.speed > slow.speed


def test_consistency_check_passes(biped, slow, fast):
    rep = consistency_check(biped, [slow, fast])
    assert rep.ok, rep.table
    assert rep.table[0, 0] <= rep.table[0, 1] and rep.table[1, 1] <= rep.table[1, 0]
    paper = [_load("slow_paper"), _load("fast_paper")]
    assert consistency_check(biped, paper).ok


def test_consistency_repair_adopts_the_better_gait(biped, slow, fast):
    """A weakened gait is repaired (without re-optimising) by adopting the better cycle."""
    weak = copy.deepcopy(fast)
    weak.waypoints["b"].qd = weak.waypoints["b"].qd + 3.0
    weak.waypoints["e"].qd = MIRROR @ weak.waypoints["b"].qd
    weak.metrics = {}
    evaluate_gait(biped, weak)
    rep = consistency_check(biped, [slow, weak], repair=True, reoptimize=False, strict=False)
    assert rep.ok and rep.repairs and rep.repairs[0]["how"] == "adopt"
    assert rep.gaits[1].gamma == 12000.0


def test_consistency_check_catches_a_weakened_gait(biped, slow, fast):
    weak = copy.deepcopy(slow)
    # a worse gait at gamma = 6000: the same cycle with a much costlier mid-swing waypoint
    weak.waypoints["b"].qd = weak.waypoints["b"].qd + 3.0
    weak.waypoints["e"].qd = MIRROR @ weak.waypoints["b"].qd
    weak.metrics = {}
    evaluate_gait(biped, weak)
    assert cycle_cost(biped, weak, 6000.0) > cycle_cost(biped, fast, 6000.0)
    rep = consistency_check(biped, [weak, fast])
    assert not rep.ok
    assert (0, 1) in {(i, j) for i, j, _ in rep.violations}


# ---------------------------------------------------------------------------- JSON, plot
def test_json_round_trip_exact(slow, tmp_path):
    s = slow.to_json()
    g = Gait.from_json_text(s)
    assert g == slow
    assert g.to_json() == s
    p = tmp_path / "g.json"
    slow.to_json(p)
    assert Gait.from_json(str(p)) == slow
    d = json.loads(s)
    assert d["schema"] == SCHEMA
    assert set(d["waypoints"]) == set("abcdef")
    for w in d["waypoints"].values():
        assert len(w["q"]) == 5 and len(w["qd"]) == 5 and w["mode"] in ("L", "R")
    for key in ("gamma", "profile", "cost", "T1", "T", "metrics"):
        assert key in d
    # the values survive the text exactly (shortest repr of float64), and the file is a gait:
    # the modes of a..f, 0 < T1 < T, and the mirror relation (16) x_e = C x_b in the raw JSON
    for k, w in d["waypoints"].items():
        assert np.array(w["q"]).tobytes() == slow.waypoints[k].q.tobytes()
        assert np.array(w["qd"]).tobytes() == slow.waypoints[k].qd.tobytes()
    assert [d["waypoints"][k]["mode"] for k in "abcdef"] == list("LLLRRR")
    assert 0.0 < d["T1"] < d["T"] and d["gamma"] == slow.gamma == 6000.0
    np.testing.assert_allclose(d["waypoints"]["e"]["q"], MIRROR @ d["waypoints"]["b"]["q"], atol=0)
    with pytest.raises(ValueError, match="schema"):
        Gait.from_dict({**d, "schema": "other/1"})


def test_metrics_reported(slow):
    m = slow.metrics
    for key in (
        "J_cycle_exact",
        "J_cycle_midpoint",
        "speed",
        "step_length",
        "step_period",
        "torque_cost_per_m",
        "cost_of_transport",
        "peak_torques",
        "min_normal_force",
        "cop_range",
        "max_friction_ratio",
        "min_swing_clearance",
        "impact_impulse",
        "landing_velocity",
        "active_constraints",
        "margins",
        "optimiser",
    ):
        assert key in m, key
    # the values, re-derived (not read back): kinematic ones from the definitions ...
    T, W = slow.T, 9.81 * (20.0 + 2 * 10.0 + 2 * 10.0)  # Table I weight [N]
    p_l, p_r = oracle.ankle_positions(Biped().params, slow.waypoints["c"].q)
    step = p_r[0] - p_l[0]
    assert m["step_length"] == pytest.approx(step, abs=1e-12)
    assert m["step_period"] == pytest.approx(T, abs=1e-12)
    assert m["speed"] == pytest.approx(step / T, rel=1e-12)
    assert m["torque_cost_per_m"] == pytest.approx(sum(m["transition_cost_exact"]) / step, rel=1e-9)
    assert m["min_normal_fraction"] == pytest.approx(m["min_normal_force"] / W, rel=1e-9)
    # ... the contact ones by brute force with the oracle on the half cycle (mode L)
    p = Biped().params
    N, Fx, cop, u = [], [], [], []
    for a_, b_, h, _ in slow.edges()[:2]:
        for t in np.linspace(0.0, h, 301):
            q, qd, v = oracle.hermite(slow.x(a_), slow.x(b_), h, t)
            F, c = oracle.ground_reaction(p, q, qd, v, "L")
            N.append(F[1])
            Fx.append(F[0])
            cop.append(c)
            u.append(oracle.inverse_dynamics(p, q, qd, v, "L"))
    N, Fx, cop, u = map(np.array, (N, Fx, cop, u))
    # sampled extremes are inside the reported ones and within sampling error of them
    assert m["min_normal_force"] <= N.min() + 1e-6 and N.min() - m["min_normal_force"] < 0.5
    assert m["cop_range"][0] <= cop.min() + 1e-9 and cop.min() - m["cop_range"][0] < 1e-3
    assert m["cop_range"][1] >= cop.max() - 1e-9 and m["cop_range"][1] - cop.max() < 1e-3
    ratio = np.max(np.abs(Fx) / N)
    # the stored friction ratio is a maximum over the library's sample grid (no root
    # refinement): measured 6e-7 below the oracle's 301-sample maximum, hence 1e-5 here
    assert m["max_friction_ratio"] >= ratio - 1e-5 and m["max_friction_ratio"] - ratio < 1e-3
    np.testing.assert_allclose(m["peak_torques"], np.abs(u).max(axis=0), rtol=1e-3, atol=1e-6)
    assert m["peak_torques"][5] == 0.0  # the swing (right) ankle of mode L carries no torque
    # the strike: the oracle's impact of c gives the stored impulse; it pushes up, inside μ
    _, lam, _ = oracle.impact(p, slow.waypoints["c"].q, slow.waypoints["c"].qd, "LR")
    np.testing.assert_allclose(m["impact_impulse"], lam, rtol=1e-9, atol=1e-9)
    assert lam[1] > 0 and abs(lam[0]) <= 0.8 * lam[1]
    assert m["landing_velocity"][1] < 0 < m["lift_velocity"]
    # the optimiser: SLSQP refined an infeasible Nelder-Mead point (measured on the shipped
    # gait), so its J may be above Nelder-Mead's; the chosen J is the gait's own J_cycle
    o = m["optimiser"]
    assert o["refined_not_worse"]
    assert o["chosen"] == "slsqp" and o["nelder_mead_grid_feasible"] is False
    assert o["J_refined"] == pytest.approx(m["J_cycle_exact"], rel=1e-12)


def test_plot_delegates_to_viz(monkeypatch, slow):
    import gbmpc.viz as viz

    seen = {}
    monkeypatch.setattr(viz, "plot_gait", lambda g, p: seen.setdefault("args", (g, p)))
    slow.plot("x.png")
    assert seen["args"] == (slow, "x.png")


def test_sample_for_plots(biped, slow):
    s = slow.sample(biped, 100)
    assert s["q"].shape[1] == 5 and len(s["t"]) == len(s["mode"])
    assert set(s["mode"]) == {"L", "R"}
    assert np.all(np.diff(s["t"]) > 0)
    assert s["t"][0] == 0.0 and s["t"][-1] < 2 * slow.T
    # every sample is the cubic of the edge holding its time, with the oracle's dynamics
    p = biped.params
    starts = np.cumsum([0.0] + [h for *_, h, _ in slow.edges()])
    for i in range(len(s["t"])):
        k = int(np.searchsorted(starts, s["t"][i], side="right")) - 1
        a, b, h, md = slow.edges()[k]
        assert s["mode"][i] == md
        q, qd, v = oracle.hermite(slow.x(a), slow.x(b), h, s["t"][i] - starts[k])
        np.testing.assert_allclose(s["q"][i], q, atol=1e-9)
        np.testing.assert_allclose(s["qd"][i], qd, atol=1e-8)
        u = oracle.inverse_dynamics(p, q, qd, v, md)
        np.testing.assert_allclose(s["u"][i], u, atol=1e-7)
        F, cop = oracle.ground_reaction(p, q, qd, v, md)
        np.testing.assert_allclose(s["force"][i], F, atol=1e-7)
        assert s["cop"][i] == pytest.approx(cop, abs=1e-9)
        assert s["stance_x"][i] == (0.0 if md == "L" else pytest.approx(slow.step_length))


# ---------------------------------------------------------------------------- stand still
def test_rest_posture_is_a_feasible_local_minimum_of_the_holding_effort(biped):
    """By the independent derivation (tests/oracle.py): the posture meets its constraints, holds
    with less uᵀu than the default posture (which is feasible), and no feasible posture among
    6000 seeded perturbations of up to 0.02 rad holds with less."""
    p = biped.params
    lift, reach, window, knee = (0.05, 0.08), 0.10, 0.01, 0.1
    q = rest_posture(biped, lift=lift, reach=reach, com_window=window, knee=knee)
    z = np.zeros(5)

    def effort(qq):
        u = oracle.inverse_dynamics(p, qq, z, z, "L")
        return float(u @ u)

    def feasible(qq, tol):
        pl, pr = oracle.ankle_positions(p, qq)
        com_x = biped.com_position(qq)[0] - biped.ankle_positions(qq)[0][0]
        return (
            lift[0] - tol <= pr[1] - pl[1] <= lift[1] + tol
            and abs(pr[0] - pl[0]) <= reach + tol
            and abs(com_x) <= window + tol
            and qq[3] >= knee - tol
            and qq[4] >= -tol
            and abs(qq[0]) <= np.deg2rad(45) + tol
        )

    assert feasible(q, 1e-6)
    default = stand_still(biped, knee=knee, lift=lift[0]).waypoints["a"].q
    assert feasible(default, 1e-9)
    assert effort(q) < effort(default)
    rng = np.random.default_rng(5)
    tried = 0
    for _ in range(6000):
        qq = q + rng.uniform(-0.02, 0.02, size=5)
        if feasible(qq, 0.0):
            tried += 1
            assert effort(qq) >= effort(q) * (1 - 1e-4)
    assert tried > 50
    # at rest the stance foot carries the weight at the CoM: CoP = CoM's offset (statics)
    g = stand_still(biped, posture=q)
    assert g.metrics["cop"] == pytest.approx(g.metrics["com_offset"], abs=1e-9)
    assert g.metrics["min_normal_fraction"] == pytest.approx(1.0)


def test_rest_posture_rejects_bad_settings_naming_the_field(biped):
    for kw, field in (
        (dict(lift=(0.08, 0.05)), "lift"),
        (dict(reach=0.0), "reach"),
        (dict(com_window=-1.0), "com_window"),
        (dict(knee=-0.1), "knee"),
        (dict(torso_max=np.nan), "torso_max"),
    ):
        with pytest.raises(ValueError, match=field):
            rest_posture(biped, **kw)


def test_stand_still_default(biped):
    g = stand_still(biped, h=0.4)
    w = g.waypoints["a"]
    assert g.kind == "stand" and list(g.waypoints) == ["a"] and g.T == 0.4
    assert w.mode == "L" and np.all(w.qd == 0)
    assert w.q[0] == 0.0 and 0 < w.q[3] < 0.3  # upright, stance knee slightly bent
    assert abs(g.metrics["com_offset"]) < 1e-9  # CoM over the stance ankle
    assert 0.02 <= g.metrics["swing_height"] <= 0.1
    assert abs(g.metrics["cop"]) < 1e-9 and g.metrics["min_normal_fraction"] == pytest.approx(1)
    assert Gait.from_json_text(g.to_json()) == g


def test_stand_still_override_and_errors(biped):
    q = np.array([0.0, 0.1, 0.3, 0.1, 0.4])
    g = stand_still(biped, posture=q, h=1.0)
    np.testing.assert_array_equal(g.waypoints["a"].q, q)
    with pytest.raises(ValueError, match="h must be"):
        stand_still(biped, h=0.0)
    with pytest.raises(ValueError, match="posture"):
        stand_still(biped, posture=[0.0, 1.0])


# ---------------------------------------------------------------------------- hybrid closure
@pytest.mark.parametrize("name", ["slow", "fast"])
def test_cycle_closes_in_hybrid_simulation(biped, name):
    from gbmpc.simulate import simulate

    g = _load(name)
    ctl = CycleController(biped, g)
    traj = simulate(
        biped,
        ctl,
        g.x("a"),
        "L",
        2.0 * g.T + 0.25 * g.T1,
        rate=None,
        rtol=1e-12,
        atol=1e-12,
        max_impacts=2,
    )
    assert len(traj.events) == 2, traj.status
    e1, e2 = traj.events
    assert e1.kind == "LR" and e2.kind == "RL"
    assert e1.t == pytest.approx(g.T, abs=1e-6)
    assert e2.t == pytest.approx(2 * g.T, abs=1e-6)
    np.testing.assert_allclose(np.concatenate([e2.q, e2.qd_plus]), g.x("a"), atol=1e-6)
    np.testing.assert_allclose(np.concatenate([e1.q, e1.qd_plus]), g.x("d"), atol=1e-6)


# ---------------------------------------------------------------------------- optimisation
@pytest.mark.slow
def test_optimize_tiny_budget_not_worse_after_refinement(biped, fast):
    d = replace(GaitDesign(gamma=12000.0), starts=1, restarts=0, maxfev=300, slsqp_maxiter=20)
    g = optimize_gait(biped, d, initial=fast)
    assert g.metrics["feasible"]
    o = g.metrics["optimiser"]
    assert o["refined_not_worse"]
    assert g.J_cycle <= cycle_cost(biped, fast, 12000.0) + 1e-6 * abs(fast.J_cycle)


def test_gait_for_speed_rejects_bad_speed(biped):
    from gbmpc.gait import gait_for_speed

    # negative speeds walk backward (gbmpc.gait.speed); zero is the stand-still motion
    with pytest.raises(ValueError, match="speed must be a finite number with"):
        gait_for_speed(biped, 0.0)


@pytest.mark.parametrize("name", ["slow_paper", "fast_paper"])
def test_paper_profile_reproduces_the_degeneracy(biped, name):
    """Taken literally, (17) walks into the splits: long steps, seconds-long edges, and a
    frozen-midpoint J~* orders of magnitude below the true torque cost; physically invalid."""
    g = _load(name)
    m = g.metrics
    assert g.profile == "paper" and g.cost == "midpoint"
    assert m["feasible"] and m["mode_invariance_certified"]  # valid in its own profile
    assert g.step_length > 1.2 and g.T > 2.0
    assert sum(m["transition_cost_exact"]) > 10 * abs(sum(m["transition_cost_midpoint"]))
    phys = copy.deepcopy(g)
    phys.metrics = {}
    evaluate_gait(biped, phys, GaitDesign(gamma=g.gamma, profile="physical"))
    assert not phys.metrics["feasible"]
