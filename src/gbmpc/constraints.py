"""Physical constraints of a gait, evaluated along the cubic transitions (III-D, beyond the paper).

A half gait cycle is two edges in mode L, ``a -(T1)-> b -(T - T1)-> c``, followed by the impact
``c => d``.  This module evaluates, for many candidate half cycles at once, every path
constraint on a fixed grid of each cubic (one batched dynamics call for all samples of all
candidates), the point constraints of the impact, and both transition costs.  The same channel
functions are used by :func:`dense_margins`, which re-checks a gait on a much denser grid and
refines every local minimum of every channel by bounded Brent iterations, so that a constraint
violated between grid points is found.

Every constraint is written ``g >= 0`` and divided by a channel scale (1 cm, 0.01 rad, 1 % of
the weight, 1 N m, ...), so that penalties and SLSQP see comparable numbers.

Profiles
--------
``paper``
    Mode invariance (the swing ankle stays above the stance ankle inside the swing) and a
    physical impact (Lambda_y > 0, the trailing foot lifts, the landing foot moves down).
``physical``
    Adds: N >= 5 % of the weight, |F_x| <= mu N, centre of pressure between heel and toe, no
    knee hyperextension (theta_knee >= 0), |theta_body| <= 45 deg, hip and knees above the
    ground, swing toe and heel >= ``clearance`` over the middle of the swing, |Lambda_x| <=
    mu Lambda_y, joint torque limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = [
    "Limits",
    "PATH_CHANNELS",
    "POINT_CHANNELS",
    "path_channels",
    "point_channels",
    "dense_margins",
    "hermite",
]

# Gauss-Legendre nodes of the exact transition cost on [0, 1] (8 nodes).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
GL_NODES = 0.5 * (_GL_X + 1.0)
GL_WEIGHTS = 0.5 * _GL_W


@dataclass(frozen=True)
class Limits:
    """Numerical limits of the constraints (SI units).

    Attributes
    ----------
    profile : {"paper", "physical"}
    mu : float
        Friction coefficient of the stance foot and of the landing impulse.
    normal_min : float
        Minimum normal force as a fraction of the weight.
    knee_min : float
        Minimum knee angle [rad] (0 = straight; negative would be hyperextension).
    body_max : float
        Maximum |theta_body| [rad].
    hip_min, knee_height_min : float
        Minimum height of the hip and of both knees above the ground [m].
    clearance : float
        Minimum height of the swing toe and heel [m] over ``clearance_window`` of the swing.
    clearance_window : tuple of float
        Fractions of the swing time (a to c) over which ``clearance`` applies.
    lift_min : float
        Minimum upward velocity of the trailing ankle just after the impact [m/s].
    landing_min : float
        Minimum downward velocity of the landing ankle just before the impact [m/s].
    impulse_min : float
        Minimum vertical ground impulse Lambda_y [N s].
    torque_limit : tuple of float
        Limits |tau| [N m] for (hip, knee, stance ankle).
    cop_margin : float
        The centre of pressure must stay this far inside the sole [m]:
        ``-foot_heel + cop_margin <= CoP <= foot_toe - cop_margin``.  A gait whose CoP touches
        the heel or toe cannot be tracked by a sampled-data controller (the hold error moves
        the CoP by centimetres on the short pre-impact edges), so the physical profile keeps a
        margin.
    """

    profile: str = "physical"
    mu: float = 0.8
    normal_min: float = 0.05
    knee_min: float = 0.0
    body_max: float = np.deg2rad(45.0)
    hip_min: float = 0.05
    knee_height_min: float = 0.02
    clearance: float = 0.02
    clearance_window: tuple[float, float] = (0.25, 0.75)
    lift_min: float = 0.02
    landing_min: float = 0.01
    impulse_min: float = 0.1
    torque_limit: tuple[float, float, float] = (200.0, 200.0, 200.0)
    cop_margin: float = 0.0

    @property
    def physical(self) -> bool:
        return self.profile == "physical"


#: THE contact and posture limits: every default elsewhere (GaitDesign, GraphSpec.mu,
#: simulate.FallCriteria.mu, the NMPC's options) is read from here, so they cannot disagree.
DEFAULT_LIMITS = Limits()
#: Torso angle beyond which the simulator declares a fall [rad].  Deliberately wider than the
#: design limit ``DEFAULT_LIMITS.body_max`` (45°): a tracked gait may overshoot its design
#: posture a little without having fallen.
BODY_FALL = 1.0


#: Path channels (name, scale, physical-only).  Torque channels are hip/knee/ankle, +/-.
PATH_CHANNELS: tuple[tuple[str, float, bool], ...] = (
    ("mode_invariance", 0.01, False),
    ("knee_l", 0.01, True),
    ("knee_r", 0.01, True),
    ("body_fwd", 0.01, True),
    ("body_back", 0.01, True),
    ("hip_height", 0.01, True),
    ("knee_l_height", 0.01, True),
    ("knee_r_height", 0.01, True),
    ("toe_clearance", 0.01, True),
    ("heel_clearance", 0.01, True),
    ("normal_force", None, True),
    ("friction_fwd", None, True),
    ("friction_back", None, True),
    ("cop_toe", 1.0, True),
    ("cop_heel", 1.0, True),
    ("torque_hip_l", 1.0, True),
    ("torque_hip_r", 1.0, True),
    ("torque_knee_l", 1.0, True),
    ("torque_knee_r", 1.0, True),
    ("torque_ankle", 1.0, True),
)

#: Point channels of one half cycle (name, scale, physical-only).
POINT_CHANNELS: tuple[tuple[str, float, bool], ...] = (
    ("reach", 0.01, False),
    ("landing_velocity", 0.01, False),
    ("impulse_y", 0.1, False),
    ("lift_velocity", 0.01, False),
    ("impulse_friction_fwd", 0.1, True),
    ("impulse_friction_back", 0.1, True),
)


def hermite(x0, x1, h, s):
    """The cubic of eq. (10) (:func:`gbmpc.transition.cubic`) at normalised times s = t/h.

    x0, x1 : (..., 10); h : (...,); s : (m,).  Returns q, qd, v each (..., m, 5).
    """
    from gbmpc.transition import cubic

    x0 = np.asarray(x0, dtype=float)
    x1 = np.asarray(x1, dtype=float)
    batch = np.broadcast_shapes(x0.shape[:-1], x1.shape[:-1], np.shape(h))
    k = int(np.prod(batch)) if batch else 1
    a = np.broadcast_to(x0, batch + (10,)).reshape(k, 10)
    b = np.broadcast_to(x1, batch + (10,)).reshape(k, 10)
    hh = np.broadcast_to(np.asarray(h, dtype=float), batch).reshape(k)
    s = np.asarray(s, dtype=float)
    q, qd, v = cubic(a, b, hh, hh[:, None] * s[None, :])
    shp = batch + (s.shape[0], 5)
    return q.reshape(shp), qd.reshape(shp), v.reshape(shp)


def path_channels(biped, q, qd, v, phase, limits: Limits, u=None):
    """All path channels (scaled, ``>= 0`` is feasible) at samples of mode-L edges.

    Parameters
    ----------
    q, qd, v : ndarray (k, 5)
        Samples of the cubic (v = q̈ along it).
    phase : ndarray (k,)
        Fraction of the swing (0 at a, 1 at c); the mode-invariance channel is
        ``h_swing / (phase (1 - phase))`` and is ``+inf`` at the ends of the swing.
    limits : Limits
    u : ndarray (k, 6), optional
        Torques at the samples if already computed.

    Returns
    -------
    G : ndarray (k, len(PATH_CHANNELS))
    u : ndarray (k, 6)
        Joint torques (exact inverse dynamics along the cubic).
    F : ndarray (k, 2)
        Ground reaction (F_x, N).
    """
    p = biped.params
    W = biped.total_mass * p.gravity
    if u is None:
        u = biped.inverse_dynamics_batch(q, qd, v, "L")
    a = biped.com_acceleration_batch(q, qd, v, "L")
    F = biped.total_mass * (a + np.array([0.0, p.gravity]))
    pts = biped.points(q)
    st_y = pts["ankle_l"][:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        den = phase * (1.0 - phase)
        sw = pts["ankle_r"][:, 1] - st_y
        mi = np.where(den > 1e-7, sw / np.where(den > 1e-7, den, 1.0), np.inf)
    lo, hi = limits.clearance_window
    inwin = (phase >= lo) & (phase <= hi)
    clear = np.where(inwin, limits.clearance, 0.0)
    open_ = (phase > 1e-12) & (phase < 1 - 1e-12)
    toe = np.where(open_, pts["toe_r"][:, 1] - st_y - clear, np.inf)
    heel = np.where(open_, pts["heel_r"][:, 1] - st_y - clear, np.inf)
    N, Fx = F[:, 1], F[:, 0]
    tau_a = u[:, 4] + p.ankle_height * Fx  # cop = -tau_a / N
    th, tk, ta = limits.torque_limit
    fscale = 0.01 * W
    cols = [
        mi,
        q[:, 3] - limits.knee_min,
        q[:, 4] - limits.knee_min,
        limits.body_max - q[:, 0],
        limits.body_max + q[:, 0],
        -st_y - limits.hip_min,
        pts["knee_l"][:, 1] - st_y - limits.knee_height_min,
        pts["knee_r"][:, 1] - st_y - limits.knee_height_min,
        toe,
        heel,
        N - limits.normal_min * W,
        limits.mu * N - Fx,
        limits.mu * N + Fx,
        (p.foot_toe - limits.cop_margin) * N + tau_a,
        (p.foot_heel - limits.cop_margin) * N - tau_a,
        th - np.abs(u[:, 0]),
        th - np.abs(u[:, 1]),
        tk - np.abs(u[:, 2]),
        tk - np.abs(u[:, 3]),
        ta - np.abs(u[:, 4]),
    ]
    G = np.stack(cols, axis=-1)
    scales = np.array([s if s is not None else fscale for _, s, _ in PATH_CHANNELS])
    return G / scales, u, F


def point_channels(reach, v_land, impulse, v_lift, limits: Limits) -> np.ndarray:
    """Point channels of half cycles (scaled): arrays (M,), (M,), (M, 2), (M,) -> (M, 6)."""
    cols = [
        reach,
        -v_land - limits.landing_min,
        impulse[:, 1] - limits.impulse_min,
        v_lift - limits.lift_min,
        limits.mu * impulse[:, 1] - impulse[:, 0],
        limits.mu * impulse[:, 1] + impulse[:, 0],
    ]
    return np.stack(cols, axis=-1) / np.array([s for _, s, _ in POINT_CHANNELS])


def active_mask(limits: Limits, channels) -> np.ndarray:
    """Boolean mask of the channels that belong to ``limits.profile``."""
    return np.array([limits.physical or not phys for _, _, phys in channels])


def dense_margins(biped, edges, limits: Limits, n: int = 400, refine: bool = True) -> dict:
    """Minimum of every path channel along a chain of mode-L cubic edges, with refinement.

    Parameters
    ----------
    edges : list of (x0, x1, h, phase0, phase1)
        Cubic edges; ``phase0, phase1`` are the swing fractions at their ends.
    n : int
        Samples per edge (endpoints included).
    refine : bool
        Refine every sampled local minimum of every channel by bounded Brent iterations on
        the neighbouring interval (finds violations between the samples).

    Returns
    -------
    dict
        ``{channel: (min_scaled, time_in_edge, edge_index)}`` for the profile's channels.
    """
    names = [c[0] for c in PATH_CHANNELS]
    use = active_mask(limits, PATH_CHANNELS)
    best = {nm: (np.inf, 0.0, -1) for nm, u in zip(names, use, strict=True) if u}
    s = np.linspace(0.0, 1.0, n)
    for ei, (x0, x1, h, ph0, ph1) in enumerate(edges):

        def chans(ss, x0=x0, x1=x1, h=h, ph0=ph0, ph1=ph1):
            ss = np.atleast_1d(ss)
            q, qd, v = hermite(x0, x1, h, ss)
            return path_channels(biped, q, qd, v, ph0 + (ph1 - ph0) * ss, limits)[0]

        G = chans(s)
        for j, nm in enumerate(names):
            if not use[j]:
                continue
            g = G[:, j]
            cand = [int(np.argmin(g))]
            if refine:
                inner = np.where((g[1:-1] <= g[:-2]) & (g[1:-1] <= g[2:]))[0] + 1
                cand = sorted(set(cand) | set(inner.tolist()))
            for i in cand:
                val, ss = g[i], s[i]
                if refine and np.isfinite(val):
                    lo, hi = s[max(i - 1, 0)], s[min(i + 1, n - 1)]
                    if hi > lo:
                        r = minimize_scalar(
                            lambda x, j=j: chans(x)[0, j],
                            bounds=(lo, hi),
                            method="bounded",
                            options={"xatol": 1e-9 * max(h, 1e-3)},
                        )
                        if r.fun < val:
                            val, ss = float(r.fun), float(r.x)
                if val < best[nm][0]:
                    best[nm] = (float(val), float(ss * h), ei)
    return best
