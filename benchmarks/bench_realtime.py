"""Real-time benchmark: GraphController vs ordinary NMPC (with / without jit) vs online DP.

Every controller runs the paper's scenario (start on the stand-still waypoint, stand
``stand_time`` s, then slow → fast → slow → stand, ``steps_per_phase`` touchdowns each) in the
same hybrid simulator (:func:`gbmpc.simulate.simulate`, 1 kHz zero-order hold, physical profile),
in one process, one after the other. Per controller:

* ``update_us``: wall time of every ``update(t, x)`` call (1 kHz), median / p99 / max;
* ``decision_us``: the calls (``update`` or ``on_impact``) in which a decision was taken — a
  table look-up + new cubic (GraphController), the DP (18) + new cubic (online DP), an NLP
  solve (NMPC);
* ``compute_per_s``: total controller time per simulated second [ms/s] (1000 = real-time limit
  on one core);
* the closed loop: ∫ uᵀRu dt (R = I), distance, torque cost per metre, absolute mechanical work
  per metre, steps, falls.

The NMPC re-solves every ``period`` (its sampling time) and plays the plan back in between, so
its ``update_us`` median is a play-back; its per-control-update cost is its solve
(``decision_us``). ``ratio_vs_X`` = X's median time per control update (NMPC: per solve) /
GraphController's median time per update; ``decision_ratio_vs_X`` the same per decision;
``compute_ratio_vs_X`` per simulated second.

Run::

    .venv/bin/python benchmarks/bench_realtime.py            # full scenario (3 steps per phase)
    .venv/bin/python benchmarks/bench_realtime.py --quick    # 1 step per phase, no jit
    .venv/bin/python benchmarks/bench_realtime.py --repeat 5 # + the graph controller 5 times:
                                                             #   the spread of its p99 ("repeat")

Writes ``benchmarks/results/realtime.json`` and ``benchmarks/results/realtime.md``
(``realtime_mujoco.*`` with ``--plant mujoco``: the same run on MuJoCo's rigid contact).
If a piece is missing (no graph, no GraphController) the benchmark says so in the output and
skips that controller: no number is ever made up.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
import traceback
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from gbmpc.controller import LAWS
from gbmpc.fileio import atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"


# ----------------------------------------------------------------------------- driver
class Driver:
    """Scenario switching and per-call timing around any controller."""

    def __init__(
        self,
        ctl,
        kind: str,
        sequence,
        steps_per_phase: int,
        stand_time: float,
        n_max: int,
        bar=None,
    ) -> None:
        self.ctl = ctl
        self.kind = kind
        self.sequence = list(sequence)
        self.spp = steps_per_phase
        self.stand_time = stand_time
        self.requests: list[tuple[float, str]] = []
        self.steps = 0
        self.walk_steps: int | None = None
        self.upd = np.zeros(n_max, dtype=np.int64)
        self.dec_flag = np.zeros(n_max, dtype=bool)
        self.n = 0
        self.impact_ns: list[tuple[int, bool]] = []
        self.bar = bar
        self._t_bar = 0.0

    def _marker(self) -> int:
        if self.kind == "nmpc":
            return len(self.ctl.solves)
        # a log entry, or a measured-state check / re-plan of law "mpc" (decision_times)
        return len(self.ctl.log) + len(getattr(self.ctl, "decision_times", ()))

    def _request(self, t, name) -> None:
        self.ctl.set_motion(name)
        self.requests.append((float(t), name))

    def update(self, t, x):
        if self.walk_steps is None and t >= self.stand_time:
            self.walk_steps = self.steps
            self._request(t, self.sequence[0])
        m = self._marker()
        t0 = time.perf_counter_ns()
        u = self.ctl.update(t, x)
        dt = time.perf_counter_ns() - t0
        if self.n < len(self.upd):
            self.upd[self.n] = dt
            self.dec_flag[self.n] = self._marker() != m
            self.n += 1
        if self.bar is not None and t - self._t_bar >= 0.1:
            self.bar.update(round(t - self._t_bar, 3))
            self._t_bar = t
        return u

    def on_impact(self, t, x_plus, new_mode):
        m = self._marker()
        t0 = time.perf_counter_ns()
        self.ctl.on_impact(t, x_plus, new_mode)
        self.impact_ns.append((time.perf_counter_ns() - t0, self._marker() != m))
        self.steps += 1
        if self.walk_steps is None:
            return
        k = len(self.requests)
        if k < len(self.sequence) and self.steps - self.walk_steps >= k * self.spp:
            self._request(t, self.sequence[k])


def _stats(a_ns) -> dict:
    a = np.asarray(a_ns, dtype=float) / 1e3
    if a.size == 0:
        return {"n": 0, "median": None, "p99": None, "max": None}
    return {
        "n": int(a.size),
        "median": float(np.median(a)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
    }


def _cost_by_phase(tr, requests) -> list[dict]:
    """∫uᵀu dt of each commanded phase (initial stand, then from each request to the next)."""
    t, uu = tr.t, (tr.u * tr.u).sum(axis=1)
    edges = [float(t[0])] + [float(r[0]) for r in requests] + [float(t[-1])]
    names = ["stand"] + [r[1] for r in requests]
    out = []
    for a, b, name in zip(edges[:-1], edges[1:], names, strict=True):
        m = (t >= a) & (t <= b)
        c = float(np.trapezoid(uu[m], t[m])) if m.sum() > 1 else 0.0
        out.append({"motion": name, "t0": a, "t1": b, "uRu": c, "per_s": c / max(b - a, 1e-9)})
    return out


def _work(tr) -> float:
    """∫ |mechanical power| dt [J] (hips and knees on their relative rates, stance ankle)."""
    qd = tr.x[:, 5:]
    u = tr.u
    p = u[:, 0] * qd[:, 1] + u[:, 1] * qd[:, 2] + u[:, 2] * qd[:, 3] + u[:, 3] * qd[:, 4]
    # stance ankle: dorsiflexion alpha = -(theta_hip - theta_body - theta_knee)
    left = tr.mode == "L"
    a_l = -(qd[:, 1] - qd[:, 0] - qd[:, 3])
    a_r = -(qd[:, 2] - qd[:, 0] - qd[:, 4])
    p = p + np.where(left, u[:, 4] * a_l, u[:, 5] * a_r)
    return float(np.trapezoid(np.abs(p), tr.t))


def _plant_text(sc) -> str:
    if sc.get("plant") == "mujoco":
        return "MuJoCo plant, default contact"
    return f"hybrid model, {sc['profile']} profile"


def run_one(name, kind, ctl, biped, x0, mode0, args, t_final) -> dict:
    from gbmpc.plants import HybridPlant, MujocoPlant

    plant = MujocoPlant(biped) if args.plant == "mujoco" else HybridPlant(biped, args.profile)
    n_max = int(t_final * 1000 * 1.2) + 1000
    with tqdm(total=round(t_final, 1), desc=f"{name:>10s}", unit="sim-s") as bar:
        drv = Driver(ctl, kind, args.sequence, args.steps_per_phase, args.stand_time, n_max, bar)
        t0 = time.perf_counter()
        tr = plant.simulate(drv, x0, mode0, t_final, rate=1000.0)
        wall = time.perf_counter() - t0
    upd = drv.upd[: drv.n]
    dec = list(upd[drv.dec_flag[: drv.n]]) + [ns for ns, d in drv.impact_ns if d]
    total = float(upd.sum() + sum(ns for ns, _ in drv.impact_ns))
    dist = tr.distance
    cost = tr.cost()
    out = {
        "update_us": _stats(upd),
        # the ticks that took no decision: the 1 kHz path proper (tracking, contact QP)
        "tracking_update_us": _stats(upd[~drv.dec_flag[: drv.n]]),
        "decision_us": _stats(dec),
        "compute_per_s_ms": total / 1e6 / max(tr.duration, 1e-9),
        "wall_time_s": wall,
        "closed_loop": {
            "duration_s": tr.duration,
            "cost_uRu": cost,
            "distance_m": dist,
            "cost_per_m": cost / dist if dist > 0.05 else None,
            "abs_work_J": _work(tr),
            "abs_work_per_m": _work(tr) / dist if dist > 0.05 else None,
            "steps": tr.steps,
            "falls": int(tr.fell),
            "failure": tr.failure,
            "fail_time": tr.fail_time,
            "status": tr.status,
            "requests": drv.requests,
            "cost_uRu_by_phase": _cost_by_phase(tr, drv.requests),
        },
    }
    if kind == "nmpc":
        out["nmpc"] = ctl.solve_stats()
        out["solve_us"] = _stats(np.array([s["wall_time"] for s in ctl.solves]) * 1e9)
        # the NMPC's control update is its solve
        out["control_update_us"] = out["solve_us"]
    else:
        out["control_update_us"] = out["update_us"]
    if kind == "online_dp":
        out["dp_us"] = _stats(np.array(ctl.dp_times) * 1e9)
    return out


def _repeat(first: dict, graph, biped, x0, mode0, args, t_final) -> dict:
    """The graph controller's timing over ``args.repeat`` runs (the first one included).

    The tail of in-loop timings moves with the machine from run to run (cold caches, other
    tenants); the spread of the p99 over repeated identical runs says how far one run's p99
    can be trusted.
    """
    from gbmpc.controller import GraphController

    runs = [first]
    for _ in range(args.repeat - 1):
        ctl = GraphController(graph, biped, "stand", args.law)
        ctl.reset(x0, mode0)
        runs.append(run_one("graph", "graph", ctl, biped, x0, mode0, args, t_final))
    out: dict = {"runs": len(runs)}
    for key, stat in (
        ("update_p99_us", ("update_us", "p99")),
        ("update_median_us", ("update_us", "median")),
        ("tracking_p99_us", ("tracking_update_us", "p99")),
        ("decision_median_us", ("decision_us", "median")),
        ("decision_p99_us", ("decision_us", "p99")),
    ):
        vals = [r[stat[0]][stat[1]] for r in runs]
        out[key] = vals
        out[key.replace("_us", "_median_of_runs_us")] = float(np.median(vals))
    return out


# ----------------------------------------------------------------------------- setup
def load_graph(path: Path | None, config: Path, notes: list):
    from gbmpc.graph import Graph, GraphSpec, build_graph

    if path is not None and path.exists():
        return Graph.load(path)
    spec = GraphSpec.from_toml(config)
    cache = Path(os.environ.get("GBMPC_CACHE", Path.home() / ".cache" / "gbmpc")) / "graphs"
    h = __import__("hashlib").sha256(spec.to_json().encode())
    for m in spec.motions:  # the gait files' contents, not only their paths
        if getattr(m, "gait", None):
            h.update(Path(spec.gait_path(m)).read_bytes())
    key = h.hexdigest()[:16]
    cached = cache / f"paper_{key}.npz"
    if cached.exists():
        return Graph.load(cached)
    notes.append(f"graph built from {config} (cached at {cached})")
    graph = build_graph(spec, progress=True)
    cache.mkdir(parents=True, exist_ok=True)
    graph.save(cached)
    return graph


def nmpc_motions(biped, graph, args):
    from gbmpc.baselines.nmpc import Motion, _stance, load_motion

    motions = {
        "slow": load_motion(ROOT / "gaits" / "slow.json", "slow"),
        "fast": load_motion(ROOT / "gaits" / "fast.json", "fast"),
    }
    node = int(np.flatnonzero(graph.motions == "stand")[0]) if graph is not None else None
    if node is not None:
        x = graph.states[node]
        mode = str(graph.modes[node])
    else:
        from gbmpc.gait import stand_still

        g = stand_still(biped)
        x, mode = g.x("a"), g.waypoints["a"].mode
    motions["stand"] = Motion("stand", "stand", 0.0, 0.8, _stance(x, mode))
    return motions, np.asarray(x, float), mode


def fmt(v, nd=1):
    if v is None:
        return "—"
    if isinstance(v, float):
        if abs(v) >= 1e5:
            return f"{v:.3g}"
        return f"{v:.{nd}f}"
    return str(v)


def markdown(res: dict) -> str:
    rows = [
        "| controller | update median / p99 / max [µs] | without a decision: median / p99 [µs] "
        "| control update median [µs] "
        "| decision median / p99 / max [µs] | compute [ms per sim-s] | ∫uᵀu | distance [m] "
        "| cost/m | |work|/m [J/m] | steps | falls |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in res["controllers"].items():
        if "error" in r:
            rows.append(f"| {name} | not run: {r['error']} |" + " |" * 10)
            continue
        u, d, c, cl = r["update_us"], r["decision_us"], r["control_update_us"], r["closed_loop"]
        tk = r.get("tracking_update_us", {"median": None, "p99": None})
        rows.append(
            f"| {name} | {fmt(u['median'])} / {fmt(u['p99'])} / {fmt(u['max'])} "
            f"| {fmt(tk['median'])} / {fmt(tk['p99'])} "
            f"| {fmt(c['median'])} | {fmt(d['median'])} / {fmt(d['p99'])} / {fmt(d['max'])} "
            f"| {fmt(r['compute_per_s_ms'])} | {fmt(cl['cost_uRu'], 0)} "
            f"| {fmt(cl['distance_m'], 2)} "
            f"| {fmt(cl['cost_per_m'], 0)} | {fmt(cl['abs_work_per_m'], 0)} | {cl['steps']} "
            f"| {cl['falls']}{' (' + cl['failure'] + ')' if cl['failure'] else ''} |"
        )
    sc = res.get("scenario", {})
    head = ["# Real-time benchmark (benchmarks/bench_realtime.py)", ""]
    if sc:
        head += [
            f"Scenario: stand {fmt(sc.get('stand_time'))} s → {' → '.join(sc['sequence'])}, "
            f"{sc['steps_per_phase']} step(s) per walking phase, {fmt(sc.get('t_final'))} s "
            f"simulated at {sc['rate_hz']:g} Hz ({_plant_text(sc)}); GraphController "
            f"law {sc.get('graph_law', 'paper')!r}; gaits (sha256[:16]) "
            + ", ".join(
                f"{k} {v}" for k, v in sc.get("gaits_sha256", {}).items() if "paper" not in k
            )
            + ".",
            "",
        ]
        done = []
        for name, r in res["controllers"].items():
            if "error" in r:
                continue
            cl = r["closed_loop"]
            ok = not cl["falls"]
            done.append(
                f"- {name}: {'completes the scenario' if ok else 'does not complete it'} "
                f"({cl['steps']} steps, {fmt(cl['distance_m'], 2)} m, ∫uᵀu = "
                f"{fmt(cl['cost_uRu'], 0)}"
                + ("" if ok else f"; {cl['failure']} at t = {fmt(cl['fail_time'], 2)} s")
                + ")"
            )
        head += [*done, ""]
    lines = [*head, *rows, ""]
    split = [
        f"- {name}: "
        + ", ".join(
            f"{ph['motion']} {fmt(ph['uRu'], 0)} ({fmt(ph['per_s'], 0)}/s)"
            for ph in r["closed_loop"]["cost_uRu_by_phase"]
        )
        for name, r in res["controllers"].items()
        if "error" not in r and "cost_uRu_by_phase" in r.get("closed_loop", {})
    ]
    if split:
        lines += ["∫uᵀu by commanded phase (per simulated second):", "", *split, ""]
    if res.get("ratios"):
        lines.append("GraphController speed-up (baseline time / GraphController time):")
        lines.append("")
        for k, v in res["ratios"].items():
            lines.append(f"- `{k}`: {fmt(v, 0)}×" if v is not None else f"- `{k}`: —")
        lines.append("")
    for name, r in res["controllers"].items():
        rp = r.get("repeat") if "error" not in r else None
        if rp:
            p99 = rp["update_p99_us"]
            lines.append(
                f"- {name} over {rp['runs']} identical runs: all-ticks p99 "
                f"{fmt(rp['update_p99_median_of_runs_us'])} µs median of runs "
                f"({fmt(min(p99))}–{fmt(max(p99))}), ticks without a decision p99 "
                f"{fmt(min(rp['tracking_p99_us']))}–{fmt(max(rp['tracking_p99_us']))} µs, "
                f"decision median {fmt(min(rp['decision_median_us']))}–"
                f"{fmt(max(rp['decision_median_us']))} µs."
            )
    for n in res.get("notes", []):
        lines.append(f"- {n}")
    la = res.get("machine", {}).get("load_avg_at_start")
    if la:
        lines.append(
            f"- {res['machine'].get('cpus')} CPUs, load average at start "
            f"{', '.join(f'{v:.2f}' for v in la)} (shared machine: times are indicative)."
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="1 step per phase, NMPC without jit")
    ap.add_argument(
        "--graph",
        type=Path,
        default=None,
        help="a built graph (default: built from --config, cached by its hash)",
    )
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "paper_refined.toml")
    ap.add_argument("--steps-per-phase", type=int, default=3)
    ap.add_argument("--stand-time", type=float, default=1.0)
    ap.add_argument("--settle-time", type=float, default=2.0)
    ap.add_argument("--profile", default="physical")
    ap.add_argument(
        "--law",
        default="mpc",
        choices=LAWS,
        help="GraphController / online-DP feedback law (default: the headline law 'mpc')",
    )
    ap.add_argument("--intervals", type=int, default=None, help="NMPC intervals per step")
    ap.add_argument("--period", type=float, default=None, help="NMPC re-solve period [s]")
    ap.add_argument("--no-jit", action="store_true")
    ap.add_argument(
        "--only", default="graph,online_dp,nmpc,nmpc_jit", help="comma-separated controllers"
    )
    ap.add_argument("--plant", default="sim", choices=("sim", "mujoco"), help="hybrid or MuJoCo")
    ap.add_argument("--out", type=Path, default=OUT, help="output folder")
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="run the graph controller this many times and report the spread of its timings",
    )
    args = ap.parse_args(argv)
    if args.out.exists() and not args.out.is_dir():
        ap.error(f"--out must be a folder (realtime[_mujoco].json is written in it): {args.out}")
    if not 1 <= args.repeat <= 100:
        ap.error(f"--repeat must be in [1, 100], got {args.repeat}")
    args.sequence = ("slow", "fast", "slow", "stand")
    if args.quick:
        args.steps_per_phase = 1
        args.no_jit = True
    from gbmpc.model import Biped

    biped = Biped()
    notes: list[str] = []
    only = set(args.only.split(","))
    if args.no_jit:
        only.discard("nmpc_jit")
    n_walk = args.steps_per_phase * (len(args.sequence) - 1)
    t_final = args.stand_time + 1.2 * n_walk + args.settle_time
    graph = None
    try:
        graph = load_graph(args.graph, args.config, notes)
    except Exception as exc:  # the graph pieces may not be ready
        notes.append(f"no graph ({type(exc).__name__}: {exc}); graph controllers not run")
    res: dict = {
        "schema": "gbmpc.bench_realtime/1",
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpus": os.cpu_count(),
            "load_avg_at_start": os.getloadavg(),
        },
        "scenario": {
            "sequence": list(args.sequence),
            "steps_per_phase": args.steps_per_phase,
            "stand_time": args.stand_time,
            "t_final": t_final,
            "rate_hz": 1000.0,
            "profile": args.profile,
            "plant": args.plant,
            "graph_law": args.law,
            "gaits_sha256": {
                f.name: __import__("hashlib").sha256(f.read_bytes()).hexdigest()[:16]
                for f in sorted((ROOT / "gaits").glob("*.json"))
            },
        },
        "controllers": {},
        "notes": notes,
    }
    nm_motions = None
    for name in ("graph", "online_dp", "nmpc", "nmpc_jit"):
        if name not in only:
            continue
        try:
            if name in ("graph", "online_dp"):
                if graph is None:
                    raise RuntimeError("no graph")
                node = int(np.flatnonzero(graph.motions == "stand")[0])
                x0, mode0 = graph.states[node], str(graph.modes[node])
                if name == "graph":
                    from gbmpc.controller import GraphController

                    ctl = GraphController(graph, biped, "stand", args.law)
                else:
                    from gbmpc.baselines.online_dp import OnlineDPController

                    ctl = OnlineDPController(graph, biped, "stand", args.law)
                ctl.reset(x0, mode0)
                res["controllers"][name] = run_one(name, name, ctl, biped, x0, mode0, args, t_final)
                if name == "graph" and args.repeat > 1:
                    res["controllers"][name]["repeat"] = _repeat(
                        res["controllers"][name], graph, biped, x0, mode0, args, t_final
                    )
            else:
                from gbmpc.baselines.nmpc import NMPCController, NMPCOptions

                if nm_motions is None:
                    nm_motions = nmpc_motions(biped, graph, args)
                motions, x0, mode0 = nm_motions
                kw = {"jit": name == "nmpc_jit"}
                if args.intervals:
                    kw["intervals"] = args.intervals
                if args.period:
                    kw["period"] = args.period
                opt = NMPCOptions(**kw)
                t0 = time.perf_counter()
                ctl = NMPCController(biped, motions, "stand", opt, mode0=mode0, standing=True)
                _ = ctl.hold  # build (and compile) both NLPs before the run
                build = time.perf_counter() - t0
                r = run_one(name, "nmpc", ctl, biped, x0, mode0, args, t_final)
                r["build_s"] = build
                r["options"] = {
                    k: getattr(opt, k)
                    for k in ("intervals", "steps_ahead", "degree", "period", "jit", "solver")
                }
                r["horizon"] = (
                    f"rest of the step + {opt.steps_ahead} step(s), {opt.intervals} Radau-"
                    f"{opt.degree} intervals each (sampling time T/{opt.intervals}: "
                    f"{motions['slow'].T / opt.intervals * 1e3:.0f} ms slow, "
                    f"{motions['fast'].T / opt.intervals * 1e3:.0f} ms fast)"
                )
                r["nlp_size"] = {"variables": ctl.walk.n_w, "constraints": ctl.walk.n_g}
                res["controllers"][name] = r
        except Exception as exc:
            traceback.print_exc()
            res["controllers"][name] = {"error": f"{type(exc).__name__}: {exc}"}
    # ratios
    ratios: dict = {}
    g = res["controllers"].get("graph")
    if g and "error" not in g:
        base_u = g["control_update_us"]["median"]
        base_d = g["decision_us"]["median"]
        base_c = g["compute_per_s_ms"]
        for name, r in res["controllers"].items():
            if name == "graph" or "error" in r:
                continue
            cu = r["control_update_us"]["median"]
            du = r["decision_us"]["median"]
            ratios[f"ratio_vs_{name}"] = cu / base_u if cu and base_u else None
            ratios[f"decision_ratio_vs_{name}"] = du / base_d if du and base_d else None
            ratios[f"compute_ratio_vs_{name}"] = r["compute_per_s_ms"] / base_c if base_c else None
    else:
        notes.append("GraphController not run: no ratios")
    res["ratios"] = ratios
    notes.append(
        f"GraphController and online DP: law {args.law!r} at 1 kHz (zero-order hold), the rate "
        "every controller runs at here."
    )
    notes.append(
        "NMPC control update = one warm-started IPOPT solve (made every `period` s; the plan is "
        "played back in between); GraphController control update = one call at 1 kHz (cubic + "
        "RNEA, law 'qp'/'mpc' with the contact QP when a limit is hit; a decision = table "
        "look-up + new cubic, law 'mpc' also the measured-state checks and re-plans)."
    )
    args.out.mkdir(parents=True, exist_ok=True)
    stem = "realtime_mujoco" if args.plant == "mujoco" else "realtime"
    atomic_write_text(args.out / f"{stem}.json", json.dumps(res, indent=1, default=str) + "\n")
    md = markdown(res)
    atomic_write_text(args.out / f"{stem}.md", md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
