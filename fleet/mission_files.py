"""The mission files a run writes, and keeps in step with what the vehicles fly.

They are written as soon as the missions are planned (so a run killed later still
leaves them), each file atomically (:func:`missions.files.write_text_atomically`).
After every takeover the current ``NAME.plan`` / ``NAME.waypoints`` and
``partition.geojson`` are rewritten from the vehicles' current assignments, and each
changed vehicle also gets ``NAME.rN.plan`` / ``NAME.rN.waypoints`` for its revision N.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

import numpy as np

from fleet.config import FleetConfig
from fleet.planning import FleetPlan, write_plan_files
from fleet.vehicle_state import Assignment
from missions.files import write_text_atomically
from missions.geodesy import GeoPoint
from missions.items import MavCmd


class MissionFiles:
    """Writes one run's files into ``folder``; ``files`` lists every file written."""

    def __init__(self, config: FleetConfig, folder: Path) -> None:
        self.config = config
        self.folder = folder
        self.files: list[Path] = []

    def write(self, plan: FleetPlan, assignments: Mapping[str, Assignment]) -> list[Path]:
        """Write the current files for ``plan`` as flown now (each vehicle's assignment
        replaces its planned piece and mission); the versioned copy of every revision."""
        current = as_flown(plan, assignments)
        written = write_plan_files(self.config, current, self.folder)
        for name, a in assignments.items():
            if a.revision == 0 or name not in plan.vehicles:
                continue
            for suffix in (".plan", ".waypoints"):
                source = self.folder / f"{name}{suffix}"
                versioned = self.folder / f"{name}.r{a.revision}{suffix}"
                write_text_atomically(versioned, source.read_text())
                written.append(versioned)
        for path in written:
            if path not in self.files:
                self.files.append(path)
        return written


def as_flown(plan: FleetPlan, assignments: Mapping[str, Assignment]) -> FleetPlan:
    """``plan`` with each vehicle's piece and mission replaced by its current assignment."""
    frame = plan.survey.frame
    vehicles = dict(plan.vehicles)
    for name, a in assignments.items():
        vp = vehicles.get(name)
        if vp is None or a.revision == 0:
            continue
        nav = [i for i in a.items if i.command == MavCmd.NAV_WAYPOINT]
        xy = [frame.to_local(i.latitude_deg, i.longitude_deg) for i in nav]
        path_m = np.array([(float(x), float(y)) for x, y in xy]).reshape(-1, 2)
        mission = replace(vp.mission, items=tuple(a.items), waypoints_m=path_m)
        vehicles[name] = replace(vp, sub_area_m=a.piece_m,
                                 sub_area_geo=frame.geometry_to_geodetic(a.piece_m),
                                 mission=mission,
                                 path_geo=tuple(GeoPoint(i.latitude_deg, i.longitude_deg)
                                                for i in nav))
    return FleetPlan(plan.survey, plan.agreement, vehicles)
