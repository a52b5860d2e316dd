"""Fixed-wing coverage a real autopilot can fly, and plans simplified to the vehicle's scale."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, box

from missions.coverage import SwathSpacing, plan_survey
from missions.coverage.cell_paths import LegKind, PointRole
from missions.coverage.geometry import polygons_of
from missions.coverage.wing_paths import RUN_IN_FACTOR, pass_order, skip_stride
from missions.files import read_area
from missions.flight_model import FixedWingModel, MultirotorModel, turn_radius_for
from missions.geodesy import LocalFrame

RADIUS_M = turn_radius_for(22.0)  # ArduPlane at AIRSPEED_CRUISE 22 m/s, 45° of bank
WING = FixedWingModel(speed_m_s=22.0, turn_radius_m=RADIUS_M)
FIELD = box(0, 0, 1500, 900)
# A pond digitised every ~4 m, as a shoreline from a survey would be.
POND = Point(700, 450).buffer(120, quad_segs=48)
FIELD_WITH_POND = FIELD.difference(POND)


def _wing(area, turnaround_m=0.0, start_m=(0.0, 0.0), **options):
    return plan_survey(area, SwathSpacing(60.0, overlap=0.1), start_m, altitude_m=50.0,
                       speed_m_s=22.0, min_turn_radius_m=RADIUS_M, turnaround_m=turnaround_m,
                       flight_model=WING, **options)


@pytest.mark.parametrize("count", [1, 2, 5, 7, 12, 13, 20, 31])
@pytest.mark.parametrize("stride", [1, 2, 3, 4])
def test_pass_order_flies_every_pass_once_with_wide_lane_changes(count, stride):
    order = pass_order(count, stride)
    assert sorted(order) == list(range(count))
    full_blocks = (count // (2 * stride)) * 2 * stride
    jumps = [abs(b - a) for a, b in zip(order[:full_blocks], order[1:full_blocks], strict=False)]
    if stride > 1 and jumps:
        assert min(jumps) >= stride - 1


def test_skip_stride_makes_lane_changes_at_least_two_radii():
    for swath_m in (20.0, 45.0, 54.0, 99.0, 100.0, 150.0):
        stride = skip_stride(swath_m, 50.0)
        assert stride == 1 if swath_m >= 100.0 else (stride - 1) * swath_m >= 100.0


def _turn_legs(mission) -> list[LineString]:
    points = mission.waypoints_m
    return [LineString(points[i : i + 2]) for i, kind in enumerate(mission.leg_kinds)
            if kind == LegKind.TURNAROUND]


def test_with_room_outside_the_plane_runs_in_and_turns_there():
    # Room for a run-out of 1.5 L1 (134 m) and a turn of R (49 m).
    mission = _wing(FIELD, turnaround_m=200.0)
    e = mission.estimates
    assert e.covered_fraction >= 0.9999 and e.outside_m == 0.0
    allowed = FIELD.buffer(200.0 + 1e-6, join_style="mitre", mitre_limit=2.0)
    assert all(allowed.covers(leg) for leg in _turn_legs(mission))
    # Every pass has a run-in of 1.5 settle distances (L1 look-ahead) on its line.
    points, roles = mission.waypoints_m, mission.roles
    run_ins = [math.dist(points[i], points[i + 1]) for i in range(len(roles) - 1)
               if roles[i] == PointRole.TURNAROUND and roles[i + 1] == PointRole.PASS_START]
    assert len(run_ins) == e.passes
    assert min(run_ins) == pytest.approx(WING.settle_distance_m * RUN_IN_FACTOR, rel=1e-6)
    # Lane changes are turn waypoints, not one corner: the autopilot flies the curve.
    assert sum(role == PointRole.TURN for role in roles) >= 2 * (e.passes - 1)


def test_without_room_outside_every_turn_stays_inside_and_off_the_pond():
    mission = _wing(FIELD_WITH_POND)
    e = mission.estimates
    slack = FIELD_WITH_POND.buffer(1e-6)
    assert all(slack.covers(leg) for leg in _turn_legs(mission))
    assert e.outside_m == 0.0 and e.in_holes_m == 0.0 and e.turnaround_outside_m == 0.0
    # Turning inside costs some of the edge; the plan says so instead of claiming 100 %.
    assert 0.95 <= e.covered_fraction < 1.0


def test_turns_outside_never_cross_the_pond_or_a_no_fly_zone():
    farm = box(1520, 300, 1700, 600)  # beside the field, inside the turn room
    mission = _wing(FIELD_WITH_POND, turnaround_m=150.0, keep_out_m=farm)
    legs = shapely.union_all(_turn_legs(mission))
    assert legs.intersection(POND.buffer(-1e-6)).length == 0.0
    assert legs.intersection(farm.buffer(-1e-6)).length == 0.0
    assert mission.estimates.in_holes_m == 0.0


def test_shore_points_are_simplified_for_every_airframe():
    wing = _wing(FIELD_WITH_POND, turnaround_m=150.0)
    # Passes a swath apart (no line-error margin: with PX4's 0.75 m a pass meets the
    # shore 0.17 m from a vertex, the case described below, which this test is not about).
    px4 = MultirotorModel.px4(10.0, line_error_m=0.0)
    copter = plan_survey(FIELD_WITH_POND, SwathSpacing(35.0), (0.0, 0.0), altitude_m=50.0,
                         speed_m_s=10.0, flight_model=px4, sweep_angle_deg=0.0)
    raw = plan_survey(FIELD_WITH_POND, SwathSpacing(35.0), (0.0, 0.0), altitude_m=50.0,
                      speed_m_s=10.0, flight_model=px4, simplify_m=0.0, sweep_angle_deg=0.0)
    def short_legs(mission, below_m: float) -> int:
        legs = np.hypot(*np.diff(mission.waypoints_m, axis=0).T)
        return int(np.count_nonzero((legs > 1e-6) & (legs < below_m)))

    assert short_legs(wing, 5.0) == 0
    # A copter keeps a leg of about a metre only where a pass meets the shore beside a
    # vertex and the shortcut would cut into the pond.
    assert short_legs(copter, 0.5) == 0 and short_legs(raw, 0.5) > 0
    assert short_legs(copter, 5.0) <= short_legs(raw, 5.0) // 4
    assert copter.estimates.spur_count <= raw.estimates.spur_count
    assert copter.estimates.covered_fraction >= 0.999
    assert copter.estimates.shortest_leg_m > raw.estimates.shortest_leg_m


def test_a_transit_around_the_pond_costs_about_its_length():
    # Issue 8: the Dubins chain charged a loop at each shore point. Now the flown length
    # of the whole mission stays within a turn per pass of its waypoint length.
    e = _wing(FIELD_WITH_POND, turnaround_m=150.0).estimates
    assert e.flown_path_length_m < e.path_length_m + e.passes * 2.0 * math.pi * RADIUS_M
    assert e.flight_time_s == pytest.approx(
        e.flown_path_length_m / 22.0 + e.climb_time_s + e.end_time_s)


@pytest.mark.parametrize("turnaround_m", [0.0, 150.0])
@pytest.mark.parametrize(
    "path", [Path(__file__).parent / "data" / "field_with_hole.geojson",
             Path(__file__).parents[2] / "fleet" / "data" / "demo_area.geojson"])
def test_real_fields_never_put_a_wing_turn_over_the_pond(path, turnaround_m):
    polygons = read_area(path)
    frame = LocalFrame.for_polygons(list(polygons))
    area = shapely.union_all([frame.polygon_to_local(p) for p in polygons])
    start = tuple(np.asarray(polygons_of(area)[0].exterior.coords)[0])
    mission = plan_survey(area, SwathSpacing(45.0), start, altitude_m=50.0, speed_m_s=22.0,
                          min_turn_radius_m=RADIUS_M, turnaround_m=turnaround_m,
                          flight_model=WING)
    e = mission.estimates
    assert e.in_holes_m == 0.0 and e.outside_m == 0.0
    allowed = area.buffer(turnaround_m + 1e-6, join_style="mitre", mitre_limit=2.0)
    assert all(allowed.covers(leg) for leg in _turn_legs(mission))
    assert e.covered_fraction > 0.9


def test_a_wing_keeps_its_passes_parallel_and_prefers_covering_to_saving_seconds():
    path = Path(__file__).parents[2] / "fleet" / "data" / "demo_area.geojson"
    polygons = read_area(path)
    frame = LocalFrame.for_polygons(list(polygons))
    area = shapely.union_all([frame.polygon_to_local(p) for p in polygons])
    start = tuple(np.asarray(polygons_of(area)[0].exterior.coords)[0])
    mission = _wing(area, turnaround_m=150.0, start_m=start)
    assert len({round(angle, 6) % 180.0 for angle in mission.sweep_angles_deg}) == 1
    assert mission.estimates.covered_fraction >= 0.995
