"""Benchmark of the model layer: inverse dynamics and the transition cost J̃*_v.

Writes ``benchmarks/results/model.json`` (or ``--out``): median and p99 microseconds per
single inverse-dynamics call (ours and bare Pinocchio RNEA, same process), and per J̃*_v /
exact-cost evaluation single and batched over many edges.

Run: ``.venv/bin/python benchmarks/bench_model.py``
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from tqdm import tqdm

from gbmpc import Biped, __version__


def _timeit(fn, repeats: int, inner: int = 1) -> np.ndarray:
    """Per-call times [µs] of ``fn`` over ``repeats`` samples of ``inner`` calls each."""
    out = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter_ns()
        for _ in range(inner):
            fn()
        out[i] = (time.perf_counter_ns() - t0) / 1e3 / inner
    return out


def _stats(us: np.ndarray, per: int = 1) -> dict:
    us = us / per
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "min_us": float(us.min()),
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="benchmarks/results/model.json")
    ap.add_argument("--repeats", type=int, default=2000)
    ap.add_argument("--batch", type=int, default=10000)
    args = ap.parse_args(argv)

    biped = Biped()
    rng = np.random.default_rng(0)
    q, qd, v = (rng.normal(scale=0.5, size=5) for _ in range(3))
    mm = biped._modes["L"]
    qp, vp, ap_ = mm.T @ q, mm.T @ qd, mm.T @ v
    res: dict = {
        "gbmpc_version": __version__,
        "pinocchio_version": pin.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
    steps = tqdm(total=6, desc="bench_model")
    res["pinocchio_rnea"] = _stats(
        _timeit(lambda: pin.rnea(mm.model, mm.data, qp, vp, ap_), args.repeats, 10)
    )
    steps.update()
    res["inverse_dynamics_single"] = _stats(
        _timeit(lambda: biped.inverse_dynamics(q, qd, v, "L"), args.repeats, 10)
    )
    steps.update()
    res["ratio_inverse_dynamics_vs_rnea"] = (
        res["inverse_dynamics_single"]["median_us"] / res["pinocchio_rnea"]["median_us"]
    )
    k = args.batch
    Q, QD, V = (rng.normal(scale=0.5, size=(k, 5)) for _ in range(3))
    t = _timeit(lambda: biped.inverse_dynamics_batch(Q, QD, V, "L"), 20)
    res["inverse_dynamics_batch"] = {"batch": k, **_stats(t, k)}
    steps.update()
    try:
        from gbmpc import transition
    except ImportError:  # transition layer not installed
        transition = None
    if transition is not None:
        x0 = rng.normal(scale=0.3, size=(k, 10))
        x1 = rng.normal(scale=0.3, size=(k, 10))
        h = rng.uniform(0.2, 0.6, size=k)
        t = _timeit(lambda: transition.midpoint_cost(biped, x0[:1], x1[:1], h[:1], "L"), 500)
        res["midpoint_cost_single"] = _stats(t)
        steps.update()
        t = _timeit(lambda: transition.midpoint_cost(biped, x0, x1, h, "L"), 20)
        res["midpoint_cost_batch"] = {"batch": k, **_stats(t, k)}
        steps.update()
        t = _timeit(lambda: transition.exact_cost(biped, x0, x1, h, "L", nodes=8), 5)
        res["exact_cost_batch_8_nodes"] = {"batch": k, **_stats(t, k)}
        steps.update()
    steps.close()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps(res, indent=2))
    return res


if __name__ == "__main__":
    main()
