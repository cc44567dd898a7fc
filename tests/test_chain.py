"""Least-effort chains (gbmpc.gait.chain) and the refined paper graph built from them."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import oracle
from gbmpc import constraints as cons
from gbmpc.gait import Gait, GaitDesign
from gbmpc.gait.chain import InfeasibleChainError, least_effort_chain
from gbmpc.model import Biped, BipedParams

ROOT = Path(__file__).resolve().parents[1]
GAITS = ROOT / "gaits"


@pytest.fixture(scope="module")
def biped():
    return Biped()


@pytest.fixture(scope="module")
def slow():
    return Gait.from_json(GAITS / "slow.json")


def _limits(gait):
    return GaitDesign.from_dict(gait.design).limits()


@pytest.fixture(scope="module")
def short_chain(biped, slow):
    """slow b -> c (0.2 s, pre-impact) with one waypoint inside: a small, quick problem."""
    path = np.array([slow.x("b"), slow.x("c")])
    h = slow.T - slow.T1
    ph = slow.T1 / slow.T
    return least_effort_chain(biped, path, [h], [1], _limits(slow), phase=(ph, 1.0)), path, h


def test_chain_keeps_its_ends_and_time_and_costs_no_more(short_chain):
    ch, path, h = short_chain
    assert ch.states.shape == (1, 10)
    assert ch.times[0] == 0.0
    assert ch.times[-1] == pytest.approx(h, abs=1e-15)
    assert ch.durations.sum() == pytest.approx(h, rel=1e-14)
    # the start is the path's own cubic at its midpoint state: the same trajectory, so the
    # same cost as the one edge (a cubic restricted to a sub-interval is the Hermite cubic
    # of its end states there)
    p = BipedParams()
    one_edge = oracle.exact_cost(p, path[0], path[1], h, "L", nodes=16)
    assert ch.cost_start == pytest.approx(one_edge, rel=1e-6)
    assert ch.cost <= ch.cost_start
    assert ch.margin >= -0.05


def test_chain_cost_is_the_quadrature_of_its_inputs(short_chain):
    """The reported cost is ∫uᵀu along the chain's cubics by the independent dynamics."""
    ch, path, _ = short_chain
    p = BipedParams()
    X = np.vstack([path[:1], ch.states, path[1:]])
    total = sum(
        oracle.exact_cost(p, X[k], X[k + 1], ch.durations[k], "L", nodes=16)
        for k in range(len(X) - 1)
    )
    assert ch.cost == pytest.approx(total, rel=1e-6)


def test_chain_meets_every_constraint_on_a_dense_grid(biped, slow, short_chain):
    ch, path, h = short_chain
    lim = _limits(slow)
    X = np.vstack([path[:1], ch.states, path[1:]])
    ph0 = slow.T1 / slow.T
    t = ch.times
    edges = [
        (
            X[k],
            X[k + 1],
            ch.durations[k],
            ph0 + (1 - ph0) * t[k] / h,
            ph0 + (1 - ph0) * t[k + 1] / h,
        )
        for k in range(len(X) - 1)
    ]
    worst = min(v[0] for v in cons.dense_margins(biped, edges, lim, n=600).values())
    assert worst >= -0.05
    # the CoP by the independent dynamics stays inside the design's margin (1 mm slack)
    pp = BipedParams()
    for k in range(len(X) - 1):
        for s in np.linspace(0.0, 1.0, 41):
            q, qd, v = oracle.hermite(X[k], X[k + 1], ch.durations[k], s * ch.durations[k])
            F, cop = oracle.ground_reaction(pp, q, qd, v, "L")
            assert F[1] > 0.0
            assert (
                -pp.foot_heel + lim.cop_margin - 1e-3 <= cop <= pp.foot_toe - lim.cop_margin + 1e-3
            )


def test_a_chain_cuts_the_effort_of_a_long_edge(biped, slow):
    """slow a -> b (0.74 s): two waypoints inside cost measurably less than the one cubic."""
    path = np.array([slow.x("a"), slow.x("b")])
    ch = least_effort_chain(
        biped, path, [slow.T1], [2], _limits(slow), phase=(0.0, slow.T1 / slow.T), maxiter=200
    )
    assert ch.cost < 0.9 * ch.cost_start
    assert ch.margin >= -0.05


def test_an_impossible_limit_fails_loudly_naming_the_channel(biped, slow):
    lim = replace(_limits(slow), torque_limit=(1.0, 1.0, 1.0))
    path = np.array([slow.x("b"), slow.x("c")])
    with pytest.raises(InfeasibleChainError, match="torque"):
        least_effort_chain(biped, path, [slow.T - slow.T1], [1], lim, maxiter=20)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"durations": [0.0]}, "durations"),
        ({"splits": [1, 1]}, "splits"),
        ({"splits": [0]}, "splits"),
        ({"splits": [-1]}, "splits"),
        ({"phase": (0.8, 0.2)}, "phase"),
        ({"phase": (0.0, 1.5)}, r"phase\[1\]"),
        ({"grid": 1}, "grid"),
        ({"path": np.zeros((1, 10))}, "path"),
        ({"path": np.full((2, 10), np.nan)}, "path"),
    ],
)
def test_bad_input_names_the_field(biped, slow, kw, field):
    args = {
        "path": np.array([slow.x("b"), slow.x("c")]),
        "durations": [slow.T - slow.T1],
        "splits": [1],
        "phase": (0.0, 1.0),
        "grid": 24,
    }
    args.update(kw)
    with pytest.raises(ValueError, match=field):
        least_effort_chain(
            biped,
            args["path"],
            args["durations"],
            args["splits"],
            _limits(slow),
            phase=args["phase"],
            grid=args["grid"],
            maxiter=1,
        )
