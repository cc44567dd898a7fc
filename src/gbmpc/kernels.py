"""Former home of the batched kernels, now :mod:`gbmpc.model.kernels` (re-exported here)."""

from gbmpc.model.kernels import (
    PARAM_NAMES,
    bias_L,
    bias_L_reference,
    mass_matrix_L,
    mass_matrix_L_reference,
    param_vector,
)

__all__ = [
    "PARAM_NAMES",
    "param_vector",
    "mass_matrix_L",
    "bias_L",
    "mass_matrix_L_reference",
    "bias_L_reference",
]
