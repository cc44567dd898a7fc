"""Benchmark of the graph machinery: DP relaxations/s and edge evaluation edges/s.

Writes ``benchmarks/results/graph.json``.  Run: ``.venv/bin/python benchmarks/bench_graph.py``
(``--quick`` for a smaller run).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import time
import tracemalloc
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from gbmpc import __version__
from gbmpc.graph import EdgeSet, SortedEdges, build_edges, candidate_edges, solve_dp

OUT = Path(__file__).parent / "results" / "graph.json"


def dense_graph(n, degree, seed=0):
    rng = np.random.default_rng(seed)
    k = n * degree
    src = np.repeat(np.arange(n), degree)
    dst = rng.integers(0, n, k)
    return EdgeSet.from_arrays(
        src=src,
        dst=dst,
        h=np.full(k, 0.2),
        cost_midpoint=rng.random(k) * 100,
        progress=rng.normal(scale=0.1, size=k),
    )


def bench_dp(n, degree, N, repeats):
    E = dense_graph(n, degree)
    edge_bytes = sum(a.nbytes for a in E.arrays().values())
    t = time.perf_counter()
    se = SortedEdges(E, n)
    sort_s = time.perf_counter() - t
    out = {
        "n_nodes": n,
        "n_edges": len(E),
        "N": N,
        "sort_s": sort_s,
        "edge_arrays_MB": edge_bytes / 1e6,
    }
    for keep in (False, True):
        times = []
        for _ in tqdm(range(repeats), desc=f"DP keep_policy={keep}", leave=False):
            t = time.perf_counter()
            sg = solve_dp(E, n, 500.0, N, keep_policy=keep, sorted_edges=se)
            times.append(time.perf_counter() - t)
        tracemalloc.start()
        solve_dp(E, n, 500.0, N, keep_policy=keep, sorted_edges=se)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        best = min(times)
        out[f"keep_policy_{keep}"] = {
            "time_s": best,
            "relaxations_per_s": N * len(E) / best,
            "peak_alloc_MB": peak / 1e6,
            "policy_MB": 0.0 if sg.policy is None else sg.policy.nbytes / 1e6,
        }
    return out


def random_states(biped, n, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.normal(scale=0.2, size=(n, 5))
    q[:, 3:] = np.abs(q[:, 3:])
    X = np.hstack([q, rng.normal(scale=0.5, size=(n, 5))])
    modes = [biped.mode_of(x) or "L" for x in q]
    return X, np.array(modes), np.array(["regular"] * n)


def bench_edges(n, T, workers_list, chunk_size):
    from gbmpc.model import Biped

    biped = Biped()
    X, modes, kinds = random_states(biped, n)
    n_cand = len(candidate_edges(modes, kinds, T)[0])
    res = {"n_nodes": n, "T": list(T), "candidates": n_cand, "chunk_size": chunk_size}
    ref = None
    for w in tqdm(workers_list, desc="edge evaluation", leave=False):
        t = time.perf_counter()
        E = build_edges(biped, X, modes, kinds, T, chunk_size=chunk_size, workers=w)
        dt = time.perf_counter() - t
        ref = E if ref is None else ref
        res[f"workers_{w}"] = {
            "time_s": dt,
            "candidates_per_s": n_cand / dt,
            "kept_edges": len(E),
            "bit_identical_to_serial": E == ref,
        }
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    if args.quick:
        dp = bench_dp(10_000, 50, 20, 2)
        ed = bench_edges(30, [0.2, 0.3], [1, 2], 512)
    else:
        dp = bench_dp(10_000, 500, 50, 3)
        ed = bench_edges(200, [0.15, 0.25, 0.35], [1, 2], 4096)
    result = {
        "gbmpc_version": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpus": os.cpu_count(),
        "dp": dp,
        "edge_evaluation": ed,
        "max_rss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3,
        "notes": (
            "DP: dense synthetic graph, N|E| relaxations over the best of the repeats; "
            "keep_policy=True also stores the int32 N x |X| argmin table. Edge evaluation: "
            "random states, candidates X x X x T (same mode) per second, including the "
            "mode-invariance certificate, both costs, progress and contact margins; "
            "workers=2 includes spawning the processes."
        ),
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
