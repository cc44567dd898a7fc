"""Benchmark of the real-time graph controller: µs per update, tracking, survival per law.

Writes ``benchmarks/results/controller.json``.  Run:
``.venv/bin/python benchmarks/bench_controller.py`` (``--quick``: fewer calls, no sweep;
``--sweep``: also the push / mass-error survival sweep, a few minutes).

Graph: the shipped physical-profile gaits (gaits/slow.json, gaits/fast.json) and the
stand-still waypoint, N = 100, exact cost (as in tests/test_controller.py).

* ``update``: per-call wall time (perf_counter_ns around each call) within one edge, on states
  of a recorded run (ZOH 1 kHz); median and p99 [µs]; plus the cost of an edge change (the
  call that starts the next edge, on a fresh controller).  The garbage collector is off while
  the clock runs (as in :mod:`timeit`, and as a real-time loop would run it).  ``warm``: the
  same edge start in one long-lived controller, reset to the start node before each sample
  (a running controller); the fresh-controller figure varies between runs on this machine
  (bimodal, ~12 or ~17-22 µs, whatever the law or order).
* ``tracking``: waypoint errors in continuous simulation (rtol = atol = 1e-12, breakpoints at
  the waypoint times) and at 1 kHz ZOH (max |x − x_node| at the touchdowns, physical profile).
* ``mass_error``: torso mass +10 % in the simulated robot only (paper and physical profile):
  survival and steps per law.
* ``sweep`` (with --sweep): :func:`gbmpc.analysis.survival.survival_sweep` per law.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from gbmpc import __version__
from gbmpc.analysis.survival import Scenario, survival_sweep
from gbmpc.controller import LAWS, GraphController
from gbmpc.fileio import atomic_write_text
from gbmpc.model import Biped, BipedParams
from gbmpc.simulate import breakpoints, simulate

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).parent / "results" / "controller.json"


def build(biped):
    from gbmpc.gait import stand_still
    from gbmpc.graph import GraphSpec, build_graph

    st = stand_still(biped)
    spec = GraphSpec.from_dict(
        {
            "motions": [
                {"name": "stand", "gamma": 0.0, "stand_still": [float(v) for v in st.x("a")[:5]]},
                {"name": "slow", "gamma": 6000.0, "gait": "slow.json"},
                {"name": "fast", "gamma": 12000.0, "gait": "fast.json"},
            ],
            "N": 100,
            "profile": "physical",
            "cost": "exact",
            "mu": 0.8,
            "stand_still_h": 0.5,
        },
        base_dir=ROOT / "gaits",
    )
    return build_graph(spec, biped)


def node(graph, name):
    return int(np.flatnonzero(graph.names == name)[0])


def _edge_starts(controller, graph, xa, xb, n=200, warmup=20) -> list[float]:
    """µs of the call that starts the edge after the first one, ``controller()`` each time."""
    pc = time.perf_counter_ns
    out = []
    for k in range(n + warmup):
        c = controller()
        c.reset(xa, "L")
        c.update(0.0, xa)
        h = float(graph.edges.h[c.edge])
        gc.disable()
        t0 = pc()
        c.update(h, xb)
        dt = pc() - t0
        gc.enable()
        if k >= warmup:
            out.append(dt / 1e3)
    return out


def bench_update(graph, biped, law, calls):
    a = node(graph, "slow.a")
    # states of a recorded run along the first edge
    ctl = GraphController(graph, biped, "slow", law)
    ctl.reset(graph.states[a], "L")
    tr = simulate(biped, ctl, graph.states[a], "L", 0.8, rate=1000.0, profile="paper")
    X = np.ascontiguousarray(tr.x)
    T = tr.t
    ctl = GraphController(graph, biped, "slow", law)
    ctl.reset(graph.states[a], "L")
    ctl.update(0.0, X[0].copy())
    # distinct, increasing times along the edge; the recorded state nearest each time
    ts = np.linspace(1e-4, 0.999 * T[-1], calls).tolist()
    idx = np.searchsorted(T, ts).clip(0, len(T) - 1)
    xs = [X[i].copy() for i in idx]
    for i in range(200):  # warm-up
        ctl.update(ts[i], xs[i])
    dt = np.empty(calls)
    pc = time.perf_counter_ns
    upd = ctl.update
    gc.collect()
    gc.disable()
    for i in range(calls):
        t0 = pc()
        upd(ts[i], xs[i])
        dt[i] = pc() - t0
    gc.enable()
    us = dt / 1e3
    # edge change (advance to the next edge) on fresh controllers, and the same edge start in
    # one long-lived controller reset to the start node each time (what a running controller
    # pays at a waypoint); the next waypoint's state is looked up before the clock starts
    xa, xb = graph.states[a], graph.states[node(graph, "slow.b")]
    chg = _edge_starts(lambda: GraphController(graph, biped, "slow", law), graph, xa, xb)
    one = GraphController(graph, biped, "slow", law)
    warm = _edge_starts(lambda: one, graph, xa, xb)
    return {
        "calls": calls,
        "median_us": float(np.median(us)),
        "edge_change_warm_median_us": float(np.median(warm)),
        "edge_change_warm_p99_us": float(np.percentile(warm, 99)),
        "p99_us": float(np.percentile(us, 99)),
        "mean_us": float(us.mean()),
        "edge_change_median_us": float(np.median(chg)),
        "edge_change_p99_us": float(np.percentile(chg, 99)),
    }


def bare_rnea(biped, calls):
    """Pinocchio's RNEA alone on the stance model (the floor of any inverse-dynamics tick)."""
    import pinocchio as pin

    sm = biped.stance_model("L")
    model, data = sm.model, sm.model.createData()
    rng = np.random.default_rng(0)
    q, v, a = (rng.normal(size=5) for _ in range(3))
    for _ in range(200):
        pin.rnea(model, data, q, v, a)
    dt = np.empty(calls)
    pc = time.perf_counter_ns
    for i in range(calls):
        t0 = pc()
        pin.rnea(model, data, q, v, a)
        dt[i] = pc() - t0
    return {"median_us": float(np.median(dt) / 1e3), "p99_us": float(np.percentile(dt, 99) / 1e3)}


class _Timed:
    """A controller wrapper timing every update; ticks with a measured-state decision apart."""

    def __init__(self, ctl):
        self.ctl = ctl
        self.tick, self.decision = [], []

    def reset(self, *a):
        return self.ctl.reset(*a)

    def set_motion(self, name):
        self.ctl.set_motion(name)

    def on_impact(self, t, x, mode):
        self.ctl.on_impact(t, x, mode)

    def update(self, t, x):
        n = len(self.ctl.decision_times) + len(self.ctl.log)
        t0 = time.perf_counter_ns()
        u = self.ctl.update(t, x)
        dt = (time.perf_counter_ns() - t0) / 1e3
        decided = len(self.ctl.decision_times) + len(self.ctl.log) != n
        (self.decision if decided else self.tick).append(dt)
        return u


def pushed_run(graph, biped, law, push=-10.0, phase=0.5):
    """Every update of a slow-gait run with a torso push mid-step (1 kHz): ticks, decisions."""
    from gbmpc.analysis.survival import run_scenario
    from gbmpc.simulate import Push

    sc = Scenario(motion="slow", start="slow.a", steps=4, push_step=1)
    nominal, _ = run_scenario(graph, sc, law, biped=biped)
    t1, t2 = nominal.events[0].t, nominal.events[1].t
    i = node(graph, "slow.a")
    ctl = GraphController(graph, biped, "slow", law)
    ctl.reset(graph.states[i], "L")
    timed = _Timed(ctl)
    tr = simulate(
        biped,
        timed,
        graph.states[i],
        "L",
        3.0,
        rate=1000.0,
        disturbances=(Push(t1 + phase * (t2 - t1), push),),
        max_impacts=sc.steps,
    )
    tk, dc = np.array(timed.tick), np.array(timed.decision)
    qp = getattr(ctl, "_cqp", None)
    return {
        "push_Ns": push,
        "survived": bool(not tr.fell),
        "steps": len(tr.events),
        "ticks": int(tk.size),
        "tick_median_us": float(np.median(tk)),
        "tick_p99_us": float(np.percentile(tk, 99)),
        "decision_ticks": int(dc.size),
        "decision_median_us": float(np.median(dc)) if dc.size else None,
        "decision_p99_us": float(np.percentile(dc, 99)) if dc.size else None,
        "qp_solves": None if qp is None else qp.solves,
    }


def tracking(graph, biped, law):
    a = node(graph, "slow.a")
    ctl = GraphController(graph, biped, "slow", law)
    ctl.reset(graph.states[a], "L")
    plan = ctl.plan(2.2)
    t_final = plan[-1][0] + 0.01
    tr = simulate(
        biped,
        ctl,
        graph.states[a],
        "L",
        t_final,
        rate=None,
        rtol=1e-12,
        atol=1e-12,
        disturbances=breakpoints(ctl, t_final),
    )
    errs = []
    for t, n, kind in plan[1:]:
        if kind == "regular":
            i = np.flatnonzero(np.abs(tr.t - t) <= 1e-12)[0]
            errs.append(np.abs(tr.x[i] - graph.states[n]).max())
        elif kind == "pre_impact":
            ev = min(tr.events, key=lambda e, t=t: abs(e.t - t))
            errs.append(np.abs(np.r_[ev.q, ev.qd_minus] - graph.states[n]).max())
    out = {"continuous_max_waypoint_error": float(max(errs)), "continuous_steps": len(tr.events)}
    # ZOH 1 kHz, physical profile, 4 s
    ctl = GraphController(graph, biped, "slow", law)
    ctl.reset(graph.states[a], "L")
    tr = simulate(biped, ctl, graph.states[a], "L", 4.0, rate=1000.0, profile="physical")
    zerr, tdt = [], []
    for d, ev in zip(
        [d for d in ctl.log if d.event in ("impact", "reenter")], tr.events, strict=False
    ):
        if d.node in (node(graph, "slow.c"), node(graph, "slow.f")):
            zerr.append(np.abs(np.r_[ev.q, ev.qd_minus] - graph.states[d.node]).max())
            tdt.append(
                float(d.detail.split("dt=")[1].split()[0].rstrip(")"))
                if "dt=" in d.detail
                else np.nan
            )
    out.update(
        zoh_1khz_fell=bool(tr.fell),
        zoh_1khz_failure=tr.failure_detail,
        zoh_1khz_steps=len(tr.events),
        zoh_1khz_max_touchdown_state_error=float(max(zerr)) if zerr else None,
        zoh_1khz_touchdown_time_offsets_s=tdt,
    )
    return out


def mass_error(graph, biped, law, factor=1.1):
    out = {}
    real = Biped(BipedParams(m_body=factor * biped.params.m_body))
    for motion, start in (("slow", "slow.a"), ("fast", "fast.a")):
        for profile in ("paper", "physical"):
            ctl = GraphController(graph, biped, motion, law)
            i = node(graph, start)
            ctl.reset(graph.states[i], "L")
            tr = simulate(real, ctl, graph.states[i], "L", 5.0, rate=1000.0, profile=profile)
            ev = [d.event for d in ctl.log]
            out[f"{motion}/{profile}"] = {
                "survived_5s": not tr.fell,
                "failure": tr.failure_detail,
                "fail_time": tr.fail_time,
                "steps": len(tr.events),
                "early_reentries": ev.count("reenter"),
                "late": ev.count("late"),
                "impulse_y_min": float(min(e.impulse[1] for e in tr.events)) if tr.events else None,
            }
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--sweep", action="store_true")
    args = ap.parse_args()
    biped = Biped()
    graph = build(biped)
    calls = 3000 if args.quick else 20000
    res = {
        "version": __version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load": os.getloadavg()[0],
        "graph": {"nodes": graph.n_nodes, "edges": len(graph.edges)},
        "laws": {},
    }
    res["bare_rnea"] = bare_rnea(biped, calls)
    print(f"bare Pinocchio RNEA: median {res['bare_rnea']['median_us']:.2f} µs")
    for law in LAWS:
        t0 = time.perf_counter()
        r = {"update": bench_update(graph, biped, law, calls)}
        r["pushed_run"] = pushed_run(graph, biped, law)
        r["update"]["ratio_to_bare_rnea"] = r["update"]["median_us"] / res["bare_rnea"]["median_us"]
        r["tracking"] = tracking(graph, biped, law)
        if not args.quick:
            r["mass_error_+10%"] = mass_error(graph, biped, law)
        r["wall_s"] = time.perf_counter() - t0
        res["laws"][law] = r
        u = r["update"]
        print(
            f"{law:9s} update median {u['median_us']:.1f} µs p99 {u['p99_us']:.1f} µs; "
            f"edge change median {u['edge_change_median_us']:.1f} µs "
            f"(warm {u['edge_change_warm_median_us']:.1f} µs); "
            f"pushed run: tick median {r['pushed_run']['tick_median_us']:.1f} µs p99 "
            f"{r['pushed_run']['tick_p99_us']:.1f} µs, "
            f"decisions {r['pushed_run']['decision_ticks']}; "
            f"waypoint err {r['tracking']['continuous_max_waypoint_error']:.2e}"
        )
    if args.sweep:
        sc = Scenario(
            motion="slow", start="slow.a", steps=4, push_step=1, push_phase=0.5, profile="paper"
        )
        t0 = time.perf_counter()
        sw = survival_sweep(graph, sc, LAWS, biped=biped, push_max=40.0, mass_max=0.5, iters=5)
        res["sweep"] = {
            "scenario": asdict(sc),
            "wall_s": time.perf_counter() - t0,
            "results": {
                k: {**asdict(v), "detail": [list(d) for d in v.detail]} for k, v in sw.items()
            },
        }
        for k, v in sw.items():
            print(k, v.push_forward, v.push_backward, v.mass_up, v.mass_down, v.sims)
    atomic_write_text(OUT, json.dumps(res, indent=1, default=float))
    print("wrote", OUT)


if __name__ == "__main__":
    main()
