"""MuJoCo benchmark: the paper run on both plants, and the contact model's sensitivity.

1. The paper run (stand 1 s → slow → fast → slow → stand, three steps each, 1 kHz) under the
   ``reanchor``, ``paper`` and ``pd`` laws on the hybrid model (:class:`HybridPlant`, physical
   profile) and on MuJoCo (:class:`MujocoPlant`, default contact).
2. The ``reanchor`` run on MuJoCo with one contact parameter changed at a time: foot inertia,
   solref time constant, timestep.

Per run: completed (no fall), failure, steps, distance, max |stance foot tip|, max slip, the
smallest stance normal force (per tick, and of the 10-ms mean in flat single support 30 ms or
more after a touchdown), the RMS of MuJoCo's N and CoP minus the model's there, the share of
ticks with the CoP on a foot edge (within 1 mm), wall time.

Run::

    .venv/bin/python benchmarks/bench_mujoco.py            # everything (~15 runs)
    .venv/bin/python benchmarks/bench_mujoco.py --quick    # laws on MuJoCo only

Writes ``benchmarks/results/mujoco.json`` (atomically).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"


def _graph(path: Path, config: Path):
    from gbmpc.graph import Graph, GraphSpec, build_graph

    if path.exists():
        return Graph.load(path)
    return build_graph(GraphSpec.from_toml(config))


def _mujoco_metrics(tr, biped) -> dict:
    ex = tr.contact
    t = tr.t
    td = np.array([e.t for e in tr.events])
    last = np.array([td[td <= ti].max() if np.any(td <= ti) else -1.0 for ti in t])
    k = np.ones(10) / 10
    N = np.nan_to_num(tr.force[:, 1])
    ones = np.convolve(np.ones(len(N)), k, "same")
    N10 = np.convolve(N, k, "same") / ones
    sel = (t - last >= 0.03) & ex.flat() & (ex.contacts == 4)
    dN = tr.force[:, 1] - ex.force_model[:, 1]
    dc = tr.cop - ex.cop_model
    p = biped.params
    edge = (tr.cop <= -p.foot_heel + 1e-3) | (tr.cop >= p.foot_toe - 1e-3)
    return {
        "max_foot_tip_deg": float(np.degrees(np.nanmax(np.abs(ex.foot_tip)))),
        "max_slip_mm": float(1e3 * np.nanmax(np.abs(ex.slip))),
        "min_N_tick": float(np.nanmin(tr.force[:, 1])),
        "min_N_10ms_flat": float(np.min(N10[sel])) if np.any(sel) else None,
        "rms_dN_flat": float(np.sqrt(np.mean(dN[sel] ** 2))) if np.any(sel) else None,
        "mean_dN_flat": float(np.mean(dN[sel])) if np.any(sel) else None,
        "rms_dcop_flat_mm": float(1e3 * np.sqrt(np.nanmean(dc[sel] ** 2))) if np.any(sel) else None,
        "flat_samples": int(np.count_nonzero(sel)),
        "cop_on_edge_share": float(np.mean(edge)),
    }


def run(graph, biped, law: str, plant) -> dict:
    from gbmpc.scenario import PaperScenario, run_paper_scenario

    t0 = time.perf_counter()
    res = run_paper_scenario(graph, PaperScenario(law=law), biped=biped, plant=plant)
    wall = time.perf_counter() - t0
    tr = res.trajectory
    row = {
        "plant": plant.name,
        "law": law,
        "completed": not tr.fell,
        "failure": tr.failure,
        "fail_time": tr.fail_time,
        "steps": int(tr.steps),
        "distance_m": float(tr.distance),
        "min_N_model": float(np.nanmin(tr.force[:, 1])) if plant.name == "hybrid" else None,
        "wall_time_s": wall,
    }
    if plant.name == "mujoco":
        row.update(_mujoco_metrics(tr, biped))
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="the three laws on MuJoCo only")
    ap.add_argument("--graph", type=Path, default=ROOT / "graphs" / "paper.npz")
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "paper.toml")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    from gbmpc.fileio import atomic_write_text
    from gbmpc.model import Biped
    from gbmpc.plants import HybridPlant, MujocoContact, MujocoPlant

    biped = Biped()
    graph = _graph(args.graph, args.config)
    base = MujocoContact()
    res: dict = {
        "schema": "gbmpc.bench_mujoco/1",
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "load_avg_at_start": os.getloadavg(),
        },
        "contact": base.to_dict(),
        "laws": [],
        "sensitivity": [],
    }
    for law in ("reanchor", "paper", "pd"):
        plants = [MujocoPlant(biped)] if args.quick else [HybridPlant(biped), MujocoPlant(biped)]
        for plant in plants:
            row = run(graph, biped, law, plant)
            print(json.dumps(row))
            res["laws"].append(row)
    if not args.quick:
        grid = [("foot_inertia", v) for v in (0.01, 0.1, 10.0)]
        grid += [("timeconst", v) for v in (5e-4, 2e-3, 5e-3)]
        grid += [("timestep", v) for v in (1e-4, 5e-4)]
        for name, v in grid:
            kw = {name: v}
            if name == "timestep" and v * 2 > base.timeconst:
                kw["timeconst"] = 2 * v
            contact = MujocoContact(**{**base.to_dict(), "solimp": base.solimp, **kw})
            row = run(graph, biped, "reanchor", MujocoPlant(biped, contact))
            row = {"parameter": name, "value": v, **row}
            print(json.dumps(row))
            res["sensitivity"].append(row)
    atomic_write_text(args.out / "mujoco.json", json.dumps(res, indent=1) + "\n")
    print(f"wrote {args.out / 'mujoco.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
