"""The ``gbmpc`` command line: parse, load config, call the library, save artifacts.

Sub-commands
------------
``gbmpc info``
    Robot parameters, package versions.
``gbmpc demo --graph graphs/paper.npz --out out/``
    The paper's run (IV): build the graph if missing, simulate stand → slow → fast → slow →
    stand (three steps each), write Fig. 4–7 analogues, joint plots, ``walk.gif`` and
    ``summary.json`` to ``--out``.
``gbmpc gait --gamma 6000 --profile physical --out gaits/slow.json``
    Optimise a gait (III-D) and save it as JSON (``--speed 0.6``: the gait designed for that speed).
``gbmpc build --config configs/paper.toml --out graphs/paper.npz``
    Build the offline graph (III-E): edges, DP per motion, checks; print a summary.
``gbmpc inspect graphs/paper.npz``
    Load a graph (refusing a corrupted file) and print its summary and checks.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["main"]


def _cmd_info(args) -> int:
    import pinocchio as pin

    from gbmpc import Biped, __version__

    b = Biped()
    print(f"gbmpc {__version__}, pinocchio {pin.__version__}, numpy {np.__version__}")
    for k, v in b.params.to_dict().items():
        print(f"  {k:13s} = {v}")
    print(f"  total mass    = {b.total_mass} kg")
    return 0


def _transition_demo(biped, out: Path) -> dict:
    from gbmpc import transition, viz

    # From a one-leg stance posture to a posture with the torso and stance leg shifted
    # forward, starting and ending at rest: one edge of h = 0.5 s in mode L.
    q0 = np.array([0.0, 0.05, 0.35, 0.10, 0.60])
    q1 = np.array([0.08, -0.10, 0.45, 0.05, 0.50])
    x0 = np.concatenate([q0, np.zeros(5)])
    x1 = np.concatenate([q1, np.zeros(5)])
    h = 0.5
    t = np.linspace(0.0, h, 201)
    q, qd, v = transition.cubic(x0, x1, h, t)
    u = biped.inverse_dynamics_batch(q, qd, v, "L")
    j_mid = float(transition.midpoint_cost(biped, x0, x1, h, "L"))
    j_exact = float(transition.exact_cost(biped, x0, x1, h, "L", nodes=16))
    inv = transition.mode_invariance(biped, x0, x1, h, "L", pre_impact_end=False)
    path = viz.plot_transition(biped, q, qd, v, u, t, "L", out / "transition.png")
    return {
        "h_s": h,
        "cost_midpoint": j_mid,
        "cost_exact": j_exact,
        "mode_invariant": bool(np.all(inv.ok)),
        "peak_torque_Nm": float(np.abs(u).max()),
        "figure": str(path.name),
    }


def _paper_graph(path: Path, config: Path):
    """Load the graph at ``path``; build it from ``config`` first if it is missing."""
    from gbmpc.graph import Graph, GraphSpec, build_graph

    if path.exists():
        return Graph.load(path)
    print(f"      building {path} from {config}")
    graph = build_graph(GraphSpec.from_toml(config), progress=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    graph.save(path)
    return graph


def _cmd_demo(args) -> int:
    from gbmpc import Biped
    from gbmpc.scenario import PaperScenario, run_paper_scenario

    if args.scenario == "speed-ramp":
        from gbmpc.speed_ramp import run_cli

        code = run_cli(
            args.graph or "graphs/speeds.npz",
            args.config or "configs/speeds.toml",
            args.out,
            gif=not args.no_gif,
            law=args.law,
            rate=args.rate if args.rate > 0 else None,
        )
        return code if args.strict else 0
    args.graph = args.graph or "graphs/paper.npz"
    args.config = args.config or "configs/paper.toml"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    biped = Biped()
    t0 = time.perf_counter()
    print("[1/3] the paper's graph (stand still, slow γ = 6000, fast γ = 12000; N = 100)")
    graph = _paper_graph(Path(args.graph), Path(args.config))
    print(graph.check().summary())
    print(
        f"[2/3] the paper's run ({args.law} law, {args.rate:g} Hz): stand → slow → fast → "
        "slow → stand, three steps each"
    )
    sc = PaperScenario(law=args.law, rate=args.rate if args.rate > 0 else None)
    res = run_paper_scenario(graph, sc, biped=biped)
    summary = res.summary()
    if not args.no_compare:
        # the same run under every law (and the paper's law at a higher rate), no figures
        rows = []
        for law, rate in (
            ("paper", 1000.0),
            ("paper", 5000.0),
            ("reanchor", 1000.0),
            ("pd", 1000.0),
        ):
            if law == sc.law and rate == sc.rate:
                r = res
            else:
                r = run_paper_scenario(graph, PaperScenario(law=law, rate=rate), biped=biped)
            sm = r.summary()
            rows.append(
                {
                    "law": law,
                    "rate_hz": rate,
                    **{
                        k: sm["run"][k]
                        for k in (
                            "fell",
                            "failure",
                            "steps",
                            "distance_m",
                            "steps_per_motion",
                            "torque_cost",
                        )
                    },
                    "update_us_median": sm["controller"]["update_us_median"],
                }
            )
            print(
                f"      law {law:8s} {rate:6.0f} Hz: "
                f"{'FELL (' + str(sm['run']['failure']) + ')' if sm['run']['fell'] else 'walked'}"
                f", {sm['run']['steps']} steps, {sm['run']['distance_m']:.2f} m"
            )
        summary["laws"] = rows
    print("[3/3] figures, animation and summary")
    summary["files"] = res.figures(out, gif=not args.no_gif)
    summary["transition_example"] = _transition_demo(biped, out)
    summary["wall_time_s"] = time.perf_counter() - t0
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    run = summary["run"]
    print(
        f"      {'FELL (' + str(run['failure']) + ')' if run['fell'] else 'walked'}: "
        f"{run['steps']} steps, {run['distance_m']:.2f} m in {run['duration_s']:.1f} s"
    )
    for ph in summary["phases"]:
        print(
            f"      {ph['motion']:6s} steps {ph['steps']:2d}  {ph['duration_s']:5.2f} s  "
            f"{ph['mean_speed_mps']:.3f} m/s  step {ph['step_length_m']:.3f} m"
        )
    c = summary["controller"]
    print(
        f"      controller update: median {c['update_us_median']:.1f} µs, "
        f"p99 {c['update_us_p99']:.1f} µs; waypoint decision median "
        f"{c['decision_us_median']:.1f} µs"
    )
    print(f"wrote {out}/summary.json and figures in {summary['wall_time_s']:.1f} s")
    return 3 if (run["fell"] and args.strict) else 0


def _cmd_gait(args) -> int:
    from gbmpc.gait import run_design

    t0 = time.perf_counter()
    gait = run_design(
        gamma=args.gamma,
        profile=args.profile,
        out=args.out,
        speed=args.speed,
        config=args.config,
        cost=args.cost,
        seed=args.seed,
    )
    out = Path(args.out)
    m = gait.metrics
    print(
        f"wrote {out} in {time.perf_counter() - t0:.1f} s: γ = {gait.gamma:g}, "
        f"T1 = {gait.T1:.4f} s, T = {gait.T:.4f} s, speed = {m.get('speed', float('nan')):.3f} "
        f"m/s, step = {m.get('step_length', float('nan')):.3f} m, J_exact = "
        f"{m.get('J_cycle_exact', float('nan')):.1f}, J_midpoint = "
        f"{m.get('J_cycle_midpoint', float('nan')):.1f}"
        + (
            f", effort/distance = {m['effort_per_distance_exact']:.2f}"
            if args.speed is not None
            else ""
        )
    )
    return 0


def _print_graph(graph, t_build=None) -> bool:
    X = np.asarray(graph.states)
    line = f"|X| = {len(X)}, |T| = {len(graph.T)}, |E| = {len(graph.edges)}"
    if t_build is not None:
        line += f", build {t_build:.2f} s"
    print(line)
    rep = graph.check()
    print(rep.summary())
    return bool(rep.ok)


def _cmd_build(args) -> int:
    from gbmpc.graph import GraphSpec, build_graph

    spec = GraphSpec.from_toml(args.config)
    t0 = time.perf_counter()
    graph = build_graph(spec, workers=args.workers, cluster=args.cluster, progress=True)
    t_build = time.perf_counter() - t0
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    graph.save(out)
    ok = _print_graph(graph, t_build)
    print(f"wrote {out}")
    return 0 if ok else 1


def _cmd_inspect(args) -> int:
    from gbmpc.graph import Graph

    graph = Graph.load(args.graph)
    ok = _print_graph(graph)
    if args.plot:
        graph.plot(args.plot)
        print(f"wrote {args.plot}")
    return 0 if ok else 1


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="gbmpc", description="Graph-based MPC of a planar biped")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="robot parameters and versions")
    p.set_defaults(func=_cmd_info)
    p = sub.add_parser("demo", help="end-to-end demonstration; writes figures and a summary")
    p.add_argument("--out", default="out", help="output folder (created)")
    p.add_argument("--no-gif", action="store_true", help="skip the GIF animation")
    p.add_argument(
        "--scenario",
        default="paper",
        choices=("paper", "speed-ramp"),
        help="paper: stand → slow → fast → slow → stand; speed-ramp: the speed family's "
        "graph, stand → up to 1 m/s → down → backward → stop",
    )
    p.add_argument(
        "--graph",
        default=None,
        help="graph file (built if missing; default graphs/paper.npz, speed-ramp: "
        "graphs/speeds.npz)",
    )
    p.add_argument("--strict", action="store_true", help="exit with status 3 if the robot falls")
    p.add_argument(
        "--config",
        default=None,
        help="graph spec to build from (default configs/paper.toml, speed-ramp: "
        "configs/speeds.toml)",
    )
    p.add_argument(
        "--law",
        default="reanchor",
        choices=("paper", "reanchor", "pd"),
        help="feedback law of the headline run (paper = III-F alone)",
    )
    p.add_argument("--no-compare", action="store_true", help="skip the run under each law")
    p.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]; 0 = continuous")
    p.set_defaults(func=_cmd_demo)
    p = sub.add_parser("gait", help="optimise a gait cycle (III-D) and save it as JSON")
    p.add_argument("--config", help="TOML gait design (configs/gait_*.toml)")
    p.add_argument("--gamma", type=float, help="walking-distance weight γ ≥ 0")
    p.add_argument(
        "--speed",
        type=float,
        help="target speed [m/s] (negative: backward): the speed family's gait (speed as a "
        "constraint, effort per distance minimised)",
    )
    p.add_argument("--profile", choices=("physical", "paper"))
    p.add_argument("--cost", choices=("exact", "midpoint"))
    p.add_argument("--seed", type=int)
    p.add_argument("--out", required=True, help="output JSON path")
    p.set_defaults(func=_cmd_gait)
    p = sub.add_parser("build", help="build the offline graph (III-E) from a TOML spec")
    p.add_argument("--config", required=True, help="graph spec TOML (configs/paper.toml)")
    p.add_argument("--out", required=True, help="output .npz path")
    p.add_argument("--workers", type=int, default=None, help="local process pool size")
    p.add_argument("--cluster", default=None, help="Dask scheduler address")
    p.set_defaults(func=_cmd_build)
    p = sub.add_parser("inspect", help="load a graph and print its checks")
    p.add_argument("graph", help=".npz written by gbmpc build")
    p.add_argument("--plot", help="write the Fig. 5 analogue to this PNG")
    p.set_defaults(func=_cmd_inspect)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
