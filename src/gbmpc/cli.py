"""The ``gbmpc`` command line: parse, load config, call the library, save artifacts.

Sub-commands
------------
``gbmpc info``
    Robot parameters, package versions.
``gbmpc demo --out out/``
    The paper's run (IV): load the graph (default ``out/paper_graph.npz``, rebuilt from the
    shipped ``configs/paper_refined.toml`` — the paper's graph plus least-effort chains of
    waypoints — when missing or when the config or a gait file changed;
    an explicit ``--graph`` that is stale is refused), simulate stand → slow → fast → slow →
    stand (three steps each), write Fig. 4–7 analogues, joint plots, ``walk.gif`` and
    ``summary.json`` to ``--out``.  Shipped files resolve against the package data or the
    project root, never the current directory.
``gbmpc gait --gamma 6000 --profile physical --out gaits/slow.json``
    Optimise a gait (III-D) and save it as JSON (``--speed 0.6``: the gait designed for that speed).
``gbmpc build --config configs/paper.toml --out graphs/paper.npz``
    Build the offline graph (III-E): edges, DP per motion, checks; print a summary.  The
    graph is checked before it is written: one that fails is not written (``--force``: it
    is, but never over a graph that passes).
``gbmpc inspect graphs/paper.npz``
    Load a graph (refusing a corrupted file) and print its summary and checks.

Errors
------
A user error (a bad, missing or malformed config, a wrong type or value, a corrupted or
stale graph, an output path that is not a regular file) prints one line
``gbmpc: error: <file>: <key>: <problem> (allowed: ...)`` and exits with status 2.  An internal
failure prints one line and a hint and exits with 1 (``--debug``: the traceback).  Ctrl-C exits
with 130; every output is written atomically, so an interrupted run leaves the old files.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from gbmpc.fileio import atomic_write_text, check_target
from gbmpc.validation import InputError, as_input_error, check_int, check_real, one_line

__all__ = ["main", "build_parser", "shipped_file"]

#: Exit status of a user error (bad input), an internal failure and Ctrl-C.
EXIT_USAGE, EXIT_INTERNAL, EXIT_INTERRUPT = 2, 1, 130


#: The demo's graph: the paper's (configs/paper.toml) plus least-effort chains of waypoints
#: (gbmpc.gait.chain, written by tools/refine_paper_graph.py).
DEMO_CONFIG = "configs/paper_refined.toml"


def shipped_file(rel: str) -> Path:
    """A shipped data file (``configs/paper.toml``, ``gaits/slow.json``) by project-relative path.

    Looked up in the installed package data (``gbmpc/data/``) and then in the project root of
    a source checkout (the folder holding ``src/gbmpc``); never in the current directory.
    """
    here = Path(__file__).resolve().parent
    for base in (here / "data", here.parent.parent):
        p = base / rel
        if p.is_file():
            return p
    raise InputError(
        "not found in the package data nor the project root (pass the path explicitly)",
        None,
        rel,
    )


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


def _build_checked(config: Path, biped=None, **kw):
    """Build the graph of ``config``, record its sources, verify and check it (nothing saved).

    Returns (graph, report, build time [s]).
    """
    from gbmpc.graph import GraphSpec, build_graph
    from gbmpc.graph.io import source_hashes

    spec = GraphSpec.from_toml(config)
    t0 = time.perf_counter()
    try:
        graph = build_graph(spec, biped, progress=True, **kw)
    except ValueError as exc:
        raise as_input_error(exc, config) from exc
    t_build = time.perf_counter() - t0
    graph = graph.with_sources(source_hashes(spec, config))
    graph.verify()
    return graph, graph.check(), t_build


def _paper_graph(path: Path, config: Path, explicit: bool):
    """The demo's graph: load ``path`` if it was built from the current ``config`` and gaits.

    A cache (``explicit`` False) that is missing or stale is rebuilt; an explicit ``--graph``
    that is stale is refused (the user's file is never replaced behind their back), and a
    missing one is built there.
    """
    from gbmpc.graph import Graph

    if path.exists():
        graph = Graph.load(path)
        stale = graph.stale_sources(config)
        if not stale:
            return graph
        if explicit:
            raise InputError(
                f"stale: built from other or changed files ({'; '.join(stale)}); rebuild it "
                "with gbmpc build, or omit --graph to use the demo's cache",
                None,
                path,
            )
        print(f"      rebuilding {path}: changed since it was built: {'; '.join(stale)}")
    else:
        print(f"      building {path} from {config}")
    graph, rep, _ = _build_checked(config)
    if not rep.ok:
        raise InputError(f"the graph fails its checks, not saved: {rep.summary()}", None, config)
    graph.save(path)
    return graph


def _plant(name: str, biped, profile: str):
    """The plant of ``--plant``: the hybrid model ("sim") or MuJoCo ("mujoco")."""
    from gbmpc.plants import HybridPlant

    if name == "mujoco":
        from gbmpc.plants import MujocoPlant

        return MujocoPlant(biped)
    return HybridPlant(biped, profile=profile)


def _graph_header(graph) -> str:
    motions = ", ".join(f"{k} γ = {sg.gamma:g}" for k, sg in graph.subgraphs.items())
    Ns = sorted({sg.N for sg in graph.subgraphs.values()})
    return f"({motions}; N = {', '.join(map(str, Ns))})"


def _speed_ramp_demo(args) -> int:
    """``gbmpc demo --scenario speed-ramp``: the speed-family graph (a cache under ``--out``,
    rebuilt when stale), the ramp, figures and ``summary.json``; 0, or 3 if a phase misses its
    speed or the robot fell."""
    from gbmpc import viz
    from gbmpc.speed_ramp import SpeedRamp, run_speed_ramp

    t0 = time.perf_counter()
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a directory", "--out", out)
    out.mkdir(parents=True, exist_ok=True)
    config = Path(args.config) if args.config else shipped_file("configs/speeds.toml")
    graph_path = Path(args.graph) if args.graph else out / "speeds_graph.npz"
    print(f"[1/3] the speed-family graph ({config})")
    graph = _paper_graph(graph_path, config, explicit=bool(args.graph))
    rep = graph.check()
    print(f"      graph check: {'OK' if rep.ok else 'FAILED'}; {len(graph.subgraphs)} motions")
    ramp = SpeedRamp(law=args.law, rate=args.rate if args.rate > 0 else None)
    hz = "continuous" if ramp.rate is None else f"{ramp.rate:g} Hz"
    print(f"[2/3] speed ramp ({ramp.law} law, {hz}): {list(ramp.speeds)} m/s")
    from gbmpc import Biped, BipedParams

    robot = graph.spec.robot if graph.spec is not None else None
    biped = Biped(BipedParams(**robot)) if robot else Biped()
    res = run_speed_ramp(graph, ramp, biped=biped, plant=_plant(args.plant, biped, "physical"))
    summary = res.summary()
    summary["plant"] = args.plant
    print("[3/3] figures and summary")
    t, com, ach = res.speed_trace()
    traj = res.scenario.trajectory
    files = {
        "speed_ramp": viz.plot_speed_tracking(t, com, ach, out / "speed_ramp.png").name,
        "joints": Path(viz.plot_trajectory(traj, out / "joints.png")).name,
    }
    family = config.parent.parent / "gaits" / "speeds" / "index.json"
    if family.exists():
        rows = json.loads(family.read_text())["rows"]
        files["speed_family"] = viz.plot_speed_family(rows, out / "speed_family.png").name
    if not args.no_gif:
        gif = viz.animate_trajectory(
            traj, out / "walk_speed_ramp.gif", traj.biped, fps=20, motions=res.scenario.motion
        )
        files["gif"] = Path(gif).name
    summary["files"] = files
    summary["graph_check_ok"] = bool(rep.ok)
    summary["wall_time_s"] = time.perf_counter() - t0
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    run = summary["run"]
    print(
        f"      {'FELL (' + str(run['failure']) + ')' if run['fell'] else 'walked'}: "
        f"{run['steps']} steps, {run['distance_m']:.2f} m in {run['duration_s']:.1f} s"
    )
    for ph in summary["phases"]:
        v, a = ph["commanded_speed_mps"], ph.get("achieved_speed_mps")
        print(
            f"      {ph['motion']:10s} steps {ph['steps']:2d}  commanded {v:+.2f} m/s  achieved "
            + (f"{a:+.3f} m/s {'ok' if ph.get('speed_ok') else 'MISSED'}" if a is not None else "-")
        )
    print(f"wrote {out}/summary.json in {summary['wall_time_s']:.1f} s")
    return 0 if res.ok else 3


def _cmd_demo(args) -> int:
    from gbmpc import Biped, BipedParams
    from gbmpc.scenario import PaperScenario, run_paper_scenario

    if args.plant == "mujoco" and args.rate <= 0:
        raise InputError(
            f"must be > 0 with --plant mujoco (MuJoCo is a sampled plant), got {args.rate:g}",
            "--rate",
        )
    if args.scenario == "speed-ramp":
        code = _speed_ramp_demo(args)
        return code if args.strict else 0
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError("is not a directory (allowed: an output folder)", "--out", out)
    config = Path(args.config) if args.config else shipped_file(DEMO_CONFIG)
    graph_path = Path(args.graph) if args.graph else out / "paper_graph.npz"
    check_target(graph_path, "graph file")
    for name in ("summary.json", "transition.png"):
        check_target(out / name)
    check_real(args.rate, "--rate", 0.0, 1e6, unit="Hz")
    from gbmpc.graph import GraphSpec

    spec = GraphSpec.from_toml(config)
    biped = Biped(BipedParams(**spec.robot)) if spec.robot else Biped()
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    print(f"[1/3] the graph of {config}")
    graph = _paper_graph(graph_path, config, explicit=bool(args.graph))
    print(f"      {graph_path} {_graph_header(graph)}")
    print(graph.check().summary())
    print(
        f"[2/3] the paper's run ({args.law} law, {args.rate:g} Hz): stand → slow → fast → "
        "slow → stand, three steps each"
    )
    sc = PaperScenario(law=args.law, rate=args.rate if args.rate > 0 else None)
    plant = _plant(args.plant, biped, sc.profile)
    res = run_paper_scenario(graph, sc, biped=biped, plant=plant)
    summary = res.summary()
    if not args.no_compare:
        # the same run under every law (and the paper's law at a higher rate), no figures
        rows = []
        for law, rate in (
            ("paper", 1000.0),
            ("paper", 5000.0),
            ("reanchor", 1000.0),
            ("pd", 1000.0),
            ("qp", 1000.0),
            ("mpc", 1000.0),
        ):
            if law == sc.law and rate == sc.rate:
                r = res
            else:
                sc_law = PaperScenario(law=law, rate=rate)
                r = run_paper_scenario(graph, sc_law, biped=biped, plant=plant)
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
    summary["files"]["transition"] = summary["transition_example"]["figure"]
    summary["graph"]["file"] = str(graph_path)
    summary["wall_time_s"] = time.perf_counter() - t0
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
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
    from gbmpc import Biped
    from gbmpc.config import load_gait_config
    from gbmpc.gait import InfeasibleGaitError, run_design
    from gbmpc.model import BipedParams

    params = load_gait_config(args.config)[1] if args.config else BipedParams()
    check_target(Path(args.out), "gait file")
    if args.gamma is not None:
        check_real(args.gamma, "--gamma", 0.0, 1e6)
    if args.seed is not None:
        check_int(args.seed, "--seed", 0, 2**32 - 1)
    if args.speed is not None:
        check_real(args.speed, "--speed", -3.0, 3.0)
    t0 = time.perf_counter()
    try:
        gait = run_design(
            gamma=args.gamma,
            profile=args.profile,
            out=args.out,
            speed=args.speed,
            config=args.config,
            cost=args.cost,
            seed=args.seed,
            biped=Biped(params),
        )
    except InfeasibleGaitError as exc:
        raise InputError(
            f"{one_line(exc)} (the constraints, e.g. torque_limit or cop_margin, may be "
            "tighter than any gait allows)",
            None,
            args.config or "command line",
        ) from exc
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


def _good_graph(path: Path) -> bool:
    """True if ``path`` holds a graph that loads, verifies and passes its checks."""
    from gbmpc.graph import Graph

    try:
        return bool(Graph.load(path).check().ok)
    except ValueError:
        return False


def _cmd_build(args) -> int:
    out = check_target(Path(args.out), "graph file")
    if args.workers is not None:
        check_int(args.workers, "--workers", 1, 256)
    config = Path(args.config)
    graph, rep, t_build = _build_checked(config, workers=args.workers, cluster=args.cluster)
    X = np.asarray(graph.states)
    print(f"|X| = {len(X)}, |T| = {len(graph.T)}, |E| = {len(graph.edges)}, build {t_build:.2f} s")
    print(rep.summary())
    if not rep.ok:
        if not args.force:
            print(
                f"gbmpc: error: {config}: the graph fails its checks; {out} not written "
                "(--force writes it, but never over a graph that passes its checks)",
                file=sys.stderr,
            )
            return EXIT_INTERNAL
        if out.exists() and _good_graph(out):
            raise InputError(
                "holds a graph that passes its checks; --force will not replace it with one "
                "that fails (choose another --out)",
                "--out",
                out,
            )
    out.parent.mkdir(parents=True, exist_ok=True)
    graph.save(out)
    print(f"wrote {out}")
    return 0 if rep.ok else EXIT_INTERNAL


def _cmd_inspect(args) -> int:
    from gbmpc.graph import Graph

    if args.plot:
        check_target(Path(args.plot), "figure")
    graph = Graph.load(args.graph)
    if graph.sources is None:
        print("note: the graph records no build sources: edge data not recomputed")
    ok = _print_graph(graph)
    if args.plot:
        graph.plot(args.plot)
        print(f"wrote {args.plot}")
    return 0 if ok else 1


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (``gbmpc: error: <option>: <problem>``), status 2."""

    def error(self, message):
        print(f"gbmpc: error: {one_line(message)} (see gbmpc {self._sub()}--help)", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)

    def _sub(self) -> str:
        parts = self.prog.split()
        return " ".join(parts[1:]) + " " if len(parts) > 1 else ""


#: The controller's laws (gbmpc.controller.LAWS; a test holds the two equal). A literal here so
#: that ``gbmpc --help`` does not import Pinocchio.
LAWS = ("paper", "reanchor", "pd", "qp", "mpc")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="gbmpc", description="Graph-based MPC of a planar biped")
    ap.add_argument("--debug", action="store_true", help="print tracebacks of failures")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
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
        help="graph file (built if missing, refused if built from other files); default: "
        "OUT/paper_graph.npz, rebuilt when the config or a gait file changed (speed-ramp: "
        "graphs/speeds.npz)",
    )
    p.add_argument("--strict", action="store_true", help="exit with status 3 if the robot falls")
    p.add_argument(
        "--config",
        default=None,
        help=f"graph spec to build from (default: the shipped {DEMO_CONFIG}, the paper's graph "
        "plus least-effort chains; configs/paper.toml: the paper's graph alone; speed-ramp: "
        "configs/speeds.toml)",
    )
    p.add_argument(
        "--law",
        default="mpc",
        choices=LAWS,
        help="feedback law of the headline run (paper = III-F alone; mpc = contact QP + "
        "decisions from the measured state)",
    )
    p.add_argument("--no-compare", action="store_true", help="skip the run under each law")
    p.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]; 0 = continuous")
    p.add_argument(
        "--plant",
        default="sim",
        choices=("sim", "mujoco"),
        help="what the robot walks on: the hybrid model (sim) or MuJoCo's rigid contact",
    )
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
    p.add_argument(
        "--force",
        action="store_true",
        help="write a graph that fails its checks (never over one that passes)",
    )
    p.set_defaults(func=_cmd_build)
    p = sub.add_parser("inspect", help="load a graph and print its checks")
    p.add_argument("graph", help=".npz written by gbmpc build")
    p.add_argument("--plot", help="write the Fig. 5 analogue to this PNG")
    p.set_defaults(func=_cmd_inspect)
    for p in sub.choices.values():
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="tracebacks")
    return ap


def _user_message(exc: BaseException) -> str | None:
    """The one-line message of a user error, or None for an internal failure."""
    from gbmpc.gait import InfeasibleGaitError

    if isinstance(exc, InfeasibleGaitError):
        return (
            f"{one_line(exc)} (the constraints, e.g. torque_limit or cop_margin, may be "
            "tighter than any gait allows)"
        )
    if isinstance(exc, ValueError):  # InputError and the library's named ValueErrors
        return one_line(exc)
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror or one_line(exc)}"
    return None


def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 internal, 2 user error, 130)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args) or 0)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2, already printed)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    except KeyboardInterrupt:
        print("gbmpc: interrupted; outputs left as they were", file=sys.stderr)
        return EXIT_INTERRUPT
    except Exception as exc:
        msg = _user_message(exc)
        if debug:
            traceback.print_exc()
        if msg is not None:
            print(f"gbmpc: error: {msg}", file=sys.stderr)
            return EXIT_USAGE
        print(
            f"gbmpc: internal error: {type(exc).__name__}: {one_line(exc)} (run with --debug "
            "for the traceback and report it)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
