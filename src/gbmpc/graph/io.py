"""The Graph result, its file format, the GraphSpec (TOML) and the gait-JSON loader.

File format (``Graph.save``): a compressed ``.npz`` holding every array plus ``__meta__``, a
JSON string with the schema version (:data:`SCHEMA`), the gbmpc version, the spec, the list of
subgraphs and a SHA-256 content hash over all arrays (name, dtype, shape and bytes, in sorted
name order) and the rest of the metadata.  The zip archive comment seals the file with a
SHA-256 of all its preceding bytes, so a flipped byte anywhere (even in zip headers that no
reader checks) or a truncation is detected.  ``Graph.load`` refuses, with a ValueError, a file
that is unsealed or truncated, not a readable npz, lacks arrays, has another schema or whose
file or content hash does not match.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import tomllib
import zipfile
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from gbmpc.constraints import DEFAULT_LIMITS
from gbmpc.fileio import atomic_write_bytes, read_toml, sha256_file
from gbmpc.graph.dp import HORIZONS, Subgraph
from gbmpc.graph.edges import KINDS, EdgeSet, check_impact_structure
from gbmpc.validation import as_input_error, check_int, check_keys, check_real

__all__ = [
    "SCHEMA",
    "GAIT_SCHEMA",
    "Graph",
    "GraphSpec",
    "MotionSpec",
    "GaitWaypoints",
    "load_gait_waypoints",
    "SPEC_LIMITS",
    "source_hashes",
]

#: Schema version string of graph files.
SCHEMA = "gbmpc.graph/1"
#: Schema of gait JSON files read by :func:`load_gait_waypoints`.
GAIT_SCHEMA = "gbmpc.gait/1"

_GAIT_KEYS = ("a", "b", "c", "d", "e", "f")
_GAIT_KINDS = ("post_impact", "regular", "pre_impact", "post_impact", "regular", "pre_impact")


def _version() -> str:
    try:
        from gbmpc import __version__

        return str(__version__)
    except ImportError:  # pragma: no cover
        return "unknown"


# ----------------------------------------------------------------------------------------
# Gait waypoints
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class GaitWaypoints:
    """The six waypoints a..f of a gait (III-D), with kinds and transition times.

    ``states`` (6, 10), ``modes`` ('L'/'R' ×6), ``kinds`` (a, d post-impact; c, f
    pre-impact; b, e regular), ``T1`` and ``T``.  Edges of the cycle: a→b (T1), b→c (T−T1),
    c⇒d (impact), d→e (T1), e→f (T−T1), f⇒a (impact).
    """

    states: np.ndarray
    modes: tuple[str, ...]
    T1: float
    T: float
    names: tuple[str, ...] = _GAIT_KEYS
    kinds: tuple[str, ...] = _GAIT_KINDS
    kind: str = "walk"
    #: γ, profile and robot (BipedParams dict) recorded in the file (None: not recorded).
    gamma: float | None = None
    profile: str | None = None
    robot: dict | None = None

    @property
    def times(self) -> tuple[float, ...]:
        """Transition times: (T1, T − T1) for a walk, (T,) (the self-loop) for a stand."""
        return (self.T,) if self.kind == "stand" else (self.T1, self.T - self.T1)

    @property
    def cycle_edges(self) -> list[tuple[int, int, float | None]]:
        """(src, dst, h) within the six waypoints; h None = impact edge."""
        t1, t2 = self.times
        return [(0, 1, t1), (1, 2, t2), (2, 3, None), (3, 4, t1), (4, 5, t2), (5, 0, None)]


def _vec(v, n: int, where: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where} must be a list of {n} numbers") from exc
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{where} must be a list of {n} finite numbers, got {v!r}")
    return a


def load_gait_waypoints(path) -> GaitWaypoints:
    """Read a gait JSON file (schema ``gbmpc.gait/1``).

    Expected keys: ``schema``, ``waypoints`` = {a..f: {"q": [5], "qd": [5], "mode": "L"|"R"}},
    ``T1``, ``T`` with 0 < T1 < T.  a, b, c must share one mode and d, e, f the other.
    A document with ``"kind": "stand"`` (as written by ``gbmpc.gait.Gait.to_json`` for a
    stand-still motion) needs only waypoint ``a`` and ``T`` (the self-loop time).

    Raises
    ------
    ValueError
        Naming the offending key.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(f"cannot read gait file {path}: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"gait file {path}: must be a JSON object (schema {GAIT_SCHEMA!r})")
    rec = {}
    g = data.get("gamma")
    if g is not None:
        if isinstance(g, bool) or not isinstance(g, int | float) or not math.isfinite(g):
            raise ValueError(f"gait file {path}: gamma must be a finite number, got {g!r}")
        rec["gamma"] = float(g)
    if isinstance(data.get("profile"), str):
        rec["profile"] = data["profile"]
    if isinstance(data.get("robot"), dict):
        rec["robot"] = dict(data["robot"])
    if not isinstance(data, dict) or data.get("schema") != GAIT_SCHEMA:
        got = data.get("schema") if isinstance(data, dict) else None
        raise ValueError(f"gait file {path}: schema must be {GAIT_SCHEMA!r}, got {got!r}")
    wps = data.get("waypoints")
    if not isinstance(wps, dict):
        raise ValueError(f"gait file {path}: 'waypoints' must be an object with keys a..f")
    stand = data.get("kind", "walk") == "stand"
    states, modes = [], []
    for key in ("a",) if stand else _GAIT_KEYS:
        wp = wps.get(key)
        if not isinstance(wp, dict):
            raise ValueError(f"gait file {path}: waypoints.{key} is missing")
        q = _vec(wp.get("q"), 5, f"gait file {path}: waypoints.{key}.q")
        qd = _vec(wp.get("qd"), 5, f"gait file {path}: waypoints.{key}.qd")
        mode = wp.get("mode")
        if mode not in ("L", "R"):
            raise ValueError(f"gait file {path}: waypoints.{key}.mode must be 'L' or 'R'")
        states.append(np.concatenate([q, qd]))
        modes.append(mode)
    if stand:
        T = data.get("T")
        if isinstance(T, bool) or not isinstance(T, int | float) or not 0 < T < math.inf:
            raise ValueError(f"gait file {path}: T must be a finite number > 0, got {T!r}")
        return GaitWaypoints(
            np.asarray(states),
            tuple(modes),
            float(T),
            float(T),
            ("a",),
            ("regular",),
            "stand",
            **rec,
        )
    if len(set(modes[:3])) != 1 or len(set(modes[3:])) != 1 or modes[0] == modes[3]:
        raise ValueError(
            f"gait file {path}: waypoints a,b,c must share one mode and d,e,f the other, "
            f"got {modes}"
        )
    T1, T = data.get("T1"), data.get("T")
    for k, v in (("T1", T1), ("T", T)):
        if not isinstance(v, int | float) or isinstance(v, bool) or not math.isfinite(v):
            raise ValueError(f"gait file {path}: {k} must be a finite number, got {v!r}")
    if not 0.0 < T1 < T:
        raise ValueError(f"gait file {path}: need 0 < T1 < T, got T1={T1}, T={T}")
    return GaitWaypoints(np.asarray(states), tuple(modes), float(T1), float(T), **rec)


# ----------------------------------------------------------------------------------------
# GraphSpec
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MotionSpec:
    """One motion: ``name``, ``gamma`` and either ``gait`` (path to a gait JSON) or
    ``stand_still`` (the posture q, 5 numbers; q̇ = 0) with ``mode``.

    A speed motion also gives ``speed`` (its commanded speed v* [m/s], negative backward,
    0 for stand-still), optionally ``time_weight`` (β, a price of time) and
    ``speed_weight`` (κ [1/m²]) and ``distance_weight`` (λ [1/m]): its edge weights are
    ``c_e - γ Pr_e + β h_e + κ (Pr_e - v* h_e)^2 + λ |Pr_e - v* h_e|``
    (see :meth:`EdgeSet.weights`).

    ``horizon`` ("edges", the default and the paper's, or "steps"): what the DP horizon N of
    this motion counts (:func:`gbmpc.graph.solve_dp`)."""

    name: str
    gamma: float
    gait: str | None = None
    stand_still: tuple[float, ...] | None = None
    mode: str = "L"
    speed: float | None = None
    speed_weight: float | None = None
    time_weight: float | None = None
    distance_weight: float | None = None
    horizon: str | None = None


@dataclass(frozen=True)
class GraphSpec:
    """What to build: motions, horizon and edge options.

    Fields
    ------
    motions : tuple of MotionSpec (≥ 1, unique names)
    N : int ≥ 1 — DP horizon.
    extra_waypoints : tuple of dicts {q: [5], qd: [5], mode, kind="regular"}.
    R : None (identity) or 6×6 nested tuple (symmetric positive definite) — input weight.
    profile : "paper" (mode-invariant edges + impact edges) or "physical" (additionally drop
        non-impact edges whose contact margins fail: N ≤ 0, |F_x|/N > mu, CoP off the foot).
    cost : "midpoint" (J~*) or "exact" (∫ uᵀRu along the cubic).
    stand_still_h : float > 0 — time of the stand-still self-loop.
    mu : float > 0 — friction coefficient of the physical profile (default: the one
        definition, ``gbmpc.constraints.DEFAULT_LIMITS.mu``).
    samples : int ≥ 2 — samples of the mode-invariance check per edge (the check is certified
        between samples, so this sets speed, not the verdict; 16 is the fastest).
    margin_samples : int ≥ 2 — samples of the contact margins per edge.
    exact_nodes : int ≥ 1 — quadrature nodes of the exact cost.
    robot : dict or None — fields of :class:`gbmpc.model.BipedParams` (the ``[robot]`` table;
        None = Table I); ``build_graph`` uses it when no biped is given.
    extra_times : tuple of float — transition times [s] added to the ones the gaits and the
        stand-still loop define (edges are evaluated between every pair of waypoints for every
        time): the durations of waypoints that split a gait's edges.  Each in [1e-3, 100] s;
        at most 100.

    Size limits (:data:`SPEC_LIMITS`): N ≤ 10000, ≤ 100 motions, ≤ 10000 extra waypoints,
    samples and margin_samples ≤ 1000, exact_nodes ≤ 64; 0 ≤ γ ≤ 1e6; stand_still_h in
    [1e-3, 100] s; mu in (0, 10].
    base_dir : str — directory relative gait paths are resolved against (TOML's directory).
    """

    motions: tuple[MotionSpec, ...]
    N: int = 100
    extra_waypoints: tuple[dict, ...] = ()
    R: tuple[tuple[float, ...], ...] | None = None
    profile: str = "paper"
    cost: str = "midpoint"
    stand_still_h: float = 0.2
    mu: float = DEFAULT_LIMITS.mu
    samples: int = 16
    margin_samples: int = 5
    exact_nodes: int = 8
    robot: dict | None = None
    base_dir: str = "."
    extra_times: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        ms = self.motions
        if not isinstance(ms, tuple | list) or not ms:
            raise ValueError("GraphSpec.motions must be a non-empty list of motions")
        if len(ms) > SPEC_LIMITS["motions"]:
            raise ValueError(f"GraphSpec.motions: at most {SPEC_LIMITS['motions']} motions")
        out = []
        for i, m in enumerate(ms):
            out.append(_motion(m, f"GraphSpec.motions[{i}]"))
        names = [m.name for m in out]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"GraphSpec.motions: duplicate name(s) {dup}")
        object.__setattr__(self, "motions", tuple(out))
        for name, lo in (("N", 1), ("samples", 2), ("margin_samples", 2), ("exact_nodes", 1)):
            v = check_int(getattr(self, name), f"GraphSpec.{name}", lo, SPEC_LIMITS[name])
            object.__setattr__(self, name, v)
        if self.profile not in ("paper", "physical"):
            raise ValueError(
                f"GraphSpec.profile must be 'paper' or 'physical', got {self.profile!r}"
            )
        if self.cost not in ("midpoint", "exact"):
            raise ValueError(f"GraphSpec.cost must be 'midpoint' or 'exact', got {self.cost!r}")
        h = check_real(self.stand_still_h, "GraphSpec.stand_still_h", 1e-3, 100.0, unit="s")
        object.__setattr__(self, "stand_still_h", h)
        object.__setattr__(self, "mu", check_real(self.mu, "GraphSpec.mu", 0.0, 10.0, True))
        if self.robot is not None:
            from gbmpc.model import BipedParams

            if not isinstance(self.robot, dict):
                raise ValueError("GraphSpec.robot must be a table of BipedParams fields")
            known = {f.name for f in fields(BipedParams)}
            unknown = sorted(set(self.robot) - known)
            if unknown:
                raise ValueError(
                    f"GraphSpec.robot: unknown key(s) {', '.join(unknown)} (allowed: "
                    f"{', '.join(sorted(known))})"
                )
            try:
                BipedParams(**self.robot)
            except ValueError as exc:
                raise ValueError(f"GraphSpec.robot.{exc}") from exc
            object.__setattr__(self, "robot", dict(sorted(self.robot.items())))
        object.__setattr__(self, "R", _R(self.R))
        wps = self.extra_waypoints
        if not isinstance(wps, tuple | list):
            raise ValueError("GraphSpec.extra_waypoints must be a list of waypoints")
        if len(wps) > SPEC_LIMITS["extra_waypoints"]:
            raise ValueError(
                f"GraphSpec.extra_waypoints: at most {SPEC_LIMITS['extra_waypoints']} waypoints"
            )
        object.__setattr__(
            self,
            "extra_waypoints",
            tuple(_waypoint(w, f"GraphSpec.extra_waypoints[{i}]") for i, w in enumerate(wps)),
        )
        if not isinstance(self.base_dir, str):
            raise ValueError("GraphSpec.base_dir must be a string")
        xt = self.extra_times
        if isinstance(xt, str) or not isinstance(xt, tuple | list):
            raise ValueError("GraphSpec.extra_times must be a list of times [s]")
        if len(xt) > 100:
            raise ValueError(f"GraphSpec.extra_times: at most 100 times, got {len(xt)}")
        object.__setattr__(
            self,
            "extra_times",
            tuple(
                sorted(
                    {
                        check_real(v, f"GraphSpec.extra_times[{i}]", 1e-3, 100.0, unit="s")
                        for i, v in enumerate(xt)
                    }
                )
            ),
        )

    # -- conversions ------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: dict, base_dir: str | os.PathLike | None = None) -> GraphSpec:
        """Build from a plain dict (as parsed from TOML/JSON); unknown keys are refused."""
        if not isinstance(d, dict):
            raise ValueError("GraphSpec must be a table/dict")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"GraphSpec: unknown field(s) {unknown}; known: {sorted(known)}")
        if "motions" not in d:
            raise ValueError("GraphSpec.motions is required")
        d = dict(d)
        if base_dir is not None and "base_dir" not in d:
            d["base_dir"] = str(base_dir)
        return cls(**d)

    @classmethod
    def from_toml(cls, path) -> GraphSpec:
        """Load a TOML file; relative gait paths resolve against the file's directory.

        Raises
        ------
        InputError (a ValueError)
            ``"<file>: <key>: <problem>"`` for an unreadable file, malformed TOML, unknown or
            missing keys, wrong types and values out of range.
        """
        path = Path(path)
        d = read_toml(path, "graph config")
        known = tuple(f.name for f in fields(cls) if f.name != "base_dir")
        check_keys(d, str(path), known, ("motions",))
        try:
            return cls.from_dict(d, base_dir=path.parent)
        except (TypeError, ValueError) as exc:
            raise as_input_error(exc, path) from exc

    @classmethod
    def loads(cls, text: str, base_dir: str = ".") -> GraphSpec:
        """Parse TOML text."""
        try:
            d = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"cannot parse graph spec: {exc}") from exc
        return cls.from_dict(d, base_dir=base_dir)

    def to_dict(self) -> dict:
        d = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "motions":
                v = [{k: x for k, x in m.__dict__.items() if x is not None} for m in v]
                for m in v:
                    if "stand_still" in m:
                        m["stand_still"] = list(m["stand_still"])
            elif f.name == "extra_waypoints":
                v = [dict(w) for w in v]
            elif f.name == "R":
                v = None if v is None else [list(r) for r in v]
            d[f.name] = v
        for k in ("R", "robot"):
            if d[k] is None:
                del d[k]
        if d["extra_times"]:  # absent when empty: specs (and their hashes) of old configs stay
            d["extra_times"] = list(d["extra_times"])
        else:
            del d["extra_times"]
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> GraphSpec:
        return cls.from_dict(json.loads(text))

    def R_matrix(self) -> np.ndarray | None:
        return None if self.R is None else np.asarray(self.R, dtype=float)

    def gait_path(self, motion: MotionSpec) -> Path:
        p = Path(motion.gait)
        return p if p.is_absolute() else Path(self.base_dir) / p


#: Size limits of a GraphSpec (memory and time of a build grow with them).
SPEC_LIMITS = {
    "N": 10000,
    "motions": 100,
    "extra_waypoints": 10000,
    "samples": 1000,
    "margin_samples": 1000,
    "exact_nodes": 64,
}
#: Largest allowed γ of a motion.
GAMMA_MAX = 1e6


def _int(v, where: str, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int | np.integer):
        raise ValueError(f"{where} must be an integer, got {v!r}")
    if v < lo:
        raise ValueError(f"{where} must be >= {lo}, got {v}")
    return int(v)


def _motion(m, where: str) -> MotionSpec:
    if isinstance(m, MotionSpec):
        m = {k: v for k, v in m.__dict__.items() if v is not None}
    if not isinstance(m, dict):
        raise ValueError(f"{where} must be a table")
    unknown = sorted(
        set(m)
        - {"name", "gamma", "gait", "stand_still", "mode", "speed"}
        - {"speed_weight", "time_weight", "distance_weight", "horizon"}
    )
    if unknown:
        raise ValueError(f"{where}: unknown field(s) {unknown}")
    name = m.get("name")
    if not isinstance(name, str) or not name or not name.isidentifier():
        raise ValueError(f"{where}.name must be a non-empty identifier string, got {name!r}")
    g = m.get("gamma")
    # a speed motion's γ rewards progress against its reference: negative walking backward
    speed_motion = m.get("speed") is not None
    g_min = -GAMMA_MAX if speed_motion else 0.0
    allowed = f"[{g_min:g}, {GAMMA_MAX:g}]"
    if isinstance(g, bool) or not isinstance(g, int | float) or not math.isfinite(g) or g < g_min:
        raise ValueError(
            f"{where}.gamma must be a finite number >= {g_min:g}"
            f"{' (negative only for a speed motion)' if not speed_motion else ''} "
            f"(allowed: {allowed}), got {g!r}"
        )
    if g > GAMMA_MAX:
        raise ValueError(f"{where}.gamma must be <= {GAMMA_MAX:g} (allowed: {allowed}), got {g!r}")
    gait, ss = m.get("gait"), m.get("stand_still")
    if (gait is None) == (ss is None):
        raise ValueError(f"{where}: give exactly one of 'gait' (path) or 'stand_still' (posture)")
    if gait is not None and (not isinstance(gait, str) or not gait):
        raise ValueError(f"{where}.gait must be a path string, got {gait!r}")
    if ss is not None:
        if isinstance(ss, dict):
            raise ValueError(f"{where}.stand_still must be the posture q (list of 5 numbers)")
        ss = tuple(float(x) for x in _vec(ss, 5, f"{where}.stand_still"))
    mode = m.get("mode", "L")
    if mode not in ("L", "R"):
        raise ValueError(f"{where}.mode must be 'L' or 'R', got {mode!r}")
    sp, sw, tw = m.get("speed"), m.get("speed_weight"), m.get("time_weight")
    dw = m.get("distance_weight")
    if dw is not None:
        if sp is None:
            raise ValueError(f"{where}.distance_weight needs a speed")
        if isinstance(dw, bool) or not isinstance(dw, int | float) or not math.isfinite(dw):
            raise ValueError(f"{where}.distance_weight must be a finite number >= 0, got {dw!r}")
        if dw < 0:
            raise ValueError(f"{where}.distance_weight must be >= 0, got {dw!r}")
        dw = float(dw)
    if sp is not None:
        if isinstance(sp, bool) or not isinstance(sp, int | float) or not math.isfinite(sp):
            raise ValueError(f"{where}.speed must be a finite number [m/s], got {sp!r}")
        sp = float(sp)
    if tw is not None:
        if sp is None:
            raise ValueError(f"{where}.time_weight needs a speed")
        if isinstance(tw, bool) or not isinstance(tw, int | float) or not math.isfinite(tw):
            raise ValueError(f"{where}.time_weight must be a finite number, got {tw!r}")
        tw = float(tw)
    if sw is not None:
        if sp is None:
            raise ValueError(f"{where}.speed_weight needs a speed")
        if isinstance(sw, bool) or not isinstance(sw, int | float) or not math.isfinite(sw):
            raise ValueError(f"{where}.speed_weight must be a finite number >= 0, got {sw!r}")
        if sw < 0:
            raise ValueError(f"{where}.speed_weight must be >= 0, got {sw!r}")
        sw = float(sw)
    hz = m.get("horizon")
    if hz is not None and hz not in HORIZONS:
        raise ValueError(f"{where}.horizon must be one of {list(HORIZONS)}, got {hz!r}")
    return MotionSpec(name, float(g), gait, ss, mode, sp, sw, tw, dw, hz)


def _waypoint(w, where: str) -> dict:
    if not isinstance(w, dict):
        raise ValueError(f"{where} must be a table {{q, qd, mode, kind}}")
    unknown = sorted(set(w) - {"q", "qd", "mode", "kind"})
    if unknown:
        raise ValueError(f"{where}: unknown field(s) {unknown}")
    q = [float(x) for x in _vec(w.get("q"), 5, f"{where}.q")]
    qd = [float(x) for x in _vec(w.get("qd", [0.0] * 5), 5, f"{where}.qd")]
    mode = w.get("mode")
    if mode not in ("L", "R"):
        raise ValueError(f"{where}.mode must be 'L' or 'R', got {mode!r}")
    kind = w.get("kind", "regular")
    if kind != "regular":
        raise ValueError(f"{where}.kind must be 'regular' (impact pairs come from gaits)")
    return {"q": q, "qd": qd, "mode": mode, "kind": kind}


def _R(R):
    if R is None:
        return None
    try:
        a = np.asarray(R, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError("GraphSpec.R must be a 6×6 matrix or 6 diagonal entries") from exc
    if a.shape == (6,):
        a = np.diag(a)
    if a.shape != (6, 6) or not np.all(np.isfinite(a)):
        raise ValueError(f"GraphSpec.R must be 6×6 (or 6 diagonal entries), got shape {a.shape}")
    if not np.allclose(a, a.T) or np.linalg.eigvalsh(0.5 * (a + a.T)).min() <= 0:
        raise ValueError("GraphSpec.R must be symmetric positive definite")
    return tuple(tuple(float(x) for x in r) for r in a)


# ----------------------------------------------------------------------------------------
# Graph
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Graph:
    """The built graph: waypoints X, times T, edges E and one subgraph per motion.

    Attributes
    ----------
    states : float64 (n, 10)
    modes : str (n,) — 'L' / 'R'.
    kinds : str (n,) — 'regular' / 'pre_impact' / 'post_impact'.
    motions : str (n,) — the motion each node came from ('' = extra waypoint).
    names : str (n,) — waypoint names (e.g. 'slow.a').
    T : float64 (m,) — transition times.
    edges : EdgeSet
    subgraphs : dict name → Subgraph (bound to ``edges``)
    spec : GraphSpec or None
    sources : dict or None
        SHA-256 of the files the graph was built from: ``{"config": {"path", "sha256"},
        "gaits": {motion: {"path", "sha256"}}}`` (see :func:`source_hashes`).
    """

    states: np.ndarray
    modes: np.ndarray
    kinds: np.ndarray
    motions: np.ndarray
    T: np.ndarray
    edges: EdgeSet
    subgraphs: dict[str, Subgraph] = field(default_factory=dict)
    names: np.ndarray | None = None
    spec: GraphSpec | None = None
    validate_impacts: bool = True
    sources: dict | None = None

    def __post_init__(self) -> None:
        X = np.array(self.states, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != 10 or X.shape[0] < 1:
            raise ValueError(f"Graph.states must have shape (n, 10), got {X.shape}")
        if not np.all(np.isfinite(X)):
            raise ValueError("Graph.states must be finite")
        n = X.shape[0]
        arrs = {"states": X}
        for name in ("modes", "kinds", "motions", "names"):
            v = getattr(self, name)
            if v is None and name == "names":
                v = [f"x{i}" for i in range(n)]
            a = np.array(v, dtype=str)
            if a.shape != (n,):
                raise ValueError(f"Graph.{name} must have shape ({n},), got {a.shape}")
            arrs[name] = a
        if not np.all(np.isin(arrs["modes"], ["L", "R"])):
            raise ValueError("Graph.modes must be 'L' or 'R'")
        if not np.all(np.isin(arrs["kinds"], KINDS)):
            raise ValueError(f"Graph.kinds must be in {KINDS}")
        T = np.array(self.T, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(T)) or np.any(T <= 0):
            raise ValueError("Graph.T must hold finite transition times > 0")
        arrs["T"] = T
        if not isinstance(self.edges, EdgeSet):
            raise ValueError("Graph.edges must be an EdgeSet")
        if len(self.edges) and int(max(self.edges.src.max(), self.edges.dst.max())) >= n:
            raise ValueError(f"Graph.edges refer to nodes outside [0, {n})")
        if self.validate_impacts:
            check_impact_structure(self.edges, arrs["kinds"], n)
        for k, a in arrs.items():
            a.setflags(write=False)
            object.__setattr__(self, k, a)
        subs = {}
        for name, sg in dict(self.subgraphs).items():
            if not isinstance(sg, Subgraph) or sg.n_nodes != n:
                raise ValueError(f"Graph.subgraphs[{name!r}] must be a Subgraph over {n} nodes")
            subs[str(name)] = sg.with_edges(self.edges)
        object.__setattr__(self, "subgraphs", subs)

    @property
    def n_nodes(self) -> int:
        return int(self.states.shape[0])

    @property
    def nodes(self) -> np.ndarray:
        """The node states (n, 10) (alias of ``states``)."""
        return self.states

    def motion_nodes(self, name: str) -> np.ndarray:
        """Indices of the nodes that came from motion ``name``."""
        return np.flatnonzero(self.motions == name)

    def check(self, raise_on_failure: bool = False):
        """Diagnostics (see :func:`gbmpc.graph.checks.check_graph`)."""
        from gbmpc.graph.checks import check_graph

        return check_graph(self, raise_on_failure=raise_on_failure)

    def plot(self, path=None):
        """Plot the graph (delegates to ``gbmpc.viz.plot_graph(graph, path)``)."""
        from gbmpc.viz import plot_graph

        return plot_graph(self, path)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Graph):
            return NotImplemented
        a, ma = self._arrays_meta()
        b, mb = other._arrays_meta()
        ma.pop("gbmpc_version", None)
        mb.pop("gbmpc_version", None)
        return ma == mb and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)

    __hash__ = None  # type: ignore[assignment]

    # -- persistence ------------------------------------------------------------------
    def _arrays_meta(self) -> tuple[dict[str, np.ndarray], dict]:
        arrays: dict[str, np.ndarray] = {
            "nodes.states": self.states,
            "nodes.modes": self.modes,
            "nodes.kinds": self.kinds,
            "nodes.motions": self.motions,
            "nodes.names": self.names,
            "T": self.T,
        }
        for k, v in self.edges.arrays().items():
            arrays[f"edges.{k}"] = v
        subs = []
        for i, (name, sg) in enumerate(self.subgraphs.items()):
            for k, v in sg.arrays().items():
                arrays[f"subgraph.{i}.{k}"] = v
            rec = {
                "name": name,
                "gamma": sg.gamma.hex(),
                "N": sg.N,
                "cost": sg.cost,
                "policy": sg.policy is not None,
            }
            if sg.speed is not None:  # a speed motion (absent for γ motions: old files load)
                rec["speed"] = sg.speed.hex()
                rec["speed_weight"] = sg.speed_weight.hex()
                rec["time_weight"] = sg.time_weight.hex()
                rec["distance_weight"] = sg.distance_weight.hex()
            if sg.horizon != "edges":  # absent for the paper's horizon: old files load
                rec["horizon"] = sg.horizon
            subs.append(rec)
        meta = {
            "schema": SCHEMA,
            "gbmpc_version": _version(),
            "spec": None if self.spec is None else self.spec.to_dict(),
            "subgraphs": subs,
            "validate_impacts": bool(self.validate_impacts),
        }
        if self.sources is not None:
            meta["sources"] = self.sources
        return arrays, meta

    def save(self, path) -> Path:
        """Write the graph to ``path`` (.npz; see module docstring). Returns the path."""
        path = Path(path)
        arrays, meta = self._arrays_meta()
        meta["sha256"] = _content_hash(arrays, meta)
        payload = dict(arrays)
        payload["__meta__"] = np.array(json.dumps(meta, sort_keys=True))
        buf = io.BytesIO()
        np.savez_compressed(buf, **payload)
        atomic_write_bytes(path, _seal(buf.getvalue()), what="graph file")
        return path

    def with_sources(self, sources: dict | None) -> Graph:
        """The same graph recording ``sources`` (see :func:`source_hashes`)."""
        if sources is not None and not isinstance(sources, dict):
            raise ValueError("Graph.sources must be a dict or None")
        g = object.__new__(Graph)
        for f in fields(Graph):
            object.__setattr__(g, f.name, getattr(self, f.name))
        object.__setattr__(
            g,
            "sources",
            None if sources is None else json.loads(json.dumps(sources, sort_keys=True)),
        )
        return g

    def stale_sources(self, config=None) -> list[str]:
        """Recorded source files whose content changed (or vanished) since the build.

        ``config``: the config file the caller would build from; a different file than the
        recorded one, or a graph with no record, counts as stale.
        """
        rec = self.sources or {}
        out = []
        entries = []
        if config is not None:
            c = rec.get("config")
            if not c:
                return [f"{config} (the graph records no config file)"]
            entries.append(("config", c, Path(config)))
        for name, g in (rec.get("gaits") or {}).items():
            entries.append((f"gait of {name}", g, Path(g.get("path", ""))))
        for what, e, p in entries:
            try:
                ok = sha256_file(p) == e.get("sha256")
            except OSError:
                ok = False
            if not ok:
                out.append(f"{what} {p}")
        return out

    def verify(self, recompute: int = 64, seed: int = 0) -> None:
        """Check the semantics a content hash cannot: finite costs and states, index ranges,
        subgraphs consistent with the edges, and (for ``recompute`` > 0 seeded edges) the
        edge data recomputed from the nodes (costs, progress, contact margins, 1e-9 relative).

        Raises
        ------
        ValueError
            Naming the array and the first bad entry.
        """
        _verify_graph(self, recompute, seed)

    @classmethod
    def load(cls, path, verify: bool = True, recompute: int = 64) -> Graph:
        """Read a graph written by :meth:`save`, verifying schema, content hash and semantics.

        ``verify`` runs :meth:`verify` (finite values, index ranges, subgraphs consistent with
        the edges, ``recompute`` seeded edges recomputed from the nodes).

        Raises
        ------
        ValueError
            If the file is unreadable, truncated, of another schema, incomplete, its content
            hash does not match or its content fails the checks.
        """
        path = Path(path)
        try:
            if path.is_dir():
                raise ValueError(f"{path}: is a directory (allowed: a graph .npz file)")
            raw = path.read_bytes()
        except OSError as exc:
            raise ValueError(f"{path}: cannot read graph file: {exc.strerror or exc}") from exc
        raw = _unseal(raw, path)
        try:
            with np.load(io.BytesIO(raw), allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, Exception) as exc:
            raise ValueError(f"corrupted or unreadable graph file {path}: {exc}") from exc
        if "__meta__" not in data:
            raise ValueError(f"graph file {path}: no __meta__ record (not a gbmpc graph)")
        try:
            meta = json.loads(str(data.pop("__meta__")[()]))
        except (json.JSONDecodeError, TypeError, IndexError) as exc:
            raise ValueError(f"graph file {path}: unreadable __meta__ record") from exc
        if not isinstance(meta, dict) or meta.get("schema") != SCHEMA:
            got = meta.get("schema") if isinstance(meta, dict) else None
            raise ValueError(f"graph file {path}: schema must be {SCHEMA!r}, got {got!r}")
        stored = meta.pop("sha256", None)
        if stored != _content_hash(data, meta):
            raise ValueError(f"graph file {path}: content hash mismatch (file corrupted)")
        try:
            edges = EdgeSet(**{k[6:]: v for k, v in data.items() if k.startswith("edges.")})
            subs = {}
            for i, s in enumerate(meta["subgraphs"]):
                pre = f"subgraph.{i}."
                subs[s["name"]] = Subgraph(
                    float.fromhex(s["gamma"]),
                    int(s["N"]),
                    s["cost"],
                    data[pre + "first_edge"],
                    data[pre + "cost_to_go"],
                    data[pre + "policy"] if s["policy"] else None,
                    edges,
                    float.fromhex(s["speed"]) if "speed" in s else None,
                    float.fromhex(s.get("speed_weight", "0x0p+0")),
                    float.fromhex(s.get("time_weight", "0x0p+0")),
                    float.fromhex(s.get("distance_weight", "0x0p+0")),
                    s.get("horizon", "edges"),
                )
            spec = None if meta["spec"] is None else GraphSpec.from_dict(meta["spec"])
            sources = meta.get("sources")
            graph = cls(
                states=data["nodes.states"],
                modes=data["nodes.modes"],
                kinds=data["nodes.kinds"],
                motions=data["nodes.motions"],
                names=data["nodes.names"],
                T=data["T"],
                edges=edges,
                subgraphs=subs,
                spec=spec,
                validate_impacts=bool(meta.get("validate_impacts", True)),
                sources=sources if isinstance(sources, dict) else None,
            )
        except (KeyError, TypeError, IndexError, AttributeError) as exc:
            raise ValueError(f"graph file {path}: incomplete ({exc})") from exc
        except ValueError as exc:
            raise ValueError(f"graph file {path}: invalid content: {exc}") from exc
        if verify:
            try:
                graph.verify(recompute=recompute)
            except ValueError as exc:
                raise ValueError(f"graph file {path}: fails its checks: {exc}") from exc
        return graph


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


_SEAL = b"gbmpc-sha256:"


def _seal(data: bytes) -> bytes:
    """Append a whole-file SHA-256 as the zip archive comment (any flipped byte is caught)."""
    if len(data) < 22 or data[-22:-18] != b"PK\x05\x06" or data[-2:] != b"\0\0":
        raise RuntimeError("unexpected zip layout from numpy.savez")  # pragma: no cover
    n = len(_SEAL) + 64
    head = data[:-2] + n.to_bytes(2, "little") + _SEAL
    return head + hashlib.sha256(head).hexdigest().encode()


def _unseal(raw: bytes, path) -> bytes:
    n = len(_SEAL) + 64
    if len(raw) < n + 22 or raw[-n:-64] != _SEAL:
        raise ValueError(f"graph file {path}: truncated or not a gbmpc graph (no file seal)")
    if hashlib.sha256(raw[:-64]).hexdigest().encode() != raw[-64:]:
        raise ValueError(f"graph file {path}: file hash mismatch (file corrupted)")
    return raw


def _content_hash(arrays: dict[str, np.ndarray], meta: dict) -> str:
    h = hashlib.sha256()
    h.update(json.dumps(meta, sort_keys=True).encode())
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode() + b"\0" + a.dtype.str.encode() + b"\0" + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


# ----------------------------------------------------------------------------------------
# Sources and semantic checks
# ----------------------------------------------------------------------------------------
def source_hashes(spec: GraphSpec, config=None) -> dict:
    """SHA-256 of the config file (if given) and of every gait file of ``spec``."""
    out: dict = {}
    if config is not None:
        out["config"] = {"path": str(Path(config).resolve()), "sha256": sha256_file(config)}
    gaits = {}
    for m in spec.motions:
        if m.gait is not None:
            p = spec.gait_path(m)
            gaits[m.name] = {"path": str(p.resolve()), "sha256": sha256_file(p)}
    out["gaits"] = gaits
    return out


def _verify_graph(g: Graph, recompute: int, seed: int) -> None:
    E = g.edges
    k = len(E)
    T = g.T
    for name in ("cost_midpoint", "cost_exact", "progress", "min_normal", "cop_min", "cop_max"):
        a = getattr(E, name)
        if np.any(np.isinf(a)):
            raise ValueError(f"edges.{name} holds inf")
    if k:
        reg = ~E.is_impact
        if np.any(reg & ~np.isin(E.h, T)):
            i = int(np.flatnonzero(reg & ~np.isin(E.h, T))[0])
            raise ValueError(f"edges.h[{i}] = {E.h[i]!r} is not one of the transition times T")
        same = g.modes[E.src] == g.modes[E.dst]
        if np.any(reg & ~same):
            i = int(np.flatnonzero(reg & ~same)[0])
            raise ValueError(f"edge {i} changes mode without an impact")
        if np.any(E.is_impact & same):
            i = int(np.flatnonzero(E.is_impact & same)[0])
            raise ValueError(f"impact edge {i} does not change mode")
    for name, sg in g.subgraphs.items():
        fe, J = sg.first_edge, sg.cost_to_go
        if np.any(np.isnan(J)) or np.any(J == -np.inf):
            raise ValueError(f"subgraph {name!r}: cost_to_go holds NaN or -inf")
        # a speed motion's γ (its fitted speed-selecting cost) is negative walking backward
        if not math.isfinite(sg.gamma) or (sg.gamma < 0 and sg.speed is None):
            raise ValueError(
                f"subgraph {name!r}: gamma must be finite and >= 0 (negative only for a speed "
                f"motion), got {sg.gamma!r}"
            )
        has = fe >= 0
        if np.any(has != np.isfinite(J)):
            i = int(np.flatnonzero(has != np.isfinite(J))[0])
            raise ValueError(
                f"subgraph {name!r}: node {i} has first_edge {fe[i]} but cost_to_go {J[i]!r}"
            )
        nodes = np.flatnonzero(has)
        if np.any(E.src[fe[nodes]] != nodes):
            i = int(nodes[E.src[fe[nodes]] != nodes][0])
            raise ValueError(f"subgraph {name!r}: first_edge of node {i} does not start there")
        if sg.cost not in ("midpoint", "exact"):
            raise ValueError(f"subgraph {name!r}: cost must be 'midpoint' or 'exact'")
        w = E.weights(sg.gamma, sg.cost) if k else np.zeros(0)
        if nodes.size and np.any(~np.isfinite(w[fe[nodes]])):
            raise ValueError(f"subgraph {name!r}: a first edge has a non-finite weight")
    # a graph built by build_graph records its sources: its edges and subgraphs must then
    # follow from the nodes and the spec (hand-made graphs carry arbitrary edge data)
    if g.spec is not None and g.sources is not None:
        names = set(g.subgraphs)
        for m in g.spec.motions:
            if m.name not in names:
                raise ValueError(f"spec motion {m.name!r} has no subgraph")
            if g.subgraphs[m.name].gamma != m.gamma:
                raise ValueError(
                    f"subgraph {m.name!r}: gamma {g.subgraphs[m.name].gamma!r} differs from the "
                    f"spec's {m.gamma!r}"
                )
            if g.subgraphs[m.name].horizon != (m.horizon or "edges"):
                raise ValueError(
                    f"subgraph {m.name!r}: horizon {g.subgraphs[m.name].horizon!r} differs "
                    f"from the spec's {m.horizon or 'edges'!r}"
                )
        if recompute > 0 and k:
            _recompute_edges(g, recompute, seed)


def _recompute_edges(g: Graph, count: int, seed: int) -> None:
    from gbmpc.graph.evaluate import evaluate_chunk
    from gbmpc.model import BipedParams

    E = g.edges
    reg = np.flatnonzero(~E.is_impact)
    if not reg.size:
        return
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(reg, size=min(count, reg.size), replace=False))
    spec = g.spec
    params = BipedParams(**spec.robot) if spec is not None and spec.robot else BipedParams()
    costs = tuple(
        c for c in ("midpoint", "exact") if not np.all(np.isnan(getattr(E, "cost_" + c)[idx]))
    )
    options = {
        "costs": costs or ("midpoint",),
        "R": None if spec is None else spec.R_matrix(),
        "samples": 16 if spec is None else spec.samples,
        "margin_samples": 5 if spec is None else spec.margin_samples,
        "exact_nodes": 8 if spec is None else spec.exact_nodes,
    }
    _, out = evaluate_chunk(
        params,
        np.asarray(g.states),
        g.modes,
        g.kinds,
        E.src[idx],
        E.dst[idx],
        E.h[idx],
        options,
        force=True,
    )
    for name, a in out.items():
        stored = getattr(E, name)[idx]
        if name.startswith("cost_") and name[5:] not in options["costs"]:
            continue
        if np.all(np.isnan(stored)) and name not in ("progress",) and not name.startswith("cost"):
            continue  # margins not computed for this graph
        both = np.isnan(a) & np.isnan(stored)
        close = np.isclose(a, stored, rtol=1e-9, atol=1e-9) | both
        if not np.all(close):
            j = int(np.flatnonzero(~close)[0])
            raise ValueError(
                f"edges.{name}[{int(idx[j])}] = {stored[j]!r} does not match the value "
                f"recomputed from its nodes ({a[j]!r})"
            )
