"""Writers never leave a partial file: temporary file, fsync, rename; failures clean up.

Failures inside the operating system calls are provoked by replacing ``os.replace`` /
``os.fsync`` for one call (the standard library, not our code), and for real by
writing into a missing folder or onto a folder.
"""

from __future__ import annotations

import os
import stat

import pytest

from missions.errors import FileWriteError, MissionFileError, MissionsError
from missions.files import VehicleShapes, write_geojson, write_qgc_plan, write_waypoints
from missions.files.atomic import write_text_atomically
from missions.geodesy import GeoPoint, GeoPolygon
from missions.items import MissionItem

ITEMS = [
    MissionItem.waypoint(1, 47.3977, 8.5456, 30.0),
    MissionItem.waypoint(2, 47.3987, 8.5456, 30.0),
]
HOME = GeoPoint(47.3970, 8.5450)


def current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_new_file_gets_default_permissions_and_existing_file_keeps_its_own(tmp_path):
    target = tmp_path / "copter.plan"
    write_text_atomically(target, "first")
    assert target.read_text() == "first"
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~current_umask()
    target.chmod(0o600)
    write_text_atomically(target, "second")
    assert target.read_text() == "second"
    assert stat.S_IMODE(target.stat().st_mode) == 0o600
    assert [p.name for p in tmp_path.iterdir()] == ["copter.plan"]


@pytest.mark.parametrize("failing_call", ["replace", "fsync"])
def test_failure_while_writing_keeps_the_old_file_and_leaves_no_temporary(
    tmp_path, monkeypatch, failing_call
):
    target = tmp_path / "copter.waypoints"
    write_waypoints(target, ITEMS, HOME)
    before = target.read_text()

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, failing_call, fail)
    with pytest.raises(FileWriteError, match="No space left on device") as info:
        write_waypoints(target, ITEMS[:1], HOME)
    monkeypatch.undo()
    assert str(info.value).startswith(f"{target}: ") and "\n" not in str(info.value)
    assert target.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["copter.waypoints"]


def test_missing_folder_and_folder_target_are_refused(tmp_path):
    with pytest.raises(FileWriteError, match="does not exist; create it first"):
        write_qgc_plan(tmp_path / "no" / "such" / "copter.plan", ITEMS, HOME)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(FileWriteError, match="is a directory"):
        write_waypoints(tmp_path, ITEMS, HOME)


def test_geojson_with_a_property_that_is_not_json_writes_nothing(tmp_path):
    area = GeoPolygon.from_lat_lon([(47.397, 8.545), (47.397, 8.555), (47.403, 8.55)])
    target = tmp_path / "split.geojson"
    with pytest.raises(MissionFileError, match="not a JSON value"):
        write_geojson(target, [VehicleShapes("copter-1", (area,), properties={"when": object()})])
    with pytest.raises(MissionFileError, match="not a JSON value"):
        write_geojson(target, [VehicleShapes("copter-1", (area,), properties={"x": float("nan")})])
    assert not target.exists()


def test_path_of_one_point_is_refused():
    with pytest.raises(MissionsError, match="0 or at least 2 points"):
        VehicleShapes("copter-1", path=(HOME,))
