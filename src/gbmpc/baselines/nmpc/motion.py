"""What the NMPC tracks: a Motion (a gait's half cycle in stance coordinates, or a rest)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gbmpc.model import Biped, mirror

__all__ = ["Motion", "load_motion", "stand_motion", "to_stance"]


@dataclass
class Motion:
    """What the NMPC tracks for one motion of the scenario.

    ``kind`` "walk": ``gamma``, step time ``T``, and the gait's half cycle a → b → c in stance
    coordinates (mode L): ``x_a`` (post-impact), ``x_b``, ``x_c`` (pre-impact, the terminal
    target of every step), ``T1``. ``kind`` "stand": ``x_c`` is the stand-still state (q̇ = 0),
    ``T`` the time given to come to rest.
    """

    name: str
    kind: str
    gamma: float
    T: float
    x_c: np.ndarray
    x_a: np.ndarray | None = None
    x_b: np.ndarray | None = None
    T1: float | None = None

    def half_cycle(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈) of the gait's half cycle a → b → c (cubic Hermite pieces) at times t."""
        from gbmpc.transition import cubic

        t = np.clip(np.asarray(t, dtype=float), 0.0, self.T)
        if self.kind != "walk":
            q = np.broadcast_to(self.x_c[:5], t.shape + (5,)).copy()
            return q, np.zeros_like(q), np.zeros_like(q)
        out = [np.zeros(t.shape + (5,)) for _ in range(3)]
        first = t <= self.T1
        for mask, xa, xb, t0, h in (
            (first, self.x_a, self.x_b, 0.0, self.T1),
            (~first, self.x_b, self.x_c, self.T1, self.T - self.T1),
        ):
            for i in np.flatnonzero(mask):
                vals = cubic(xa, xb, h, float(t[i] - t0))
                for o, v in zip(out, vals, strict=True):
                    o[i] = v
        return out[0], out[1], out[2]


def to_stance(x: np.ndarray, mode: str) -> np.ndarray:
    """State (10,) in stance coordinates (mode L frame): x if mode L, C x if mode R.

    The mirror C is :func:`gbmpc.model.mirror` (the one mirror map of the package).
    """
    x = np.asarray(x, dtype=float)
    return x.copy() if mode == "L" else mirror(x)


#: Former private name of :func:`to_stance`.
_stance = to_stance


def load_motion(path, name: str | None = None) -> Motion:
    """A walking :class:`Motion` from a gait JSON file (schema gbmpc.gait/1)."""
    path = Path(path)
    from gbmpc.gait.result import Gait

    d = Gait.from_json(path).to_dict()  # the one validated gait-JSON parser
    wp = d["waypoints"]

    def x(k):
        return to_stance(np.array(wp[k]["q"] + wp[k]["qd"], dtype=float), wp[k]["mode"])

    nm = name or path.stem
    if d.get("kind", "walk") == "stand":
        xs = x("a")
        xs[5:] = 0.0
        return Motion(nm, "stand", 0.0, float(d["T"]), xs)
    return Motion(
        nm, "walk", float(d["gamma"]), float(d["T"]), x("c"), x("a"), x("b"), float(d["T1"])
    )


def stand_motion(biped: Biped, T: float = 0.8, name: str = "stand") -> Motion:
    """The stand-still motion of :func:`gbmpc.gait.stand_still` (posture, q̇ = 0)."""
    from gbmpc.gait import stand_still

    g = stand_still(biped)
    return Motion(name, "stand", 0.0, float(T), to_stance(g.x("a"), g.waypoints["a"].mode))
