"""Which dense QP solver for the 1 kHz contact QP: µs per solve from Python, and agreement.

Writes ``benchmarks/results/qp.json``.  The problems are the contact QPs of the controller
itself: states of a pushed run of the slow gait (law ``qp``, a −10 N·s torso push mid-step)
on the ticks where the plain inverse dynamics violates a contact limit, rebuilt here with
:meth:`gbmpc.realtime.StanceDynamics.wrench_map` (5 variables, 5 inequality rows).

Solvers: DAQP (shipped), and — when installed — quadprog and proxsuite (dense, warm QP object
updated in place).  Each is timed on every problem (perf_counter_ns, median and p99 over the
problems, 20 repetitions each), and its solution compared with DAQP's.  Run:
``.venv/bin/python benchmarks/bench_qp.py``.
"""

from __future__ import annotations

import json
import os
import platform
import time
from ctypes import c_int
from pathlib import Path

import daqp
import numpy as np

from gbmpc import __version__
from gbmpc.analysis.survival import Scenario, run_scenario
from gbmpc.fileio import atomic_write_text
from gbmpc.graph import GraphSpec, build_graph
from gbmpc.model import Biped
from gbmpc.realtime.contact_qp import ContactLimits, ContactQP
from gbmpc.realtime.dynamics import StanceDynamics
from gbmpc.simulate import Push

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).parent / "results" / "qp.json"


def problems(biped, graph, limit=300):
    """(H, A, b) of the contact QPs met on a pushed run (ticks where the QP is active)."""
    sc = Scenario(motion="slow", start="slow.a", steps=3, push_step=1)
    nominal, _ = run_scenario(graph, sc, "qp", biped=biped)
    t1, t2 = nominal.events[0].t, nominal.events[1].t
    traj, _ = run_scenario(
        graph, sc, "qp", biped=biped, pushes=(Push(t1 + 0.5 * (t2 - t1), -10.0),)
    )
    dyn = StanceDynamics(biped)
    qp = ContactQP(dyn, ContactLimits())
    out = []
    for k in range(len(traj.t) - 1):
        mode = str(traj.mode[k])
        q, qd = traj.x[k, :5], traj.x[k, 5:]
        qdd = biped.forward_dynamics(q, qd, traj.u[k], mode)  # the acceleration applied
        v = qdd + 0.5 * np.sign(np.arange(5) - 2)  # a commanded acceleration near it
        dyn.inverse_dynamics(mode, q, qd, v, wrench=True)
        if min(qp.margins(dyn.wrench)) >= 0.0:
            continue
        qp.input(mode, q, qd, v)
        out.append((qp._W[mode].copy(), qp._A.copy(), qp._b.copy()))
        if len(out) >= limit:
            break
    return out


def _time(fn, reps=20):
    fn()
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter_ns()
        fn()
        ts.append(time.perf_counter_ns() - t0)
    return float(np.median(ts)) / 1e3


def main() -> None:
    biped = Biped()
    graph = build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper.toml"), biped)
    probs = problems(biped, graph)
    f = np.zeros(5)
    bl = np.full(5, -1e30)
    sense = np.zeros(5, dtype=c_int)
    res: dict[str, dict] = {}
    ref = []
    ts = []
    for H, A, b in probs:
        x, *_ = daqp.solve(H, f, A, b, bl, sense)
        ref.append(x)
        ts.append(_time(lambda H=H, A=A, b=b: daqp.solve(H, f, A, b, bl, sense)))
    res["daqp"] = {"median_us": float(np.median(ts)), "p99_us": float(np.percentile(ts, 99))}
    try:
        import quadprog

        ts, err = [], []
        for (H, A, b), xr in zip(probs, ref, strict=True):
            x = quadprog.solve_qp(H, -f, -A.T, -b)[0]
            err.append(float(np.abs(x - xr).max()))
            ts.append(_time(lambda H=H, A=A, b=b: quadprog.solve_qp(H, -f, -A.T, -b)))
        res["quadprog"] = {
            "median_us": float(np.median(ts)),
            "p99_us": float(np.percentile(ts, 99)),
            "max_diff_vs_daqp": max(err),
        }
    except ImportError:
        res["quadprog"] = {"installed": False}
    try:
        import proxsuite

        qp = proxsuite.proxqp.dense.QP(5, 0, 5)
        qp.init(probs[0][0], f, None, None, probs[0][1], bl, probs[0][2])
        ts, err = [], []
        for (H, A, b), xr in zip(probs, ref, strict=True):

            def solve(H=H, A=A, b=b):
                qp.update(H=H, g=f, C=A, l=bl, u=b)
                qp.solve()

            solve()
            err.append(float(np.abs(qp.results.x - xr).max()))
            ts.append(_time(solve))
        res["proxsuite"] = {
            "median_us": float(np.median(ts)),
            "p99_us": float(np.percentile(ts, 99)),
            "max_diff_vs_daqp": max(err),
        }
    except ImportError:
        res["proxsuite"] = {"installed": False}
    out = {
        "schema": "gbmpc.bench.qp/1",
        "version": __version__,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "load_avg": list(os.getloadavg()),
        "problems": len(probs),
        "solvers": res,
    }
    atomic_write_text(OUT, json.dumps(out, indent=2) + "\n")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
