"""gbmpc — Graph-based Model Predictive Control of a planar bipedal robot."""

from gbmpc.model import MIRROR, Biped, BipedParams, GroundReaction, ImpactResult, mirror

__version__ = "0.1.0"

__all__ = [
    "Biped",
    "BipedParams",
    "GroundReaction",
    "ImpactResult",
    "MIRROR",
    "mirror",
    "__version__",
]
