"""The one-cubic check of the 1 kHz path (gbmpc.realtime.edge_check) against its references.

Mode invariance: the same verdicts as the batched certificate
(:func:`gbmpc.transition.mode_invariance_ok_unchecked`) on random edges from perturbed graph
states, with and without subdivision, and every certified edge's swing ankle above the ground
on a dense grid of the biped's own kinematics.  Contact: the compiled closed-form stance
wrench against Pinocchio's (RNEA and centre of mass, through Biped) at 1e-12 on
several robots, against statics (at rest the CoP is under the centre of mass), and the
check's violation and the planner's compiled scoring against the planner's batched evaluation
(generated kernels).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gbmpc.graph import GraphSpec, build_graph
from gbmpc.model import MIRROR_INDEX, Biped, BipedParams
from gbmpc.realtime import _compiled
from gbmpc.realtime.dynamics import StanceDynamics
from gbmpc.realtime.edge_check import EdgeCheck
from gbmpc.replan import MeasuredStatePlanner
from gbmpc.transition import hermite_coefficients_unchecked, mode_invariance_ok_unchecked

ROOT = Path(__file__).resolve().parents[1]
BIPED = Biped()


@pytest.fixture(scope="module")
def graph():
    return build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper.toml"), BIPED)


def _cases(graph, n, seed, noise=(0.03, 0.3)):
    """n random edges (x0, x1, h, mode, pre-impact end, target node): a perturbed graph state
    to a node of the same mode in a random time."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        i = int(rng.integers(graph.n_nodes))
        mode = str(graph.modes[i])
        same = np.flatnonzero((graph.modes == mode) & (graph.kinds != "post_impact"))
        j = int(rng.choice(same))
        x0 = graph.states[i].copy()
        if rng.random() < 0.8:  # else exactly on the node (touching starts stay touching)
            x0[:5] += rng.normal(0.0, noise[0], 5)
            x0[5:] += rng.normal(0.0, noise[1], 5)
        h = float(rng.uniform(0.05, 0.9))
        out.append((x0, graph.states[j], h, mode, bool(graph.kinds[j] == "pre_impact"), j))
    return out


def _batched(x0, x1, h, mode, pre, depth=12):
    return bool(
        mode_invariance_ok_unchecked(
            BIPED, x0[None], x1[None], np.array([h]), mode, np.array([pre]), 8, max_depth=depth
        )[0]
    )


def _coeffs(x0, x1, h):
    return hermite_coefficients_unchecked(x0[None], x1[None], np.array([h]))[0]


def _check(**kw):
    return EdgeCheck(StanceDynamics(BIPED), 30.0, 0.7, 0.01, **kw)


def test_invariance_verdicts_equal_the_batched_certificate(graph):
    """600 random edges: the same verdict as the batched certificate, at full depth and with no
    subdivision at all (max_depth = 0) -- and the two depths disagree on some edges, so the
    subdivision is exercised, not only the grid."""
    cases = _cases(graph, 600, seed=3)
    full, flat = _check(), _check(max_depth=0)
    fast = [full.invariant(_coeffs(*c[:3]), c[2], c[3], c[4]) for c in cases]
    ref = [_batched(*c[:5]) for c in cases]
    assert fast == ref
    fast0 = [flat.invariant(_coeffs(*c[:3]), c[2], c[3], c[4]) for c in cases]
    ref0 = [_batched(*c[:5], depth=0) for c in cases]
    assert fast0 == ref0
    assert 100 <= sum(ref) <= 500  # both verdicts are well represented
    assert sum(a != b for a, b in zip(ref, ref0, strict=True)) >= 5  # subdivision decided some
    assert sum(c[4] and r for c, r in zip(cases, ref, strict=True)) >= 10  # touchdown ends


def test_certified_edges_keep_the_swing_ankle_above_the_ground(graph):
    """Every edge the check certifies: the swing ankle (the biped's kinematics) is above the
    stance ankle at 801 times inside (0, h), and a pre-impact end is on the ground."""
    chk = _check()
    n_ok = 0
    for x0, x1, h, mode, pre, _ in _cases(graph, 300, seed=5):
        A = _coeffs(x0, x1, h)
        if not chk.invariant(A, h, mode, pre):
            continue
        n_ok += 1
        t = np.linspace(0.0, h, 803)[1:-1]
        q = np.polynomial.polynomial.polyval(t, A).T  # (801, 5)
        left, right = BIPED.ankle_positions(q)
        height = (right[:, 1] - left[:, 1]) * (1.0 if mode == "L" else -1.0)
        assert height.min() > 0.0
        lend, rend = BIPED.ankle_positions(x1[:5])
        end = (rend[1] - lend[1]) * (1.0 if mode == "L" else -1.0)
        assert abs(end) < 1e-6 if pre else end > 0.0
    assert n_ok >= 50


ROBOTS = [
    BipedParams(),
    BipedParams(ankle_height=0.07, foot_toe=0.2, foot_heel=0.05),
    BipedParams(
        m_body=31.0, m_thigh=6.5, m_shank=3.2, l_body=0.7, l_thigh=0.45, l_shank=0.38,
        c_body=0.35, c_thigh=0.42, c_shank=0.61, I_body=1.9, I_thigh=0.21, I_shank=0.05,
        ankle_height=0.04, gravity=9.7,
    ),
]  # fmt: skip


def pinocchio_wrench(biped: Biped, mode: str, q, qd, v) -> np.ndarray:
    """(F_x, N, m_a) from Pinocchio alone: RNEA (Biped.inverse_dynamics) for the ankle torque,
    the centre-of-mass acceleration (Biped.ground_reaction) for the force."""
    u = biped.inverse_dynamics(q, qd, v, mode)
    fx, fn = biped.ground_reaction(q, qd, v, mode).force
    ankle = 4 if mode == "L" else 5
    return np.array([fx, fn, u[ankle] + biped.params.ankle_height * fx])


@pytest.mark.parametrize("params", ROBOTS, ids=["paper", "ankle_height", "asymmetric"])
def test_compiled_wrench_equals_pinocchio(params):
    """(F_x, N, m_a) of the closed form (momentum balance about the stance ankle) equal
    Pinocchio's RNEA + centre-of-mass acceleration at 1e-12, both modes, random states."""
    biped = Biped(params)
    chk = EdgeCheck(StanceDynamics(biped), 10.0, 0.8, 0.01)
    rng = np.random.default_rng(11)
    w = np.zeros(3)
    worst = 0.0
    for _ in range(300):
        q = rng.uniform(-1.2, 1.2, 5)
        qd, v = rng.normal(0.0, 3.0, 5), rng.normal(0.0, 40.0, 5)
        for mode in ("L", "R"):
            ref = pinocchio_wrench(biped, mode, q, qd, v)
            _compiled.wrench(chk._p, q, qd, v, mode == "L", w)
            scale = biped.total_mass * params.gravity + np.abs(ref).max()
            worst = max(worst, np.abs(w - ref).max() / scale)
    assert worst < 1e-12


def test_compiled_wrench_is_mirror_symmetric():
    """Mode R of the mirrored state (legs swapped) has the wrench of mode L of the state."""
    chk = EdgeCheck(StanceDynamics(BIPED), 10.0, 0.8, 0.01)
    rng = np.random.default_rng(13)
    idx = list(MIRROR_INDEX)
    wl, wr = np.zeros(3), np.zeros(3)
    for _ in range(100):
        q, qd, v = rng.uniform(-1.0, 1.0, 5), rng.normal(0.0, 3.0, 5), rng.normal(0.0, 30.0, 5)
        _compiled.wrench(chk._p, q, qd, v, True, wl)
        _compiled.wrench(chk._p, q[idx], qd[idx], v[idx], False, wr)
        np.testing.assert_allclose(wr, wl, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("params", ROBOTS, ids=["paper", "ankle_height", "asymmetric"])
def test_compiled_wrench_at_rest_is_statics(params):
    """At rest (q̇ = q̈ = 0): N is the weight, F_x = 0, and the CoP (−m_a / N forward of the
    ankle) is the centre of mass's horizontal position over the stance ankle."""
    biped = Biped(params)
    chk = EdgeCheck(StanceDynamics(biped), 10.0, 0.8, 0.01)
    rng = np.random.default_rng(12)
    w, zero = np.zeros(3), np.zeros(5)
    for _ in range(50):
        q = rng.uniform(-0.8, 0.8, 5)
        for mode, side in (("L", 0), ("R", 1)):
            _compiled.wrench(chk._p, q, zero, zero, mode == "L", w)
            com_x = biped.com_position(q)[0] - biped.ankle_positions(q)[side][0]
            weight = biped.total_mass * params.gravity
            assert w[0] == pytest.approx(0.0, abs=1e-9)
            assert w[1] == pytest.approx(weight, rel=1e-12)
            assert -w[2] / w[1] == pytest.approx(com_x, rel=1e-9, abs=1e-12)


def test_kernel_parameter_vector_follows_its_names():
    """Every entry of the check's parameter vector is the quantity its name says."""
    p = BIPED.params
    chk = EdgeCheck(StanceDynamics(BIPED), 30.0, 0.7, 0.01, samples=12, max_depth=5)
    named = dict(zip(_compiled.PARAMS, chk._p.tolist(), strict=True))
    assert named["I_thigh"] == p.inertia("thigh") and named["g"] == p.gravity
    assert named["normal_min"] == 30.0 and named["mu"] == 0.7
    assert named["toe"] == pytest.approx(p.foot_toe - 0.01)
    assert named["heel"] == pytest.approx(-p.foot_heel + 0.01)
    assert named["weight"] == pytest.approx(BIPED.total_mass * p.gravity)
    assert (named["length_0"], named["length_1"]) == (p.l_thigh, p.l_shank)
    assert (named["samples"], named["max_depth"]) == (12, 5)


def test_valid_is_contact_and_invariance(graph):
    """The fused check (one compiled call) is ``contact_violation <= tol and invariant``, with
    both outcomes represented."""
    chk = _check()
    seen = set()
    for x0, x1, h, mode, pre, _ in _cases(graph, 300, seed=9, noise=(0.01, 0.1)):
        A = _coeffs(x0, x1, h)
        for tol in (0.0, 0.05):
            ref = chk.contact_violation(A, h, mode, tol) <= tol and chk.invariant(A, h, mode, pre)
            assert chk.valid(A, h, mode, pre, tol) == ref
            seen.add(ref)
    assert seen == {True, False}


def test_fit_valid_is_the_fit_then_the_check(graph):
    """The fused fit + check writes the cubic of the numpy fit (CubicFitter, a BLAS product) to
    1e-12, meets the boundary conditions, and gives the verdict of ``valid`` on it, both
    outcomes."""
    from gbmpc.realtime.cubic import fit_cubic

    chk = _check()
    K, ref_K = np.zeros((6, 5)), np.zeros((6, 5))
    seen = set()
    for x0, x1, h, mode, pre, _ in _cases(graph, 300, seed=19, noise=(0.01, 0.1)):
        x0 = np.asfortranarray(x0)  # any layout of the measured state
        for tol in (0.0, 0.05):
            ok = chk.fit_valid(x0, np.ascontiguousarray(x1), h, K, mode == "L", pre, tol)
            fit_cubic(x0, x1, h, ref_K)
            scale = 1.0 + np.abs(ref_K).max(axis=1, keepdims=True)
            assert np.all(np.abs(K - ref_K) <= 1e-12 * scale)
            assert ok == chk.valid(K[:4].copy(), h, mode, pre, tol)
            seen.add(ok)
    # the fit meets the boundary conditions: q*(h) = q1, q̇*(h) = q̇1
    tau = np.array([1.0, h, h * h, h**3])
    np.testing.assert_allclose(tau @ K[:4], x1[:5], atol=1e-9)
    np.testing.assert_allclose(np.array([0.0, 1.0, 2 * h, 3 * h * h]) @ K[:4], x1[5:], atol=1e-9)
    np.testing.assert_array_equal(K[4:], np.array([2.0, 6.0])[:, None] * K[2:4])
    assert seen == {True, False}


def test_contact_violation_equals_the_planners(graph):
    """The violation from the compiled stance wrench at the planner's samples equals the
    planner's from the generated kernels; the early exit keeps the yes/no answer."""
    planner = MeasuredStatePlanner(graph, BIPED)
    sub = graph.subgraphs["slow"]
    chk = _check()
    E = graph.edges
    rng = np.random.default_rng(7)
    vals, ref = [], []
    for e in rng.choice(np.flatnonzero(~E.is_impact), 200):
        i, j = int(E.src[e]), int(E.dst[e])  # a graph edge from a perturbed start, re-timed
        x0 = graph.states[i] + np.r_[rng.normal(0.0, 0.01, 5), rng.normal(0.0, 0.3, 5)]
        x1, h, mode = graph.states[j], float(E.h[e] * rng.uniform(0.6, 1.3)), graph.modes[i]
        ref.append(float(planner.evaluate(x0, mode, sub, np.array([j]), np.array([h]))[1][0]))
        vals.append(chk.contact_violation(_coeffs(x0, x1, h), h, mode))
        early = chk.contact_violation(_coeffs(x0, x1, h), h, mode, stop=0.0)
        assert (early > 0.0) == (ref[-1] > 0.0)
    np.testing.assert_allclose(vals, ref, rtol=1e-9, atol=1e-12)
    assert 20 <= sum(r == 0.0 for r in ref) <= 180


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"normal_min": -1.0}, "normal_min"),
        ({"mu": 0.0}, "mu"),
        ({"cop_margin": 0.2}, "cop_margin"),
        ({"nodes": 0}, "nodes"),
        ({"samples": 2.5}, "samples"),
        ({"max_depth": -1}, "max_depth"),
        ({"touch_tol": 0.0}, "touch_tol"),
    ],
)
def test_bad_settings_are_rejected_naming_the_field(kw, field):
    args = {"normal_min": 30.0, "mu": 0.7, "cop_margin": 0.01} | kw
    with pytest.raises(ValueError, match=field):
        EdgeCheck(StanceDynamics(BIPED), **args)
    with pytest.raises(ValueError, match="dynamics"):
        EdgeCheck(BIPED, 30.0, 0.7, 0.01)


@pytest.mark.parametrize("mode", ["L", "R"])
def test_planner_scoring_equals_the_batched_reference(graph, mode):
    """The planner's compiled scoring (:meth:`EdgeCheck.score`: the 1 kHz path's inverse
    dynamics per sample, a candidate dropped at its first violating sample, the start first)
    against the batched numpy evaluation (generated kernels): the same contact verdict for
    every candidate, the same ∫uᵀu (1e-12) where valid; where the start already violates,
    the reported violation is the single-state ground reaction's (Pinocchio) at τ = 0."""
    planner = MeasuredStatePlanner(graph, BIPED)
    o, p = planner.options, BIPED.params
    sub = graph.subgraphs["slow"]
    # effort only: no progress reward, no cost-to-go
    zero = type(sub)(0.0, 1, "exact", sub.first_edge, np.zeros(graph.n_nodes))
    start = int(np.flatnonzero((graph.motions == "slow") & (graph.modes == mode))[0])
    cand = planner.candidates(sub, mode)
    nodes = np.repeat(cand, len(o.h_grid_inside)).astype(np.int64)
    hs = np.tile(np.asarray(o.h_grid_inside), cand.size)
    toe, heel = p.foot_toe - o.cop_margin, -p.foot_heel + o.cop_margin
    weight = BIPED.total_mass * p.gravity
    n_valid = n_start = 0
    for dv in (-0.6, -0.3, 0.0, 0.3, 0.6):  # torso rate after a push [rad/s]
        x = graph.states[start].copy()
        x[5] += dv
        J_ref, v_ref = planner.evaluate(x, mode, zero, nodes, hs)
        effort, viol = np.empty(nodes.size), np.empty(nodes.size)
        planner.check.score(x, graph.states.copy(), nodes, hs, mode, effort, viol)
        np.testing.assert_array_equal(viol > 0.0, v_ref > 0.0)
        ok = v_ref == 0.0
        np.testing.assert_allclose(effort[ok], J_ref[ok], rtol=1e-12)
        assert np.all(np.isinf(effort[~ok])) and np.all(viol[~ok] <= v_ref[~ok] * (1 + 1e-9))
        n_valid += int(ok.sum())
        for k in np.flatnonzero(~ok)[::5]:
            A = _coeffs(x, graph.states[nodes[k]], hs[k])
            gr = BIPED.ground_reaction(x[:5], x[5:], 2.0 * A[2], mode)
            fx, n = gr.force
            ma = -gr.cop * n  # moment about the ankle's ground point: CoP = -m_a / N
            v0 = max(
                o.normal_min - n,
                abs(fx) - o.mu * n,
                -(toe * n + ma) / (toe - heel),
                (ma + heel * n) / (toe - heel),
            )
            if v0 > 1e-9 * weight:  # failed at the start: the score stopped there
                n_start += 1
                assert viol[k] == pytest.approx(v0 / weight, rel=1e-9)
        plan = planner.decide(x, mode, sub, inside=True)
        _, v_sub = planner.evaluate(x, mode, sub, nodes, hs)
        assert plan.valid == int(np.count_nonzero(v_sub == 0.0))
    assert 0.02 * 5 * nodes.size < n_valid < 0.9 * 5 * nodes.size
    assert n_start >= 20
