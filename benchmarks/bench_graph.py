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
ROOT = Path(__file__).resolve().parents[1]
GAITS = ROOT / "gaits"
CONFIGS = ROOT / "configs"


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


def gait_states(biped, n, seed=0):
    """n states around the waypoints of the shipped slow and fast gaits (regular kind)."""
    from gbmpc.graph import load_gait_waypoints

    rng = np.random.default_rng(seed)
    W = [load_gait_waypoints(GAITS / f"{g}.json") for g in ("slow", "fast")]
    S = np.vstack([w.states for w in W])
    M = np.concatenate([np.asarray(w.modes) for w in W])
    pick = rng.integers(0, len(S), n)
    X = S[pick] + np.hstack(
        [rng.normal(scale=0.05, size=(n, 5)), rng.normal(scale=0.2, size=(n, 5))]
    )
    modes = [biped.mode_of(x[:5]) or m for x, m in zip(X, M[pick], strict=True)]
    return X, np.array(modes), np.array(["regular"] * n)


def _timed(f, repeats, cpu=None):
    """Result, best and median wall time over the repeats (and the best CPU time of this
    process in ``cpu["s"]`` if given: robust to other jobs on the shared cores)."""
    times, cpus, out = [], [], None
    for _ in range(repeats):
        c = time.process_time()
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    if cpu is not None:
        cpu["s"] = min(cpus)
    return out, min(times), float(np.median(times))


def bench_edges(X, modes, kinds, T, chunk_size, repeats, workers_list=(1, 2), label=""):
    """Candidates/s and kept edges/s, midpoint cost only and with the exact cost as well."""
    from gbmpc.model import Biped

    biped = Biped()
    n_cand = len(candidate_edges(modes, kinds, T)[0])
    res = {"n_nodes": len(X), "T": list(T), "candidates": n_cand, "chunk_size": chunk_size}
    build_edges(biped, X[:10], modes[:10], kinds[:10], T)  # warm up (imports, kernels)
    for name, costs in (("midpoint", ("midpoint",)), ("midpoint_and_exact", ("midpoint", "exact"))):
        ref = None
        for w in tqdm(workers_list, desc=f"edges {label} {name}", leave=False):
            cpu = {}
            E, best, med = _timed(
                lambda w=w, costs=costs: build_edges(
                    biped, X, modes, kinds, T, costs=costs, chunk_size=chunk_size, workers=w
                ),
                repeats if w == 1 else max(1, repeats - 1),
                cpu,
            )
            ref = E if ref is None else ref
            r = {
                "time_s_min": best,
                "time_s_median": med,
                "candidates_per_s": n_cand / best,
                "kept_edges": len(E),
                "kept_edges_per_s": len(E) / best,
                "bit_identical_to_serial": E == ref,
            }
            if w == 1:  # CPU time of the serial run (unaffected by other jobs' load)
                r["cpu_s_min"] = cpu["s"]
                r["candidates_per_cpu_s"] = n_cand / cpu["s"]
                r["kept_edges_per_cpu_s"] = len(E) / cpu["s"]
            res[f"{name}_workers_{w}"] = r
    return res


def bench_mode_invariance(X, modes, kinds, T, chunk_size, repeats):
    """µs per candidate edge of the certified check alone (verdict-only path of the build)."""
    from gbmpc.model import Biped
    from gbmpc.transition import mode_invariance, mode_invariance_ok

    biped = Biped()
    src, dst, h = candidate_edges(modes, kinds, T)
    pre = kinds[dst] == "pre_impact"
    cs = chunk_size
    chunks = [slice(a, a + cs) for a in range(0, len(src), cs)]
    out = {}
    for s in (16, 64):
        cpu = {}
        _, best, _ = _timed(
            lambda s=s: [
                mode_invariance_ok(
                    biped, X[src[c]], X[dst[c]], h[c], modes[src[c]], pre[c], samples=s
                )
                for c in chunks
            ],
            repeats,
            cpu,
        )
        out[f"verdict_only_samples_{s}_us_per_edge"] = best / len(src) * 1e6
        out[f"verdict_only_samples_{s}_cpu_us_per_edge"] = cpu["s"] / len(src) * 1e6
    cpu = {}
    _, best, _ = _timed(
        lambda: [
            mode_invariance(biped, X[src[c]], X[dst[c]], h[c], modes[src[c]], pre[c])
            for c in chunks
        ],
        repeats,
        cpu,
    )
    out["full_diagnostics_samples_64_us_per_edge"] = best / len(src) * 1e6
    out["full_diagnostics_samples_64_cpu_us_per_edge"] = cpu["s"] / len(src) * 1e6
    return out


def bench_paper_graph(repeats):
    """Build the paper's graph (configs/paper.toml): edges plus the N = 100 DP subgraphs."""
    from gbmpc.graph import GraphSpec, build_graph

    spec = GraphSpec.from_toml(CONFIGS / "paper.toml")
    g, best, med = _timed(lambda: build_graph(spec), repeats)
    return {
        "n_nodes": g.n_nodes,
        "n_edges": len(g.edges),
        "samples": spec.samples,
        "build_graph_s_min": best,
        "build_graph_s_median": med,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    from gbmpc.model import Biped

    biped = Biped()
    T = [0.15, 0.25, 0.35]
    if args.quick:
        dp = bench_dp(10_000, 50, 20, 2)
        sizes, cs, rep = {"random": 30, "gait_neighbourhood": 30}, 512, 2
    else:
        dp = bench_dp(10_000, 500, 50, 3)
        sizes, cs, rep = {"random": 200, "gait_neighbourhood": 400}, 4096, 5
    sets = {
        "random": random_states(biped, sizes["random"]),
        "gait_neighbourhood": gait_states(biped, sizes["gait_neighbourhood"]),
    }
    ed = {k: bench_edges(*v, T, cs, rep, label=k) for k, v in sets.items()}
    mi = bench_mode_invariance(*sets["random"], T, cs, rep)
    paper = bench_paper_graph(1 if args.quick else 3)
    result = {
        "gbmpc_version": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpus": os.cpu_count(),
        "load_average": list(os.getloadavg()),
        "dp": dp,
        "edge_evaluation": ed,
        "mode_invariance": mi,
        "paper_graph": paper,
        "max_rss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3,
        "notes": (
            "DP: dense synthetic graph, N|E| relaxations over the best of the repeats; "
            "keep_policy=True also stores the int32 N x |X| argmin table. Edge evaluation "
            "(build_edges, default samples=16, margin_samples=5, exact_nodes=8): candidates "
            "X x X x T (same mode) per second and kept (mode-invariant) edges per second, "
            "time_s_min = best wall time of the repeats (cpu_s_min: best CPU time of the "
            "serial run, robust to the load of other jobs); each includes the "
            "mode-invariance certificate on every candidate, then for the kept edges the "
            "midpoint cost ('midpoint_workers_*') or the midpoint and the exact cost "
            "('midpoint_and_exact_workers_*'), progress and contact margins. 'random': "
            "random states (as before); 'gait_neighbourhood': states around the slow/fast "
            "gait waypoints. workers=2 includes spawning the processes (spawn context). "
            "mode_invariance: µs per candidate of the check alone. paper_graph: "
            "build_graph(configs/paper.toml) including the DP subgraphs. The 2 cores are "
            "shared with other jobs (load_average at the end of the run)."
        ),
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
