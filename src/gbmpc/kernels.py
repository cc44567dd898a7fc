"""Batched mass matrix and bias for many states at once (mode L, paper coordinates).

Reference implementation: a loop over Pinocchio. To be replaced by a generated closed-form
vectorised kernel that the tests hold to Pinocchio at 1e-12.
"""

from __future__ import annotations

import numpy as np

__all__ = ["mass_matrix_L", "bias_L"]


def mass_matrix_L(biped, q: np.ndarray) -> np.ndarray:
    """M_L(q) for q of shape (k, 5) -> (k, 5, 5)."""
    return np.stack([biped.mass_matrix(qi, "L") for qi in q])


def bias_L(biped, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """h_L(q, qd) for (k, 5) inputs -> (k, 5)."""
    return np.stack([biped.bias(qi, qdi, "L") for qi, qdi in zip(q, qd, strict=True)])
