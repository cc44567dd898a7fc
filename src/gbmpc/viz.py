"""Figures and animations. The only module of gbmpc that imports matplotlib.

Every function takes a result object and an optional output path; with a path the figure is
saved (PNG for figures, GIF for animations) and closed, and the path is returned; without one
the matplotlib Figure is returned.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = [
    "draw_robot",
    "plot_transition",
    "plot_trajectory",
    "animate_trajectory",
    "plot_stick_figures",
    "plot_gait",
    "plot_graph",
    "plot_waypoints",
    "plot_phase_portrait",
    "plot_contact_comparison",
    "plot_robustness_map",
    "plot_speed_tracking",
    "plot_speed_family",
]

MOTION_COLOURS = ("tab:gray", "tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange")
_JOINT_NAMES = ("θ_body", "θ_hip_l", "θ_hip_r", "θ_knee_l", "θ_knee_r")
_INPUT_NAMES = ("τ_hip_l", "τ_hip_r", "τ_knee_l", "τ_knee_r", "τ_ankle_l", "τ_ankle_r")


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg")
        except Exception:  # pragma: no cover - backend already fixed by the user
            pass
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, path):
    if path is None:
        return fig
    from gbmpc.fileio import atomic_path

    path = Path(path)
    try:
        with atomic_path(path, "figure") as tmp:  # temp file + os.replace: never half-written
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format=path.suffix[1:] or "png")
    finally:
        _plt().close(fig)
    return path


def robot_segments(biped, q, mode, stance_x=0.0) -> dict[str, np.ndarray]:
    """World-frame polylines of the robot at posture q: torso, legs and feet, each (n, 2)."""
    w = biped.world_points(q, mode, stance_x)
    hip = w["hip"]
    out = {"torso": np.array([hip, w["head"]])}
    for s in "lr":
        out[f"leg_{s}"] = np.array([hip, w[f"knee_{s}"], w[f"ankle_{s}"]])
        sole = np.array([w[f"heel_{s}"], w[f"toe_{s}"]])
        out[f"foot_{s}"] = np.array([w[f"ankle_{s}"], sole[0], sole[1], w[f"ankle_{s}"]])
    return out


def draw_robot(ax, biped, q, mode, stance_x=0.0, colour="k", alpha=1.0, lw=2.0):
    """Draw the robot on a matplotlib axis (left leg solid, right leg dashed)."""
    seg = robot_segments(biped, q, mode, stance_x)
    artists = []
    artists += ax.plot(*seg["torso"].T, color=colour, lw=lw + 1, alpha=alpha)
    for s, ls in (("l", "-"), ("r", "--")):
        artists += ax.plot(*seg[f"leg_{s}"].T, color=colour, lw=lw, ls=ls, alpha=alpha)
        artists += ax.plot(*seg[f"foot_{s}"].T, color=colour, lw=lw * 0.7, ls=ls, alpha=alpha)
    return artists


def _ground(ax, x0, x1):
    ax.axhline(0.0, color="saddlebrown", lw=1.5)
    ax.fill_between([x0, x1], -0.05, 0.0, color="burlywood", alpha=0.4, lw=0)


def plot_transition(biped, q, qd, v, u, t, mode, path=None, title="Inter-waypoint transition"):
    """Joint angles, velocities and torques along one edge, with stick figures."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    ax = axes[0, 0]
    for i in [*range(0, len(t), max(1, len(t) // 6)), len(t) - 1]:
        draw_robot(ax, biped, q[i], mode, alpha=0.25 + 0.75 * i / (len(t) - 1))
    _ground(ax, -0.6, 0.6)
    ax.set_aspect("equal")
    ax.set_title(title)
    for k, name in enumerate(_JOINT_NAMES):
        axes[0, 1].plot(t, q[:, k], label=name)
        axes[1, 0].plot(t, qd[:, k], label=name)
    for k, name in enumerate(_INPUT_NAMES):
        axes[1, 1].plot(t, u[:, k], label=name)
    axes[0, 1].set_ylabel("q [rad]")
    axes[1, 0].set_ylabel("q̇ [rad/s]")
    axes[1, 1].set_ylabel("u [N m]")
    for a in (axes[0, 1], axes[1, 0], axes[1, 1]):
        a.set_xlabel("t [s]")
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    fig.tight_layout()
    return _finish(fig, path)


def _motion_colour(labels, names=None):
    names = list(dict.fromkeys(labels)) if names is None else list(names)
    return {n: MOTION_COLOURS[i % len(MOTION_COLOURS)] for i, n in enumerate(names)}


def plot_trajectory(traj, path=None, biped=None):
    """Joint angles, torques, ground reaction and centre of pressure of a simulated run."""
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    t = traj.t
    for k, name in enumerate(_JOINT_NAMES):
        axes[0].plot(t, traj.x[:, k], label=name)
    for k, name in enumerate(_INPUT_NAMES):
        axes[1].plot(t, traj.u[:, k], label=name)
    axes[2].plot(t, traj.force[:, 1], label="N")
    axes[2].plot(t, traj.force[:, 0], label="F_x")
    axes[3].plot(t, traj.cop, label="CoP (from stance ankle)")
    if biped is not None:
        axes[3].axhline(biped.params.foot_toe, color="k", ls=":", lw=1)
        axes[3].axhline(-biped.params.foot_heel, color="k", ls=":", lw=1)
    for ev in getattr(traj, "events", []):
        for a in axes:
            a.axvline(ev.t, color="gray", lw=0.6, alpha=0.5)
    labels = ("q [rad]", "u [N m]", "force [N]", "CoP [m]")
    for a, lab in zip(axes, labels, strict=True):
        a.set_ylabel(lab)
        a.legend(fontsize=7, ncol=3)
        a.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    if getattr(traj, "fell", False):
        axes[0].set_title(f"fell at t = {traj.fail_time:.3f} s: {traj.failure}")
    fig.tight_layout()
    return _finish(fig, path)


def plot_stick_figures(biped, traj, path=None, every=0.08, motions=None, title=None):
    """Stick figures over a whole run (Fig. 6 analogue), coloured by motion if given.

    Parameters
    ----------
    motions : array of str, shape (n,), optional
        Active motion at each sample of ``traj``.
    """
    plt = _plt()
    t = traj.t
    idx = [0]
    for i in range(1, len(t)):
        if t[i] - t[idx[-1]] >= every:
            idx.append(i)
    x_all = traj.hip[:, 0]
    fig, ax = plt.subplots(figsize=(max(8, 2.5 * (np.ptp(x_all) + 1.2)), 3.6))
    colours = _motion_colour(motions) if motions is not None else None
    for i in idx:
        col = colours[motions[i]] if colours else "k"
        draw_robot(
            ax, biped, traj.x[i, :5], traj.mode[i], traj.stance_x[i], colour=col, alpha=0.55, lw=1.2
        )
    _ground(ax, x_all.min() - 0.6, x_all.max() + 0.6)
    if colours:
        for name, col in colours.items():
            ax.plot([], [], color=col, label=name)
        ax.legend(loc="upper left", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or "Gait")
    fig.tight_layout()
    return _finish(fig, path)


def animate_trajectory(traj, path, biped, fps=25, motions=None, max_frames=400):
    """Write a GIF animation of a run (robot, feet, ground, trail of the hip)."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    t = traj.t
    frame_t = np.arange(t[0], t[-1] + 1e-12, 1.0 / fps)
    if len(frame_t) > max_frames:
        frame_t = np.linspace(t[0], t[-1], max_frames)
    idx = np.clip(np.searchsorted(t, frame_t), 0, len(t) - 1)
    x_all = traj.hip[:, 0]
    fig, ax = plt.subplots(figsize=(8, 3.6))
    _ground(ax, x_all.min() - 1.0, x_all.max() + 1.0)
    ax.set_aspect("equal")
    ax.set_ylim(-0.1, 1.5)
    colours = _motion_colour(motions) if motions is not None else None
    (trail,) = ax.plot([], [], color="tab:orange", lw=0.8)
    artists: list = []
    text = ax.text(0.02, 0.92, "", transform=ax.transAxes, fontsize=9)

    def frame(k):
        nonlocal artists
        for a in artists:
            a.remove()
        i = idx[k]
        col = colours[motions[i]] if colours else "k"
        artists = draw_robot(ax, biped, traj.x[i, :5], traj.mode[i], traj.stance_x[i], colour=col)
        trail.set_data(traj.hip[: i + 1, 0], traj.hip[: i + 1, 1])
        cx = traj.hip[i, 0]
        ax.set_xlim(cx - 1.2, cx + 1.2)
        label = f"t = {t[i]:5.2f} s"
        if colours:
            label += f"   {motions[i]}"
        text.set_text(label)
        return [*artists, trail, text]

    anim = FuncAnimation(fig, frame, frames=len(idx), blit=False)
    from gbmpc.fileio import atomic_path

    path = Path(path)
    try:
        with atomic_path(path, "animation") as tmp:
            anim.save(tmp, writer=PillowWriter(fps=fps))
    finally:
        plt.close(fig)
    return path


def plot_waypoints(biped, groups, path=None, title="Waypoints (Fig. 4 analogue)"):
    """Waypoints projected to the left-ankle → right-ankle vector (Fig. 4).

    Parameters
    ----------
    groups : dict of str to ndarray (n, 10) or (n, 5)
        Named sets of waypoints (e.g. one per motion).
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    colours = _motion_colour(list(groups))
    for name, xs in groups.items():
        xs = np.atleast_2d(xs)
        p_l, p_r = biped.ankle_positions(xs[:, :5])
        d = p_r - p_l
        ax.plot(d[:, 0], d[:, 1], "o-", color=colours[name], label=name, ms=6)
    ax.set_xlabel("x of left ankle → right ankle [m]")
    ax.set_ylabel("y of left ankle → right ankle [m]")
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    return _finish(fig, path)


def plot_gait(gait, path=None, biped=None):
    """Stick figures of a gait cycle and its joint angles, torques and ground reaction.

    ``gait`` must provide ``sample(biped, n)`` returning a dict with arrays ``t`` (n,),
    ``q`` (n, 5), ``u`` (n, 6), ``force`` (n, 2), ``mode`` (n,) and ``stance_x`` (n,).
    """
    from gbmpc.model import Biped

    plt = _plt()
    biped = biped or Biped()
    s = gait.sample(biped, 200)
    fig = plt.figure(figsize=(11, 8))
    ax0 = fig.add_subplot(2, 1, 1)
    for i in range(0, len(s["t"]), 12):
        draw_robot(ax0, biped, s["q"][i], s["mode"][i], s["stance_x"][i], alpha=0.6, lw=1.2)
    _ground(ax0, s["stance_x"].min() - 0.6, s["stance_x"].max() + 0.6)
    ax0.set_aspect("equal")
    ax0.set_title(f"gait γ = {getattr(gait, 'gamma', '?')}")
    ax1 = fig.add_subplot(2, 3, 4)
    ax2 = fig.add_subplot(2, 3, 5)
    ax3 = fig.add_subplot(2, 3, 6)
    for k, name in enumerate(_JOINT_NAMES):
        ax1.plot(s["t"], s["q"][:, k], label=name)
    for k, name in enumerate(_INPUT_NAMES):
        ax2.plot(s["t"], s["u"][:, k], label=name)
    ax3.plot(s["t"], s["force"][:, 1], label="N")
    ax3.plot(s["t"], s["force"][:, 0], label="F_x")
    for a, lab in ((ax1, "q [rad]"), (ax2, "u [N m]"), (ax3, "force [N]")):
        a.set_xlabel("t [s]")
        a.set_ylabel(lab)
        a.legend(fontsize=6)
        a.grid(alpha=0.3)
    fig.tight_layout()
    return _finish(fig, path)


def plot_graph(graph, path=None, biped=None):
    """Fig. 5 analogue: nodes in the Fig. 4 projection, each subgraph's edges in its colour."""
    from gbmpc.model import Biped

    plt = _plt()
    biped = biped or Biped()
    X = np.asarray(graph.nodes)
    p_l, p_r = biped.ankle_positions(X[:, :5])
    d = p_r - p_l
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.plot(d[:, 0], d[:, 1], "ko", ms=4, zorder=3)
    for k, (name, sub) in enumerate(graph.subgraphs.items()):
        col = MOTION_COLOURS[k % len(MOTION_COLOURS)]
        first = True
        for node, e in enumerate(sub.edge):
            if e < 0:
                continue
            j = graph.edges.dst[e]
            ax.annotate(
                "",
                xy=d[j],
                xytext=d[node],
                arrowprops=dict(
                    arrowstyle="->",
                    color=col,
                    lw=1.0,
                    alpha=0.7,
                    connectionstyle=f"arc3,rad={0.06 * (k + 1)}",
                ),
            )
            if first:
                ax.plot([], [], color=col, label=name)
                first = False
    ax.set_xlabel("x of left ankle → right ankle [m]")
    ax.set_ylabel("y of left ankle → right ankle [m]")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Subgraphs (Fig. 5 analogue)")
    fig.tight_layout()
    return _finish(fig, path)


def plot_phase_portrait(biped, traj, path=None, motions=None, title=None):
    """Fig. 7 analogue: x and y of the left-ankle → right-ankle vector against kinetic energy.

    Parameters
    ----------
    traj : Trajectory
        A simulated run (``x`` (n, 10), ``mode`` (n,)).
    motions : array of str (n,), optional
        Motion in effect at each sample (colours).
    """
    plt = _plt()
    q, qd = traj.x[:, :5], traj.x[:, 5:]
    p_l, p_r = biped.ankle_positions(q)
    d = p_r - p_l
    ke = np.array(
        [biped.kinetic_energy(qi, qdi, m) for qi, qdi, m in zip(q, qd, traj.mode, strict=True)]
    )
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    if motions is None:
        ax.plot(d[:, 0], d[:, 1], ke, color="k", lw=1)
    else:
        colours = _motion_colour(motions)
        start = 0
        for i in range(1, len(motions) + 1):
            if i == len(motions) or motions[i] != motions[start]:
                sl = slice(start, min(i + 1, len(motions)))
                ax.plot(d[sl, 0], d[sl, 1], ke[sl], color=colours[motions[start]], lw=1.2)
                start = i
        for name, col in colours.items():
            ax.plot([], [], [], color=col, label=name)
        ax.legend(loc="upper left")
    ax.set_xlabel("x: left → right ankle [m]")
    ax.set_ylabel("y: left → right ankle [m]")
    ax.set_zlabel("kinetic energy [J]")
    ax.set_title(title or "Fig. 7 analogue: phase portrait")
    fig.tight_layout()
    return _finish(fig, path)


def plot_contact_comparison(traj, path=None, biped=None, smooth=0.01):
    """MuJoCo's normal force and CoP on the stance foot beside the model's, along a run.

    Parameters
    ----------
    traj : gbmpc.plants.MujocoTrajectory
        A run of :class:`gbmpc.plants.MujocoPlant` (its ``contact`` record holds the model's
        ``force_model`` and ``cop_model`` for every sample's state and input).
    path : path, optional
    biped : Biped, optional
        For the foot's toe and heel lines.
    smooth : float
        Width [s] of the moving average drawn over MuJoCo's per-tick values (0: none).
    """
    ex = getattr(traj, "contact", None)
    if ex is None:
        raise ValueError("traj has no MuJoCo contact record (run it on MujocoPlant)")
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(10, 8.5), sharex=True)
    t = traj.t
    N, Nm = traj.force[:, 1], ex.force_model[:, 1]
    cop, copm = traj.cop, ex.cop_model
    n = max(1, int(round(smooth / np.median(np.diff(t))))) if smooth > 0 and len(t) > 2 else 1
    k = np.ones(n) / n

    def avg(y):
        if n == 1:
            return y
        ones = np.convolve(np.ones(len(y)), k, mode="same")  # no dip at the ends
        return np.convolve(np.nan_to_num(y), k, mode="same") / ones

    axes[0].plot(t, N, color="tab:blue", lw=0.4, alpha=0.35, label="MuJoCo N (per tick)")
    axes[0].plot(t, avg(N), color="tab:blue", lw=1.2, label=f"MuJoCo N ({1e3 * smooth:g} ms mean)")
    axes[0].plot(t, Nm, color="k", lw=1.0, ls="--", label="model N")
    top = np.nanpercentile(np.concatenate([N, Nm]), 99.5) if len(t) else 1.0
    axes[0].set_ylim(-0.05 * top, 1.3 * top)
    axes[1].plot(t, cop, color="tab:red", lw=0.4, alpha=0.35, label="MuJoCo CoP (per tick)")
    w = np.nan_to_num(N)
    with np.errstate(invalid="ignore", divide="ignore"):
        cop_avg = avg(np.nan_to_num(cop) * w) / avg(w) if n > 1 else cop
    axes[1].plot(t, cop_avg, color="tab:red", lw=1.2, label="MuJoCo CoP (force-weighted mean)")
    axes[1].plot(t, copm, color="k", lw=1.0, ls="--", label="model CoP")
    if biped is not None:
        for a in (axes[1],):
            a.axhline(biped.params.foot_toe, color="k", ls=":", lw=1)
            a.axhline(-biped.params.foot_heel, color="k", ls=":", lw=1)
    axes[2].plot(t, np.degrees(ex.foot_tip), color="tab:green", lw=1.0, label="stance foot tip")
    axes[2].plot(t, 1e3 * ex.slip, color="tab:orange", lw=1.0, label="slip [mm]")
    for ev in getattr(traj, "events", []):
        for a in axes:
            a.axvline(ev.t, color="gray", lw=0.6, alpha=0.5)
    for a, lab in zip(axes, ("N [N]", "CoP [m]", "tip [deg] / slip [mm]"), strict=True):
        a.set_ylabel(lab)
        a.legend(fontsize=7, ncol=3, loc="upper right")
        a.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    title = "MuJoCo (rigid contact) vs the model: stance-foot normal force and CoP"
    if getattr(traj, "fell", False):
        title += f" -- fell at t = {traj.fail_time:.3f} s: {traj.failure}"
    axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    return _finish(fig, path)


def plot_robustness_map(result, path=None, plant="sim", laws=None, gaits=None):
    """Survival heat map of the single-push protocol: push phase × signed push magnitude.

    Parameters
    ----------
    result : dict
        A ``gbmpc.robustness/1`` document (``benchmarks/results/robustness.json``) or its
        ``plants.<plant>`` entry.
    plant : str
        Which plant of the document.
    laws, gaits : sequence of str, optional
        Panels: one column per law, one row per gait (default: all in the document).

    Each cell is one trial: green survived, red fell (the first failure ends the scan of
    that phase and direction), white not tried; forward pushes up, backward pushes down
    [N s]; the black step line is the reported value (every grid push up to it survived).
    """
    plt = _plt()
    from matplotlib.colors import ListedColormap

    entry = result["plants"][plant] if "plants" in result else result
    laws_d = entry["laws"]
    laws = list(laws) if laws is not None else list(laws_d)
    if not laws:
        raise ValueError("laws must name at least one law of the result")
    for law in laws:
        if law not in laws_d or "push" not in laws_d[law]:
            raise ValueError(f"laws: no single-push map for law {law!r} in the result")
    gaits = list(gaits) if gaits is not None else list(laws_d[laws[0]]["push"])
    fig, axes = plt.subplots(
        len(gaits), len(laws), figsize=(3.2 * len(laws), 3.0 * len(gaits)), squeeze=False
    )
    cmap = ListedColormap(["white", "tab:red", "tab:green"])
    cap = max(float(entry.get("config", {}).get("grid_cap", 40.0)), 1.0)
    tried = [
        (float(t[0]), float(laws_d[law].get("grid_step_Ns", 1.0)))
        for law in laws
        for cells in laws_d[law].get("push_trials", {}).values()
        for dirs in cells.values()
        for lst in dirs.values()
        for t in lst
    ]
    top = max([p + 1.5 * st for p, st in tried] + [5.0])  # the trials, not the whole cap
    for r, gait in enumerate(gaits):
        for c, law in enumerate(laws):
            ax = axes[r, c]
            d = laws_d[law]
            cells = d["push"].get(gait, {})
            trials = d.get("push_trials", {}).get(gait, {})
            step = float(d.get("grid_step_Ns", 1.0))
            phases = sorted(cells, key=float)
            if not phases:  # this law was not measured on this gait
                ax.set_axis_off()
                ax.text(0.5, 0.5, f"{law}, {gait}:\nnot measured", ha="center", va="center")
                continue
            n = int(round(cap / step))
            img = np.zeros((2 * n + 1, max(len(phases), 1)))
            for j, ph in enumerate(phases):
                for dkey, sgn in (("fwd", 1), ("back", -1)):
                    for p, ok, *_ in trials.get(ph, {}).get(dkey, []):
                        k = int(round(p / step))
                        if 0 < k <= n:
                            img[n + sgn * k, j] = 2 if ok else 1
                nominal_ok = cells[ph]["fwd"] is not None
                img[n, j] = 2 if nominal_ok else 1
            ax.imshow(
                img,
                origin="lower",
                aspect="auto",
                cmap=cmap,
                vmin=0,
                vmax=2,
                extent=(-0.5, len(phases) - 0.5, -cap - step / 2, cap + step / 2),
                interpolation="nearest",
            )
            for j, ph in enumerate(phases):
                for dkey, sgn in (("fwd", 1), ("back", -1)):
                    v = cells[ph][dkey]
                    if v is not None:
                        ax.hlines(sgn * (v + step / 2), j - 0.5, j + 0.5, colors="k", lw=1.5)
            ax.axhline(0.0, color="0.5", lw=0.5)
            ax.set_ylim(-top, top)
            ax.set_xticks(range(len(phases)))
            ax.set_xticklabels([f"{ph} %" for ph in phases])
            ax.set_title(f"{law}, {gait}", fontsize=10)
            if c == 0:
                ax.set_ylabel("push [N s]  (− backward, + forward)")
            if r == len(gaits) - 1:
                ax.set_xlabel("push at % of the step")
    fig.suptitle(f"Single 1-ms torso push, survival of 5 further steps ({plant})", fontsize=11)
    fig.tight_layout()
    return _finish(fig, path)


def plot_speed_tracking(t, commanded, achieved, path=None, title="Speed ramp"):
    """Commanded and achieved speed over time (at every touchdown) [s, m/s]."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.step(t, commanded, where="post", color="k", lw=1.5, label="commanded")
    ax.plot(t, achieved, "o-", ms=3, color="C1", label="achieved (hip, last 2 steps)")
    ax.axhline(0.0, color="gray", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("speed [m/s]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _finish(fig, path)


def plot_speed_family(rows, path=None, title="Gait family: cost of transport and Froude number"):
    """Cost of transport and Froude number per speed of a gait family (rows of its index)."""
    plt = _plt()
    ok = [r for r in rows if r.get("feasible")]
    v = np.array([r["speed"] for r in ok])
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.4))
    ax[0].plot(v, [r["cost_of_transport"] for r in ok], "o-")
    ax[0].set_ylabel("mech. cost of transport")
    ax[1].plot(v, [r["froude"] for r in ok], "o-")
    ax[1].axhline(0.25, color="gray", ls=":", lw=1)
    ax[1].set_ylabel("Froude number v²/(g l)")
    ax[2].plot(v, [r["step_length"] for r in ok], "o-", label="step [m]")
    ax[2].plot(v, [r["period"] for r in ok], "s-", label="period [s]")
    ax[2].legend(fontsize=8)
    for a in ax:
        a.set_xlabel("speed [m/s]")
        a.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    return _finish(fig, path)
