"""Writing and reading missions: QGroundControl .plan and QGC WPL 110 waypoint text.

Round trips must give the same items back; the waypoint text must load in pymavlink's
own reader (tests may import pymavlink; missions/ may not); the .plan must use
QGroundControl's key layout, checked against a plan in QGroundControl's own format.
"""

from __future__ import annotations

import json
import math
from dataclasses import astuple, replace
from pathlib import Path

import pytest
from pymavlink import mavwp

from missions.errors import BrokenFileError, LatLonSwapError, MissionsError, MissionTooLongError
from missions.files import (
    plan_document,
    read_qgc_plan_mission,
    read_waypoints,
    write_qgc_plan,
    write_waypoints,
)
from missions.files.waypoints import parse_waypoints
from missions.geodesy import GeoPoint, GeoPolygon, geodesic_area_m2
from missions.items import MavCmd, MavFrame, MissionItem

DATA = Path(__file__).parent / "data"


def survey_items(latitude_deg: float, longitude_deg: float) -> tuple[MissionItem, ...]:
    """A small but complete survey mission as the pipeline makes one.

    Numbered 0..N-1 without a home item, and with param4 (yaw) NaN on the NAV items,
    meaning "keep the current heading", as missions.coverage writes it.
    """
    items = [
        MissionItem(0, MavCmd.NAV_TAKEOFF, altitude_m=40.0, param4=math.nan,
                    latitude_e7=round(latitude_deg * 1e7), longitude_e7=round(longitude_deg * 1e7)),
        MissionItem(1, MavCmd.DO_CHANGE_SPEED, MavFrame.MISSION, param1=1.0, param2=7.5,
                    param3=-1.0),
        MissionItem(2, MavCmd.DO_SET_CAM_TRIGG_DIST, MavFrame.MISSION, param1=23.4567, param3=1.0),
    ]  # fmt: skip
    for k in range(6):
        waypoint = MissionItem.waypoint(
            seq=len(items),
            latitude_deg=latitude_deg + 0.00021 * (k // 2) + 0.0000001,
            longitude_deg=longitude_deg + (0.0031 if k % 4 in (1, 2) else 0.0) - 0.0000001,
            relative_altitude_m=40.0 + 0.25 * k,
            acceptance_radius_m=1.5,
        )
        items.append(replace(waypoint, param4=math.nan))
    items.append(MissionItem(len(items), MavCmd.DO_SET_CAM_TRIGG_DIST, MavFrame.MISSION))
    items.append(MissionItem(len(items), MavCmd.NAV_RETURN_TO_LAUNCH, MavFrame.MISSION))
    return tuple(items)


def same_items(a: tuple[MissionItem, ...], b: tuple[MissionItem, ...]) -> bool:
    """Field-by-field equality where NaN equals NaN (dataclass == would say NaN != NaN)."""

    def key(item: MissionItem) -> tuple:
        return tuple("NaN" if isinstance(v, float) and math.isnan(v) else v for v in astuple(item))

    return len(a) == len(b) and all(key(x) == key(y) for x, y in zip(a, b, strict=True))


HOMES = [
    pytest.param(GeoPoint(47.3977419, 8.5455939), 488.25, id="zurich"),
    pytest.param(GeoPoint(-35.3632621, 149.1652374), 584.07, id="canberra"),
    pytest.param(GeoPoint(-22.9519, -43.2105), 3.5, id="rio"),
]


# --- QGC WPL 110 ---------------------------------------------------------------------------


@pytest.mark.parametrize(("home", "home_altitude_m"), HOMES)
def test_waypoints_round_trip_gives_the_same_items(tmp_path, home, home_altitude_m):
    items = survey_items(home.latitude_deg, home.longitude_deg)
    path = tmp_path / "copter.waypoints"
    write_waypoints(path, items, home, home_altitude_amsl_m=home_altitude_m)
    loaded = read_waypoints(path)
    assert same_items(loaded.items, items)
    assert not same_items(loaded.items, items[:-1] + (replace(items[-1], command=21),))
    assert loaded.home == home and loaded.home_altitude_amsl_m == home_altitude_m
    assert loaded.fence_polygons == ()


@pytest.mark.parametrize(("home", "home_altitude_m"), HOMES)
def test_waypoints_load_in_pymavlink(tmp_path, home, home_altitude_m):
    items = survey_items(home.latitude_deg, home.longitude_deg)
    path = tmp_path / "copter.waypoints"
    write_waypoints(path, items, home, home_altitude_amsl_m=home_altitude_m)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == len(items) + 1
    home_row = loader.wp(0)
    assert (home_row.seq, home_row.frame, home_row.command, home_row.current) == (0, 0, 16, 1)
    assert home_row.x == pytest.approx(home.latitude_deg, abs=1e-9)
    assert home_row.y == pytest.approx(home.longitude_deg, abs=1e-9)
    assert home_row.z == pytest.approx(home_altitude_m)
    for item in items:
        row = loader.wp(item.seq + 1)
        assert row.command == item.command and row.autocontinue == item.autocontinue
        # Files carry float degrees, so the plain frame: 6 (..._INT) is written as 3.
        expected_frame = 3 if item.frame == MavFrame.GLOBAL_RELATIVE_ALT_INT else item.frame
        assert row.frame == expected_frame
        assert (row.param1, row.param2, row.param3, row.param4) == pytest.approx(
            (item.param1, item.param2, item.param3, item.param4), nan_ok=True
        )
        assert round(row.x * 1e7) == item.latitude_e7 and round(row.y * 1e7) == item.longitude_e7
        assert row.z == pytest.approx(item.altitude_m)


def test_mission_planner_file_is_read():
    loaded = read_waypoints(DATA / "mission_planner.waypoints")  # CRLF, %f numbers
    assert loaded.home == GeoPoint(-35.36218, 149.16478)
    assert loaded.home_altitude_amsl_m == pytest.approx(584.2)
    assert [item.seq for item in loaded.items] == [0, 1, 2, 3, 4]
    assert [item.command for item in loaded.items] == [22, 178, 16, 16, 20]
    assert all(item.frame == MavFrame.GLOBAL_RELATIVE_ALT_INT for item in loaded.items)
    assert loaded.items[1].param2 == 8.0
    assert loaded.items[2].latitude_e7 == -353620901 and loaded.items[2].longitude_e7 == 1491651650


def test_nan_params_survive_both_formats(tmp_path):
    item = MissionItem.waypoint(1, 47.0, 8.0, 30.0)
    item = MissionItem(**{**item.__dict__, "param4": math.nan})
    write_waypoints(tmp_path / "m.waypoints", [item], GeoPoint(47.0, 8.0))
    write_qgc_plan(tmp_path / "m.plan", [item], GeoPoint(47.0, 8.0))
    assert "\tNaN\t" in (tmp_path / "m.waypoints").read_text()
    assert json.loads((tmp_path / "m.plan").read_text())["mission"]["items"][0]["params"][3] is None
    for loaded in (
        read_waypoints(tmp_path / "m.waypoints"),
        read_qgc_plan_mission(tmp_path / "m.plan"),
    ):
        assert math.isnan(loaded.items[0].param4)


BAD_WAYPOINTS = [
    ("", "does not start with 'QGC WPL 110'"),
    ("QGC WPL 100\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\t1\n", "only 'QGC WPL 110'"),
    ("QGC WPL 110\n", "no rows after the header"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\n", "line 2: 11 fields where 12"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\tx\t47\t8\t0\t1\n", "line 2: a field is not a number"),
    (
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\t1\n\n# gap\n2\t0\t3\t16\t0\t0\t0\t0\t47\t8\t9\t1\n",
        "line 5: index 2 where 1 was expected",
    ),
    (
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\t1\n1\t0\t3\t16\t0\t0\t0\t0\t147.1\t8.2\t9\t1\n",
        "line 3: point: latitude 147.1° .* look swapped",
    ),
]


@pytest.mark.parametrize(("text", "match"), BAD_WAYPOINTS)
def test_broken_waypoint_file_names_file_and_line(tmp_path, text, match):
    path = tmp_path / "bad.waypoints"
    path.write_text(text)
    with pytest.raises(MissionsError, match=match) as info:
        read_waypoints(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)
    if "swapped" in match:
        assert isinstance(info.value, LatLonSwapError)


def test_comment_lines_are_skipped():
    text = "QGC WPL 110\n# home\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\t1\n"
    assert parse_waypoints(text).items == ()


# --- QGroundControl .plan ------------------------------------------------------------------


@pytest.mark.parametrize(("home", "home_altitude_m"), HOMES)
def test_plan_round_trip_gives_the_same_items_and_fence(tmp_path, home, home_altitude_m):
    items = survey_items(home.latitude_deg, home.longitude_deg)
    lat, lon = home.latitude_deg, home.longitude_deg
    fence = GeoPolygon.from_lat_lon(
        [(lat - 0.001, lon - 0.001), (lat - 0.001, lon + 0.004), (lat + 0.002, lon + 0.004),
         (lat + 0.002, lon - 0.001)],
        holes=[[(lat + 0.0005, lon + 0.001), (lat + 0.0005, lon + 0.002),
                (lat + 0.001, lon + 0.002)]],
    )  # fmt: skip
    path = tmp_path / "copter.plan"
    write_qgc_plan(
        path, items, home, home_altitude_amsl_m=home_altitude_m, fence_polygons=[fence],
        rally_points=[(GeoPoint(lat + 0.0001, lon), 30.0)], firmware_type=3, vehicle_type=1,
    )  # fmt: skip
    loaded = read_qgc_plan_mission(path)
    assert same_items(loaded.items, items)
    assert loaded.home == home and loaded.home_altitude_amsl_m == home_altitude_m
    (fence_back,) = loaded.fence_polygons
    assert set(fence_back.exterior) == set(fence.exterior)
    assert set(fence_back.holes[0]) == set(fence.holes[0])
    assert geodesic_area_m2(fence_back) == pytest.approx(geodesic_area_m2(fence), rel=1e-12)


def key_layout(value):
    """The nested key structure of a JSON value (lists reduced to their first element)."""
    if isinstance(value, dict):
        return {key: key_layout(child) for key, child in value.items()}
    if isinstance(value, list):
        return [key_layout(value[0])] if value and isinstance(value[0], dict) else "list"
    return "value"


def test_plan_layout_matches_qgroundcontrol(tmp_path):
    reference = json.loads((DATA / "survey_qgc.plan").read_text())
    items = survey_items(-35.36, 149.16)
    fence = GeoPolygon.from_lat_lon([(-35.361, 149.159), (-35.361, 149.165), (-35.358, 149.165)])
    path = tmp_path / "copter.plan"
    write_qgc_plan(path, items, GeoPoint(-35.36, 149.16), fence_polygons=[fence],
                   rally_points=[(GeoPoint(-35.3601, 149.16), 30.0)])  # fmt: skip
    text = path.read_text()
    ours = json.loads(text)

    assert set(ours) == set(reference)
    assert (ours["fileType"], ours["version"]) == ("Plan", 1)
    assert set(ours["mission"]) == set(reference["mission"])
    assert ours["mission"]["version"] == 2 and ours["geoFence"]["version"] == 2
    assert ours["rallyPoints"] == {"points": [[-35.3601, 149.16, 30.0]], "version": 2}
    assert key_layout(ours["geoFence"]["polygons"]) == key_layout(reference["geoFence"]["polygons"])
    assert ours["geoFence"]["polygons"][0]["version"] == 1

    reference_takeoff = reference["mission"]["items"][0]  # a positioned item, as QGC saves it
    reference_do_item = reference["mission"]["items"][1]["TransectStyleComplexItem"]["Items"][0]
    saved = ours["mission"]["items"]
    assert set(saved[0]) == set(reference_takeoff)  # takeoff: Altitude/AltitudeMode/AMSL...
    assert set(saved[1]) == set(reference_do_item)  # DO_CHANGE_SPEED: no altitude keys
    assert [item["doJumpId"] for item in saved] == list(range(1, len(items) + 1))
    assert all(len(item["params"]) == 7 and item["type"] == "SimpleItem" for item in saved)
    waypoint = saved[3]
    assert (waypoint["command"], waypoint["frame"], waypoint["AltitudeMode"]) == (16, 3, 1)
    assert waypoint["params"][4:] == [items[3].latitude_deg, items[3].longitude_deg, 40.0]
    assert ours["mission"]["globalPlanAltitudeMode"] == 1
    assert ours["mission"]["plannedHomePosition"] == [-35.36, 149.16, 0.0]
    # Keys sorted and 4-space indents, as Qt's QJsonDocument writes a plan.
    assert text == json.dumps(ours, indent=4, sort_keys=True) + "\n"


def test_plan_written_by_qgroundcontrol_is_read():
    loaded = read_qgc_plan_mission(DATA / "survey_qgc.plan")
    commands = [item.command for item in loaded.items]
    assert commands == [22, 206, 16, 16, 16, 16, 206, 20]  # survey's generated items expanded
    assert [item.seq for item in loaded.items] == list(range(8))
    assert math.isnan(loaded.items[0].param4)
    assert loaded.items[2].frame == MavFrame.GLOBAL_RELATIVE_ALT_INT
    assert loaded.items[1].frame == MavFrame.MISSION and loaded.items[1].param1 == 25
    assert loaded.home == GeoPoint(-35.3621803, 149.1647799)
    assert loaded.home_altitude_amsl_m == 584.2
    (fence,) = loaded.fence_polygons  # inclusion square minus an exclusion polygon and circle
    assert len(fence.holes) == 2


def test_structure_scan_without_generated_items_is_refused(tmp_path):
    plan = json.loads((DATA / "survey_qgc.plan").read_text())
    plan["mission"]["items"][1] = {"type": "ComplexItem", "complexItemType": "StructureScan"}
    path = tmp_path / "scan.plan"
    path.write_text(json.dumps(plan))
    with pytest.raises(BrokenFileError, match="'StructureScan' complex item .* convert it"):
        read_qgc_plan_mission(path)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda p: p["mission"].update(version=1), "mission has version 1"),
        (lambda p: p["mission"].update(plannedHomePosition=[1, 2]), "plannedHomePosition must"),
        (lambda p: p["mission"]["items"][0].update(params=[0, 0]), "has 2 params"),
        (lambda p: p["mission"]["items"][0].update(autoContinue=1), "autoContinue is 1"),
        (lambda p: p["mission"]["items"][0].update(type="Waypoint"), "not 'SimpleItem'"),
        (
            lambda p: p["mission"]["items"][0].update(params=[0, 0, 0, 0, 149.16, -35.36, 50]),
            "mission item 0: point: latitude 149.16° .* look swapped",
        ),
        (lambda p: p["geoFence"]["circles"][0]["circle"].update(radius=-3), "radius is -3"),
    ],  # fmt: skip
    ids=["version", "home", "params", "autocontinue", "type", "swap", "radius"],
)
def test_broken_plan_mission_names_the_problem(tmp_path, change, match):
    plan = json.loads((DATA / "survey_qgc.plan").read_text())
    change(plan)
    path = tmp_path / "broken.plan"
    path.write_text(json.dumps(plan))
    with pytest.raises(MissionsError, match=match) as info:
        read_qgc_plan_mission(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)


# --- capacity and empty missions -----------------------------------------------------------


@pytest.mark.parametrize("writer", [write_waypoints, write_qgc_plan], ids=["waypoints", "plan"])
def test_mission_over_capacity_is_refused_and_nothing_is_written(tmp_path, writer):
    items = survey_items(47.0, 8.0)
    fresh = tmp_path / "fresh.mission"
    with pytest.raises(MissionTooLongError, match=f"{len(items)} items .* at most 5") as info:
        writer(fresh, items, GeoPoint(47.0, 8.0), capacity_items=5)
    assert str(info.value).startswith(f"{fresh}: ")
    assert not fresh.exists()
    existing = tmp_path / "existing.mission"
    existing.write_text("previous mission")
    with pytest.raises(MissionTooLongError):
        writer(existing, items, GeoPoint(47.0, 8.0), capacity_items=len(items) - 1)
    assert existing.read_text() == "previous mission"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["existing.mission"]
    writer(existing, items, GeoPoint(47.0, 8.0), capacity_items=len(items))  # exactly fits
    assert existing.read_text() != "previous mission"


@pytest.mark.parametrize("writer", [write_waypoints, write_qgc_plan], ids=["waypoints", "plan"])
def test_empty_mission_is_refused(tmp_path, writer):
    with pytest.raises(MissionsError, match="no items"):
        writer(tmp_path / "m", [], GeoPoint(47.0, 8.0))
    assert not (tmp_path / "m").exists()


def test_plan_document_mixed_altitude_modes():
    relative = MissionItem.waypoint(1, 47.0, 8.0, 30.0)
    absolute = MissionItem(2, MavCmd.NAV_WAYPOINT, MavFrame.GLOBAL_INT, latitude_e7=470000000,
                           longitude_e7=80000000, altitude_m=520.0)  # fmt: skip
    document = plan_document([relative, absolute], GeoPoint(47.0, 8.0))
    saved = document["mission"]["items"]
    assert [item["AltitudeMode"] for item in saved] == [1, 2]
    assert [item["frame"] for item in saved] == [3, 0]
    assert document["mission"]["globalPlanAltitudeMode"] == 0  # mixed
