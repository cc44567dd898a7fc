"""Benchmark of the batched generated kernels against the Pinocchio loop (mode L).

Moved here from ``gbmpc.kernels.benchmark`` so that the kernel module never builds a
``Biped`` (it takes the parameters).  Prints µs per state, best of
``--repeat``; with ``--out`` also writes the rows as JSON (atomically).

Run: ``.venv/bin/python benchmarks/bench_kernels.py [--out benchmarks/results/kernels.json]``
"""

from __future__ import annotations

import argparse
import json
import timeit
from pathlib import Path

import numpy as np

from gbmpc import kernels
from gbmpc.fileio import atomic_write_text
from gbmpc.model import Biped


def benchmark(ks=(10_000, 100), repeat: int = 7, seed: int = 0) -> list[dict]:
    """Time the kernel against the Pinocchio loop; µs per state (best of ``repeat``)."""
    biped = Biped()
    params = biped.params
    rng = np.random.default_rng(seed)
    rows = []
    for k in ks:
        q = rng.uniform(-np.pi, np.pi, (k, 5))
        qd = rng.normal(0.0, 2.0, (k, 5))
        k_ref = min(k, 1000)

        def best(f, n, k=k):
            number = max(1, int(2e4 // k))
            return min(timeit.repeat(f, number=number, repeat=repeat)) / number / n * 1e6

        rows.append(
            {
                "k": k,
                "M": best(lambda q=q: kernels.mass_matrix_L(params, q), k),
                "h": best(lambda q=q, qd=qd: kernels.bias_L(params, q, qd), k),
                "M+h": best(
                    lambda q=q, qd=qd: (
                        kernels.mass_matrix_L(params, q),
                        kernels.bias_L(params, q, qd),
                    ),
                    k,
                ),
                "M+h reference": best(
                    lambda q=q[:k_ref], qd=qd[:k_ref]: (
                        kernels.mass_matrix_L_reference(biped, q),
                        kernels.bias_L_reference(biped, q, qd),
                    ),
                    k_ref,
                    k=k_ref,
                ),
            }
        )
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--out", type=Path, default=None, help="JSON file for the rows")
    args = ap.parse_args(argv)
    rows = benchmark(repeat=args.repeat)
    print(f"{'k':>7} {'M':>8} {'h':>8} {'M+h':>8} {'M+h pin':>9}   [µs per state]")
    for row in rows:
        print(
            f"{row['k']:>7} {row['M']:>8.3f} {row['h']:>8.3f} {row['M+h']:>8.3f}"
            f" {row['M+h reference']:>9.2f}"
        )
    if args.out is not None:
        atomic_write_text(args.out, json.dumps({"unit": "us per state", "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
