"""Regenerate the paper's gaits (gaits/*.json): gamma = 6000 (slow) and 12000 (fast).

For each profile: optimise slow and fast from the built-in guess (multi-start Nelder-Mead,
restarts, SLSQP), then continuation (each warm-started from the other's gait, the better kept),
then the library consistency check with repair.  Also writes the stand-still waypoint
(the posture of :func:`gbmpc.gait.rest_posture`; ``--stand upright``: the one shipped before).

    .venv/bin/python tools/optimize_paper_gaits.py                  # both profiles
    .venv/bin/python tools/optimize_paper_gaits.py --profile physical
    .venv/bin/python tools/optimize_paper_gaits.py --gamma 8000 --out /tmp/g.json
    .venv/bin/python tools/optimize_paper_gaits.py --stand-only     # gaits/stand.json
    .venv/bin/python tools/optimize_paper_gaits.py --stand-only --stand upright --out-dir D
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]


def _bar(total, desc):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="eval", smoothing=0.05, dynamic_ncols=True)


def _budget(design):
    starts = design.starts
    return starts * (design.restarts + 1) * (design.maxfev + 1) + 4000


def run_one(biped, design, desc, initial=None, strict=True, include_guess=True):
    from gbmpc.gait import optimize_gait

    bar = _bar(_budget(design), desc)
    try:
        g = optimize_gait(
            biped,
            design,
            initial=initial,
            progress=bar.update,
            strict=strict,
            include_guess=include_guess,
        )
    finally:
        bar.close()
    return g


def summarise(name, g):
    m = g.metrics
    o = m.get("optimiser", {})
    return (
        f"{name:12s} gamma={g.gamma:7.0f} T1={g.T1:.3f} T={g.T:.3f} v={m['speed']:.3f} "
        f"s={m['step_length']:.3f} Jex={m['J_cycle_exact']:.1f} Jmid={m['J_cycle_midpoint']:.1f} "
        f"feasible={m['feasible']} active={m['active_constraints']} "
        f"wall={o.get('wall_time', float('nan')):.0f}s"
    )


def optimise_profile(biped, profile, outdir, continuation=True, warm_dir=None):
    from gbmpc.gait import Gait, GaitDesign, consistency_check, cycle_cost

    suffix = "" if profile == "physical" else "_paper"
    strict = profile == "physical"
    designs = {
        name: GaitDesign.from_toml(ROOT / "configs" / f"gait_{name}{suffix}.toml")
        for name in ("slow", "fast")
    }
    gaits, walls = {}, {}
    for name, d in designs.items():
        t0 = time.perf_counter()
        warm = None
        if warm_dir is not None and (Path(warm_dir) / f"{name}{suffix}.json").exists():
            # warm start (continuation) from a previous gait: extra starts, guess kept
            warm = Gait.from_json(str(Path(warm_dir) / f"{name}{suffix}.json"))
        gaits[name] = run_one(biped, d, f"{profile}:{name}", initial=warm, strict=strict)
        walls[name] = time.perf_counter() - t0
        print(summarise(name, gaits[name]), flush=True)
    if continuation:
        # continuation in gamma: a ladder from each gait to the other's gamma
        ladders = {
            "fast": ("slow", (8000.0, 10000.0, 12000.0)),
            "slow": ("fast", (10000.0, 8000.0, 6000.0)),
        }
        for name, (other, steps) in ladders.items():
            g = gaits[other]
            t0 = time.perf_counter()
            for gm in steps:
                last = gm == steps[-1]
                d = replace(designs[name], gamma=gm, starts=1)
                if not last:
                    d = replace(d, restarts=1, maxfev=3000)
                try:
                    g = run_one(
                        biped,
                        d,
                        f"{profile}:{other}->{gm:g}",
                        initial=g,
                        strict=strict,
                        include_guess=False,
                    )
                except RuntimeError as exc:
                    print(f"continuation {other} -> {gm:g} failed: {exc}")
                    g = None
                    break
            walls[name] += time.perf_counter() - t0
            if g is None:
                continue
            own = cycle_cost(biped, gaits[name], gaits[name].gamma)
            new = cycle_cost(biped, g, gaits[name].gamma)
            ok = g.metrics["feasible"] or not gaits[name].metrics["feasible"]
            print(
                f"continuation {other} -> {name}: J {own:.2f} -> {new:.2f} "
                f"(feasible {g.metrics['feasible']})",
                flush=True,
            )
            if new < own and ok:
                g.metrics["continuation_from"] = other
                gaits[name] = g
    rep = consistency_check(biped, [gaits["slow"], gaits["fast"]], repair=True, strict=strict)
    gaits["slow"], gaits["fast"] = rep.gaits
    print(f"consistency ({profile}): ok={rep.ok} table=\n{rep.table}\nrepairs={rep.repairs}")
    for name, g in gaits.items():
        g.metrics["consistency_ok"] = bool(rep.ok)
        g.metrics["wall_time_total"] = walls[name]
        path = outdir / f"{name}{suffix}.json"
        g.to_json(path)
        print("wrote", path, "|", summarise(name, g), flush=True)
    return gaits


def sweep(biped, out, gammas=(2000, 4000, 6000, 8000, 10000, 12000, 14000, 16000, 18000, 20000)):
    """Speed, step length and cost of transport against gamma (physical profile)."""
    import json

    from gbmpc.gait import Gait, GaitDesign

    base = GaitDesign.from_toml(ROOT / "configs" / "gait_slow.toml")
    warm = [Gait.from_json(str(ROOT / "gaits" / f"{n}.json")) for n in ("slow", "fast")]
    rows = []
    for gm in gammas:
        d = replace(base, gamma=float(gm), starts=1, restarts=1, maxfev=3000)
        best = None
        for w in warm:
            try:
                g = run_one(biped, d, f"sweep {gm}", initial=w)
            except RuntimeError as exc:
                print(f"gamma {gm}: {exc}")
                continue
            if best is None or g.J_cycle < best.J_cycle:
                best = g
        if best is None:
            continue
        warm = [best, warm[-1]]
        m = best.metrics
        rows.append(
            dict(
                gamma=float(gm),
                speed=m["speed"],
                step_length=m["step_length"],
                T=best.T,
                T1=best.T1,
                cost_of_transport=m["cost_of_transport"],
                J_cycle_exact=m["J_cycle_exact"],
                J_cycle_midpoint=m["J_cycle_midpoint"],
                active_constraints=m["active_constraints"],
            )
        )
        print(summarise(f"sweep {gm}", best), flush=True)
        out.write_text(json.dumps({"schema": "gbmpc.gait-sweep/1", "rows": rows}, indent=1))
    return 0


def refresh(biped, outdir):
    """Recompute the metrics of every walking gait in ``outdir``, keeping optimiser records."""
    from gbmpc.gait import Gait, evaluate_gait

    keep = ("optimiser", "continuation_from", "consistency_ok", "wall_time_total")
    for path in sorted(outdir.glob("*.json")):
        try:
            g = Gait.from_json(str(path))
        except (ValueError, KeyError):
            continue
        if g.kind != "walk":
            continue
        kept = {k: g.metrics[k] for k in keep if k in g.metrics}
        g.metrics = {}
        evaluate_gait(biped, g)
        g.metrics.update(kept)
        g.to_json(path)
        print("refreshed", path, "|", summarise(path.stem, g))
    return 0


def figures(biped, gaitdir, outdir):
    """The gamma-sweep figure and the Fig. 4 analogue (waypoints on the ankle-to-ankle vector)."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from gbmpc.gait import Gait

    outdir.mkdir(parents=True, exist_ok=True)
    sw = gaitdir / "sweep_physical.json"
    if sw.exists():
        rows = json.loads(sw.read_text())["rows"]
        gm = [r["gamma"] for r in rows]
        fig, ax = plt.subplots(1, 3, figsize=(12, 3.4))
        for a, key, lab in zip(
            ax,
            ("speed", "step_length", "cost_of_transport"),
            ("speed [m/s]", "step length [m]", "mech. cost of transport"),
            strict=True,
        ):
            a.plot(gm, [r[key] for r in rows], "o-")
            a.set_xlabel("gamma")
            a.set_ylabel(lab)
            a.grid(alpha=0.3)
        fig.suptitle("Physical-profile optimal gaits against gamma")
        fig.tight_layout()
        fig.savefig(outdir / "gamma_sweep.png", dpi=120)
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, mk in (("stand", "*"), ("slow", "o"), ("fast", "s")):
        path = gaitdir / f"{name}.json"
        if not path.exists():
            continue
        g = Gait.from_json(str(path))
        pts = []
        for k, w in g.waypoints.items():
            p_l, p_r = biped.ankle_positions(w.q)
            d = p_r - p_l
            pts.append(d)
            ax.annotate(f"{name}.{k}", d, fontsize=7)
        pts = np.array(pts)
        ax.plot(pts[:, 0], pts[:, 1], mk, label=name)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("x of p_r - p_l [m]")
    ax.set_ylabel("y of p_r - p_l [m]")
    ax.legend()
    ax.set_title("Waypoints on p_r - p_l (Fig. 4 analogue)")
    fig.tight_layout()
    fig.savefig(outdir / "fig4_waypoints.png", dpi=120)
    plt.close(fig)
    return 0


def stand(biped, posture: str):
    """The stand-still gait: ``"least-effort"`` (the shipped one, :func:`gbmpc.gait.rest_posture`:
    swing foot 5 cm up and 10 cm behind, 152 (N m)²/s) or ``"upright"`` (swing foot 5 cm up
    beside the stance foot, 660 (N m)²/s; shipped before)."""
    from gbmpc.gait import rest_posture, stand_still

    return stand_still(biped, posture=rest_posture(biped) if posture == "least-effort" else None)


def main(argv=None) -> int:
    from gbmpc.gait import GaitDesign
    from gbmpc.model import Biped

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--profile", choices=("physical", "paper", "both"), default="both")
    ap.add_argument("--out-dir", default=str(ROOT / "gaits"))
    ap.add_argument("--no-continuation", action="store_true")
    ap.add_argument("--gamma", type=float, help="optimise a single gait at this gamma")
    ap.add_argument(
        "--speed", type=float, help="a single gait designed for this speed (gbmpc.gait.speed)"
    )
    ap.add_argument("--config", help="TOML design for --gamma/--speed")
    ap.add_argument("--out", help="output JSON for --gamma/--speed")
    ap.add_argument(
        "--sweep",
        action="store_true",
        help="gamma sweep 2000..20000 (continuation from gaits/slow.json)",
    )
    ap.add_argument(
        "--refresh",
        action="store_true",
        help="recompute the metrics of the gaits in --out-dir (no optimisation)",
    )
    ap.add_argument("--figures", help="write the sweep and Fig. 4 figures to this folder")
    ap.add_argument(
        "--warm-from",
        help="also start each gait from <dir>/<name>.json (e.g. gaits/): continuation",
    )
    ap.add_argument("--stand-only", action="store_true", help="write only <out-dir>/stand.json")
    ap.add_argument(
        "--stand",
        choices=("upright", "least-effort"),
        default="least-effort",
        help="stand-still posture: gait.rest_posture (shipped) or upright, swing foot beside",
    )
    a = ap.parse_args(argv)
    biped = Biped()
    if a.stand_only:
        outdir = Path(a.out_dir)
        outdir.mkdir(parents=True, exist_ok=True)
        stand(biped, a.stand).to_json(outdir / "stand.json")
        return 0
    if a.figures:
        return figures(biped, Path(a.out_dir), Path(a.figures))
    if a.refresh:
        return refresh(biped, Path(a.out_dir))
    if a.sweep:
        return sweep(biped, Path(a.out or ROOT / "gaits" / "sweep_physical.json"))
    if a.gamma is not None or a.speed is not None:
        from gbmpc.gait import gait_for_speed

        d = GaitDesign.from_toml(a.config) if a.config else GaitDesign()
        if a.profile != "both":
            d = replace(d, profile=a.profile, cost=None)
        if a.speed is not None:
            # the speed family's design (gbmpc.gait.speed_base) unless a config is given
            g = gait_for_speed(biped, a.speed, d if a.config else None)
        else:
            g = run_one(biped, replace(d, gamma=a.gamma), f"gamma={a.gamma:g}")
        print(summarise("gait", g))
        if a.out:
            g.to_json(a.out)
        return 0
    outdir = Path(a.out_dir)
    outdir.mkdir(parents=True, exist_ok=True)
    profiles = ("physical", "paper") if a.profile == "both" else (a.profile,)
    for p in profiles:
        optimise_profile(biped, p, outdir, continuation=not a.no_continuation, warm_dir=a.warm_from)
    stand(biped, a.stand).to_json(outdir / "stand.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
