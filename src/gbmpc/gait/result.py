"""The Gait result (waypoints, metrics, history) and its JSON schema ``gbmpc.gait/1``."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gbmpc import constraints as cons
from gbmpc import validation as val
from gbmpc.fileio import atomic_write_text
from gbmpc.validation import InputError

__all__ = ["Gait", "Waypoint", "SCHEMA", "WAYPOINTS", "NZ"]

SCHEMA = "gbmpc.gait/1"
WAYPOINTS = ("a", "b", "c", "d", "e", "f")
NZ = 21
#: Largest allowed speed weight γ (the shipped γ sweep reaches 20 000).
GAMMA_MAX = 1e6
_DOC_KEYS = (
    "schema",
    "kind",
    "gamma",
    "profile",
    "cost",
    "T1",
    "T",
    "waypoints",
    "metrics",
    "history",
    "design",
    "robot",
    "sources",
)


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
    robot : dict or None
        The robot (:class:`gbmpc.model.BipedParams` as a dict) the gait was designed for
        (None: not recorded, Table I assumed); a graph refuses a gait of another robot.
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
    robot: dict | None = None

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
        d = self._to_dict()
        if self.robot is not None:
            d["robot"] = _jsonable(self.robot)
        return d

    def _to_dict(self) -> dict:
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
        """Serialise in the schema ``gbmpc.gait/1`` (exact round trip); write to ``path``
        atomically (temporary file in the same folder, then ``os.replace``)."""
        s = json.dumps(self.to_dict(), indent=indent, allow_nan=False)
        if path is not None:
            atomic_write_text(path, s + "\n", what="gait file")
        return s

    @classmethod
    def from_dict(cls, d: dict, where: str | None = None) -> Gait:
        """Build from a ``gbmpc.gait/1`` document, validating every field.

        Raises
        ------
        InputError (a ValueError)
            Naming ``where`` (the file, if any) and the offending key.
        """
        try:
            return cls._from_dict(d)
        except InputError as exc:
            if where is not None:
                exc.at(where)
            raise
        except ValueError as exc:
            raise InputError(str(exc), None, where) from exc

    @classmethod
    def _from_dict(cls, d) -> Gait:
        if not isinstance(d, dict):
            raise InputError(f"must be a JSON object (schema {SCHEMA}), got {type(d).__name__}")
        if d.get("schema") != SCHEMA:
            raise InputError(f"must be {SCHEMA!r}, got {d.get('schema')!r}", "schema")
        val.check_keys(d, None, _DOC_KEYS, ("gamma", "profile", "cost", "T1", "T", "waypoints"))
        kind = val.check_choice(d.get("kind", "walk"), "kind", ("walk", "stand"))
        gamma = val.check_real(d["gamma"], "gamma", 0.0, GAMMA_MAX)
        profile = val.check_choice(d["profile"], "profile", ("physical", "paper"))
        cost = val.check_choice(d["cost"], "cost", ("exact", "midpoint"))
        T1 = val.check_real(d["T1"], "T1", 0.0, lo_open=True, hi=1e3, unit="s")
        T = val.check_real(d["T"], "T", 0.0, lo_open=True, hi=1e3, unit="s")
        if kind == "walk" and not T1 < T:
            raise InputError(f"must be < T = {T:g} s (allowed: (0, T)), got {T1!r}", "T1")
        raw = d["waypoints"]
        names = ("a",) if kind == "stand" else WAYPOINTS
        val.check_keys(raw, None, names, names, table="waypoints")
        wps = {}
        for k in names:
            w = val.check_keys(
                raw[k], None, ("q", "qd", "mode"), ("q", "qd", "mode"), table=f"waypoints.{k}"
            )
            q = val.check_vector(w["q"], f"waypoints.{k}.q", 5)
            qd = val.check_vector(w["qd"], f"waypoints.{k}.qd", 5)
            mode = val.check_mode(w["mode"], f"waypoints.{k}.mode")
            wps[k] = Waypoint(np.array(q, dtype=float), np.array(qd, dtype=float), mode)
        if kind == "walk":
            modes = [wps[k].mode for k in WAYPOINTS]
            if modes != ["L", "L", "L", "R", "R", "R"]:
                raise InputError(
                    f"modes must be L, L, L, R, R, R for a..f, got {modes}", "waypoints"
                )
        metrics, history, design = d.get("metrics", {}), d.get("history", []), d.get("design")
        if not isinstance(metrics, dict):
            raise InputError("must be an object", "metrics")
        if not isinstance(history, list):
            raise InputError("must be a list", "history")
        if design is not None and not isinstance(design, dict):
            raise InputError("must be an object or null", "design")
        robot = d.get("robot")
        if robot is not None:
            from gbmpc.model import BipedParams

            known = tuple(BipedParams.__dataclass_fields__)
            val.check_keys(robot, None, known, table="robot")
            try:
                BipedParams(**robot)
            except ValueError as exc:
                raise InputError(str(exc), "robot") from exc
        return cls(
            gamma=gamma,
            profile=profile,
            cost=cost,
            T1=T1,
            T=T,
            waypoints=wps,
            metrics=metrics,
            history=history,
            kind=kind,
            design=design,
            robot=None if robot is None else dict(robot),
        )

    @classmethod
    def from_json(cls, path) -> Gait:
        """Read a gait JSON file (a path; for JSON text use :meth:`from_json_text`).

        Raises
        ------
        InputError (a ValueError)
            The file is missing, not a regular file, not JSON or not a valid gait; the message
            names the file and the key.
        """
        if not isinstance(path, str | os.PathLike):
            raise InputError(
                f"must be a file path, got {type(path).__name__}", "path", "Gait.from_json"
            )
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            msg = getattr(exc, "strerror", None) or str(exc)
            raise InputError(f"cannot read gait file: {msg}", None, p) from exc
        return cls.from_json_text(text, where=str(p))

    @classmethod
    def from_json_text(cls, text: str, where: str | None = None) -> Gait:
        """Parse a gait from JSON text (schema ``gbmpc.gait/1``)."""
        if not isinstance(text, str):
            raise InputError(
                f"must be a str, got {type(text).__name__}", "text", where or "Gait.from_json_text"
            )
        try:
            d = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as exc:
            raise InputError(f"not valid JSON ({exc})", None, where or "gait JSON") from exc
        return cls.from_dict(d, where=where or "gait JSON")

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
