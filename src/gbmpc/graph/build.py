"""Evaluate the candidate edges X × X × T with the transition and cost modules.

A candidate ``(i, j, h)`` runs in the source's mode ``I = modes[i]``; it is considered when
``i`` is not pre-impact (a pre-impact node's only edge is its impact edge), ``j`` is not
post-impact (entered only through its impact edge) and ``modes[j] == I``.  It is kept when
the cubic is mode-invariant (the certified check of ``gbmpc.transition.mode_invariance``,
``pre_impact_end`` when ``j`` is pre-impact; the build uses its verdict-only form
``mode_invariance_ok``, same rules and certificate, without the min-height diagnostics,
``samples=16`` by default).  Only kept edges get their midpoint and/or exact transition
cost, the progress (eq. 15) and contact margins from ``Biped.ground_reaction_batch`` on
``margin_samples`` equispaced points of the cubic (ends included).  Then the forced edges
are appended: the self-loops (stand-still, ``(i, i, h)``, kept whatever the mode-invariance
check says, with costs and margins evaluated like any edge) and the impact edges (h = 0,
cost 0, Pr = 0, margins NaN).

Candidates are cut into fixed chunks (``chunk_size``) that are evaluated in process, by a
``ProcessPoolExecutor`` with ``workers`` processes (spawn context), or on a dask.distributed
``cluster`` (a Client); every chunk is evaluated by the same pure function on the same inputs,
so the result is bit-identical whichever way it is run.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

from gbmpc.graph.dp import SortedEdges, solve_dp
from gbmpc.graph.edges import EdgeSet, check_impact_structure
from gbmpc.graph.evaluate import VALUE_KEYS, evaluate_chunk
from gbmpc.graph.io import Graph, GraphSpec, load_gait_waypoints, source_hashes

__all__ = ["candidate_edges", "build_edges", "build_graph", "evaluate_chunk", "check_gait_agrees"]


def candidate_edges(modes, kinds, T) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All candidate (src, dst, h) in lexicographic (src, dst, h-index) order."""
    modes = np.asarray(modes, dtype=str)
    kinds = np.asarray(kinds, dtype=str)
    T = np.asarray(T, dtype=float)
    n = len(modes)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    i, j = i.ravel(), j.ravel()
    ok = (kinds[i] != "pre_impact") & (kinds[j] != "post_impact") & (modes[i] == modes[j])
    i, j = i[ok], j[ok]
    src = np.repeat(i, len(T)).astype(np.int32)
    dst = np.repeat(j, len(T)).astype(np.int32)
    h = np.tile(T, len(i))
    return src, dst, h


def _check_costs(costs) -> tuple[str, ...]:
    costs = (costs,) if isinstance(costs, str) else tuple(costs)
    if not costs or any(c not in ("midpoint", "exact") for c in costs):
        raise ValueError(f"costs must be a subset of ('midpoint', 'exact'), got {costs!r}")
    return costs


def build_edges(
    biped,
    states,
    modes,
    kinds,
    T,
    *,
    impacts=(),
    self_loops=(),
    costs=("midpoint", "exact"),
    R=None,
    samples: int = 16,
    margin_samples: int = 5,
    exact_nodes: int = 8,
    chunk_size: int = 2048,
    workers: int | None = None,
    cluster=None,
    progress: bool = False,
) -> EdgeSet:
    """Evaluate all candidate edges and append the forced edges (module docstring).

    Parameters
    ----------
    biped : Biped
    states : (n, 10) array; modes, kinds : (n,) str arrays; T : (m,) transition times.
    impacts : sequence of (pre, post) node pairs — the forced impact edges.
    self_loops : sequence of (node, h) — forced self-loops (stand-still).
    costs : which transition costs to compute ("midpoint", "exact"); the others stay NaN.
    R : (6, 6) input weight or None (identity).
    samples, margin_samples, exact_nodes : accuracy options (see gbmpc.transition);
        ``samples`` only changes the speed of the certified mode-invariance check (16 is
        about the fastest), not its verdicts.
    chunk_size : candidates per chunk (the unit of parallel work).
    workers : None / 1 = in process; K > 1 = ProcessPoolExecutor with K processes.
    cluster : a ``dask.distributed.Client`` (takes precedence over ``workers``).
    progress : show a tqdm bar over the chunks.

    Returns
    -------
    EdgeSet
        Evaluated edges in candidate order, then self-loops, then impact edges.
    """
    states = np.ascontiguousarray(np.asarray(states, dtype=float))
    modes = np.asarray(modes, dtype=str)
    kinds = np.asarray(kinds, dtype=str)
    n = states.shape[0]
    if states.shape != (n, 10) or modes.shape != (n,) or kinds.shape != (n,):
        raise ValueError("states must be (n, 10) and modes, kinds (n,)")
    T = np.asarray(T, dtype=float).reshape(-1)
    if not np.all(np.isfinite(T)) or np.any(T <= 0):
        raise ValueError("T must hold finite transition times > 0")
    if int(chunk_size) < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise ValueError(f"workers must be None or an integer >= 1, got {workers!r}")
    from gbmpc.transition import check_weight

    options = {
        "costs": _check_costs(costs),
        "R": None if R is None else check_weight(R),
        "samples": int(samples),
        "margin_samples": int(margin_samples),
        "exact_nodes": int(exact_nodes),
    }
    if options["margin_samples"] < 2:
        raise ValueError("margin_samples must be >= 2")
    params = biped.params
    src, dst, h = candidate_edges(modes, kinds, T)
    loops = np.asarray(self_loops, dtype=float).reshape(-1, 2)
    if len(loops):  # a forced self-loop replaces the same candidate
        dup = np.zeros(len(src), bool)
        for node, hl in loops:
            dup |= (src == int(node)) & (dst == int(node)) & (h == hl)
        src, dst, h = src[~dup], dst[~dup], h[~dup]
    cs = int(chunk_size)
    bounds = [(a, min(a + cs, len(src))) for a in range(0, len(src), cs)]
    args = [(params, states, modes, kinds, src[a:b], dst[a:b], h[a:b], options) for a, b in bounds]
    results = _run(args, workers, cluster, progress)
    parts = []
    for (a, _b), (keep, vals) in zip(bounds, results, strict=True):
        sel = a + keep
        parts.append(_edge_part(src[sel], dst[sel], h[sel], vals, impact=False))
    if len(loops):
        ls = loops[:, 0].astype(np.int32)
        lh = loops[:, 1]
        keep, vals = evaluate_chunk(params, states, modes, kinds, ls, ls, lh, options, True)
        parts.append(_edge_part(ls, ls, lh, vals, impact=False))
    if len(impacts):
        imp = np.asarray(impacts, dtype=np.int32).reshape(-1, 2)
        k = len(imp)
        z = np.zeros(k)
        vals = {key: np.full(k, np.nan) for key in VALUE_KEYS}
        for c in options["costs"]:
            vals[f"cost_{c}"] = z
        vals["progress"] = z
        parts.append(_edge_part(imp[:, 0], imp[:, 1], z, vals, impact=True))
    E = EdgeSet.concatenate(parts) if parts else EdgeSet.empty()
    return E


def _edge_part(src, dst, h, vals, impact):
    return EdgeSet(
        src=src, dst=dst, h=h, is_impact=np.full(len(src), impact), **{k: vals[k] for k in vals}
    )


def _star(a):
    return evaluate_chunk(*a)


def _run(args, workers, cluster, progress):
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(args), desc="edges", unit="chunk")
    out = []
    try:
        if cluster is not None:
            from dask.distributed import as_completed

            futs = cluster.map(_star, args, pure=False)
            index = {f.key: i for i, f in enumerate(futs)}
            res = [None] * len(futs)
            for f in as_completed(futs):
                res[index[f.key]] = f.result()
                if bar is not None:
                    bar.update(1)
            out = res
        elif workers is not None and int(workers) > 1:
            with ProcessPoolExecutor(int(workers), mp_context=get_context("spawn")) as ex:
                for r in ex.map(_star, args):
                    out.append(r)
                    if bar is not None:
                        bar.update(1)
        else:
            for a in args:
                out.append(_star(a))
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return out


def build_graph(
    spec: GraphSpec,
    biped=None,
    *,
    workers: int | None = None,
    cluster=None,
    chunk_size: int = 2048,
    progress: bool = False,
    check_gaits: bool = True,
) -> Graph:
    """Build the whole graph of a :class:`GraphSpec`: nodes, T, edges and subgraphs.

    ``check_gaits`` (default) refuses a gait file whose recorded γ, profile or robot differ
    from the spec's (:func:`check_gait_agrees`); False only for experiments that relabel gaits.

    Nodes, in spec order: each gait motion's six waypoints a..f (names ``<motion>.a`` …),
    each stand-still motion's single waypoint (``<motion>.stand``, q̇ = 0, kind regular,
    self-loop of ``stand_still_h``), then the extra waypoints (motion label '').  T is the
    sorted set of the gaits' T1, T − T1, ``stand_still_h`` (if any stand-still motion) and
    the spec's ``extra_times``.  Profile "physical" drops non-impact edges whose contact
    margins fail (``mu``, foot length), except the forced stand-still self-loops.
    """
    from gbmpc.model import Biped, BipedParams

    if biped is None:
        biped = Biped(BipedParams(**spec.robot)) if spec.robot else Biped()
    states, modes, kinds, labels, names = [], [], [], [], []
    impacts, loops, times = [], [], set()
    for m in spec.motions:
        base = len(states)
        if m.gait is not None:
            g = load_gait_waypoints(spec.gait_path(m))
            if check_gaits:
                check_gait_agrees(spec, m, g, biped.params)
            states += list(g.states)
            modes += list(g.modes)
            kinds += list(g.kinds)
            labels += [m.name] * len(g.names)
            names += [f"{m.name}.{k}" for k in g.names]
            if g.kind == "stand":
                loops.append((base, g.T))
            else:
                impacts += [(base + 2, base + 3), (base + 5, base)]
            times.update(g.times)
        else:
            states.append(np.concatenate([np.asarray(m.stand_still), np.zeros(5)]))
            modes.append(m.mode)
            kinds.append("regular")
            labels.append(m.name)
            names.append(f"{m.name}.stand")
            loops.append((base, spec.stand_still_h))
            times.add(spec.stand_still_h)
    for i, w in enumerate(spec.extra_waypoints):
        states.append(np.concatenate([w["q"], w["qd"]]))
        modes.append(w["mode"])
        kinds.append(w["kind"])
        labels.append("")
        names.append(f"extra{i}")
    times.update(spec.extra_times)
    T = np.array(sorted(times))
    costs = ("midpoint", "exact") if spec.cost == "exact" else ("midpoint",)
    E = build_edges(
        biped,
        np.asarray(states),
        modes,
        kinds,
        T,
        impacts=impacts,
        self_loops=loops,
        costs=costs,
        R=spec.R_matrix(),
        samples=spec.samples,
        margin_samples=spec.margin_samples,
        exact_nodes=spec.exact_nodes,
        chunk_size=chunk_size,
        workers=workers,
        cluster=cluster,
        progress=progress,
    )
    if spec.profile == "physical":
        p = biped.params
        keep = E.contact_ok(spec.mu, p.foot_heel, p.foot_toe)
        is_loop = np.zeros(len(E), bool)
        for node, hl in loops:  # the forced stand-still loops stay
            is_loop |= (E.src == node) & (E.dst == node) & (E.h == hl)
        E = E.subset(keep | is_loop)
    n = len(states)
    check_impact_structure(E, kinds, n)
    se = SortedEdges(E, n)
    subs = {
        m.name: solve_dp(
            E,
            n,
            m.gamma,
            spec.N,
            spec.cost,
            sorted_edges=se,
            progress=progress,
            speed=m.speed,
            speed_weight=m.speed_weight or 0.0,
            time_weight=m.time_weight or 0.0,
            distance_weight=m.distance_weight or 0.0,
            horizon=m.horizon or "edges",
        )
        for m in spec.motions
    }
    return Graph(
        states=np.asarray(states),
        modes=modes,
        kinds=kinds,
        motions=labels,
        names=names,
        T=T,
        edges=E,
        subgraphs=subs,
        spec=spec,
        sources=source_hashes(spec),
    )


def check_gait_agrees(spec: GraphSpec, motion, gait, params) -> None:
    """Refuse a gait file whose γ, profile or robot disagree with the graph config.

    γ of a motion is defined once: the graph config's ``gamma`` must equal the γ the gait
    was designed for (when the file records one); likewise the profile and the robot.
    """
    path = spec.gait_path(motion)
    # a speed motion's γ is a weight of its fitted speed-selecting cost (gbmpc.graph.speeds),
    # not the γ a gait was designed for (speed gaits are designed for a speed, γ = 0)
    if motion.speed is None and gait.gamma is not None and gait.gamma != motion.gamma:
        raise ValueError(
            f"{path}: gamma: the gait file has gamma = {gait.gamma:g} but the graph config's "
            f"motion {motion.name!r} has gamma = {motion.gamma:g} (they must agree)"
        )
    if gait.profile is not None and gait.profile != spec.profile:
        raise ValueError(
            f"{path}: profile: the gait file has profile = {gait.profile!r} but the graph "
            f"config has profile = {spec.profile!r} (they must agree)"
        )
    if gait.robot is not None:
        mine = params.to_dict()
        diff = sorted(k for k in set(mine) | set(gait.robot) if gait.robot.get(k) != mine.get(k))
        if diff:
            k = diff[0]
            raise ValueError(
                f"{path}: robot.{k}: the gait file's robot has {k} = {gait.robot.get(k)!r} but "
                f"the graph's robot has {k} = {mine.get(k)!r} (they must agree)"
            )
