"""The paper's hybrid model as a plant: :func:`gbmpc.simulate.simulate`, unchanged."""

from __future__ import annotations

from collections.abc import Iterable

from gbmpc.model import Biped
from gbmpc.simulate import FallCriteria, Push, Trajectory, simulate

__all__ = ["HybridPlant"]


class HybridPlant:
    """The hybrid simulator (massless feet, flat stance foot, rigid impact map) as a Plant.

    Parameters
    ----------
    biped : Biped, optional
        The simulated robot (Table I by default).
    profile : {"physical", "paper"}
        Fall/contact profile of :func:`gbmpc.simulate.simulate`.
    fall : FallCriteria or None
    **options
        Any other keyword of :func:`gbmpc.simulate.simulate` (``rtol``, ``method``,
        ``resample_on_impact``, ...), passed on unchanged.
    """

    name = "hybrid"

    def __init__(
        self,
        biped: Biped | None = None,
        profile: str = "physical",
        fall: FallCriteria | None = FallCriteria(),  # noqa: B008 (frozen, immutable)
        **options,
    ) -> None:
        biped = biped if biped is not None else Biped()
        if not isinstance(biped, Biped):
            raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
        bad = {"rate", "disturbances", "max_impacts", "stance_x0"} & set(options)
        if bad:
            raise ValueError(f"options: {sorted(bad)} are arguments of simulate(), not options")
        self.biped = biped
        self.profile = profile
        self.fall = fall
        self.options = dict(options)

    def parameters(self) -> dict:
        """The profile and the options (JSON-ready)."""
        return {"profile": self.profile, **{k: v for k, v in self.options.items()}}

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
        stance_x0: float = 0.0,
    ) -> Trajectory:
        """:func:`gbmpc.simulate.simulate` with this plant's robot, profile and options."""
        return simulate(
            self.biped,
            controller,
            x0,
            mode0,
            t_final,
            rate=rate,
            stance_x0=stance_x0,
            disturbances=disturbances,
            fall=self.fall,
            profile=self.profile,
            max_impacts=max_impacts,
            **self.options,
        )
