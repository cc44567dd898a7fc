"""Coordinates, modes and the mirror C of the biped (the conventions of docs/model.md)."""

from __future__ import annotations

from typing import Literal

import numpy as np

from gbmpc.validation import MODES, check_real_array

__all__ = ["Mode", "MODES", "IMPACTS", "MIRROR", "MIRROR_INDEX", "MIRROR_U", "mirror"]

Mode = Literal["L", "R"]
IMPACTS: dict[str, tuple[str, str]] = {"LR": ("L", "R"), "RL": ("R", "L")}

#: The mirror C of the paper (swaps left and right); C = C^T = C^-1.
MIRROR = np.array(
    [
        [1, 0, 0, 0, 0],
        [0, 0, 1, 0, 0],
        [0, 1, 0, 0, 0],
        [0, 0, 0, 0, 1],
        [0, 0, 0, 1, 0],
    ],
    dtype=float,
)
MIRROR.setflags(write=False)
#: The mirror C as a permutation of the five coordinates: ``C x == x[..., MIRROR_INDEX]``.
MIRROR_INDEX: tuple[int, ...] = (0, 2, 1, 4, 3)

#: Mirror of the full 6-vector of inputs (swaps l and r in each pair).
MIRROR_U = np.kron(np.eye(3), np.array([[0.0, 1.0], [1.0, 0.0]]))
MIRROR_U.setflags(write=False)

# Index of each actuator in u.
_HIP = {"l": 0, "r": 1}
_KNEE = {"l": 2, "r": 3}
_ANKLE = {"l": 4, "r": 5}
_STANCE = {"L": "l", "R": "r"}
_SWING = {"L": "r", "R": "l"}


def mirror(x: np.ndarray) -> np.ndarray:
    """Apply the mirror C to q, q̇ or a stacked state (..., 5) or (..., 10)."""
    x = check_real_array(x, "x")
    if x.shape[-1] == 5:
        return x[..., list(MIRROR_INDEX)]
    if x.shape[-1] == 10:
        return x[..., [*MIRROR_INDEX, *(5 + i for i in MIRROR_INDEX)]]
    raise ValueError(f"mirror: last axis must have length 5 or 10, got shape {x.shape}")
