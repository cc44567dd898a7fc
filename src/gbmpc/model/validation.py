"""Argument checks shared by every layer: modes, impacts, real vectors and scalars.

Each raises ValueError with one line naming the argument and what is allowed.
"""

from __future__ import annotations

import numpy as np

from gbmpc.model.conventions import IMPACTS, MODES

__all__ = ["check_mode", "check_impact", "check_vector", "check_real"]


def check_mode(mode: str, name: str = "mode") -> str:
    """Return ``mode`` if it is ``"L"`` or ``"R"``, else raise ValueError naming ``name``."""
    if mode not in MODES:
        raise ValueError(f"{name} must be 'L' or 'R', got {mode!r}")
    return mode


def check_impact(kind: str, name: str = "kind") -> str:
    """Return ``kind`` if it is ``"LR"`` or ``"RL"``, else raise ValueError naming ``name``."""
    if kind not in IMPACTS:
        raise ValueError(f"{name} must be 'LR' or 'RL', got {kind!r}")
    return kind


def check_vector(x, name: str, n: int | tuple[int, ...], batch: bool = False) -> np.ndarray:
    """Validate a real vector argument.

    Parameters
    ----------
    x : array_like
        The value.
    name : str
        Argument name used in the error message.
    n : int or tuple of int
        Allowed length(s) of the last axis.
    batch : bool
        If True, accept shape (n,) or (k, n); else only (n,).

    Returns
    -------
    numpy.ndarray
        ``x`` as a float array.

    Raises
    ------
    ValueError
        If the shape is wrong or any entry is not finite.
    """
    if type(x) is np.ndarray and x.dtype == np.float64 and x.ndim == 1 and x.shape[0] == n:
        s = float(x @ x)  # NaN or inf if any entry is; a cheap check for the hot path
        if s == s and s != np.inf:
            return x
    sizes = (n,) if isinstance(n, int) else tuple(n)
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real array, got {type(x).__name__}") from exc
    ok_ndim = a.ndim in ((1, 2) if batch else (1,))
    if not ok_ndim or a.shape[-1] not in sizes:
        want = " or ".join(f"({s},)" for s in sizes)
        if batch:
            want += " or (k, n)"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a}")
    return a


def check_real(name, value, lo=None, hi=None, lo_open=False, hi_open=False) -> None:
    if not isinstance(value, (int, float, np.floating, np.integer)) or isinstance(value, bool):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    bad = (lo is not None and (v <= lo if lo_open else v < lo)) or (
        hi is not None and (v >= hi if hi_open else v > hi)
    )
    if bad:
        lb = "-inf" if lo is None else f"{lo:g}"
        ub = "inf" if hi is None else f"{hi:g}"
        left = "(" if lo_open or lo is None else "["
        right = ")" if hi_open or hi is None else "]"
        rng = f"{left}{lb}, {ub}{right}"
        raise ValueError(f"{name} must be in {rng}, got {value!r}")


#: Former private name of :func:`check_real`.
_require = check_real
