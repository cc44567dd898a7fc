"""Tests of gbmpc.cost: progress (15), edge costs and J_path (14)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import oracle
from gbmpc.cost import edge_costs, path_cost, progress
from gbmpc.model import Biped, mirror

BIPED = Biped()


def random_states(rng, k):
    q = rng.uniform(-0.4, 0.4, (k, 5))
    q[:, 3:] = rng.uniform(0.0, 1.0, (k, 2))
    return np.hstack([q, rng.normal(0, 0.5, (k, 5))])


def test_progress_positive_when_the_stance_leg_rotates_forward():
    b = BIPED
    q0 = np.array([0.0, 0.3, -0.1, 0.05, 0.6])  # left ankle ahead of the hip
    q1 = np.array([0.0, -0.3, 0.2, 0.05, 0.6])  # ... and behind it
    pr = progress(b, q0, q1, "L")
    assert pr > 0
    expect = 0.4 * (np.sin(0.3) + np.sin(0.25)) - 0.4 * (np.sin(-0.3) + np.sin(-0.35))
    assert pr == pytest.approx(expect, rel=1e-14)
    assert progress(b, q1, q0, "L") == pytest.approx(-pr, rel=1e-14)


angles = arrays(float, 5, elements=st.floats(-1.5, 1.5, allow_nan=False))


@settings(max_examples=50, deadline=None)
@given(angles, angles)
def test_progress_mirror_symmetry(q0, q1):
    b = BIPED
    assert progress(b, mirror(q0), mirror(q1), "R") == pytest.approx(
        progress(b, q0, q1, "L"), abs=1e-15
    )


def test_progress_vectorised_with_mixed_modes():
    rng = np.random.default_rng(0)
    b = BIPED
    q0, q1 = rng.uniform(-0.5, 0.5, (2, 7, 5))
    modes = np.array(["L", "R", "R", "L", "L", "R", "L"])
    pr = progress(b, q0, q1, modes)
    ref = [progress(b, q0[i], q1[i], modes[i]) for i in range(7)]
    np.testing.assert_allclose(pr, ref, rtol=0, atol=1e-15)


@pytest.mark.parametrize("cost", ["midpoint", "exact"])
def test_edge_costs_and_path_cost(cost):
    rng = np.random.default_rng(1)
    b = BIPED
    xs = random_states(rng, 6)
    hs = rng.uniform(0.2, 0.5, 5)
    modes = np.array(["L", "L", "LR", "R", "R"])
    xs[3] = np.concatenate([xs[2, :5], rng.normal(0, 0.5, 5)])  # the impact keeps q
    hs[2] = 0.0
    gamma = 123.0
    c, pr, J = edge_costs(b, xs[:-1], xs[1:], hs, modes, gamma, cost=cost)
    # expected values from the independent oracle (tests/oracle.py: hand-written dynamics,
    # Hermite basis, hand-written ankle positions), not from gbmpc.transition / gbmpc.cost
    fn = oracle.midpoint_cost if cost == "midpoint" else oracle.exact_cost
    p = b.params
    c_ref = np.zeros(5)
    pr_ref = np.zeros(5)
    for i in (0, 1, 3, 4):
        c_ref[i] = fn(p, xs[i], xs[i + 1], hs[i], modes[i])
        pr_ref[i] = oracle.progress(p, xs[i, :5], xs[i + 1, :5], modes[i])
    np.testing.assert_allclose(c, c_ref, rtol=1e-9, atol=0)
    np.testing.assert_allclose(pr, pr_ref, rtol=0, atol=1e-12)
    assert np.all(np.abs(pr_ref[[0, 1, 3, 4]]) > 1e-3)  # the progress term is not vacuous
    assert c[2] == 0.0 and pr[2] == 0.0
    np.testing.assert_allclose(J, c_ref - gamma * pr_ref, rtol=1e-9, atol=1e-9)
    total = path_cost(b, xs, hs, modes, gamma, cost=cost)
    assert total == pytest.approx(J.sum(), rel=1e-13)
    # single edge returns floats
    one = edge_costs(b, xs[0], xs[1], hs[0], "L", gamma, cost=cost)
    assert all(isinstance(v, float) for v in one)
    assert one[2] == pytest.approx(J[0], rel=1e-13)
    # gamma = 0: pure transition cost
    assert path_cost(b, xs, hs, modes, 0.0, cost=cost) == pytest.approx(c.sum(), rel=1e-13)


def test_bad_inputs_raise_value_errors_naming_the_argument():
    b = BIPED
    x = np.zeros(10)
    xs = np.zeros((3, 10))
    cases = [
        (lambda: progress(b, np.zeros(4), np.zeros(5), "L"), "q0"),
        (lambda: progress(b, np.zeros(5), np.full(5, np.nan), "L"), "q1"),
        (lambda: progress(b, np.zeros(5), np.zeros(5), "X"), "mode"),
        (lambda: edge_costs(b, x, x, 0.3, "L", -1.0), "gamma"),
        (lambda: edge_costs(b, x, x, 0.3, "L", np.nan), "gamma"),
        (lambda: edge_costs(b, x, x, 0.3, "L", 1.0, cost="trapezoid"), "cost"),
        (lambda: edge_costs(b, x, x, 0.0, "L", 1.0), r"^h must be > 0 on mode edges"),
        (lambda: edge_costs(b, x, x, -0.1, "LR", 1.0), r"^h must be >= 0 on impact edges"),
        (lambda: edge_costs(b, x, x, 0.3, "Q", 1.0), "mode"),
        (lambda: edge_costs(b, np.zeros(9), x, 0.3, "L", 1.0), "x0"),
        (
            lambda: edge_costs(b, x, x, 0.3, "L", 1.0, R=np.ones((6, 5))),
            r"^R must have shape \(6, 6\)",
        ),
        (lambda: path_cost(b, xs, [0.3, 0.3], ["L", "L"], -2.0), "gamma"),
        (lambda: path_cost(b, xs, [0.3, 0.3], ["L", "L"], 1.0, cost="x"), "cost"),
        (lambda: path_cost(b, xs, [0.3], ["L", "L"], 1.0), "hs"),
        (lambda: path_cost(b, xs, [0.3, 0.3], ["L"], 1.0), "modes"),
        (lambda: path_cost(b, xs[:1], [], [], 1.0), "xs"),
        (lambda: path_cost(b, xs, [0.3, -0.3], ["L", "L"], 1.0), r"^h must be > 0 on mode edges"),
    ]
    for fn, name in cases:
        with pytest.raises(ValueError, match=name):
            fn()
