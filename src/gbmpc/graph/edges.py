"""The edge set E of the graph (paper III-E) and its validation.

An edge ``e = (src, dst, h)`` carries the transition cost of its cubic (the frozen-midpoint
``J~*`` of eq. 8–12, ``cost_midpoint``, and/or the exact ``∫ uᵀRu`` along the cubic,
``cost_exact``), the progress ``Pr`` of eq. 15, a flag for the forced impact edges (``h = 0``,
cost 0, ``Pr = 0``) and contact margins along the cubic (minimum normal force, maximum friction
ratio ``|F_x| / F_y`` and the range of the centre of pressure, all NaN where not computed, e.g.
on impact edges).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

__all__ = ["EdgeSet", "KINDS", "check_impact_structure"]

#: Node kinds.
KINDS: tuple[str, str, str] = ("regular", "pre_impact", "post_impact")

_FLOAT_FIELDS = (
    "h",
    "cost_midpoint",
    "cost_exact",
    "progress",
    "min_normal",
    "max_friction",
    "cop_min",
    "cop_max",
)


@dataclass(frozen=True, eq=False)
class EdgeSet:
    """Edges of the graph as parallel arrays (one entry per edge).

    Parameters
    ----------
    src, dst : array of int32, shape (k,)
        Source and destination node indices.
    h : array of float, shape (k,)
        Transition time [s]; 0 exactly for impact edges, > 0 otherwise.
    cost_midpoint, cost_exact : array of float, shape (k,)
        Transition cost (midpoint ``J~*`` / exact integral).  NaN = not computed (then that
        cost cannot be used by :func:`~gbmpc.graph.solve_dp`); otherwise finite and ≥ 0.
    progress : array of float, shape (k,)
        ``Pr^x`` of eq. 15 [m], finite.
    is_impact : array of bool, shape (k,)
        Forced impact edge (pre-impact node → its post-impact node).
    min_normal, max_friction, cop_min, cop_max : array of float, shape (k,), optional
        Contact margins along the cubic; NaN = not computed.  Default: all NaN.

    Arrays are copied, converted to their dtypes and made read-only.  Equality (``==``) is
    bit-exact equality of all arrays (NaNs in the same places compare equal).
    """

    src: np.ndarray
    dst: np.ndarray
    h: np.ndarray
    cost_midpoint: np.ndarray
    cost_exact: np.ndarray
    progress: np.ndarray
    is_impact: np.ndarray
    min_normal: np.ndarray | None = None
    max_friction: np.ndarray | None = None
    cop_min: np.ndarray | None = None
    cop_max: np.ndarray | None = None

    def __post_init__(self) -> None:
        try:
            k = len(np.atleast_1d(np.asarray(self.src)))
        except TypeError as exc:  # pragma: no cover - defensive
            raise ValueError("EdgeSet.src must be an array") from exc
        for name in ("src", "dst"):
            a = np.asarray(getattr(self, name))
            if a.ndim != 1 or a.shape[0] != k:
                raise ValueError(f"EdgeSet.{name} must have shape ({k},), got {a.shape}")
            if a.size and not np.issubdtype(a.dtype, np.integer):
                if not np.all(np.equal(np.mod(a, 1), 0)):
                    raise ValueError(f"EdgeSet.{name} must hold integers")
            if a.size and (a.min() < 0 or a.max() > np.iinfo(np.int32).max):
                raise ValueError(f"EdgeSet.{name} must hold node indices in [0, 2**31)")
            self._set(name, a.astype(np.int32))
        for name in _FLOAT_FIELDS:
            v = getattr(self, name)
            if v is None:
                v = np.full(k, np.nan)
            a = np.asarray(v, dtype=np.float64)
            if a.shape != (k,):
                raise ValueError(f"EdgeSet.{name} must have shape ({k},), got {a.shape}")
            self._set(name, a.astype(np.float64, copy=True))
        imp = np.asarray(self.is_impact)
        if imp.shape != (k,):
            raise ValueError(f"EdgeSet.is_impact must have shape ({k},), got {imp.shape}")
        if imp.dtype != np.bool_:
            if not np.all((imp == 0) | (imp == 1)):
                raise ValueError("EdgeSet.is_impact must be boolean")
        self._set("is_impact", imp.astype(bool))
        self._validate_values()
        for f in fields(self):
            getattr(self, f.name).setflags(write=False)

    def _set(self, name: str, value: np.ndarray) -> None:
        object.__setattr__(self, name, np.array(value, copy=True))

    def _validate_values(self) -> None:
        if not np.all(np.isfinite(self.h)) or np.any(self.h < 0):
            raise ValueError("EdgeSet.h must be finite and >= 0")
        imp = self.is_impact
        if np.any(self.h[imp] != 0.0):
            raise ValueError("EdgeSet.h must be 0 on impact edges (is_impact)")
        if np.any(self.h[~imp] <= 0.0):
            bad = int(np.flatnonzero(self.h[~imp] <= 0.0)[0])
            raise ValueError(f"EdgeSet.h must be > 0 on non-impact edges (edge {bad})")
        for name in ("cost_midpoint", "cost_exact"):
            c = getattr(self, name)
            given = ~np.isnan(c)
            if np.any(~np.isfinite(c[given])) or np.any(c[given] < 0):
                raise ValueError(f"EdgeSet.{name} must be NaN (not computed) or finite >= 0")
            if np.any(c[imp & given] != 0.0):
                raise ValueError(f"EdgeSet.{name} must be 0 on impact edges")
        if not np.all(np.isfinite(self.progress)):
            raise ValueError("EdgeSet.progress must be finite")
        if np.any(self.progress[imp] != 0.0):
            raise ValueError("EdgeSet.progress must be 0 on impact edges")
        for name in ("min_normal", "cop_min", "cop_max"):
            if np.any(np.isinf(getattr(self, name))):
                raise ValueError(f"EdgeSet.{name} must be finite or NaN")
        if np.any(self.max_friction < 0):
            raise ValueError("EdgeSet.max_friction must be >= 0 (inf allowed) or NaN")

    # ------------------------------------------------------------------------------
    def __len__(self) -> int:
        return int(self.src.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, EdgeSet):
            return NotImplemented
        return all(_bit_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def empty(cls) -> EdgeSet:
        """An edge set with no edges."""
        z = np.zeros(0)
        return cls(np.zeros(0, np.int32), np.zeros(0, np.int32), z, z, z, z, np.zeros(0, bool))

    @classmethod
    def from_arrays(cls, **arrays) -> EdgeSet:
        """Build from keyword arrays; missing cost/margin arrays default to NaN."""
        k = len(np.asarray(arrays["src"]))
        for name in ("cost_midpoint", "cost_exact"):
            arrays.setdefault(name, np.full(k, np.nan))
        arrays.setdefault("is_impact", np.zeros(k, bool))
        return cls(**arrays)

    def arrays(self) -> dict[str, np.ndarray]:
        """All arrays by field name."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def cost(self, which: str = "midpoint") -> np.ndarray:
        """The transition cost array ``cost_<which>`` (``which`` in midpoint, exact)."""
        if which not in ("midpoint", "exact"):
            raise ValueError(f"cost must be 'midpoint' or 'exact', got {which!r}")
        return getattr(self, f"cost_{which}")

    def weights(
        self,
        gamma: float,
        cost: str = "midpoint",
        speed: float | None = None,
        speed_weight: float = 0.0,
        time_weight: float = 0.0,
        distance_weight: float = 0.0,
    ) -> np.ndarray:
        """Edge weights (float64, shape (k,)).

        ``w_e = c_e - gamma * Pr_e`` (eq. 14).  A speed motion adds a price of time
        ``time_weight * h_e`` and, with a commanded ``speed`` v* [m/s],
        ``speed_weight * (Pr_e - v* h_e)^2`` (the squared distance by which the edge runs
        ahead of or behind a reference moving at v*) and ``distance_weight * |Pr_e - v* h_e|``
        (the same distance, L1); all are zero on impact edges (h = Pr = 0).
        """
        c = self.cost(cost)
        if np.any(np.isnan(c)):
            n = int(np.isnan(c).sum())
            raise ValueError(f"cost {cost!r} is not computed on {n} edge(s) (NaN)")
        w = c - float(gamma) * self.progress
        if time_weight:
            w = w + float(time_weight) * self.h
        if speed is not None and (speed_weight or distance_weight):
            d = self.progress - float(speed) * self.h
            w = w + float(speed_weight) * d * d + float(distance_weight) * np.abs(d)
        return w

    def subset(self, mask_or_index) -> EdgeSet:
        """A new edge set holding the selected edges (boolean mask or index array)."""
        sel = np.asarray(mask_or_index)
        return EdgeSet(**{k: v[sel] for k, v in self.arrays().items()})

    @staticmethod
    def concatenate(parts: list[EdgeSet]) -> EdgeSet:
        """Concatenate edge sets in order."""
        if not parts:
            return EdgeSet.empty()
        keys = parts[0].arrays().keys()
        return EdgeSet(**{k: np.concatenate([p.arrays()[k] for p in parts]) for k in keys})

    def contact_ok(self, mu: float, foot_heel: float, foot_toe: float) -> np.ndarray:
        """Boolean mask: contact-valid edges.

        An impact edge is always valid.  Any other edge is valid iff its margins are computed
        and ``min_normal > 0``, ``max_friction <= mu`` and ``-foot_heel <= cop_min``,
        ``cop_max <= foot_toe``.
        """
        with np.errstate(invalid="ignore"):
            ok = (
                (self.min_normal > 0.0)
                & (self.max_friction <= mu)
                & (self.cop_min >= -foot_heel)
                & (self.cop_max <= foot_toe)
            )
        return ok | self.is_impact


def _bit_equal(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def check_impact_structure(edges: EdgeSet, kinds, n_nodes: int | None = None) -> None:
    """Validate the impact structure of an edge set against the node kinds.

    Rules: every edge's nodes exist; an impact edge runs from a pre-impact to a post-impact
    node; each pre-impact node has exactly one outgoing edge, its impact edge; each
    post-impact node has exactly one incoming edge, an impact edge.

    Raises
    ------
    ValueError
        Naming the first offending node or edge.
    """
    kinds = np.asarray(kinds, dtype=str)
    n = len(kinds) if n_nodes is None else int(n_nodes)
    if len(kinds) != n:
        raise ValueError(f"kinds must have length {n}, got {len(kinds)}")
    bad = set(np.unique(kinds)) - set(KINDS)
    if bad:
        raise ValueError(f"kinds must be in {KINDS}, got {sorted(bad)}")
    if len(edges) and (edges.src.max() >= n or edges.dst.max() >= n):
        raise ValueError(f"edge endpoint out of range: the graph has {n} nodes")
    imp = edges.is_impact
    pre, post = kinds == "pre_impact", kinds == "post_impact"
    wrong = ~pre[edges.src[imp]] | ~post[edges.dst[imp]]
    if np.any(wrong):
        e = int(np.flatnonzero(imp)[np.flatnonzero(wrong)[0]])
        raise ValueError(f"impact edge {e} must run from a pre-impact to a post-impact node")
    out_deg = np.bincount(edges.src, minlength=n)
    in_deg = np.bincount(edges.dst, minlength=n)
    imp_out = np.bincount(edges.src[imp], minlength=n)
    imp_in = np.bincount(edges.dst[imp], minlength=n)
    for node in np.flatnonzero(pre):
        if out_deg[node] != 1 or imp_out[node] != 1:
            raise ValueError(
                f"pre-impact node {node} must have exactly one outgoing edge, its impact edge "
                f"(has {out_deg[node]} outgoing, {imp_out[node]} impact)"
            )
    for node in np.flatnonzero(post):
        if in_deg[node] != 1 or imp_in[node] != 1:
            raise ValueError(
                f"post-impact node {node} must be entered only through its impact edge "
                f"(has {in_deg[node]} incoming, {imp_in[node]} impact)"
            )
