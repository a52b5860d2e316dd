"""plan_survey end to end: the reference shapes, mission items, holes, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely import affinity
from shapely.geometry import LineString, MultiPolygon, Point, Polygon, box

from missions import errors
from missions.coverage import (
    CameraSpacing,
    MissionEnd,
    MissionTooLongError,
    PlanningInputError,
    SwathSpacing,
    SwathWiderThanAreaError,
    plan_survey,
)
from missions.coverage.cell_paths import LegKind
from missions.errors import InvalidPolygonError, MissionsError
from missions.geodesy import GeoPoint, LocalFrame
from missions.items import MavCmd, MavFrame

RECTANGLE = box(0, 0, 200, 120)
L_SHAPE = Polygon([(0, 0), (200, 0), (200, 60), (100, 60), (100, 120), (0, 120)])
U_SHAPE = Polygon(
    [(0, 0), (200, 0), (200, 120), (140, 120), (140, 40), (60, 40), (60, 120), (0, 120)]
)


def _plan(area, swath_m=10.0, radius_m=0.0, **options):
    options.setdefault("start_m", (0.0, 0.0))
    return plan_survey(
        area,
        SwathSpacing(swath_m),
        altitude_m=40.0,
        speed_m_s=10.0,
        min_turn_radius_m=radius_m,
        **options,
    )


@pytest.mark.parametrize(
    ("area", "passes", "swath_m", "path_m"),
    [(RECTANGLE, 12, 2400.0, 2572.8), (L_SHAPE, 12, 1800.0, 1972.8)],
)
def test_reference_shapes_match_fields2cover(area, passes, swath_m, path_m):
    estimates = _plan(area, radius_m=5.0).estimates
    assert estimates.passes <= passes
    assert estimates.swath_length_m == pytest.approx(swath_m)
    assert estimates.flown_survey_length_m <= 1.02 * path_m
    assert estimates.outside_m == 0.0 and estimates.covered_fraction >= 0.999


def test_u_shape_stays_inside_where_the_reference_left_the_field():
    for radius_m in (0.0, 5.0):
        survey = _plan(U_SHAPE, radius_m=radius_m)
        assert survey.estimates.outside_m < 1e-6
        assert survey.estimates.covered_fraction >= 0.999
        line = LineString(survey.waypoints_m)
        assert line.difference(U_SHAPE.buffer(1e-6)).length < 1e-6


def test_holes_are_never_crossed_and_transits_bend_around_them():
    hole_a = box(150, 250, 400, 450)
    hole_b = affinity.rotate(box(600, 550, 800, 750), 30.0, origin="center")
    field = box(0, 0, 1000, 1000).difference(hole_a).difference(hole_b)
    survey = _plan(field, swath_m=5.0)
    estimates = survey.estimates
    assert estimates.in_holes_m == 0.0 and estimates.outside_m < 1e-6
    assert estimates.covered_fraction >= 0.999
    legs = [LineString(survey.waypoints_m[i : i + 2]) for i in range(len(survey.waypoints_m) - 1)]
    for hole in (hole_a, hole_b):
        assert max(leg.intersection(hole.buffer(-1e-6)).length for leg in legs) == 0.0
    # Its speed (floor 0.5 s) is measured by tools/bench_lawnmower.py, not here.


def test_start_decides_the_entry_and_the_route_returns_there():
    near_top_right = _plan(RECTANGLE, start_m=(200.0, 120.0))
    assert tuple(near_top_right.waypoints_m[1]) == pytest.approx((200.0, 115.0))
    assert tuple(near_top_right.waypoints_m[-1]) == (200.0, 120.0)


def test_start_outside_the_area_is_a_link_leg_reported_apart():
    survey = _plan(RECTANGLE, start_m=(-50.0, -50.0))
    assert survey.leg_kinds[0] == LegKind.LINK
    assert survey.estimates.outside_m < 1e-6
    assert survey.estimates.link_outside_m == pytest.approx(2 * math.hypot(50.0, 50.0), rel=0.2)


def test_multipolygon_parts_are_all_covered():
    parts = MultiPolygon([box(0, 0, 100, 100), box(150, 0, 250, 60)])
    survey = _plan(parts)
    assert len(survey.cells_m) == 2
    assert survey.estimates.covered_fraction >= 0.999
    assert survey.estimates.outside_m < 1e-6 and survey.estimates.link_outside_m > 40.0


def test_fixed_sweep_angle_is_obeyed():
    survey = _plan(RECTANGLE, sweep_angle_deg=90.0)
    assert survey.estimates.passes == 20
    for (x0, _), (x1, _) in survey.passes_m:
        assert x0 == pytest.approx(x1)


def test_turnaround_points_overshoot_outside_the_area_but_not_into_holes():
    field = box(0, 0, 200, 200).difference(box(80, 80, 120, 120))
    survey = _plan(field, radius_m=20.0, turnaround_m=15.0)
    estimates = survey.estimates
    assert estimates.turnaround_outside_m > 0.0
    assert estimates.in_holes_m == 0.0 and estimates.outside_m < 1e-6
    assert estimates.covered_fraction >= 0.999


def _assert_items_well_formed(survey, frame, end):
    items = survey.items
    assert [item.seq for item in items] == list(range(len(items)))
    assert items[0].command == MavCmd.NAV_TAKEOFF and items[0].altitude_m == 40.0
    assert items[1].command == MavCmd.DO_CHANGE_SPEED and items[1].param2 == 10.0
    assert items[-1].command == (
        MavCmd.NAV_LAND if end == MissionEnd.LAND else MavCmd.NAV_RETURN_TO_LAUNCH
    )
    waypoints = [item for item in items if item.command == MavCmd.NAV_WAYPOINT]
    assert all(item.frame == MavFrame.GLOBAL_RELATIVE_ALT_INT for item in waypoints)
    assert all(isinstance(item.latitude_e7, int) for item in waypoints)
    # Every waypoint maps back into the area within the 1e-7° rounding (≤ 1.1 cm).
    xs, ys = frame.to_local(
        np.array([w.latitude_deg for w in waypoints]),
        np.array([w.longitude_deg for w in waypoints]),
    )
    for x, y in zip(np.atleast_1d(xs), np.atleast_1d(ys), strict=True):
        assert survey_area.distance(Point(x, y)) < 0.02


survey_area = box(0, 0, 200, 120).difference(box(80, 40, 120, 80))


@pytest.mark.parametrize("end", [MissionEnd.RTL, MissionEnd.LAND])
def test_mission_items_with_a_camera(end):
    frame = LocalFrame(GeoPoint(-33.86, 151.21))
    camera = CameraSpacing(13.2, 8.8, 8.8, 5472, 3648, side_overlap=0.8, front_overlap=0.8)
    survey = plan_survey(
        survey_area,
        camera,
        start_m=(0.0, 0.0),
        frame=frame,
        altitude_m=40.0,
        speed_m_s=10.0,
        end=end,
    )
    _assert_items_well_formed(survey, frame, end)
    triggers = [item for item in survey.items if item.command == MavCmd.DO_SET_CAM_TRIGG_DIST]
    assert len(triggers) == 2 * len(survey.cells_m)
    assert [t.param1 > 0 for t in triggers] == [True, False] * len(survey.cells_m)
    assert triggers[0].param1 == pytest.approx(survey.trigger_distance_m)
    assert survey.home == GeoPoint(-33.86, 151.21)
    if end == MissionEnd.LAND:
        assert (survey.items[-1].latitude_e7, survey.items[-1].longitude_e7) == (
            -338600000,
            1512100000,
        )


def test_mission_positions_are_rounded_not_truncated():
    frame = LocalFrame(GeoPoint(47.0, 8.0))
    survey = plan_survey(
        box(0, 0, 100, 60),
        SwathSpacing(10.0),
        start_m=(0, 0),
        frame=frame,
        altitude_m=30.0,
        speed_m_s=5.0,
    )
    first = next(item for item in survey.items if item.command == MavCmd.NAV_WAYPOINT)
    latitude, longitude = frame.to_geodetic(*survey.waypoints_m[1])
    assert first.latitude_e7 == round(float(latitude) * 1e7)
    assert first.longitude_e7 == round(float(longitude) * 1e7)


def test_mission_longer_than_the_vehicle_holds_is_refused():
    with pytest.raises(MissionTooLongError, match="holds 20"):
        _plan(box(0, 0, 500, 500), max_items=20)
    # One class for the pipeline and the mission files: catching either catches both.
    assert MissionTooLongError is errors.MissionTooLongError


@pytest.mark.parametrize(
    ("area", "options", "error", "words"),
    [
        (box(0, 0, 8, 300), {}, SwathWiderThanAreaError, "wider than the area"),
        (
            Polygon([(0, 0), (10, 10), (10, 0), (0, 10)]),
            {},
            InvalidPolygonError,
            "not a valid polygon",
        ),
        ("not a polygon", {}, InvalidPolygonError, "shapely Polygon"),
        (RECTANGLE, {"start_m": (float("nan"), 0.0)}, PlanningInputError, "start_m"),
        (RECTANGLE, {"turnaround_m": -1.0}, PlanningInputError, "turnaround"),
        (RECTANGLE, {"max_items": 2}, PlanningInputError, "max_items"),
    ],
)
def test_bad_input_gets_a_clear_one_line_error(area, options, error, words):
    with pytest.raises(error, match=words) as caught:
        _plan(area, **options)
    assert isinstance(caught.value, MissionsError) and isinstance(caught.value, ValueError)
    assert "\n" not in str(caught.value)


def test_bad_speed_and_altitude():
    with pytest.raises(PlanningInputError, match="speed"):
        plan_survey(RECTANGLE, SwathSpacing(10.0), (0, 0), altitude_m=40.0, speed_m_s=0.0)
    with pytest.raises(PlanningInputError, match="altitude"):
        plan_survey(RECTANGLE, SwathSpacing(10.0), (0, 0), altitude_m=float("inf"), speed_m_s=5.0)


def test_flight_time_counts_the_turns():
    copter = _plan(RECTANGLE).estimates
    straight_time = copter.path_length_m / 10.0
    assert copter.flight_time_s > straight_time + 11 * 10.0 / 2.5
    plane = _plan(RECTANGLE, radius_m=5.0).estimates
    # A fixed wing flies its flown path at cruise, plus the climb (TECS_CLMB_MAX 5 m/s).
    assert plane.climb_time_s == pytest.approx(40.0 / 5.0)
    assert plane.flight_time_s == pytest.approx(plane.flown_path_length_m / 10.0 + 8.0)
    assert plane.turn_outside_m > 0.0


def test_covered_fraction_agrees_with_point_sampling():
    # An overlay-free estimate: random points of the area tested against each leg's
    # footprint (predicates only). GEOS's floating union once lost ~5 % here.
    hole_a = box(150, 250, 400, 450)
    hole_b = affinity.rotate(box(600, 550, 800, 750), 30.0, origin="center")
    field = affinity.rotate(box(0, 0, 1000, 1000).difference(hole_a).difference(hole_b), 12.0)
    survey = _plan(field, swath_m=10.0, start_m=tuple(field.representative_point().coords[0]))
    points, kinds = survey.waypoints_m, survey.leg_kinds
    legs = [
        LineString(points[i : i + 2]).buffer(
            5.0, cap_style="flat" if kind == LegKind.PASS else "round"
        )
        for i, kind in enumerate(kinds)
        if kind in (LegKind.PASS, LegKind.CONNECTION)
    ]
    rng = np.random.default_rng(5)
    minx, miny, maxx, maxy = field.bounds
    samples = rng.uniform((minx, miny), (maxx, maxy), (40000, 2))
    samples = samples[shapely.contains_xy(field, samples[:, 0], samples[:, 1])]
    hits = shapely.STRtree(legs).query(shapely.points(samples), predicate="intersects")
    sampled = len(np.unique(hits[0])) / len(samples)
    assert survey.estimates.covered_fraction == pytest.approx(sampled, abs=0.003)
    assert survey.estimates.covered_fraction >= 0.999


# A quad's piece of bench_division's convex-00 (local metres), and the quad's start.
CONVEX00_QUAD_PIECE = Polygon([(226.078362, -253.806279), (-20.664495, -101.962551),
                               (127.254742, 138.403091), (234.689483, 82.631834)])


def test_a_multirotor_flies_the_quickest_of_its_edge_aligned_patterns():
    """Each cell's chooser judges its passes without spurs or transits: on this piece it
    chose passes along an edge that took 502 s, where the passes along another took
    439 s. The route's predicted time decides between the patterns now."""
    from missions.coverage.geometry import edge_directions_deg
    from missions.flight_model import MultirotorModel

    def plan(**options):
        return plan_survey(CONVEX00_QUAD_PIECE, SwathSpacing(35.507), (-267.84, -286.19),
                           altitude_m=40.0, speed_m_s=10.33,
                           flight_model=MultirotorModel.ardupilot(10.33), **options)

    fixed = {round(a, 1): plan(sweep_angle_deg=a).estimates.flight_time_s
             for a in edge_directions_deg(CONVEX00_QUAD_PIECE)}
    chosen = plan().estimates.flight_time_s
    assert max(fixed.values()) > 1.1 * min(fixed.values())  # the choice matters here
    assert chosen <= min(fixed.values()) + 1e-6, (chosen, fixed)
