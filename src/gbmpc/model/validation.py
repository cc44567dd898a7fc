"""Argument checks of the model layer, delegating to the one validator :mod:`gbmpc.validation`.

:mod:`gbmpc.validation` (the lowest layer, importing nothing of gbmpc) holds the only
implementation.  ``check_mode``, ``check_impact`` and ``check_vector`` are thin delegates
defined here, so that the names ``gbmpc.model.check_*`` keep their home in the model package
(their import path since before the split); ``check_real`` and ``check_range`` are re-exported.
Each check raises ValueError with one line naming the argument and what is allowed.
"""

from __future__ import annotations

import numpy as np

from gbmpc import validation as _v
from gbmpc.validation import check_range, check_real

__all__ = ["check_mode", "check_impact", "check_vector", "check_real", "check_range"]


def check_mode(mode, name: str = "mode") -> str:
    """Return ``mode`` if it is ``"L"`` or ``"R"``, else raise ValueError naming ``name``.

    See :func:`gbmpc.validation.check_mode`.
    """
    return _v.check_mode(mode, name)


def check_impact(kind, name: str = "kind") -> str:
    """Return ``kind`` if it is ``"LR"`` or ``"RL"``, else raise ValueError naming ``name``.

    See :func:`gbmpc.validation.check_impact`.
    """
    return _v.check_impact(kind, name)


def check_vector(x, name: str, n: int | tuple[int, ...], batch: bool = False) -> np.ndarray:
    """A real, finite vector (n,) (or (k, n) if ``batch``) as a float array.

    See :func:`gbmpc.validation.check_vector` (shapes, the bound |x| <= 1e8, messages).
    """
    return _v.check_vector(x, name, n, batch)


#: Former private name of the (name, value) range check of ``BipedParams``.
_require = check_range
