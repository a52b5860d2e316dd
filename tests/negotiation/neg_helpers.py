"""Helpers shared by the negotiation tests (imported by name: tests are not a package)."""

from __future__ import annotations

from negotiation.area_negotiation import AreaAgentSpec


def vehicle(name: str, x: float, y: float, discount: float | None = None,
            speed: float = 12.0, endurance: float = 3600.0, swath: float = 40.0,
            zones: tuple = ()) -> AreaAgentSpec:
    """One area agent with sensible defaults (plenty of capacity for the test areas)."""
    return AreaAgentSpec(name, (x, y), speed_m_s=speed, endurance_s=endurance, swath_m=swath,
                         discount_factor=discount, forbidden_zones=zones)
