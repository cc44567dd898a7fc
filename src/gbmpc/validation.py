"""One validation module: every public entry point and config loader checks its input here.

Every check raises a one-line :class:`ValueError` (or :class:`TypeError` for a value of the
wrong kind where the caller asks for it) whose message starts with the field's name and, for a
range, names the allowed range: ``"h must be >= 1e-06 s (allowed: [1e-06, 1e+06]), got 0"``.
The CLI prints such a message as ``gbmpc: error: <file>: <key>: <problem>`` and exits with 2.

Conventions
-----------
* Arrays: real (bool, complex and object arrays are refused, never cast), finite, of a stated
  shape.  ``check_vector`` keeps a fast path for a float64 (n,) array (the per-tick callers).
* Scalars: ``check_real`` / ``check_int`` refuse bool, strings, complex and NaN/inf, and name
  the allowed interval.  ``check_choice`` names the allowed strings.
* :class:`InputError` is a ValueError with a ``where`` (file) and ``key`` that formats as
  ``<where>: <key>: <problem>``; config loaders raise it so that the file and key are named.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping

import numpy as np

__all__ = [
    "InputError",
    "MODES",
    "IMPACTS",
    "check_mode",
    "check_impact",
    "check_vector",
    "check_array",
    "check_real_array",
    "VECTOR_MAX",
    "check_real",
    "check_range",
    "check_int",
    "check_bool",
    "check_choice",
    "check_keys",
    "one_line",
    "as_input_error",
]

MODES = ("L", "R")
IMPACTS = ("LR", "RL")


class InputError(ValueError):
    """A user-input error naming where (a file or an API entry point) and which key.

    ``str(err)`` is ``"<where>: <key>: <problem>"`` (parts that are None are left out).
    """

    def __init__(self, problem: str, key: str | None = None, where: str | None = None):
        self.problem = one_line(problem)
        self.key = key
        self.where = None if where is None else str(where)
        super().__init__(self._text())

    def _text(self) -> str:
        return ": ".join(p for p in (self.where, self.key, self.problem) if p)

    def at(self, where) -> InputError:
        """The same error located in ``where`` (e.g. the file name); keeps an existing one."""
        if self.where is None:
            self.where = str(where)
            self.args = (self._text(),)
        return self

    def __str__(self) -> str:
        return self._text()


def one_line(text) -> str:
    """Collapse a message onto one line (newlines to '; ', runs of spaces to one)."""
    s = str(text).replace("\r", " ").replace("\n", "; ")
    return " ".join(s.split())


def _short(v, n: int = 60) -> str:
    s = repr(v)
    return s if len(s) <= n else s[: n - 3] + "..."


def _fmt(x: float) -> str:
    return f"{x:g}"


def _interval(lo, hi, lo_open, hi_open) -> str:
    a = "(" if lo_open else "["
    b = ")" if hi_open else "]"
    return f"{a}{'-inf' if lo is None else _fmt(lo)}, {'inf' if hi is None else _fmt(hi)}{b}"


# ------------------------------------------------------------------------------- strings
def check_mode(mode, name: str = "mode") -> str:
    """Return ``mode`` if it is ``"L"`` or ``"R"``, else a ValueError naming ``name``."""
    if not isinstance(mode, str) or mode not in MODES:
        raise ValueError(f"{name} must be 'L' or 'R', got {_short(mode)}")
    return mode


def check_impact(kind, name: str = "kind") -> str:
    """Return ``kind`` if it is ``"LR"`` or ``"RL"``, else a ValueError naming ``name``."""
    if not isinstance(kind, str) or kind not in IMPACTS:
        raise ValueError(f"{name} must be 'LR' or 'RL', got {_short(kind)}")
    return kind


def check_choice(v, name: str, allowed: Iterable[str]) -> str:
    """``v`` must be one of the strings ``allowed``."""
    allowed = tuple(allowed)
    if not isinstance(v, str) or v not in allowed:
        raise ValueError(
            f"{name} must be one of {', '.join(map(repr, allowed))} (allowed: "
            f"{', '.join(allowed)}), got {_short(v)}"
        )
    return v


def check_bool(v, name: str) -> bool:
    """``v`` must be a bool (true/false in TOML), not a string or a number."""
    if not isinstance(v, bool | np.bool_):
        raise ValueError(f"{name} must be true or false, got {_short(v)}")
    return bool(v)


# ------------------------------------------------------------------------------- scalars
def check_real(
    v,
    name: str,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """A finite real scalar in the interval (lo, hi) (ends open or closed) as a float.

    Refuses bool, strings, complex, arrays and NaN/inf; the message names the interval.
    """
    if isinstance(v, bool | np.bool_) or not isinstance(v, int | float | np.integer | np.floating):
        if isinstance(v, np.ndarray) and v.ndim == 0 and v.dtype.kind in "iuf":
            v = v.item()
        else:
            raise ValueError(
                f"{name} must be a real number (allowed: {_interval(lo, hi, lo_open, hi_open)}"
                f"{' ' + unit if unit else ''}), got {_short(v)}"
            )
    try:
        x = float(v)
    except OverflowError:
        x = math.inf
    rng = f"allowed: {_interval(lo, hi, lo_open, hi_open)}{' ' + unit if unit else ''}"
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite ({rng}), got {_short(v)}")
    if lo is not None and (x <= lo if lo_open else x < lo):
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {_fmt(lo)} ({rng}), got {v!r}")
    if hi is not None and (x >= hi if hi_open else x > hi):
        raise ValueError(f"{name} must be {'<' if hi_open else '<='} {_fmt(hi)} ({rng}), got {v!r}")
    return x


def check_range(
    name: str,
    v,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """:func:`check_real` in (name, value) order, with the range message of ``BipedParams``.

    A finite real scalar outside the interval raises ``"<name> must be in (lo, hi], got v"``;
    a value that is not a finite real scalar raises :func:`check_real`'s message.
    """
    try:
        return check_real(v, name, lo, hi, lo_open, hi_open)
    except ValueError as exc:
        try:
            check_real(v, name)
        except ValueError:
            raise exc from None  # not a finite real number: check_real's message
        raise ValueError(
            f"{name} must be in {_interval(lo, hi, lo_open, hi_open)}, got {v!r}"
        ) from None


def check_int(v, name: str, lo: int | None = None, hi: int | None = None) -> int:
    """An integer (not bool, not a float such as 1e9) in [lo, hi]."""
    rng = f"allowed: integers in [{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"
    if isinstance(v, bool | np.bool_) or not isinstance(v, int | np.integer):
        raise ValueError(f"{name} must be an integer ({rng}), got {_short(v)}")
    x = int(v)
    if lo is not None and x < lo:
        raise ValueError(f"{name} must be >= {lo} ({rng}), got {x}")
    if hi is not None and x > hi:
        raise ValueError(f"{name} must be <= {hi} ({rng}), got {x}")
    return x


# ------------------------------------------------------------------------------- arrays
def _as_real_array(x, name: str) -> np.ndarray:
    if isinstance(x, str | bytes):
        raise ValueError(f"{name} must be a real array, got {type(x).__name__}")
    try:
        a = np.asarray(x)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{name} must be a real array, got {type(x).__name__}") from exc
    if a.dtype.kind == "c":
        raise ValueError(f"{name} must be real, got a complex array")
    if a.dtype.kind not in "iuf":
        if a.dtype.kind == "O":
            try:
                b = a.astype(float)
            except (TypeError, ValueError, OverflowError) as exc:
                raise ValueError(f"{name} must be a real array of numbers") from exc
            if any(isinstance(e, bool | complex | np.complexfloating) for e in a.flat):
                raise ValueError(f"{name} must be a real array of numbers")
            return b
        raise ValueError(f"{name} must be a real array, got dtype {a.dtype}")
    return a.astype(float, copy=False)


#: Largest |entry| check_vector accepts: beyond it products of states overflow float64
#: (no joint angle, rate, acceleration or torque of a biped comes near it).
VECTOR_MAX = 1e8
_VECTOR_MAX2 = VECTOR_MAX * VECTOR_MAX


def check_real_array(x, name: str) -> np.ndarray:
    """``x`` as a float array of at least one dimension (complex, bool, strings refused)."""
    a = _as_real_array(x, name)
    if a.ndim == 0:
        raise ValueError(f"{name} must be an array, got a scalar")
    return a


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
        If ``x`` is not real (complex, bool, strings), the shape is wrong or an entry is not
        finite.
    """
    if type(x) is np.ndarray and x.dtype == np.float64 and x.ndim == 1 and x.shape[0] == n:
        s = float(x @ x)  # NaN or inf if any entry is; a cheap check for the hot path
        if s <= _VECTOR_MAX2:
            return x
    sizes = (n,) if isinstance(n, int) else tuple(n)
    a = _as_real_array(x, name)
    ok_ndim = a.ndim in ((1, 2) if batch else (1,))
    if not ok_ndim or a.shape[-1] not in sizes:
        want = " or ".join(f"({s},)" for s in sizes)
        if batch:
            want += " or (k, n)"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got non-finite entries")
    if a.size and np.max(np.abs(a)) > VECTOR_MAX:
        raise ValueError(f"{name} entries must satisfy |x| <= {VECTOR_MAX:g} (allowed range)")
    return a


def check_array(x, name: str, shape: tuple[int | None, ...], finite: bool = True) -> np.ndarray:
    """A real array of ``shape`` (None = any length on that axis) as float64."""
    a = _as_real_array(x, name)
    bad = a.ndim != len(shape) or any(
        s is not None and s != d for s, d in zip(shape, a.shape, strict=True)
    )
    if bad:
        want = "(" + ", ".join("k" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    if finite and not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got non-finite entries")
    return a


# ------------------------------------------------------------------------------- tables
def check_keys(
    d, where: str, known: Iterable[str], required: Iterable[str] = (), table: str | None = None
) -> dict:
    """A table (dict) with no unknown keys and every required key; raises InputError."""
    if not isinstance(d, Mapping):
        raise InputError(f"must be a table, got {type(d).__name__}", table, where)
    known = tuple(known)
    unknown = sorted(set(d) - set(known))
    if unknown:
        raise InputError(
            f"unknown key(s) {', '.join(unknown)} (allowed: {', '.join(known)})", table, where
        )
    missing = [k for k in required if k not in d]
    if missing:
        k = missing[0]
        raise InputError("missing (a required key)", f"{table}.{k}" if table else k, where)
    return dict(d)


_PREFIX = re.compile(r"^(?:GaitDesign|GraphSpec|BipedParams)[.:]?\s*([\w\[\].]*)\s*(.*)$")


def as_input_error(exc: Exception, where, table: str | None = None) -> InputError:
    """Turn a validator's ``"GaitDesign.grid must be ..."`` into ``<file>: [gait].grid: ...``."""
    if isinstance(exc, InputError):
        return exc.at(where)
    msg = str(exc)
    m = _PREFIX.match(msg)
    key, problem = None, msg
    if m and m.group(1):
        key, problem = m.group(1), m.group(2)
    elif m:
        problem = m.group(2)
    if key is not None and table:
        key = f"{table}.{key}"
    elif table:
        key = table
    return InputError(problem, key, where)
