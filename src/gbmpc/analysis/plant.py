"""The plant the robustness harness drives: ``plant.simulate(controller, x0, mode0, t_final, ...)``.

The plant protocol (of :mod:`gbmpc.plants`) is

    plant.simulate(controller, x0, mode0, t_final, *, rate, disturbances, max_impacts)
        -> gbmpc.simulate.Trajectory

:class:`SimPlant` is a small adapter with exactly that signature around the project's hybrid
simulator :func:`gbmpc.simulate.simulate` (until :mod:`gbmpc.plants` provides ``HybridPlant``;
switching is the one line in :func:`make_plant`).  A plant owns the simulated robot (which may
differ from the controller's model: model error) and the fall criteria (friction μ).
"""

from __future__ import annotations

from collections.abc import Iterable

from gbmpc.analysis.perturb import friction
from gbmpc.model import Biped
from gbmpc.simulate import FallCriteria, Push, Trajectory, simulate

__all__ = ["SimPlant", "make_plant", "PLANTS"]

#: Plant names :func:`make_plant` knows.
PLANTS: tuple[str, str] = ("sim", "mujoco")


class SimPlant:
    """The hybrid simulator as a plant (the simulated robot ``biped``, criteria ``fall``).

    Parameters
    ----------
    biped : Biped, optional
        The simulated ("true") robot (default Table I).
    fall : FallCriteria, optional
        Fall and contact criteria (default :class:`FallCriteria`, μ = 0.8).
    profile : {"physical", "paper"}
        Simulator profile (physical: contact criteria checked).
    """

    def __init__(
        self, biped: Biped | None = None, *, fall: FallCriteria | None = None, profile="physical"
    ):
        self.biped = biped if biped is not None else Biped()
        if not isinstance(self.biped, Biped):
            raise ValueError(f"biped must be a Biped, got {type(self.biped).__name__}")
        self.fall = fall if fall is not None else FallCriteria()
        if not isinstance(self.fall, FallCriteria):
            raise ValueError(f"fall must be a FallCriteria, got {type(self.fall).__name__}")
        if profile not in ("physical", "paper"):
            raise ValueError(f"profile must be 'physical' or 'paper', got {profile!r}")
        self.profile = profile

    def simulate(
        self,
        controller,
        x0,
        mode0: str,
        t_final: float,
        *,
        rate: float | None = 1000.0,
        disturbances: Iterable[Push] = (),
        max_impacts: int = 1000,
    ) -> Trajectory:
        """Run ``controller`` on the plant from ``(x0, mode0)`` for ``t_final`` s."""
        return simulate(
            self.biped,
            controller,
            x0,
            mode0,
            t_final,
            rate=rate,
            disturbances=disturbances,
            max_impacts=max_impacts,
            fall=self.fall,
            profile=self.profile,
        )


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
        # with gbmpc.plants: return HybridPlant(biped, fall=friction(mu))
        return SimPlant(biped, fall=friction(mu))
    if kind == "mujoco":
        try:
            from gbmpc.plants import MujocoContact, MujocoPlant
        except ImportError as exc:
            raise ValueError("plant 'mujoco' needs gbmpc.plants.MujocoPlant (not found)") from exc
        return MujocoPlant(biped, contact=MujocoContact(mu=mu))
    raise ValueError(f"plant must be one of {PLANTS}, got {kind!r}")
