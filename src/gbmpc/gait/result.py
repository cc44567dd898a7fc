"""The Gait result (waypoints, metrics, history) and its JSON schema ``gbmpc.gait/1``."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from gbmpc import constraints as cons

__all__ = ["Gait", "Waypoint", "SCHEMA", "WAYPOINTS", "NZ"]

SCHEMA = "gbmpc.gait/1"
WAYPOINTS = ("a", "b", "c", "d", "e", "f")
NZ = 21


@dataclass
class Waypoint:
    """A waypoint x = (q, q̇) with its mode."""

    q: np.ndarray
    qd: np.ndarray
    mode: str

    @property
    def x(self) -> np.ndarray:
        return np.concatenate([self.q, self.qd])

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, Waypoint)
            and self.mode == other.mode
            and np.array_equal(self.q, other.q)
            and np.array_equal(self.qd, other.qd)
        )


@dataclass
class Gait:
    """A gait cycle (or a one-waypoint stand-still motion) with its metrics.

    Attributes
    ----------
    gamma, profile, cost : the design's gamma, profile and objective transition cost.
    T1, T : float
        Times a -> b and a -> c [s] (stand-still: both the self-loop time h).
    waypoints : dict of str to Waypoint
        ``a .. f`` for a walk (modes L, L, L, R, R, R); only ``a`` for a stand-still.
    metrics : dict
        J_cycle under both costs, speed, step length, margins, ... (see :func:`evaluate_gait`).
    history : list of dict
        Optimiser stages (start, method, evaluations, objective, time, success, message).
    kind : {"walk", "stand"}
    design : dict or None
        The :class:`GaitDesign` as a dict.
    """

    gamma: float
    profile: str
    cost: str
    T1: float
    T: float
    waypoints: dict
    metrics: dict = field(default_factory=dict)
    history: list = field(default_factory=list)
    kind: str = "walk"
    design: dict | None = None

    # ---- convenience
    def x(self, name: str) -> np.ndarray:
        return self.waypoints[name].x

    @property
    def J_cycle(self) -> float:
        """J_cycle (17) under the gait's own objective cost."""
        return float(self.metrics[f"J_cycle_{self.cost}"])

    @property
    def speed(self) -> float:
        return float(self.metrics["speed"])

    @property
    def step_length(self) -> float:
        return float(self.metrics["step_length"])

    def edges(self) -> list[tuple[str, str, float, str]]:
        """Edges of the full cycle (from, to, h, mode); impacts are c => d and f => a."""
        if self.kind == "stand":
            return [("a", "a", self.T, self.waypoints["a"].mode)]
        h2 = self.T - self.T1
        return [
            ("a", "b", self.T1, "L"),
            ("b", "c", h2, "L"),
            ("d", "e", self.T1, "R"),
            ("e", "f", h2, "R"),
        ]

    def z(self, biped) -> np.ndarray:
        """The decision vector of this gait (for warm starts)."""
        if self.kind != "walk":
            raise ValueError("a stand-still motion has no gait decision vector")
        qc = self.waypoints["c"].q
        p_l, p_r = biped.ankle_positions(qc)
        z = np.zeros(NZ)
        z[0:10] = self.x("b")
        z[10:13] = qc[[0, 1, 3]]
        z[13] = p_r[0] - p_l[0]
        z[14:19] = self.waypoints["c"].qd
        z[19], z[20] = self.T1, self.T
        return z

    def sample(self, biped, n: int = 200) -> dict:
        """The full cycle sampled at ``n`` times (for plots): t, q, qd, u, force, cop, mode,
        stance_x (world x of the stance ankle; the left foot at 0 in the first half)."""
        if self.kind == "stand":
            segs = [("a", "a", self.T, self.waypoints["a"].mode, 0.0)]
        else:
            st = self.step_length if "step_length" in self.metrics else 0.0
            segs = [(a, b, h, md, 0.0 if md == "L" else st) for a, b, h, md in self.edges()]
        total = sum(sg[2] for sg in segs)
        out = {k: [] for k in ("t", "q", "qd", "u", "force", "cop", "mode", "stance_x")}
        t0 = 0.0
        for a, b, h, md, sx in segs:
            k = max(2, int(round(n * h / total)))
            ss = np.linspace(0.0, 1.0, k, endpoint=False)
            q, qd, v = cons.hermite(self.x(a), self.x(b), h, ss)
            gr = biped.ground_reaction_batch(q, qd, v, md)
            out["t"].append(t0 + ss * h)
            out["q"].append(q)
            out["qd"].append(qd)
            out["u"].append(biped.inverse_dynamics_batch(q, qd, v, md))
            out["force"].append(gr["force"])
            out["cop"].append(gr["cop"])
            out["mode"].append(np.array([md] * k))
            out["stance_x"].append(np.full(k, sx))
            t0 += h
        return {k: np.concatenate(v) for k, v in out.items()}

    def plot(self, path=None):
        """Stick figures, joint angles, torques and ground reaction (by :mod:`gbmpc.viz`)."""
        from gbmpc import viz

        return viz.plot_gait(self, path)

    # ---- JSON
    def to_dict(self) -> dict:
        return {
            "schema": SCHEMA,
            "kind": self.kind,
            "gamma": float(self.gamma),
            "profile": self.profile,
            "cost": self.cost,
            "T1": float(self.T1),
            "T": float(self.T),
            "waypoints": {
                k: {"q": [float(v) for v in w.q], "qd": [float(v) for v in w.qd], "mode": w.mode}
                for k, w in self.waypoints.items()
            },
            "metrics": _jsonable(self.metrics),
            "history": _jsonable(self.history),
            "design": _jsonable(self.design),
        }

    def to_json(self, path=None, indent: int | None = 1) -> str:
        """Serialise in the schema ``gbmpc.gait/1`` (exact round trip); write to ``path``."""
        s = json.dumps(self.to_dict(), indent=indent, allow_nan=False)
        if path is not None:
            with open(path, "w") as fh:
                fh.write(s + "\n")
        return s

    @classmethod
    def from_dict(cls, d: dict) -> Gait:
        if d.get("schema") != SCHEMA:
            raise ValueError(f"not a {SCHEMA} document (schema = {d.get('schema')!r})")
        wps = {}
        for k, w in d["waypoints"].items():
            q, qd = np.array(w["q"], dtype=float), np.array(w["qd"], dtype=float)
            if q.shape != (5,) or qd.shape != (5,) or w["mode"] not in ("L", "R"):
                raise ValueError(f"waypoint {k!r}: need q, qd of 5 floats and mode 'L' or 'R'")
            wps[k] = Waypoint(q, qd, w["mode"])
        return cls(
            gamma=float(d["gamma"]),
            profile=d["profile"],
            cost=d["cost"],
            T1=float(d["T1"]),
            T=float(d["T"]),
            waypoints=wps,
            metrics=d.get("metrics", {}),
            history=d.get("history", []),
            kind=d.get("kind", "walk"),
            design=d.get("design"),
        )

    @classmethod
    def from_json(cls, s: str) -> Gait:
        """Parse a JSON string, or read a file if ``s`` is a path."""
        text = s
        if not s.lstrip().startswith("{"):
            with open(s) as fh:
                text = fh.read()
        return cls.from_dict(json.loads(text))

    def __eq__(self, other) -> bool:
        return isinstance(other, Gait) and self.to_dict() == other.to_dict()


def _jsonable(o):
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, (bool, np.bool_)):
        return bool(o)
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (float, np.floating)):
        v = float(o)
        return v if np.isfinite(v) else None
    return o
