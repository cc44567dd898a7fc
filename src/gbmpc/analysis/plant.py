"""The plant the robustness harness drives: ``plant.simulate(controller, x0, mode0, t_final, ...)``.

The plant protocol (of :mod:`gbmpc.plants`) is

    plant.simulate(controller, x0, mode0, t_final, *, rate, disturbances, max_impacts)
        -> gbmpc.simulate.Trajectory

:func:`make_plant` names the two plants of :mod:`gbmpc.plants` (``HybridPlant``, the project's
simulator, and ``MujocoPlant``).  A plant owns the simulated robot (which may differ from the
controller's model: model error) and the fall criteria or the ground friction μ.
"""

from __future__ import annotations

from gbmpc.analysis.perturb import friction
from gbmpc.model import Biped
from gbmpc.plants import HybridPlant

__all__ = ["make_plant", "PLANTS"]

#: Plant names :func:`make_plant` knows.
PLANTS: tuple[str, str] = ("sim", "mujoco")


def make_plant(kind: str, biped: Biped | None = None, *, mu: float = 0.8):
    """A plant by name: ``"sim"`` (hybrid simulator) or ``"mujoco"`` (:mod:`gbmpc.plants`).

    Parameters
    ----------
    kind : {"sim", "mujoco"}
    biped : Biped, optional
        The simulated robot (e.g. :func:`gbmpc.analysis.perturb.scaled_torso`).
    mu : float
        Friction coefficient of the ground: the hybrid simulator's fall criterion
        (``|F_x| <= mu N``, ``|Λ_x| <= mu Λ_y``; its feet never slip), MuJoCo's Coulomb
        friction (``MujocoContact(mu=...)``; its feet slip).
    """
    if kind == "sim":
        return HybridPlant(biped, fall=friction(mu))
    if kind == "mujoco":
        try:
            from gbmpc.plants import MujocoContact, MujocoPlant
        except ImportError as exc:
            raise ValueError("plant 'mujoco' needs gbmpc.plants.MujocoPlant (not found)") from exc
        return MujocoPlant(biped, contact=MujocoContact(mu=mu))
    raise ValueError(f"plant must be one of {PLANTS}, got {kind!r}")
