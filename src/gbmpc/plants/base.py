"""The plant protocol: what every simulated robot offers a controller.

A plant owns the physics. It calls the controller (:class:`gbmpc.realtime.Controller`, or a
plain callable ``f(t, x, mode) -> u``) at ``t = k / rate`` with the measured state ``x`` (10,)
= (q, q̇) in the paper's coordinates, holds the returned input ``u`` (6,) [N m] until the next
tick (zero-order hold), decides from its own contact state when a touchdown happened and then
calls ``on_impact(t, x_plus, new_mode)`` with the measured state.  The result is a
:class:`gbmpc.simulate.Trajectory` filled with the plant's measured values.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Protocol, runtime_checkable

import numpy as np

from gbmpc.simulate import Push, Trajectory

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


class _Adapter:
    """Uniform ``update(t, x, mode) -> u (copy)`` and ``on_impact`` over both controller kinds."""

    def __init__(self, controller) -> None:
        update = getattr(controller, "update", None)
        if callable(update):
            self._update: Callable | None = update
            self._plain = None
            on_impact = getattr(controller, "on_impact", None)
            self.on_impact: Callable | None = on_impact if callable(on_impact) else None
        elif callable(controller):
            self._update = None
            self._plain = controller
            self.on_impact = None
        else:
            raise ValueError(
                "controller must have update(t, x) or be a callable f(t, x, mode), "
                f"got {type(controller).__name__}"
            )

    def __call__(self, t: float, x: np.ndarray, mode: str) -> np.ndarray:
        if self._plain is not None:
            u = self._plain(t, x.copy(), mode)
        else:
            u = self._update(t, x.copy())
        u = np.array(u, dtype=float)  # a copy: the controller's buffer is reused
        if u.shape != (6,) or not np.all(np.isfinite(u)):
            raise ValueError(f"controller output u must be finite with shape (6,), got {u!r}")
        return u


def as_controller(controller) -> _Adapter:
    """Wrap ``controller`` (``update``/``on_impact`` object or ``f(t, x, mode)``) for a plant.

    The wrapper's ``__call__(t, x, mode)`` returns a fresh, validated (6,) copy of ``u``; its
    ``on_impact`` is the controller's (or None).

    Raises
    ------
    ValueError
        If ``controller`` is neither kind.
    """
    return _Adapter(controller)
