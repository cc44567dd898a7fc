"""Spot checks of single torso pushes on MuJoCo (not the full grid protocol of
``bench_robustness.py --plant mujoco``, which did not fit this machine's time budget).

Slow gait from ``slow.a``, push in step 2 at a fraction of that step (from the law's own nominal
touchdowns on MuJoCo), survived = no fall and 6 touchdowns.  Writes
``benchmarks/results/mujoco_spot.json``.  Run:

    nice .venv/bin/python benchmarks/bench_mujoco_spot.py --laws reanchor,mpc \\
        --phases 0.1,0.5,0.9 --pushes -20,-15,-10,10,15,20
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from gbmpc import Biped
from gbmpc.controller import GraphController
from gbmpc.fileio import atomic_write_text
from gbmpc.graph import GraphSpec, build_graph
from gbmpc.plants import MujocoPlant
from gbmpc.simulate import Push

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "mujoco_spot.json"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--laws", default="reanchor,mpc")
    ap.add_argument("--gait", default="slow")
    ap.add_argument("--phases", default="0.1,0.5,0.9")
    ap.add_argument("--pushes", default="-20,-15,-10,10,15,20")
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args()
    biped = Biped()
    graph = build_graph(GraphSpec.from_toml(ROOT / "configs" / "paper.toml"), biped)
    plant = MujocoPlant(biped)
    a = int(np.flatnonzero(graph.names == f"{args.gait}.a")[0])

    def run(law, pushes=()):
        ctl = GraphController(graph, biped, args.gait, law)
        ctl.reset(graph.states[a], "L")
        return plant.simulate(
            ctl, graph.states[a], "L", 8.0, rate=1000.0, disturbances=pushes, max_impacts=6
        )

    t0 = time.perf_counter()
    res = {}
    for law in args.laws.split(","):
        nominal = run(law)
        ts = [0.0] + [e.t for e in nominal.events]
        trials = []
        for ph in (float(v) for v in args.phases.split(",")):
            tp = ts[1] + ph * (ts[2] - ts[1])
            for P in (float(v) for v in args.pushes.split(",")):
                tr = run(law, (Push(tp, P),))
                ok = bool(not tr.fell and tr.steps >= 6)
                trials.append([ph, P, ok, int(tr.steps), None if ok else str(tr.failure)])
                print(law, ph, P, "survived" if ok else f"fell: {tr.failure}", flush=True)
        res[law] = {
            "nominal_steps": int(nominal.steps),
            "nominal_fell": bool(nominal.fell),
            "trials": trials,
        }
    doc = {
        "schema": "gbmpc.mujoco_spot/1",
        "plant": "mujoco",
        "gait": args.gait,
        "protocol": "push in step 2 at phase x (its duration), survive 6 touchdowns",
        "laws": res,
        "wall_time_s": time.perf_counter() - t0,
        "load_avg": list(os.getloadavg()),
    }
    out = Path(args.out)
    atomic_write_text(out, json.dumps(doc, indent=1) + "\n")
    print("wrote", out)


if __name__ == "__main__":
    main()
