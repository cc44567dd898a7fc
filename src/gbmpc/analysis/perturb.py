"""Perturbations for robustness measurements: sensor noise, actuation delay, model errors.

The controller side is perturbed by wrappers that implement the controller protocol
(:class:`gbmpc.realtime.Controller`) around any controller, so they work on any plant:

* :class:`SensorNoise` -- the wrapped controller sees ``x + w``, ``w ~ N(0, diag(σ_q² I₅,
  σ_q̇² I₅))`` drawn afresh (seeded) at every ``update`` and ``on_impact``;
* :class:`ActuationDelay` -- the plant gets the input the wrapped controller computed ``ticks``
  control ticks earlier (at ``rate`` Hz: a delay of ``ticks / rate`` s).

The plant side is perturbed by the robot it simulates (the controller keeps its nominal model):
:func:`scaled_torso` (torso mass ×s) and :func:`friction` (the fall criteria with another μ).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from gbmpc.model import Biped
from gbmpc.simulate import FallCriteria

__all__ = ["SensorNoise", "ActuationDelay", "scaled_torso", "friction"]


def _real(value, name: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (positive and v == 0.0):
        raise ValueError(f"{name} must be finite and {'>' if positive else '>='} 0, got {value!r}")
    return v


def _check_controller(inner) -> None:
    for name in ("reset", "update", "on_impact"):
        if not callable(getattr(inner, name, None)):
            raise ValueError(
                f"controller must implement the Controller protocol (no {name}()), "
                f"got {type(inner).__name__}"
            )


class _Wrapper:
    """Forwards the protocol (and any other attribute, e.g. ``steps`` or ``log``) to ``inner``."""

    def __init__(self, inner) -> None:
        _check_controller(inner)
        self.inner = inner

    def reset(self, x0, mode: str | None = None, t0: float = 0.0):
        return self.inner.reset(x0, mode, t0)

    def set_motion(self, name: str) -> None:
        self.inner.set_motion(name)

    def update(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.inner.update(t, x)

    def on_impact(self, t: float, x_plus: np.ndarray, new_mode: str) -> None:
        self.inner.on_impact(t, x_plus, new_mode)

    def __getattr__(self, name: str):
        if name == "inner":  # not yet set (e.g. during unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.inner, name)


class SensorNoise(_Wrapper):
    """Gaussian measurement noise on the state the wrapped controller sees.

    Parameters
    ----------
    inner : Controller
        The controller to wrap.
    sigma_q : float
        Standard deviation of the joint-angle noise [rad] (default 1e-3).
    sigma_qd : float
        Standard deviation of the joint-rate noise [rad/s] (default 1e-2).
    seed : int
        Seed of the noise generator (``numpy.random.default_rng``); :meth:`reset` does not
        re-seed, so a run is reproducible from construction.

    Notes
    -----
    ``update`` and ``on_impact`` pass ``x + w`` (a fresh draw each call, independent across
    joints and calls); ``reset`` passes the true state (the robot is put on its start state).
    ``update`` allocates nothing (the draw goes into a preallocated buffer).
    """

    def __init__(self, inner, sigma_q: float = 1e-3, sigma_qd: float = 1e-2, seed: int = 0):
        super().__init__(inner)
        self.sigma_q = _real(sigma_q, "sigma_q")
        self.sigma_qd = _real(sigma_qd, "sigma_qd")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        self._sigma = np.r_[np.full(5, self.sigma_q), np.full(5, self.sigma_qd)]
        self._w = np.zeros(10)
        self._x = np.zeros(10)

    def _noisy(self, x: np.ndarray) -> np.ndarray:
        self._rng.standard_normal(out=self._w)
        np.multiply(self._w, self._sigma, out=self._w)
        np.add(x, self._w, out=self._x)
        return self._x

    def update(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.inner.update(t, self._noisy(x))

    def on_impact(self, t: float, x_plus: np.ndarray, new_mode: str) -> None:
        self.inner.on_impact(t, self._noisy(x_plus).copy(), new_mode)


class ActuationDelay(_Wrapper):
    """The plant receives the input computed ``ticks`` control ticks earlier.

    Parameters
    ----------
    inner : Controller
        The controller to wrap.
    ticks : int
        Delay in control ticks (>= 1); at 1 kHz, ``ticks=1`` is a 1 ms delay.

    Notes
    -----
    Meant for sampled control (one ``update`` per tick, in order, as the plants do with a
    ``rate``). Call k returns the input the wrapped controller returned at call ``k - ticks``;
    the first ``ticks`` calls return the first computed input (the actuator holds the input
    the robot was standing under). :meth:`reset` empties the delay line. ``update``
    allocates nothing.
    """

    def __init__(self, inner, ticks: int = 1) -> None:
        super().__init__(inner)
        if isinstance(ticks, bool) or not isinstance(ticks, (int, np.integer)) or ticks < 1:
            raise ValueError(f"ticks must be an integer >= 1, got {ticks!r}")
        self.ticks = int(ticks)
        self._line = np.zeros((self.ticks + 1, 6))
        self._out = np.zeros(6)
        self._k = 0

    def reset(self, x0, mode: str | None = None, t0: float = 0.0):
        self._k = 0
        return self.inner.reset(x0, mode, t0)

    def update(self, t: float, x: np.ndarray) -> np.ndarray:
        n = self.ticks + 1
        self._line[self._k % n] = self.inner.update(t, x)
        self._out[:] = self._line[max(self._k - self.ticks, 0) % n]
        self._k += 1
        return self._out


def scaled_torso(biped: Biped, scale: float) -> Biped:
    """The robot ``biped`` with its torso mass multiplied by ``scale`` (> 0)."""
    if not isinstance(biped, Biped):
        raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
    s = _real(scale, "scale", positive=True)
    p = biped.params
    return Biped(replace(p, m_body=p.m_body * s))


def friction(mu: float, fall: FallCriteria | None = None) -> FallCriteria:
    """``fall`` (default :class:`FallCriteria`) with the friction coefficient ``mu`` (>= 0).

    The hybrid simulator checks ``|F_x| <= mu N`` on the stance foot and ``|Λ_x| <= mu Λ_y``
    at every touchdown with it (physical profile).
    """
    base = fall if fall is not None else FallCriteria()
    if not isinstance(base, FallCriteria):
        raise ValueError(f"fall must be a FallCriteria, got {type(base).__name__}")
    return replace(base, mu=_real(mu, "mu"))
