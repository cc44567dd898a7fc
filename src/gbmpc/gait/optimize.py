"""Multi-start Nelder-Mead + SLSQP, evaluation of a gait, consistency, speed targeting."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import minimize

from gbmpc import constraints as cons
from gbmpc.gait.design import GaitDesign, InfeasibleGaitError
from gbmpc.gait.problem import CycleProblem, _swing_velocity
from gbmpc.gait.result import NZ, Gait, Waypoint
from gbmpc.model import mirror

__all__ = [
    "optimize_gait",
    "gait_from_z",
    "evaluate_gait",
    "cycle_cost",
    "ConsistencyReport",
    "consistency_check",
]


def _nelder_mead(problem, z0, maxfev, scale, rng=None):
    n = len(z0)
    sim = np.empty((n + 1, n))
    sim[0] = z0
    for i in range(n):
        sim[i + 1] = z0
        sim[i + 1, i] += scale[i] * (1 if rng is None else rng.choice([-1.0, 1.0]))
    r = minimize(
        problem.penalised,
        z0,
        method="Nelder-Mead",
        options={
            "maxfev": maxfev,
            "initial_simplex": sim,
            "xatol": 1e-7,
            "fatol": 1e-7,
            "adaptive": True,
        },
    )
    return r


def _slsqp(problem, z0, design):
    """SLSQP on the fixed grid, in scaled variables, Jacobian by batched forward differences.

    Variables ``y = (z - z0) / scale``; objective ``J / J_scale``; constraints are the scaled
    channels minus ``design.safety``.
    """
    key = problem.objective_key()
    scale = problem.simplex_scale()
    z0 = np.asarray(z0, dtype=float)
    J0 = float(problem.evaluate(z0)[key][0])
    jscale = max(abs(J0), 100.0)
    eps = 1e-6
    cache: dict = {}

    def both(y):
        k = y.tobytes()
        if k not in cache:
            z = z0 + y * scale
            Zs = np.vstack([z, z + np.diag(eps * scale)])
            r = problem.evaluate(Zs)
            J, C, S = r[key] / jscale, r["C"] - design.safety, r["S"]
            cache.clear()
            cache[k] = (
                J[0],
                C[0],
                (J[1:] - J[0]) / eps,
                ((C[1:] - C[0]) / eps).T,
                S[:1],
                ((S[1:] - S[0]) / eps)[None, :],
            )
        return cache[k]

    cons_ = [{"type": "ineq", "fun": lambda y: both(y)[1], "jac": lambda y: both(y)[3]}]
    if design.speed is not None:
        cons_.append({"type": "eq", "fun": lambda y: both(y)[4], "jac": lambda y: both(y)[5]})
    r = minimize(
        lambda y: both(y)[0],
        np.zeros_like(z0),
        jac=lambda y: both(y)[2],
        method="SLSQP",
        constraints=cons_,
        options={"maxiter": design.slsqp_maxiter, "ftol": design.slsqp_ftol},
    )
    r.x = z0 + r.x * scale
    return r


def _score(problem, z):
    """(objective, worst scaled constraint) at z (the speed residual counts as a constraint)."""
    r = problem.evaluate(z)
    cmin = float(np.min(r["C"][0]))
    d = problem.design
    if d.speed is not None:
        cmin = min(cmin, d.speed_tol / 1e-3 - abs(float(r["S"][0])))
    return float(r[problem.objective_key()][0]), cmin


def optimize_gait(
    biped,
    design: GaitDesign | None = None,
    initial=None,
    progress=None,
    strict: bool = True,
    include_guess: bool = True,
) -> Gait:
    """Optimise the gait cycle of III-D for ``design`` (multi-start NM, then SLSQP).

    Parameters
    ----------
    biped : Biped
    design : GaitDesign
    initial : Gait or array (21,) or list of them, optional
        Warm starts (continuation); the built-in guess is always one of the starts.
    progress : callable(int) or None
        Called with the number of new evaluations (e.g. a tqdm ``update``).
    strict : bool
        Raise :class:`InfeasibleGaitError` when the best gait violates a constraint.
    include_guess : bool
        Also start from the built-in guess when warm starts are given (default True); the
        perturbed starts are drawn around the last start.

    Returns
    -------
    Gait
    """
    design = design or GaitDesign()
    prob = CycleProblem(biped, design)
    prob.callback = progress
    rng = np.random.default_rng(design.seed)
    scale = prob.simplex_scale()
    starts = [("guess", prob.guess())]
    inits = [] if initial is None else (initial if isinstance(initial, list) else [initial])
    for k, g in enumerate(inits):
        zz = g.z(biped) if isinstance(g, Gait) else np.asarray(g, dtype=float)
        starts.insert(0, (f"warm{k}", zz))
    if inits and not include_guess:
        starts = starts[:-1]
    base = starts[-1][1]
    for k in range(len(starts), design.starts + (len(inits) if include_guess else 0)):
        zz = base + rng.normal(size=NZ) * scale * 0.5
        zz[19] = np.clip(zz[19], *design.T1_bounds)
        zz[20] = max(zz[20], zz[19] + design.h_min)
        starts.append((f"random{k}", zz))
    history = []
    t_start = time.perf_counter()
    best = None
    for name, z0 in starts:
        z = np.asarray(z0, dtype=float)
        for rr in range(design.restarts + 1):
            t0 = time.perf_counter()
            nf0 = prob.nfev
            r = _nelder_mead(
                prob, z, design.maxfev, scale * (1.0 if rr == 0 else 0.5), rng if rr else None
            )
            z = r.x
            J, cmin = _score(prob, z)
            history.append(
                dict(
                    start=name,
                    stage=f"nelder-mead{rr}",
                    nfev=prob.nfev - nf0,
                    penalised=float(r.fun),
                    J=J,
                    min_constraint=cmin,
                    time=time.perf_counter() - t0,
                    message=str(r.message),
                )
            )
            if best is None or r.fun < best[0]:
                best = (float(r.fun), z.copy(), name)
    nm_time = time.perf_counter() - t_start
    z_nm = best[1]
    J_nm, c_nm = _score(prob, z_nm)
    refined_ok = None
    cands = [(J_nm, c_nm, z_nm, "nelder-mead")]
    if design.refine:
        t0 = time.perf_counter()
        nf0 = prob.nfev
        r = _slsqp(prob, z_nm, design)
        J_sq, c_sq = _score(prob, r.x)
        refined_ok = bool(r.success)
        history.append(
            dict(
                start=best[2],
                stage="slsqp",
                nfev=prob.nfev - nf0,
                J=J_sq,
                min_constraint=c_sq,
                time=time.perf_counter() - t0,
                success=bool(r.success),
                message=str(r.message),
                nit=int(r.nit),
            )
        )
        cands.append((J_sq, c_sq, r.x, "slsqp"))
    # best objective among the candidates feasible on the grid, then by the dense re-check
    cands.sort(key=lambda c: (c[1] < 0.0, c[0]))
    gait = None
    chosen = cands[0][3]
    tried = []
    for _J, _c, z_c, stage in cands:
        chosen = stage
        gait = gait_from_z(biped, z_c, design)
        evaluate_gait(biped, gait, design)
        tried.append((gait, stage))
        if gait.metrics["feasible"]:
            break
        if stage != "slsqp":
            continue
        # violated between the grid samples: tighten the safety margin and refine again
        safety, z_t = design.safety, z_c
        for k in range(3):
            worst = min(gait.metrics["margins_scaled"].values())
            safety = safety + 2.0 * max(-worst, 0.01)
            t0 = time.perf_counter()
            nf0 = prob.nfev
            r = _slsqp(prob, z_t, replace(design, safety=safety))
            z_t = r.x
            J_t, c_t = _score(prob, z_t)
            history.append(
                dict(
                    start=best[2],
                    stage=f"slsqp-tightened{k}",
                    nfev=prob.nfev - nf0,
                    J=J_t,
                    min_constraint=c_t,
                    safety=safety,
                    time=time.perf_counter() - t0,
                    success=bool(r.success),
                    message=str(r.message),
                    nit=int(r.nit),
                )
            )
            gait = gait_from_z(biped, z_t, design)
            evaluate_gait(biped, gait, design)
            if gait.metrics["feasible"]:
                break
        if gait.metrics["feasible"]:
            chosen = "slsqp-tightened"
            refined_ok = bool(r.success)
            break
    if not gait.metrics["feasible"]:
        # nothing passes the dense re-check: report the best-ranked candidate (grid feasible
        # first, then the objective); strict mode raises below
        gait, chosen = tried[0]
    wall = time.perf_counter() - t_start
    gait.history = history
    m = gait.metrics
    m.update(
        optimiser=dict(
            chosen=chosen,
            J_nelder_mead=J_nm,
            J_refined=_objective_value(gait, design)
            if chosen.startswith("slsqp")
            else (history[-1]["J"] if design.refine else None),
            refined_success=refined_ok,
            refined_not_worse=bool(
                not design.refine
                or (
                    chosen.startswith("slsqp")
                    and _objective_value(gait, design) <= J_nm + 1e-9 * abs(J_nm)
                )
                or c_nm < 0.0
                or not chosen.startswith("slsqp")
            ),
            nelder_mead_grid_feasible=bool(c_nm >= 0.0),
            nfev=prob.nfev,
            wall_time=wall,
            nelder_mead_time=nm_time,
            evals_per_second=prob.nfev / max(prob.eval_time, 1e-9),
            starts=len(starts),
            restarts=design.restarts,
            maxfev=design.maxfev,
        )
    )
    if strict and not m["feasible"]:
        bad = {k: v for k, v in m["margins_scaled"].items() if v < -1e-6}
        what = f"gamma = {design.gamma:g}"
        if design.speed is not None:
            what = f"speed = {design.speed:g} m/s"
        exc = InfeasibleGaitError(
            f"no feasible gait found for {what} ({design.profile} profile): "
            f"violated constraints (scaled margins) {bad}"
        )
        exc.violated = bad
        exc.gait = gait
        raise exc
    return gait


def _objective_value(gait: Gait, design: GaitDesign) -> float:
    """The optimised objective of ``gait``: J_cycle, or effort per distance (speed design)."""
    if design.speed is not None:
        return float(gait.metrics["effort_per_distance_" + design.objective])
    return float(gait.metrics["J_cycle_" + design.objective])


def gait_from_z(biped, z, design: GaitDesign) -> Gait:
    """Build the six waypoints (mirror relations and impacts) from a decision vector."""
    prob = CycleProblem(biped, design)
    w = prob.waypoints(np.asarray(z, dtype=float)[None])
    xa, xb, xc = w["xa"][0], w["xb"][0], w["xc"][0]
    res = biped.impact(xc[:5], xc[5:], "LR")
    xd = np.concatenate([xc[:5], res.qd_plus])
    wp = {
        "a": Waypoint(xa[:5].copy(), xa[5:].copy(), "L"),
        "b": Waypoint(xb[:5].copy(), xb[5:].copy(), "L"),
        "c": Waypoint(xc[:5].copy(), xc[5:].copy(), "L"),
        "d": Waypoint(xd[:5].copy(), xd[5:].copy(), "R"),
        "e": Waypoint(mirror(xb[:5]), mirror(xb[5:]), "R"),
        "f": Waypoint(mirror(xc[:5]), mirror(xc[5:]), "R"),
    }
    return Gait(
        gamma=float(design.gamma),
        profile=design.profile,
        cost=design.objective,
        T1=float(w["T1"][0]),
        T=float(w["T"][0]),
        waypoints=wp,
        design=design.to_dict(),
    )


def _design_of(gait: Gait, design: GaitDesign | None) -> GaitDesign:
    if design is not None:
        return design
    if gait.design is not None:
        return GaitDesign.from_dict(gait.design)
    return GaitDesign(gamma=gait.gamma, profile=gait.profile, cost=gait.cost)


def evaluate_gait(biped, gait: Gait, design: GaitDesign | None = None, dense: int = 400) -> dict:
    """Recompute every metric and margin of a walking gait from its waypoints (in place).

    Margins come from :func:`gbmpc.constraints.dense_margins` (dense sampling with
    refinement of local minima), the costs from both transition costs.
    """
    design = _design_of(gait, design)
    limits = design.limits()
    prob = CycleProblem(biped, replace(design, grid=max(design.grid, 64)))
    z = gait.z(biped)
    r = prob.evaluate(z)
    w = r["w"]
    xa, xb, xc = w["xa"][0], w["xb"][0], w["xc"][0]
    T1, T = gait.T1, gait.T
    edges = [(xa, xb, T1, 0.0, T1 / T), (xb, xc, T - T1, T1 / T, 1.0)]
    margins = cons.dense_margins(biped, edges, limits, n=dense, refine=True)
    pscale = {
        nm: (s if s is not None else 0.01 * biped.total_mass * biped.params.gravity)
        for nm, s, _ in cons.PATH_CHANNELS
    }
    P = cons.point_channels(w["reach"], w["vland"], w["impulse"], w["lift"], limits)[0]
    pt_use = cons.active_mask(limits, cons.POINT_CHANNELS)
    scaled = {k: v[0] for k, v in margins.items()}
    for (nm, s, _), val, u in zip(cons.POINT_CHANNELS, P, pt_use, strict=True):
        if u:
            scaled[nm] = float(val)
            pscale[nm] = s
    margins_si = {k: v * pscale[k] for k, v in scaled.items()}
    # dense profiles for the metrics
    s = np.linspace(0.0, 1.0, dense)
    W = biped.total_mass * biped.params.gravity
    prof = {}
    for key, (x0, x1, h, _, _) in zip(("ab", "bc"), edges, strict=True):
        q, qd, v = cons.hermite(x0, x1, h, s)
        gr = biped.ground_reaction_batch(q, qd, v, "L")
        u = biped.inverse_dynamics_batch(q, qd, v, "L")
        pts = biped.points(q)
        prof[key] = dict(t=s * h, q=q, qd=qd, u=u, F=gr["force"], cop=gr["cop"], pts=pts)
    cat = {k: np.concatenate([prof["ab"][k], prof["bc"][k]]) for k in ("q", "qd", "u", "F", "cop")}
    tt = np.concatenate([prof["ab"]["t"], T1 + prof["bc"]["t"]])
    # mechanical power: hips and knees on their angles, stance ankle on alpha = -phi_shank_l
    q_, qd_, u_ = cat["q"], cat["qd"], cat["u"]
    alpha_d = qd_[:, 0] - qd_[:, 1] + qd_[:, 3]
    power = (
        np.abs(u_[:, 0] * qd_[:, 1])
        + np.abs(u_[:, 1] * qd_[:, 2])
        + np.abs(u_[:, 2] * qd_[:, 3])
        + np.abs(u_[:, 3] * qd_[:, 4])
        + np.abs(u_[:, 4] * alpha_d)
    )
    work = 0.0
    for key in ("ab", "bc"):
        n0 = 0 if key == "ab" else dense
        work += float(np.trapezoid(power[n0 : n0 + dense], prof[key]["t"]))
    F = cat["F"]
    with np.errstate(divide="ignore", invalid="ignore"):
        fr = np.abs(F[:, 0]) / F[:, 1]
    clear_win = []
    lo, hi = limits.clearance_window
    for key, ph0, ph1 in (("ab", 0.0, T1 / T), ("bc", T1 / T, 1.0)):
        ph = ph0 + (ph1 - ph0) * s
        m = (ph >= lo) & (ph <= hi)
        pts = prof[key]["pts"]
        y = np.minimum(pts["toe_r"][:, 1], pts["heel_r"][:, 1]) - pts["ankle_l"][:, 1]
        clear_win.append(y[m])
    clear_win = np.concatenate(clear_win)
    imp = w["impulse"][0]
    vl = _swing_velocity(biped, xc[:5], xc[5:])
    active_tol = 0.25  # scaled: 2.5 mm, 0.0025 rad, 1.7 N, 0.25 N m
    # J_cycle and mode invariance by the shared functions of gbmpc.cost / gbmpc.transition
    from gbmpc import cost as gcost
    from gbmpc import transition as tr

    xs = np.stack([xa, xb, xc])
    hs = np.array([T1, T - T1])
    Rm = np.diag(prob.R)
    c_ex, _, _ = gcost.edge_costs(biped, xs[:-1], xs[1:], hs, ["L", "L"], 0.0, "exact", R=Rm)
    c_mid, pr_e, _ = gcost.edge_costs(biped, xs[:-1], xs[1:], hs, ["L", "L"], 0.0, "midpoint", R=Rm)
    mi = tr.mode_invariance(biped, xs[:-1], xs[1:], hs, "L", pre_impact_end=[False, True])
    step = float(np.sum(pr_e))
    gm = float(gait.gamma)
    astep = abs(step)
    if design.speed is not None:
        # the speed equality as a margin (scaled: 1 = 1 mm/s), always active
        scaled["speed"] = float((design.speed_tol - abs(step / T - design.speed)) / 1e-3)
        margins_si["speed"] = scaled["speed"] * 1e-3
    feasible = all(v >= -1e-6 for v in scaled.values()) and bool(np.all(mi.ok))
    m = gait.metrics
    m.update(
        J_cycle_exact=float(np.sum(c_ex) - gm * step),
        J_cycle_midpoint=float(np.sum(c_mid) - gm * step),
        transition_cost_exact=[float(x) for x in c_ex],
        transition_cost_midpoint=[float(x) for x in c_mid],
        exact_over_midpoint=float(np.sum(c_ex) / np.sum(c_mid)),
        mode_invariance_certified=bool(np.all(mi.ok)),
        mode_invariance_min_height=[float(x) for x in mi.min_height],
        progress=step,
        speed=step / T,
        step_length=step,
        step_period=T,
        cadence=1.0 / T,
        torque_cost_per_m=float(r["exact"][0].sum() / astep) if astep > 0 else None,
        effort_per_distance_exact=float(np.sum(c_ex) / astep) if astep > 0 else None,
        effort_per_distance_midpoint=float(np.sum(c_mid) / astep) if astep > 0 else None,
        cost_of_transport=work / (W * astep) if astep > 0 else None,
        froude=float((step / T) ** 2 / (biped.params.gravity * biped.params.leg_length)),
        target_speed=design.speed,
        peak_torques=[float(x) for x in np.max(np.abs(u_), axis=0)],
        min_normal_force=float(F[:, 1].min()),
        min_normal_fraction=float(F[:, 1].min() / W),
        cop_range=[float(np.nanmin(cat["cop"])), float(np.nanmax(cat["cop"]))],
        max_friction_ratio=float(np.nanmax(np.where(F[:, 1] > 0, fr, np.inf))),
        min_swing_clearance=float(clear_win.min()) if clear_win.size else None,
        hip_height_min=float(
            -np.max(
                np.concatenate(
                    [prof["ab"]["pts"]["ankle_l"][:, 1], prof["bc"]["pts"]["ankle_l"][:, 1]]
                )
            )
        ),
        impact_impulse=[float(imp[0]), float(imp[1])],
        landing_velocity=[float(vl[0]), float(vl[1])],
        lift_velocity=float(w["lift"][0]),
        margins=margins_si,
        margins_scaled=scaled,
        margin_times={k: [v[1], v[2]] for k, v in margins.items()},
        active_constraints=sorted(k for k, v in scaled.items() if v < active_tol and k != "speed"),
        feasible=bool(feasible),
        max_abs_joint_angle=float(np.max(np.abs(q_))),
        duration=float(tt[-1]),
    )
    return m


def cycle_cost(biped, gait: Gait, gamma: float, cost: str | None = None) -> float:
    """J_cycle (17) of ``gait`` under another speed weight ``gamma`` (and cost)."""
    cost = cost or gait.cost
    key = "transition_cost_exact" if cost == "exact" else "transition_cost_midpoint"
    if key not in gait.metrics or "progress" not in gait.metrics:
        evaluate_gait(biped, gait)
    return float(sum(gait.metrics[key]) - gamma * gait.metrics["progress"])


@dataclass
class ConsistencyReport:
    """Result of :func:`consistency_check`."""

    ok: bool
    table: np.ndarray  # table[i, j] = J_cycle(g_j; gamma_i)
    violations: list  # (i, j, J_ii - J_ij)
    repairs: list = field(default_factory=list)
    gaits: list = field(default_factory=list)


def _relabel(biped, g: Gait, design: GaitDesign) -> Gait:
    """A copy of ``g`` as a gait of ``design`` (its gamma), with re-evaluated metrics."""
    out = Gait(
        gamma=float(design.gamma),
        profile=design.profile,
        cost=design.objective,
        T1=g.T1,
        T=g.T,
        waypoints={k: Waypoint(w.q.copy(), w.qd.copy(), w.mode) for k, w in g.waypoints.items()},
        history=list(g.history),
        kind=g.kind,
        design=design.to_dict(),
    )
    evaluate_gait(biped, out, design)
    if "optimiser" in g.metrics:
        out.metrics["optimiser"] = g.metrics["optimiser"]
    return out


def consistency_check(
    biped,
    gaits,
    repair: bool = False,
    tol: float = 1e-6,
    max_rounds: int = 3,
    progress=None,
    strict: bool = True,
    reoptimize: bool = True,
) -> ConsistencyReport:
    """Each gait must be at least as good under its own gamma as every other gait.

    J_cycle(g_i; gamma_i) <= J_cycle(g_j; gamma_i) for all i, j of the same profile and cost.
    With ``repair``, a violating g_i is replaced by the better of g_j itself (relabelled
    with gamma_i) and g_i re-optimised from g_j (continuation in gamma; skipped if not
    ``reoptimize``), until the check holds or ``max_rounds`` is reached.
    """
    gaits = list(gaits)
    repairs = []
    for _ in range(max_rounds + 1):
        n = len(gaits)
        tab = np.full((n, n), np.nan)
        for i, gi in enumerate(gaits):
            for j, gj in enumerate(gaits):
                if gi.profile == gj.profile and gi.kind == gj.kind == "walk":
                    tab[i, j] = cycle_cost(biped, gj, gi.gamma, gi.cost)
        viol = [
            (i, j, float(tab[i, i] - tab[i, j]))
            for i in range(n)
            for j in range(n)
            if np.isfinite(tab[i, j]) and tab[i, i] > tab[i, j] + tol
        ]
        if not viol or not repair:
            return ConsistencyReport(
                ok=not viol, table=tab, violations=viol, repairs=repairs, gaits=gaits
            )
        for i in sorted({v[0] for v in viol}):
            j = int(np.nanargmin(tab[i]))
            d = _design_of(gaits[i], None)
            # candidate 1: the better gait itself, as a gait for gamma_i (it is feasible in
            # the same profile); candidate 2: re-optimised from it (continuation in gamma)
            adopt = _relabel(biped, gaits[j], d)
            cands = [(cycle_cost(biped, adopt, gaits[i].gamma, gaits[i].cost), adopt, "adopt")]
            if reoptimize:
                try:
                    g_new = optimize_gait(
                        biped, d, initial=gaits[j], progress=progress, strict=strict
                    )
                    cands.append(
                        (cycle_cost(biped, g_new, gaits[i].gamma, gaits[i].cost), g_new, "reopt")
                    )
                except InfeasibleGaitError as exc:
                    repairs.append(dict(i=i, from_j=j, error=str(exc)))
            cands = [c for c in cands if c[1].metrics.get("feasible", False) or not strict]
            if not cands:
                continue
            new_J, g_best, how = min(cands, key=lambda c: c[0])
            repairs.append(dict(i=i, from_j=j, before=float(tab[i, i]), after=new_J, how=how))
            if new_J < tab[i, i]:
                g_best.metrics["consistency_repair"] = dict(from_gamma=gaits[j].gamma, how=how)
                gaits[i] = g_best
    return ConsistencyReport(ok=False, table=tab, violations=viol, repairs=repairs, gaits=gaits)
