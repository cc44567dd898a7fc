"""Physical parameters of the biped (Table I of the paper)."""

from __future__ import annotations

from dataclasses import dataclass

from gbmpc.model.validation import check_range

__all__ = ["BipedParams"]


@dataclass(frozen=True)
class BipedParams:
    """Physical parameters of the planar biped (Table I and the choices of model.md).

    Every link is a rod whose centre of mass lies on its axis; by default it is uniform
    (centre of mass at mid-length, inertia ``m l^2 / 12`` about it).

    Parameters
    ----------
    m_body, m_thigh, m_shank : float
        Link masses [kg] (torso, each thigh, each shank). Table I: 20, 10, 10.
    l_body, l_thigh, l_shank : float
        Link lengths [m]. Table I: 0.5, 0.4, 0.4.
    c_body, c_thigh, c_shank : float
        Centre-of-mass position as a fraction of the link length measured from the proximal
        joint (torso: from the hip; thigh: from the hip; shank: from the knee), in (0, 1).
    I_body, I_thigh, I_shank : float or None
        Rotational inertia about the link's centre of mass [kg m^2]; None = uniform rod.
    foot_toe, foot_heel : float
        Distance from the ankle to the toe (forward) and heel (backward) along the sole [m].
    ankle_height : float
        Height of the ankle above the sole [m] (model.md: 0, ankle on the sole).
    gravity : float
        Gravitational acceleration [m/s^2], acting along -y.
    """

    m_body: float = 20.0
    m_thigh: float = 10.0
    m_shank: float = 10.0
    l_body: float = 0.5
    l_thigh: float = 0.4
    l_shank: float = 0.4
    c_body: float = 0.5
    c_thigh: float = 0.5
    c_shank: float = 0.5
    I_body: float | None = None
    I_thigh: float | None = None
    I_shank: float | None = None
    foot_toe: float = 0.15
    foot_heel: float = 0.15
    ankle_height: float = 0.0
    gravity: float = 9.81

    def __post_init__(self) -> None:
        # upper limits keep every derived quantity finite (a 1e160 m leg overflows)
        for name in ("m_body", "m_thigh", "m_shank"):
            check_range(name, getattr(self, name), lo=0.0, hi=1e4, lo_open=True)
        for name in ("l_body", "l_thigh", "l_shank"):
            check_range(name, getattr(self, name), lo=0.0, hi=100.0, lo_open=True)
        check_range("gravity", self.gravity, lo=0.0, hi=1e3, lo_open=True)
        for name in ("c_body", "c_thigh", "c_shank"):
            check_range(name, getattr(self, name), lo=0.0, hi=1.0, lo_open=True, hi_open=True)
        for name in ("I_body", "I_thigh", "I_shank"):
            if getattr(self, name) is not None:
                check_range(name, getattr(self, name), lo=0.0, hi=1e6, lo_open=True)
        for name in ("foot_toe", "foot_heel", "ankle_height"):
            check_range(name, getattr(self, name), lo=0.0, hi=100.0)
        if self.foot_toe + self.foot_heel <= 0.0:
            raise ValueError("foot_toe + foot_heel must be > 0 (the foot needs a support length)")

    # Derived quantities -------------------------------------------------------------
    def inertia(self, link: str) -> float:
        """Rotational inertia about the centre of mass of ``link`` in {body, thigh, shank}."""
        if link not in ("body", "thigh", "shank"):
            raise ValueError(f"link must be 'body', 'thigh' or 'shank', got {link!r}")
        given = getattr(self, f"I_{link}")
        if given is not None:
            return float(given)
        return getattr(self, f"m_{link}") * getattr(self, f"l_{link}") ** 2 / 12.0

    @property
    def total_mass(self) -> float:
        """Total mass [kg] (feet are massless)."""
        return self.m_body + 2.0 * (self.m_thigh + self.m_shank)

    @property
    def leg_length(self) -> float:
        """Hip-to-ankle length of a straight leg [m]."""
        return self.l_thigh + self.l_shank

    def to_dict(self) -> dict:
        """Parameters as a plain dict (for JSON/TOML)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}
