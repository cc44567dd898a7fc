"""Plants: what a controller walks on (the hybrid model, or MuJoCo's rigid contact).

Every plant implements :class:`Plant`: ``simulate(controller, x0, mode0, t_final, ...)``
returns a :class:`gbmpc.simulate.Trajectory` of the plant's measured values.

* :class:`HybridPlant` -- the paper's hybrid model (:func:`gbmpc.simulate.simulate`);
* :class:`MujocoPlant` -- a free planar robot on a ground plane in MuJoCo (optional
  dependency ``mujoco``), imported on first use.
"""

from __future__ import annotations

import importlib

from gbmpc.plants.base import Plant, as_controller
from gbmpc.plants.hybrid import HybridPlant

__all__ = [
    "Plant",
    "HybridPlant",
    "MujocoPlant",
    "MujocoContact",
    "MujocoFall",
    "MujocoTrajectory",
    "as_controller",
]

_LAZY = ("MujocoPlant", "MujocoContact", "MujocoFall", "MujocoTrajectory")


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module("gbmpc.plants.mujoco"), name)
    raise AttributeError(f"module 'gbmpc.plants' has no attribute {name!r}")
