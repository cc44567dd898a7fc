"""Regenerate the speed-indexed gait family gaits/speeds/ (one gait per 0.1 m/s).

Each gait is designed for its speed (speed = step / T as an equality constraint, effort per
distance minimised, the physical profile of :func:`gbmpc.gait.speed_base`) by continuation
along speed from the anchors (0.5 m/s forward, -0.3 m/s backward, from the built-in guess),
each warm-started from its neighbour; a chain stops at its first infeasible speed and the
index names the violated constraints.  Writes ``v+0.50.json`` ... and ``index.json`` (the
table: speed, step, period, effort per distance, J, cost of transport, Froude number, active
constraints).

    nice .venv/bin/python tools/build_speed_family.py                     # -0.3 .. 1.0 and beyond
    nice .venv/bin/python tools/build_speed_family.py --min -0.3 --max 1.0 --out-dir /tmp/f
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def row_of(v, g) -> dict:
    """One row of the family table (a gait or an InfeasibleGaitError)."""
    if isinstance(g, Exception):
        return dict(
            speed_target=v,
            feasible=False,
            violated=getattr(g, "violated", {}),
            message=str(g),
        )
    m = g.metrics
    return dict(
        speed_target=v,
        feasible=bool(m["feasible"]),
        file=f"v{v:+.2f}.json",
        speed=m["speed"],
        step_length=m["step_length"],
        period=2.0 * g.T,
        T=g.T,
        T1=g.T1,
        effort_per_distance=m["effort_per_distance_exact"],
        effort_half_cycle=float(sum(m["transition_cost_exact"])),
        J_cycle_exact=m["J_cycle_exact"],
        cost_of_transport=m["cost_of_transport"],
        froude=m["froude"],
        peak_torques=m["peak_torques"],
        cop_range=m["cop_range"],
        active_constraints=m["active_constraints"],
        continuation_from=m.get("continuation_from"),
        wall_time_s=m.get("wall_time_total"),
    )


def main(argv=None) -> int:
    from tqdm import tqdm

    from gbmpc.gait import speed_base, speed_family
    from gbmpc.model import Biped

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--min", type=float, default=-1.0, help="lowest speed [m/s]")
    ap.add_argument("--max", type=float, default=1.8, help="highest speed [m/s]")
    ap.add_argument("--out-dir", default=str(ROOT / "gaits" / "speeds"))
    a = ap.parse_args(argv)
    out = Path(a.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    grid = [round(k / 10.0, 9) for k in range(int(round(a.min * 10)), int(round(a.max * 10)) + 1)]
    grid = [v for v in grid if abs(v) > 1e-9]
    biped = Biped()
    base = speed_base()
    rows = {}
    t0 = time.perf_counter()
    bar = tqdm(total=len(grid), desc="speed family", unit="gait", dynamic_ncols=True)

    def done(v, g):
        rows[v] = row_of(v, g)
        if not isinstance(g, Exception):
            _atomic_write(out / f"v{v:+.2f}.json", g.to_json() + "\n")
            bar.set_postfix_str(
                f"{v:+.1f} m/s: E/d {g.metrics['effort_per_distance_exact']:.0f}, "
                f"{g.metrics['wall_time_total']:.1f} s"
            )
        else:
            bar.write(f"{v:+.2f} m/s infeasible: {sorted(getattr(g, 'violated', {}))}")
        bar.update(1)

    speed_family(biped, grid, base, on_gait=done)
    bar.close()
    index = dict(
        schema="gbmpc.gait-family/1",
        design=base.to_dict(),
        anchors=dict(forward=0.5, backward=-0.3, step=0.1),
        wall_time_s=time.perf_counter() - t0,
        rows=[rows[v] for v in sorted(rows)],
        unreached=[v for v in grid if v not in rows],
        g=float(biped.params.gravity),
        leg_length=float(biped.params.leg_length),
    )
    _atomic_write(out / "index.json", json.dumps(index, indent=1, allow_nan=False) + "\n")
    for r in index["rows"]:
        if r["feasible"]:
            print(
                f"{r['speed_target']:+.2f} step {r['step_length']:+.3f} m  period "
                f"{r['period']:.3f} s  E/d {r['effort_per_distance']:8.1f}  CoT "
                f"{r['cost_of_transport']:.3f}  Fr {r['froude']:.3f}  {r['active_constraints']}"
            )
        else:
            print(f"{r['speed_target']:+.2f} infeasible: {r['violated']}")
    print(f"wrote {out} in {index['wall_time_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
