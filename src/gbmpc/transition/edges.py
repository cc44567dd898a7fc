"""Validation of edge batches shared by the transition modules (x0, x1, h, mode, R)."""

from __future__ import annotations

import numpy as np

from gbmpc.model import MODES, check_mode, check_vector

__all__ = ["as_edges", "check_weight", "H_MIN", "H_MAX", "STATE_MAX"]

#: Allowed transition times of an edge [s]: below 1 µs the cubic's coefficients (∝ 1/h³)
#: leave the float range for ordinary states; no motion lasts 10⁶ s.
H_MIN = 1e-6
H_MAX = 1e6
#: Largest allowed |entry| of a state (rad, rad/s) given to the edge functions.
STATE_MAX = 1e6


def as_edges(x0, x1, h, positive_h: bool = True):
    """Validate and broadcast an edge batch (x0, x1 (10,) or (k, 10); h scalar or (k,) [s]).

    Returns x0 (k, 10), x1 (k, 10), h (k,), and ``batched`` (False for a single edge).
    ``positive_h=False`` leaves the sign of h to the caller (impact edges have h = 0).
    """
    x0 = check_vector(x0, "x0", 10, batch=True)
    x1 = check_vector(x1, "x1", 10, batch=True)
    if isinstance(h, str | bytes | bool) or np.iscomplexobj(h):
        raise ValueError(f"h must be a real scalar or (k,) array, got {type(h).__name__}")
    try:
        h_arr = np.asarray(h, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"h must be a real scalar or (k,) array, got {type(h).__name__}") from exc
    if h_arr.ndim > 1:
        raise ValueError(f"h must be a scalar or have shape (k,), got {h_arr.shape}")
    if not np.all(np.isfinite(h_arr)):
        raise ValueError(f"h must be finite, got {h_arr}")
    if positive_h and np.any(h_arr <= 0.0):
        raise ValueError(
            f"h must be > 0, a transition time in [{H_MIN:g}, {H_MAX:g}] s (allowed: "
            f"[{H_MIN:g}, {H_MAX:g}]), got {h_arr}"
        )
    if positive_h and np.any((h_arr < H_MIN) | (h_arr > H_MAX)):
        raise ValueError(
            f"h must be a transition time in [{H_MIN:g}, {H_MAX:g}] s (allowed: "
            f"[{H_MIN:g}, {H_MAX:g}]), got {h_arr}"
        )
    for nm, a in (("x0", x0), ("x1", x1)):
        big = float(a @ a) > STATE_MAX**2 if a.ndim == 1 else np.max(np.abs(a), initial=0.0)
        if big is True or (big is not False and big > STATE_MAX):
            raise ValueError(f"{nm} entries must satisfy |x| <= {STATE_MAX:g} (allowed range)")
    batched = x0.ndim == 2 or x1.ndim == 2 or h_arr.ndim == 1
    sizes = {a.shape[0] for a in (x0, x1) if a.ndim == 2}
    if h_arr.ndim == 1:
        sizes.add(h_arr.shape[0])
    if len(sizes) > 1:
        sizes.discard(1)
    if len(sizes) > 1:
        raise ValueError(
            f"x0, x1 and h have incompatible batch sizes: x0 {x0.shape}, x1 {x1.shape}, "
            f"h {h_arr.shape}"
        )
    k = sizes.pop() if sizes else 1
    x0 = np.broadcast_to(np.atleast_2d(x0), (k, 10))
    x1 = np.broadcast_to(np.atleast_2d(x1), (k, 10))
    h_arr = np.broadcast_to(np.atleast_1d(h_arr), (k,))
    return x0, x1, h_arr, batched


def _mode_groups(mode, k: int):
    """Split k edges by mode: list of (mode, index array) and the per-edge mode array."""
    if isinstance(mode, str):
        check_mode(mode, "mode")
        return [(mode, np.arange(k))], np.full(k, mode)
    try:
        m = np.asarray(mode)
    except Exception as exc:  # pragma: no cover - defensive
        raise ValueError(f"mode must be 'L', 'R' or an array of them, got {mode!r}") from exc
    if m.ndim == 0:
        raise ValueError(f"mode must be 'L', 'R' or an array of {k} of them, got {mode!r}")
    if m.ndim != 1 or m.shape[0] != k:
        raise ValueError(f"mode must be 'L', 'R' or an array of {k} of them, got shape {m.shape}")
    m = m.astype(object)
    bad = ~np.isin(m, np.array(MODES, dtype=object))
    if np.any(bad):
        raise ValueError(f"mode entries must be 'L' or 'R', got {m[bad][0]!r}")
    groups = [(md, np.flatnonzero(m == md)) for md in MODES]
    return [(md, idx) for md, idx in groups if idx.size], m.astype("<U1")


def check_weight(R, name: str = "R") -> np.ndarray:
    """Validate the input weight R (6, 6): finite, symmetric, positive semi-definite.

    ``None`` gives the identity (model.md default).
    """
    if R is None:
        return np.eye(6)
    try:
        R = np.asarray(R, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real (6, 6) array") from exc
    if R.shape != (6, 6):
        raise ValueError(f"{name} must have shape (6, 6), got {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError(f"{name} must be finite")
    scale = max(1.0, float(np.max(np.abs(R))))
    if np.max(np.abs(R - R.T)) > 1e-12 * scale:
        raise ValueError(f"{name} must be symmetric")
    if np.min(np.linalg.eigvalsh(R)) < -1e-12 * scale:
        raise ValueError(f"{name} must be positive semi-definite")
    return R


def _out(values, batched):
    return values if batched else values[0]
