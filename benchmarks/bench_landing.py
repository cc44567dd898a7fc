"""The landing torque: the compiled kernel against the Pinocchio path it replaced.

Writes ``benchmarks/results/landing.json``.  States: pre-impact waypoints of the paper's graph,
perturbed (posture σ 0.01 rad, rates σ 0.5 rad/s), both modes, with random held inputs
(σ 40 N m).  For each state:

* ``compiled``: :meth:`gbmpc.realtime.landing.LandingPreload.torque` (one numba call);
* ``pinocchio``: the same torque computed as before the kernel, kept here as the baseline —
  :meth:`gbmpc.model.Biped.post_impact_velocity` (Pinocchio's impulse dynamics), the new
  stance's inverse dynamics, :meth:`StanceDynamics.wrench_map` (CRBA + CoM Jacobian) and
  ``input_map``, ``np.linalg.solve`` and the same max–min.

Both are timed warm (back-to-back calls) and cold (after reading 32 MB, as on the ticks of a
closed loop whose simulator runs between the controller's calls), in one run on one machine;
``ratio_*`` = baseline / kernel.  Also the largest torque difference.  Run:
``.venv/bin/python benchmarks/bench_landing.py``.
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from gbmpc import __version__
from gbmpc.fileio import atomic_write_text
from gbmpc.graph import GraphSpec, build_graph
from gbmpc.model import IMPACTS, Biped
from gbmpc.realtime.contact_qp import ContactQP
from gbmpc.realtime.dynamics import StanceDynamics
from gbmpc.realtime.landing import LandingPreload

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).parent / "results" / "landing.json"
KIND = {old: kind for kind, (old, _) in IMPACTS.items()}  # the impact that ends a mode


class PinocchioLanding:
    """The landing torque through Pinocchio and numpy (the path before the kernel)."""

    def __init__(self, biped: Biped, pre: LandingPreload) -> None:
        self.biped, self.pre = biped, pre
        self.dyn = StanceDynamics(biped)
        self.qp = pre.qp
        self.data = biped.floating_data()
        p, margin = biped.params, pre.qp.limits.cop_margin
        lf = float(p.foot_toe + p.foot_heel) - 2.0 * margin
        self.scale = np.array([1.0, 1.0, 1.0, 1.0 / lf, 1.0 / lf])
        self.idx = {md: np.asarray(biped.input_indices(md), dtype=int) for md in ("L", "R")}
        self.k = {
            md: int(np.flatnonzero(self.idx[md] == self.dyn.ankle_index(md))[0])
            for md in ("L", "R")
        }
        self.D = np.zeros((6, 5))
        self.zero = np.zeros(5)

    def torque(self, mode: str, x: np.ndarray, u: np.ndarray) -> float:
        new = IMPACTS[KIND[mode]][1]
        qd_plus = self.biped.post_impact_velocity(x[:5], x[5:], KIND[mode], self.data)
        dyn = self.dyn
        u0 = dyn.inverse_dynamics(new, x[:5], qd_plus, self.zero, wrench=True)
        w0 = dyn.wrench
        G = dyn.wrench_map(new)
        D = dyn.input_map(new, self.D)
        idx, k = self.idx[new], self.k[new]
        ubar = u[idx].astype(float)
        ubar[k] = 0.0
        Z = np.linalg.solve(D[idx].T, G.T).T
        wa, wb = w0 + Z @ (ubar - u0[idx]), Z[:, k].copy()
        ma = np.asarray(self.qp.margins(wa)) * self.scale
        slope = np.asarray(self.qp.margins(wa + wb)) * self.scale - ma
        T = self.pre.max_torque
        cands = [-T, T]
        for i in range(5):
            for j in range(i + 1, 5):
                ds = slope[i] - slope[j]
                if ds != 0.0:
                    t = (ma[j] - ma[i]) / ds
                    if -T < t < T:
                        cands.append(t)
        c = np.asarray(cands)
        worst = (ma[:, None] + slope[:, None] * c[None, :]).min(axis=0)
        return float(c[int(np.argmax(worst))])


def _states(graph, n, seed):
    rng = np.random.default_rng(seed)
    pre = np.flatnonzero(graph.kinds == "pre_impact")
    out = []
    for i in rng.choice(pre, n):
        x = graph.states[i].copy()
        x[:5] += rng.normal(0.0, 0.01, 5)
        x[5:] += rng.normal(0.0, 0.5, 5)
        out.append((str(graph.modes[i]), x, rng.normal(0.0, 40.0, 6)))
    return out


def _timings(fn, cases, flush: np.ndarray | None) -> list[float]:
    ts = []
    for mode, x, u in cases:
        fn(mode, x, u)  # the first call of a case is not timed (warm) / caches flushed (cold)
        if flush is not None:
            flush.sum()
        t0 = time.perf_counter_ns()
        fn(mode, x, u)
        ts.append((time.perf_counter_ns() - t0) / 1e3)
    return ts


def _stats(ts) -> dict:
    return {"median_us": float(np.median(ts)), "p99_us": float(np.percentile(ts, 99))}


def main() -> None:
    biped = Biped()
    graph = build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper.toml"), biped)
    pre = LandingPreload(biped, StanceDynamics(biped), ContactQP(StanceDynamics(biped)))
    ref = PinocchioLanding(biped, pre)
    cases = _states(graph, 2000, 0)
    diff = max(abs(pre.torque(*c) - ref.torque(*c)) for c in cases)
    flush = np.ones(4_000_000)  # 32 MB
    res = {}
    for name, fn in (("compiled", pre.torque), ("pinocchio", ref.torque)):
        res[name] = {
            "warm": _stats(_timings(fn, cases, None)),
            "cold": _stats(_timings(fn, cases[:300], flush)),
        }
    ratios = {
        f"ratio_{kind}": res["pinocchio"][kind]["median_us"] / res["compiled"][kind]["median_us"]
        for kind in ("warm", "cold")
    }
    out = {
        "schema": "gbmpc.bench.landing/1",
        "version": __version__,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "load_avg": list(os.getloadavg()),
        "cases": len(cases),
        "max_torque_difference_Nm": float(diff),
        "torque": res,
        **ratios,
    }
    atomic_write_text(OUT, json.dumps(out, indent=2) + "\n")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
