"""Benchmark of the speed design: wall and CPU time per gait of the speed family.

Times the forward anchor (0.5 m/s from the built-in guess) and the continuation steps
0.6 … ``--to`` m/s (each warm-started from the previous gait), with the machine's load
average beside them (the machine is shared: compare ratios within one run).  Writes
``benchmarks/results/speed.json`` (or ``--out``).

Run: ``nice .venv/bin/python benchmarks/bench_speed.py``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

from gbmpc import __version__
from gbmpc.fileio import atomic_write_text
from gbmpc.gait import speed_base
from gbmpc.gait.speed import continuation_path, gait_at_speed
from gbmpc.model import Biped


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--to", type=float, default=1.0, help="last speed of the chain [m/s]")
    ap.add_argument(
        "--out", default=str(Path(__file__).parent / "results" / "speed.json"), help="JSON"
    )
    a = ap.parse_args(argv)
    biped, base = Biped(), speed_base()
    rows, g = [], None
    for v in continuation_path(a.to):
        load0 = os.getloadavg()[0]
        w0, c0 = time.perf_counter(), time.process_time()
        g = gait_at_speed(biped, v, base, initial=g)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        o = g.metrics["optimiser"]
        rows.append(
            dict(
                speed=v,
                stage="anchor" if g.metrics["continuation_from"] is None else "continuation",
                wall_s=wall,
                cpu_s=cpu,
                nfev=o["nfev"],
                evals_per_second=o["evals_per_second"],
                load_average=load0,
                effort_per_distance=g.metrics["effort_per_distance_exact"],
            )
        )
        print(
            f"{v:+.2f} m/s {rows[-1]['stage']:12s} wall {wall:6.1f} s cpu {cpu:6.1f} s "
            f"nfev {o['nfev']:6d} load {load0:.1f}",
            flush=True,
        )
    out = dict(
        schema="gbmpc.bench-speed/1",
        gbmpc=__version__,
        python=platform.python_version(),
        machine=platform.machine(),
        rows=rows,
        chain_wall_s=sum(r["wall_s"] for r in rows),
        chain_cpu_s=sum(r["cpu_s"] for r in rows),
    )
    path = Path(a.out)
    atomic_write_text(path, json.dumps(out, indent=1) + "\n")
    print(
        f"chain to {a.to:+.2f} m/s: wall {out['chain_wall_s']:.1f} s, cpu "
        f"{out['chain_cpu_s']:.1f} s; wrote {path}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
