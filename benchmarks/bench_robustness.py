"""Robustness benchmark (issue 10) → benchmarks/results/robustness.json (gbmpc.robustness/1).

Per plant and law (protocol in :mod:`gbmpc.analysis.robustness`): the single-push map (largest
push on a grid, every smaller grid push survived, 5 further steps; slow and fast gaits, 10-90 %
of a step, forward and backward), Poisson pushes (mean steps until fall, censored), and the
paper run with torso mass ×0.8-1.2, μ = 0.6, sensor noise and a 1-ms actuation delay.

Run (from the repository root):

    nice .venv/bin/python benchmarks/bench_robustness.py --plant sim --laws paper,reanchor,pd
    .venv/bin/python benchmarks/bench_robustness.py --quick --out /tmp/robustness_quick.json

``--headline`` (default: the first law) is measured on the 1 N s grid, the others on 2 N s.
An existing output file keeps the results of the other plants (``plants.<other>``) and, with
``--merge-laws``, of the other laws of the same plant. ``--jobs 2`` runs laws in 2 processes.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from tqdm import tqdm

from gbmpc import Biped
from gbmpc.analysis.robustness import (
    SCHEMA,
    RobustnessConfig,
    evaluate_law,
    law_factory,
    summary_markdown,
)
from gbmpc.controller import LAWS
from gbmpc.fileio import atomic_write_text
from gbmpc.graph import GraphSpec, build_graph

ROOT = Path(__file__).resolve().parents[1]


def _machine() -> dict:
    import pinocchio
    import scipy

    return {
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "cpu_count": os.cpu_count(),
        "loadavg_start": list(os.getloadavg()),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "pinocchio": pinocchio.__version__,
    }


def _config(args) -> RobustnessConfig:
    over = {}
    if args.trials is not None:
        over["random_trials"] = args.trials
    if args.cap is not None:
        over["grid_cap"] = args.cap
    if args.grid is not None:
        over["grid_step"] = args.grid
    if args.phases is not None:
        over["phases"] = tuple(float(v) / 100.0 for v in args.phases.split(","))
    if args.random_P is not None:
        over["random_P"] = tuple(float(v) for v in args.random_P.split(","))
    return RobustnessConfig.quick(**over) if args.quick else RobustnessConfig(**over)


def _nmpc_factory(biped: Biped, graph):
    """The NMPC baseline (gbmpc.baselines.nmpc, IPOPT + gcc jit) as a controller factory."""
    from gbmpc.baselines.nmpc import Motion, NMPCController, NMPCOptions, _stance, load_motion

    motions = {m: load_motion(ROOT / "gaits" / f"{m}.json", m) for m in ("slow", "fast")}
    i = int(np.flatnonzero(graph.motions == "stand")[0])
    x_st, m_st = graph.states[i], str(graph.modes[i])
    motions["stand"] = Motion("stand", "stand", 0.0, 0.8, _stance(x_st, m_st))
    opt = NMPCOptions(jit=True)

    def factory(motion: str):
        j = int(np.flatnonzero(graph.names == f"{motion}.a")[0]) if motion != "stand" else i
        return NMPCController(
            biped, motions, motion, opt, mode0=str(graph.modes[j]), standing=motion == "stand"
        )

    return factory


def _job(law: str, section: str, part, args) -> tuple[str, str, dict, float]:
    """One piece of the protocol: a law's push map of one gait, random pushes of one P, or
    its paper runs."""
    from gbmpc.analysis.plant import make_plant

    cpu0 = time.process_time()
    biped = Biped()
    graph = build_graph(GraphSpec.from_toml(args.config), biped)
    cfg = _config(args)
    if section == "push":
        cfg = replace(cfg, gaits=(part[0],), phases=(part[1],))
    elif section == "random":
        cfg = replace(cfg, random_P=(part,))
    step = cfg.grid_step if law == args.headline else cfg.grid_step_other
    with tqdm(desc=f"{args.plant}/{law}/{section}/{part}", unit="sim", leave=False) as bar:
        factory = _nmpc_factory(biped, graph) if law == "nmpc" else law_factory(graph, biped, law)
        res = evaluate_law(
            graph,
            factory,
            cfg,
            biped=biped,
            plant_factory=lambda b, mu: make_plant(args.plant, b, mu=mu),
            grid_step=step,
            sections=(section,),
            progress=bar,
        )
    return law, section, res, time.process_time() - cpu0


def _merge(dst: dict, src: dict) -> None:
    for k, v in src.items():
        if isinstance(v, dict) and isinstance(dst.get(k), dict):
            _merge(dst[k], v)
        else:
            dst[k] = v


def _write_atomic(path: Path, data: dict) -> None:
    """Write ``data`` as JSON at ``path`` atomically; NaN/inf refused before anything is written."""
    atomic_write_text(path, json.dumps(data, indent=1, allow_nan=False) + "\n")


def _rel(path) -> str:
    """``path`` relative to the repository root when inside it (as recorded in the JSON)."""
    p = Path(path).resolve()
    try:
        return str(p.relative_to(ROOT))
    except ValueError:
        return str(p)


def _document(out_path, args, cfg, laws, results, machine, started, t0, cpu_total) -> dict:
    data = {}
    if out_path.exists():
        try:
            old = json.loads(out_path.read_text())
            if old.get("schema") == SCHEMA:
                data = old
        except (OSError, ValueError):
            data = {}
    plants = data.get("plants", {})
    entry = plants.get(args.plant, {}) if args.merge_laws else {}
    laws_out = dict(entry.get("laws", {}))
    for law in laws:  # merged per section: a re-run section replaces that section only
        merged = dict(laws_out.get(law, {}))
        for k, v in results[law].items():
            if k in ("wall_time_s", "cpu_time_s"):
                merged[k] = {**merged.get(k, {}), **v}
            else:
                merged[k] = v
        laws_out[law] = merged
    wall = time.perf_counter() - t0
    this_run = {
        "started_utc": started,
        "sections": list(args.sections),
        "laws": laws,
        "graph_config": _rel(args.config),
    }
    this_run.update({"wall_time_s": wall, "cpu_time_s": cpu_total})
    before = entry.get("runs")
    if before is None and "wall_time_s" in entry:  # a file written without a run list
        before = [{k: entry.get(k) for k in ("started_utc", "wall_time_s", "cpu_time_s")}]
    runs = [r for r in before or [] if r.get("started_utc") != started] + [this_run]
    plants[args.plant] = {
        "laws": laws_out,
        "config": asdict(cfg),
        "graph_config": _rel(args.config),
        "quick": bool(args.quick),
        "headline_grid_law": entry.get("headline_grid_law", args.headline)
        if args.merge_laws
        else args.headline,
        # runs merged by hand may lack a time: the sum of those recorded
        "wall_time_s": sum(r.get("wall_time_s") or 0.0 for r in runs),
        "cpu_time_s": sum(r.get("cpu_time_s") or 0.0 for r in runs),
        "runs": runs,
        "started_utc": started,
        "machine": {**machine, "loadavg_now": list(os.getloadavg())},
        "jobs": args.jobs,
    }
    data.update(
        {
            "schema": SCHEMA,
            "headline_law": data.get("headline_law", args.headline)
            if args.merge_laws
            else args.headline,
            "plants": plants,
            "machine": machine,
            "wall_time_s": plants[args.plant]["wall_time_s"],
        }
    )
    return data


def _report(data: dict, args) -> None:
    if args.figure:
        from gbmpc.viz import plot_robustness_map

        print("wrote", plot_robustness_map(data, args.figure, plant=args.plant))
    if args.markdown:
        text = summary_markdown(data, args.plant)
        path = Path(args.markdown)
        atomic_write_text(path, text)
        print(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--plant", choices=("sim", "mujoco"), default="sim")
    ap.add_argument("--laws", default=",".join(LAWS), help="comma-separated law names")
    ap.add_argument("--headline", default=None, help="law on the fine grid (default: first)")
    ap.add_argument("--quick", action="store_true", help="coarse grid, few trials (CI size)")
    ap.add_argument("--trials", type=int, default=None, help="random-push trials per P")
    ap.add_argument("--grid", type=float, default=None, help="headline law's grid [N s]")
    ap.add_argument("--phases", default=None, help="push phases [%% of a step], e.g. 10,50,90")
    ap.add_argument("--cap", type=float, default=None, help="largest single push [N s]")
    ap.add_argument("--random-P", default=None, help="random-push bounds P [N s], e.g. 5,10,15")
    ap.add_argument(
        "--sections", default="push,random,paper_run", help="subset of push,random,paper_run"
    )
    ap.add_argument("--jobs", type=int, default=1, help="processes (one law each)")
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper_refined.toml"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "robustness.json"))
    ap.add_argument("--figure", default=None, help="also write the heat map (PNG) here")
    ap.add_argument("--markdown", default=None, help="also write the README tables here")
    ap.add_argument(
        "--report-only", action="store_true", help="no simulation: figure/tables from --out"
    )
    ap.add_argument("--merge-laws", action="store_true", help="keep other laws of this plant")
    args = ap.parse_args(argv)
    laws = [s.strip() for s in args.laws.split(",") if s.strip()]
    bad = [law for law in laws if law not in (*LAWS, "nmpc")]
    if not laws or bad:
        ap.error(f"--laws must be among {', '.join(LAWS)}, nmpc; got {args.laws!r}")
    args.headline = args.headline or laws[0]
    if args.headline not in laws:
        ap.error(f"--headline must be one of --laws, got {args.headline!r}")
    args.sections = tuple(s.strip() for s in args.sections.split(",") if s.strip())
    if args.jobs < 1:
        ap.error("--jobs must be >= 1")
    cfg = _config(args)  # validates the numbers before any simulation
    if args.report_only:
        _report(json.loads(Path(args.out).read_text()), args)
        return 0

    t0 = time.perf_counter()
    started = datetime.now(UTC).isoformat(timespec="seconds")
    machine = _machine()
    tasks = []  # cheap sections first: a run cut short keeps the push maps and paper runs
    if "push" in args.sections:
        gaits = {law: ("slow",) if law == "nmpc" else cfg.gaits for law in laws}  # NMPC: slow
        tasks += [(law, "push", (g, ph)) for law in laws for g in gaits[law] for ph in cfg.phases]
    other = [law for law in laws if law != "nmpc"]  # the NMPC: single-push map only
    if "paper_run" in args.sections:
        tasks += [(law, "paper_run", None) for law in other]
    if "random" in args.sections:
        tasks += [(law, "random", P) for P in cfg.random_P for law in other]
    results: dict[str, dict] = {law: {"wall_time_s": {}, "cpu_time_s": {}} for law in laws}
    cpu_total = 0.0
    out_path = Path(args.out)

    def collect(item, n_done: int) -> None:
        nonlocal cpu_total
        law, sec, res, cpu = item
        for k, v in res.pop("wall_time_s").items():
            results[law]["wall_time_s"][k] = results[law]["wall_time_s"].get(k, 0.0) + v
        results[law]["cpu_time_s"][sec] = results[law]["cpu_time_s"].get(sec, 0.0) + cpu
        _merge(results[law], res)
        cpu_total += cpu
        doc = _document(out_path, args, cfg, laws, results, machine, started, t0, cpu_total)
        doc["plants"][args.plant]["complete"] = n_done == len(tasks)
        _write_atomic(out_path, doc)

    if args.jobs == 1:
        for i, (law, sec, part) in enumerate(tasks):
            collect(_job(law, sec, part, args), i + 1)
    else:
        with ProcessPoolExecutor(max_workers=args.jobs) as ex:
            futs = [ex.submit(_job, law, sec, part, args) for law, sec, part in tasks]
            for i, f in enumerate(as_completed(futs)):
                collect(f.result(), i + 1)
    wall = time.perf_counter() - t0
    data = json.loads(out_path.read_text())
    _report(data, args)
    print(f"wrote {out_path} ({wall:.0f} s wall, {cpu_total:.0f} s CPU)")
    for law in laws:
        r = results[law]
        for gait, cells in r.get("push", {}).items():
            row = "  ".join(f"{k}%: {v['fwd']}/{v['back']}" for k, v in cells.items())
            print(f"{law:>9} {gait:>5} push fwd/back [N s]  {row}")
        if "random" in r:
            ms = ", ".join(f"P={k}: {v['mean_steps']:.1f}" for k, v in r["random"].items())
            print(f"{law:>9} random mean steps  {ms}")
        if "mass" in r:
            cond = {f"m×{k}": v["completed"] for k, v in r["mass"].items()}
            cond.update({k: r[k]["completed"] for k in ("nominal", "mu06", "noise", "delay")})
            print(f"{law:>9} paper run completed  {cond}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
