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


GRAPH_HEADER = """# Graph of the speed family: one motion per commanded speed (gaits/speeds/,
# built by tools/build_speed_family.py) plus stand-still.  Written by
#   .venv/bin/python tools/build_speed_family.py --graph-config configs/speeds.toml
# A speed motion's edge weight is (S1) of gbmpc.graph.speeds,
#   w_e = c_e - gamma * Pr_e + time_weight * h_e,   time_weight = gamma * speed,
# i.e. the effort minus gamma times the progress against a reference moving at the commanded
# speed; gamma is fitted to the family so that each motion's own gait is the cheapest half
# cycle of the family under its cost (fit interval and margin in the comments), plus the
# quadratic tracking term speed_weight * (Pr_e - speed * h_e)^2.  Stand-still prices every
# metre walked (speed = 0, distance_weight * |Pr_e|): the cheapest way to stand is to stop.
# Build: gbmpc build --config configs/speeds.toml --out graphs/speeds.npz
N = 100
profile = "physical"
cost = "exact"
mu = 0.8
stand_still_h = 0.5

[[motions]]
name = "stand"
gamma = 0.0
gait = "%s"
speed = 0.0
distance_weight = %r
"""


def motion_name(v: float) -> str:
    """Motion name of a commanded speed: fwd_0_50, back_0_30."""
    return ("fwd_" if v > 0 else "back_") + f"{abs(v):.2f}".replace(".", "_")


def write_graph_config(
    gait_dir: Path, out: Path, lo: float, hi: float, stand_weight: float, kappa_min: float = 0.0
):
    """configs/speeds.toml: the family's gaits in [lo, hi] with fitted gamma, plus stand."""
    from gbmpc.gait import Gait
    from gbmpc.graph.speeds import fit_speed_costs
    from gbmpc.model import Biped

    grid = [round(k / 10.0, 9) for k in range(int(round(lo * 10)), int(round(hi * 10)) + 1)]
    grid = [v for v in grid if abs(v) > 1e-9 and (gait_dir / f"v{v:+.2f}.json").exists()]
    gaits = [Gait.from_json(str(gait_dir / f"v{v:+.2f}.json")) for v in grid]
    fits = fit_speed_costs(Biped(), gaits, kappa_min)
    rel = os.path.relpath(gait_dir, out.parent)
    stand = os.path.relpath(gait_dir.parent / "stand.json", out.parent)
    text = GRAPH_HEADER % (stand, float(stand_weight))
    for v, f in zip(grid, fits, strict=True):
        text += (
            f"\n# gamma in [{f.lo:.6g}, {f.hi:.6g}], margin {f.margin:.4g}"
            f"{'' if f.ok else ' (NOT on the lower hull: the cost cannot single it out)'}\n"
            f'[[motions]]\nname = "{motion_name(v)}"\ngamma = {f.gamma!r}\n'
            f'gait = "{rel}/v{v:+.2f}.json"\nspeed = {v!r}\n'
            f"time_weight = {f.time_weight!r}\n"
            + (f"speed_weight = {f.speed_weight!r}\n" if f.speed_weight else "")
        )
    _atomic_write(out, text)
    for v, f in zip(grid, fits, strict=True):
        print(
            f"{motion_name(v):10s} gamma {f.gamma:10.2f} in [{f.lo:.2f}, {f.hi:.2f}] "
            f"margin {f.margin:.3g}"
        )
    return fits


def main(argv=None) -> int:
    from tqdm import tqdm

    from gbmpc.gait import speed_base, speed_family
    from gbmpc.model import Biped

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--min", type=float, default=-1.0, help="lowest speed [m/s]")
    ap.add_argument("--max", type=float, default=1.8, help="highest speed [m/s]")
    ap.add_argument("--out-dir", default=str(ROOT / "gaits" / "speeds"))
    ap.add_argument(
        "--graph-config",
        help="only write this graph config (e.g. configs/speeds.toml) from the gaits in "
        "--out-dir: speeds --graph-min..--graph-max with fitted costs, plus stand-still",
    )
    ap.add_argument("--graph-min", type=float, default=-0.3)
    ap.add_argument("--graph-max", type=float, default=1.0)
    ap.add_argument("--stand-weight", type=float, default=1.0e5, help="lambda of stand-still [1/m]")
    ap.add_argument(
        "--kappa-min", type=float, default=1.0e4, help="smallest kappa of a speed motion"
    )
    a = ap.parse_args(argv)
    if a.graph_config:
        write_graph_config(
            Path(a.out_dir),
            Path(a.graph_config),
            a.graph_min,
            a.graph_max,
            a.stand_weight,
            a.kappa_min,
        )
        return 0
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
