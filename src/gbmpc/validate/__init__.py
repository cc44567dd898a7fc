"""Independent checks of the model's physics (MuJoCo: :mod:`gbmpc.validate.mujoco_check`).

The MuJoCo functions are imported lazily so that ``import gbmpc.validate`` works without it.
"""

from __future__ import annotations

import importlib

__all__ = ["compare_dynamics", "mjcf", "validate_contact"]


def __getattr__(name):
    if name in __all__:
        return getattr(importlib.import_module("gbmpc.validate.mujoco_check"), name)
    raise AttributeError(f"module 'gbmpc.validate' has no attribute {name!r}")
