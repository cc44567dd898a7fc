"""The plant protocol: what every simulated robot offers a controller.

A plant owns the physics. It calls the controller (:class:`gbmpc.realtime.Controller`, or a
plain callable ``f(t, x, mode) -> u``) at ``t = k / rate`` with the measured state ``x`` (10,)
= (q, q̇) in the paper's coordinates, holds the returned input ``u`` (6,) [N m] until the next
tick (zero-order hold), decides from its own contact state when a touchdown happened and then
calls ``on_impact(t, x_plus, new_mode)`` with the measured state.  The result is a
:class:`gbmpc.simulate.Trajectory` filled with the plant's measured values.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol, runtime_checkable

from gbmpc.simulate import Push, Trajectory
from gbmpc.simulate.segment import ControllerAdapter

__all__ = ["Plant", "as_controller"]


@runtime_checkable
class Plant(Protocol):
    """A simulated robot a controller can walk on.

    Attributes
    ----------
    name : str
        Short name ("hybrid", "mujoco"), written to ``summary.json`` as ``"plant"``.

    Methods
    -------
    simulate(controller, x0, mode0, t_final, *, rate, disturbances, max_impacts, stance_x0)
        Run ``controller`` from ``x0`` (10,) in stance ``mode0`` for ``t_final`` s at ``rate``
        Hz with the pushes ``disturbances``; stop after ``max_impacts`` touchdowns; the stance
        ankle starts at world x ``stance_x0`` [m]. Returns a Trajectory.
    parameters()
        JSON-ready dict of the plant's own parameters (contact model, ...).
    """

    name: str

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
    ) -> Trajectory: ...

    def parameters(self) -> dict: ...


def as_controller(controller) -> ControllerAdapter:
    """Wrap ``controller`` (``update``/``on_impact`` object or ``f(t, x, mode)``) for a plant.

    The wrapper's ``__call__(t, x, mode)`` returns a fresh, validated (6,) copy of ``u``; its
    ``on_impact`` is the controller's (or None).

    Raises
    ------
    ValueError
        If ``controller`` is neither kind.
    """
    return ControllerAdapter(controller)
