"""The controller protocol every plant, baseline and benchmark uses.

A controller is itself a system (python-control style): it is reset onto a measured state,
told which motion to perform, asked for the input at every control tick, and told when the
plant detected a touchdown.  Plants (:mod:`gbmpc.plants`) call nothing else.

The 1 kHz contract: ``update`` validates nothing (``reset`` did), allocates nothing, and
returns an internal (6,) buffer that the next call overwrites.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Controller"]


@runtime_checkable
class Controller(Protocol):
    """What a plant needs of a controller.

    Methods
    -------
    reset(x0, mode, t0)
        Put the controller onto the measured state ``x0`` (10,) in stance ``mode`` ("L" or
        "R") at time ``t0`` [s]; validates its arguments.
    set_motion(name)
        Request a motion (a subgraph of the graph); it takes effect at the next waypoint.
    update(t, x) -> u
        Input ``u`` (6,) [N m] for the measured state ``x`` (10,) at time ``t`` [s]
        (hot path: no validation, no allocation; the returned buffer is reused).
    on_impact(t, x_plus, new_mode)
        The plant detected a touchdown at ``t``; ``x_plus`` (10,) is the measured post-impact
        state in the coordinates of the new stance ``new_mode``.
    """

    def reset(self, x0: np.ndarray, mode: str | None = None, t0: float = 0.0): ...

    def set_motion(self, name: str) -> None: ...

    def update(self, t: float, x: np.ndarray) -> np.ndarray: ...

    def on_impact(self, t: float, x_plus: np.ndarray, new_mode: str) -> None: ...
