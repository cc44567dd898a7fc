"""Disturbance survival per feedback law (issue: real-time control), written to JSON.

For the slow and fast motions of the paper's graph, started on their own cycle (waypoint a),
1 kHz zero-order hold, the simulator's physical profile: the largest horizontal torso push
[N s] in the second step at 25 % and 75 % of it, and the largest torso-mass error (relative,
simulated robot only) with which 4 touchdowns complete, by bisection (4 halvings of 40 N s and
of 40 %; resolution 2.5 N s and 2.5 %; assumes survival is monotone in the size, which it need
not be).  Writes benchmarks/results/survival.json.
Run: .venv/bin/python benchmarks/bench_survival.py
"""

import json
import time

from gbmpc import Biped
from gbmpc.analysis.survival import Scenario, survival_sweep
from gbmpc.graph import GraphSpec, build_graph

b = Biped()
g = build_graph(GraphSpec.from_toml("configs/paper.toml"), b)
out = {}
for motion in ("slow", "fast"):
    for phase in (0.25, 0.75):
        sc = Scenario(
            motion=motion,
            start=f"{motion}.a",
            steps=4,
            push_step=1,
            push_phase=phase,
            rate=1000.0,
            profile="physical",
        )
        t0 = time.perf_counter()
        res = survival_sweep(
            g,
            sc,
            ("paper", "reanchor", "pd"),
            biped=b,
            push_max=40.0,
            mass_max=0.4,
            iters=4,
            mass_signs=("up", "down") if phase == 0.25 else (),
        )
        for law, r in res.items():
            out[f"{motion}/phase{phase}/{law}"] = {
                "push_forward_Ns": r.push_forward,
                "push_backward_Ns": r.push_backward,
                "mass_up": r.mass_up,
                "mass_down": r.mass_down,
                "nominal_survives": r.nominal_survives,
                "sims": r.sims,
            }
            print(
                motion,
                phase,
                law,
                out[f"{motion}/phase{phase}/{law}"],
                round(time.perf_counter() - t0, 1),
                flush=True,
            )
with open("benchmarks/results/survival.json", "w") as fh:
    json.dump(out, fh, indent=1)
