"""Each vehicle's MAVLink system id on an on-board negotiation's links.

The negotiation's inputs (the public survey, a vehicle's private zones and its agent
spec) come from :mod:`fleet.negotiation_inputs`, as in the ground mode.
"""

from __future__ import annotations

from fleet.config import FleetConfig
from fleet.onboard.errors import OnboardSetupError


def vehicle_system_ids(config: FleetConfig) -> dict[str, int]:
    """Each vehicle's MAVLink system id: its ``system_id``, else its 1-based place in the file.

    >>> from fleet.config import load_fleet
    >>> from importlib.resources import files
    >>> vehicle_system_ids(load_fleet(files("fleet") / "data" / "demo_fleet.toml"))
    {'hexa': 1, 'quad': 2, 'wing': 3}
    """
    ids = {v.name: v.system_id if v.system_id is not None else index + 1
           for index, v in enumerate(config.vehicles)}
    seen: dict[int, str] = {}
    for name, system_id in ids.items():
        if system_id in seen:
            raise OnboardSetupError(
                f"{config.path}: vehicles {seen[system_id]!r} and {name!r} would both be "
                f"system {system_id}; give every vehicle an explicit, distinct system_id")
        seen[system_id] = name
    return ids
