"""Write configs/paper_refined.toml: the paper's graph plus least-effort chains of waypoints.

The paper's graph (configs/paper.toml) has one cubic per edge.  This tool adds, as extra
waypoints (:func:`gbmpc.gait.chain.least_effort_chain`, each under its gait's design limits):

* each gait's half cycle a → b → c with two waypoints inside a → b and one inside b → c
  (b itself free), and its mirror (mode R);
* the start: the stand-still waypoint → slow b → slow c, with three inside the first edge
  and one inside the second;
* the stop: slow a → the stand-still waypoint over the time of the paper graph's stop edge,
  with three inside.

and counts the walking motions' DP horizon in steps (``horizon = "steps"``: a step of more,
cheaper edges is not penalised for using up the horizon).  Deterministic: the same inputs give
the same file.

    .venv/bin/python tools/refine_paper_graph.py                    # configs/paper_refined.toml
    .venv/bin/python tools/refine_paper_graph.py --out /tmp/r.toml
    .venv/bin/python tools/refine_paper_graph.py --gaits slow --out /tmp/s.toml  # no fast chain
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]

#: (motion, splits per edge of a -> b -> c) of the gait chains.
GAIT_SPLITS = (("slow", (2, 1)), ("fast", (2, 1)))
START_SPLITS = (3, 1)
STOP_SPLITS = (3,)


def _fmt(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def chains(base_config: Path, log=print, gaits=("slow", "fast")) -> tuple[list[dict], list[float]]:
    """The chains' waypoints (tables of ``extra_waypoints``) and their edge times."""
    import numpy as np

    from gbmpc.gait import Gait, GaitDesign, least_effort_chain
    from gbmpc.graph import GraphSpec, build_graph
    from gbmpc.model import Biped, BipedParams, mirror

    spec = GraphSpec.from_toml(base_config)
    biped = Biped(BipedParams(**spec.robot)) if spec.robot else Biped()
    graph = build_graph(spec, biped)
    names = list(graph.names)
    motions = {m.name: m for m in spec.motions}
    gait_files = {n: Gait.from_json(spec.gait_path(motions[n])) for n in ("slow", "fast")}
    x = {n: graph.states[names.index(n)] for n in names}
    wps, times = [], set()

    def add(name, ch, both_modes):
        log(
            f"  {name:6s} {ch.cost_start:8.1f} -> {ch.cost:8.1f} (N m)^2 s, "
            f"{len(ch.states)} waypoints, margin {ch.margin:.3g}, {ch.iterations} it"
        )
        times.update(float(h) for h in ch.durations)
        for s in ch.states:
            wps.append({"q": s[:5], "qd": s[5:], "mode": "L"})
            if both_modes:
                m = mirror(s)
                wps.append({"q": m[:5], "qd": m[5:], "mode": "R"})

    for motion, splits in GAIT_SPLITS:
        if motion not in gaits:
            continue
        g = gait_files[motion]
        lim = GaitDesign.from_dict(g.design).limits()
        path = np.array([x[f"{motion}.{k}"] for k in "abc"])
        ch = least_effort_chain(biped, path, [g.T1, g.T - g.T1], splits, lim, phase=(0.0, 1.0))
        add(motion, ch, True)

    slow = gait_files["slow"]
    lim = GaitDesign.from_dict(slow.design).limits()
    stand = x["stand.a"]
    # start: the swing foot is already lifted at rest, so the clearance applies from the start
    path = np.array([stand, x["slow.b"], x["slow.c"]])
    ch = least_effort_chain(
        biped,
        path,
        [slow.T1, slow.T - slow.T1],
        START_SPLITS,
        lim,
        phase=(lim.clearance_window[0], 1.0),
    )
    add("start", ch, False)
    # stop: the stand subgraph's edge from slow a (it ends at rest with the foot in the air)
    e = int(graph.subgraphs["stand"].first_edge[names.index("slow.a")])
    if names[int(graph.edges.dst[e])] != "stand.a":
        raise SystemExit("the paper graph's stand subgraph does not stop from slow a in one edge")
    h = float(graph.edges.h[e])
    path = np.array([x["slow.a"], stand])
    ch = least_effort_chain(
        biped, path, [h], STOP_SPLITS, lim, phase=(0.0, lim.clearance_window[1])
    )
    add("stop", ch, False)
    merged = []  # the knot differences repeat to rounding: one time each (1e-9 s)
    for t in sorted(times):
        if not merged or t - merged[-1] > 1e-9:
            merged.append(t)
    return wps, merged


def render(base_config: Path, wps, times, out: Path) -> str:
    """The refined config: the base config's motions, walking horizons in steps, the chains."""
    from gbmpc.fileio import sha256_file
    from gbmpc.graph import GraphSpec

    spec = GraphSpec.from_toml(base_config)
    here = out.resolve().parent
    sources = [Path(base_config)] + [Path(spec.gait_path(m)) for m in spec.motions if m.gait]
    lines = [
        "# The paper's graph (configs/paper.toml) plus least-effort chains of waypoints",
        "# (gbmpc.gait.chain): each gait's half cycle with three more waypoints, the start",
        "# stand -> slow and the stop slow -> stand; the walking motions count their DP horizon",
        "# in steps.  GENERATED by tools/refine_paper_graph.py: do not edit by hand.",
        *(
            f"# source {Path(os.path.relpath(p.resolve(), here)).as_posix()} sha256 "
            f"{sha256_file(p)}"
            for p in sources
        ),
        f"N = {spec.N}",
        f'profile = "{spec.profile}"',
        f'cost = "{spec.cost}"',
        f"mu = {spec.mu!r}",
        f"stand_still_h = {spec.stand_still_h!r}",
        f"extra_times = {_fmt(times)}",
    ]
    for m in spec.motions:
        rel = Path(os.path.relpath(spec.gait_path(m), here)).as_posix()
        lines += ["", "[[motions]]", f'name = "{m.name}"', f"gamma = {m.gamma!r}"]
        lines.append(f'gait = "{rel}"')
        if m.name != "stand":
            lines.append('horizon = "steps"')
    for w in wps:
        lines += [
            "",
            "[[extra_waypoints]]",
            f"q = {_fmt(w['q'])}",
            f"qd = {_fmt(w['qd'])}",
            f'mode = "{w["mode"]}"',
        ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.toml"))
    ap.add_argument("--out", default=str(ROOT / "configs" / "paper_refined.toml"))
    ap.add_argument(
        "--gaits", default="slow,fast", help="gaits whose half cycle is chained (slow,fast)"
    )
    args = ap.parse_args(argv)
    from gbmpc.fileio import atomic_write_bytes

    t0 = time.perf_counter()
    print(f"least-effort chains of {args.config}:")
    gaits = tuple(g.strip() for g in args.gaits.split(",") if g.strip())
    bad = sorted(set(gaits) - {m for m, _ in GAIT_SPLITS})
    if bad:
        ap.error(f"--gaits: unknown {bad} (allowed: slow, fast)")
    wps, times = chains(Path(args.config), gaits=gaits)
    text = render(Path(args.config), wps, times, Path(args.out))
    atomic_write_bytes(Path(args.out), text.encode())
    print(
        f"wrote {args.out} ({len(wps)} waypoints, {len(times)} times) in "
        f"{time.perf_counter() - t0:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
