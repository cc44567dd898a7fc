"""gbmpc — Graph-based Model Predictive Control of a planar bipedal robot.

The architecture, one concept per module: ``model`` → ``transition`` → ``cost`` → ``gait`` →
``graph`` → ``controller`` → ``simulate`` → ``scenario`` → ``viz``; ``baselines`` (NMPC, online
DP) and ``validate`` (MuJoCo) beside them.  The names below are the public API; the heavier ones
are imported on first use.
"""

from importlib import import_module

from gbmpc import transition
from gbmpc.model import MIRROR, Biped, BipedParams, GroundReaction, ImpactResult, mirror

__version__ = "0.1.0"

_LAZY = {
    "Gait": "gbmpc.gait",
    "GaitDesign": "gbmpc.gait",
    "optimize_gait": "gbmpc.gait",
    "stand_still": "gbmpc.gait",
    "Graph": "gbmpc.graph",
    "GraphSpec": "gbmpc.graph",
    "build_graph": "gbmpc.graph",
    "solve_dp": "gbmpc.graph",
    "GraphController": "gbmpc.controller",
    "Push": "gbmpc.simulate",
    "Trajectory": "gbmpc.simulate",
    "PaperScenario": "gbmpc.scenario",
    "run_paper_scenario": "gbmpc.scenario",
}

__all__ = [
    "Biped",
    "BipedParams",
    "GroundReaction",
    "ImpactResult",
    "MIRROR",
    "mirror",
    "transition",
    *_LAZY,
    "__version__",
]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'gbmpc' has no attribute {name!r}")
