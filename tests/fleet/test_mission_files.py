"""The mission files follow what is flown: the planned path is converted to degrees once,
and after a takeover the partition's path is the vehicle's current mission."""

from __future__ import annotations

import json

from fleet_files import write_fleet

from fleet.config import load_fleet
from fleet.mission_files import MissionFiles
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.planning import plan_missions, whole_area_agreement
from fleet.vehicle_state import Assignment
from missions.items import MavCmd


def _path_lonlat(partition: dict, vehicle: str) -> list[list[float]]:
    [line] = [f["geometry"]["coordinates"] for f in partition["features"]
              if f["properties"].get("vehicle") == vehicle
              and f["geometry"]["type"] == "LineString"]
    return line


def test_the_partition_path_is_the_planned_then_the_current_mission(tmp_path):
    config = load_fleet(write_fleet(tmp_path, vehicles=2))  # quad has the zone
    survey = load_survey(config)
    plan = plan_missions(config, survey, whole_area_agreement(survey, "hexa"),
                         starts_from_config(config, survey))
    planned = plan.vehicles["hexa"]
    assert len(planned.path_geo) == len(planned.mission.waypoints_m)
    files = MissionFiles(config, tmp_path / "out")
    first = Assignment(planned.sub_area_m, planned.mission.items, 0)
    files.write(plan, {"hexa": first})
    partition = json.loads((tmp_path / "out" / "partition.geojson").read_text())
    assert all(abs(lon - p.longitude_deg) < 1e-7 and abs(lat - p.latitude_deg) < 1e-7
               for (lon, lat), p in zip(_path_lonlat(partition, "hexa"), planned.path_geo,
                                        strict=True))
    # A takeover gave it a new mission: the first half of its waypoints, revision 1.
    nav = [i for i in planned.mission.items if i.command == MavCmd.NAV_WAYPOINT]
    kept = planned.mission.items[:planned.mission.items.index(nav[len(nav) // 2]) + 1]
    files.write(plan, {"hexa": Assignment(planned.sub_area_m, tuple(kept), 1)})
    partition = json.loads((tmp_path / "out" / "partition.geojson").read_text())
    path = _path_lonlat(partition, "hexa")
    kept_nav = [i for i in kept if i.command == MavCmd.NAV_WAYPOINT]
    assert len(path) == len(kept_nav) < len(planned.path_geo)
    assert all(abs(lon - i.longitude_deg) < 1e-7 and abs(lat - i.latitude_deg) < 1e-7
               for (lon, lat), i in zip(path, kept_nav, strict=True))
    assert (tmp_path / "out" / "hexa.r1.plan").is_file()
