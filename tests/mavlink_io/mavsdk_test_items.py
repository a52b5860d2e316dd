"""Small item lists shared by the client tests (not a test module)."""

from __future__ import annotations

from mavlink_io.types import MissionItem


def three_items(altitude_m: float) -> list[MissionItem]:
    return [MissionItem(seq=i, command=16, latitude_e7=470000000 + i, longitude_e7=80000000,
                        altitude_m=altitude_m) for i in range(3)]
