"""Baselines against which Graph-based MPC is measured (issue 6).

* :mod:`gbmpc.baselines.nmpc` — ordinary nonlinear MPC (CasADi + IPOPT, Radau collocation,
  implicit dynamics, fixed contact schedule, impacts as reset maps, warm start, optional jit);
* :mod:`gbmpc.baselines.online_dp` — the same graph with the DP (18) solved online at each
  waypoint instead of the offline subgraphs, and the same III-F cubic + inverse-dynamics law.

The submodules are imported lazily (CasADi is only needed for the NMPC).
"""

from __future__ import annotations

__all__ = ["nmpc", "online_dp"]


def __getattr__(name):
    if name in __all__:
        import importlib

        return importlib.import_module(f"gbmpc.baselines.{name}")
    raise AttributeError(f"module 'gbmpc.baselines' has no attribute {name!r}")
