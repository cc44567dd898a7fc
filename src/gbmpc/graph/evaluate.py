"""One chunk of candidate edges evaluated with the transition and cost modules.

:func:`evaluate_chunk` is the pure function every way of building runs (in process, a process
pool, dask) and :meth:`gbmpc.graph.Graph.load` re-runs on seeded edges to verify a file; it
sits below both :mod:`gbmpc.graph.build` and :mod:`gbmpc.graph.io` (no import cycle).
"""

from __future__ import annotations

import numpy as np

__all__ = ["evaluate_chunk", "VALUE_KEYS"]

_BIPEDS: dict = {}


def _biped(params):
    from gbmpc.model import Biped

    key = tuple(sorted(params.to_dict().items()))
    if key not in _BIPEDS:
        _BIPEDS[key] = Biped(params)
    return _BIPEDS[key]


def evaluate_chunk(params, states, modes, kinds, src, dst, h, options, force=False):
    """Evaluate one chunk of candidates; returns (kept index array, dict of value arrays).

    Pure function of its arguments (used serially and by the workers).
    """
    from gbmpc.cost import progress as pr
    from gbmpc.transition import cubic, exact_cost, midpoint_cost, mode_invariance_ok

    biped = _biped(params)
    x0, x1 = states[src], states[dst]
    mode = np.asarray(modes)[src]
    if force:
        keep = np.arange(len(src))
    else:
        pre_end = np.asarray(kinds)[dst] == "pre_impact"
        ok = mode_invariance_ok(biped, x0, x1, h, mode, pre_end, samples=options["samples"])
        keep = np.flatnonzero(ok)
    out = {k: np.full(len(keep), np.nan) for k in VALUE_KEYS}
    if not len(keep):
        return keep, out
    x0, x1, hk, mk = x0[keep], x1[keep], h[keep], mode[keep]
    R = options["R"]
    if "midpoint" in options["costs"]:
        out["cost_midpoint"] = np.atleast_1d(midpoint_cost(biped, x0, x1, hk, mk, R=R))
    if "exact" in options["costs"]:
        out["cost_exact"] = np.atleast_1d(
            exact_cost(biped, x0, x1, hk, mk, R=R, nodes=options["exact_nodes"])
        )
    out["progress"] = np.atleast_1d(pr(biped, x0[:, :5], x1[:, :5], mk))
    m = options["margin_samples"]
    t = hk[:, None] * np.linspace(0.0, 1.0, m)[None, :]
    q, qd, v = cubic(x0, x1, hk, t)
    for md in ("L", "R"):
        idx = np.flatnonzero(mk == md)
        if not idx.size:
            continue
        gr = biped.ground_reaction_batch(
            q[idx].reshape(-1, 5), qd[idx].reshape(-1, 5), v[idx].reshape(-1, 5), md
        )
        F = gr["force"].reshape(idx.size, m, 2)
        cop = gr["cop"].reshape(idx.size, m)
        N, Fx = F[..., 1], np.abs(F[..., 0])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(N > 0, Fx / N, np.inf)
        out["min_normal"][idx] = N.min(axis=1)
        out["max_friction"][idx] = ratio.max(axis=1)
        bad = np.isnan(cop).any(axis=1)
        out["cop_min"][idx] = np.where(bad, np.nan, np.nanmin(np.nan_to_num(cop), axis=1))
        out["cop_max"][idx] = np.where(bad, np.nan, np.nanmax(np.nan_to_num(cop), axis=1))
    return keep, out


VALUE_KEYS = (
    "cost_midpoint",
    "cost_exact",
    "progress",
    "min_normal",
    "max_friction",
    "cop_min",
    "cop_max",
)
