"""Fixed-wing coverage a real autopilot can fly, and plans simplified to the vehicle's scale."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, box

from missions.coverage import SwathSpacing, plan_survey
from missions.coverage.cell_paths import LegKind, PointRole
from missions.coverage.geometry import polygons_of
from missions.coverage.pipeline import turn_space_m
from missions.coverage.swaths import ParallelSwaths
from missions.coverage.wing_paths import (
    RUN_IN_FACTOR,
    WingPattern,
    build_wing_cell_path,
    lane_changes_m,
    pass_order,
    run_ins_m,
    shore_side,
    skip_stride,
    wing_cell_variants,
)
from missions.files import read_area
from missions.flight_model import FixedWingModel, MultirotorModel, turn_radius_for
from missions.geodesy import GeoPoint, LocalFrame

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


def test_a_wing_flies_on_over_a_step_in_the_outline_to_cover_the_band_beside_it():
    """A T-shaped field swept along its bar: the pass above the bar's top edge runs only
    over the stem, the one below ends its footprint 25 m short of that edge, and a wing
    has no spurs. With turn room outside the field the upper pass is flown on over the
    bar on both sides, as run-in and run-out, before it turns (bench_division's
    star-46: a wing covered 96.3 % of its piece; here 97.4 % before)."""
    field = box(0, 0, 1000, 250).union(box(400, 0, 600, 330))
    wing = FixedWingModel(speed_m_s=16.0, turn_radius_m=25.0)

    def plan(turnaround_m: float):
        return plan_survey(field, SwathSpacing(60.0), (-40.0, 0.0), altitude_m=60.0,
                           speed_m_s=16.0, min_turn_radius_m=25.0, turnaround_m=turnaround_m,
                           flight_model=wing, sweep_angle_deg=0.0)

    mission = plan(80.0)
    e = mission.estimates
    assert e.covered_fraction >= 0.999
    assert e.outside_m == 0.0 and e.in_holes_m == 0.0
    allowed = field.buffer(80.0 + 1e-6, join_style="mitre", mitre_limit=2.0)
    assert allowed.covers(LineString(mission.waypoints_m[1:-1]))
    # The stretch over the bar is turnaround legs (in the turn room), the pass is the stem.
    kinds, roles = mission.leg_kinds, mission.roles
    points = mission.waypoints_m
    over_bar = [k for k, kind in enumerate(kinds)
                if kind == LegKind.TURNAROUND and PointRole.TURNAROUND in roles[k:k + 2]
                and points[k][1] > 250.0 and abs(points[k][1] - points[k + 1][1]) < 1e-6
                and abs(points[k][0] - points[k + 1][0]) > 300.0]
    assert len(over_bar) == 2
    # Without room outside the field the pass cannot run on over the bar: the bar and
    # the stem are flown as blocks of their own (the pattern cut at its steps), which
    # leaves a little more than the run-on did (under 97 % as one cell).
    tight = plan(0.0)
    assert 0.99 < tight.estimates.covered_fraction < e.covered_fraction
    assert len(tight.cells_m) == 2


def test_a_wing_gives_seconds_for_coverage_only_above_the_fleets_floor(monkeypatch):
    """bench_division's star-38: a wing's piece ending in one of the star's points. Its
    quickest pattern stops a pass short of the point, where the turn to the next pass
    must stay clear of the notch beside it, and covers 99.57 % of the piece; weighed at
    10 % of time per 1 % uncovered it won, and the fleet covered 99.84 %. Below the
    floor (99.9 %) the gap weighs ten times more: the wing takes passes that reach the
    point, 15 % slower."""
    from shapely import wkt

    import missions.coverage.pipeline as pipeline

    star = wkt.loads(
        "POLYGON ((13.5 400.2, -126.3 146.2, -414.7 117.4, -216.4 -94.0, -278.1 -377.2, "
        "-15.8 -253.9, 234.5 -400.2, 198.3 -112.6, 414.7 80.3, 130.0 134.8, 13.5 400.2))")
    piece = wkt.loads("POLYGON ((116.6 -331.3, 19.5 -274.5, 46.3 325.4, 130.0 134.8, "
                      "280.6 106.0, 198.8 -112.2, 198.3 -112.6, 234.5 -400.2, 116.6 -331.3))")
    turnaround_m = 83.9

    def plan():
        return plan_survey(piece, SwathSpacing(53.4), (265.3, -324.4), altitude_m=40.0,
                           speed_m_s=16.94, min_turn_radius_m=27.98, turnaround_m=turnaround_m,
                           flight_model=FixedWingModel(speed_m_s=16.94, turn_radius_m=27.98),
                           way_out_area_m=turn_space_m(star, turnaround_m))

    kept = plan().estimates
    assert kept.covered_fraction >= pipeline.COVERED_FLOOR
    assert kept.outside_m == 0.0
    monkeypatch.setattr(pipeline, "BELOW_FLOOR_WEIGHT", 0.0)
    quicker = plan().estimates
    assert quicker.covered_fraction < 0.997
    assert quicker.flight_time_s < kept.flight_time_s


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


def _run_ins(mission) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(run-in start, pass start, pass end) of every pass the plan relies on: each PASS
    leg from a PASS_START waypoint (a one-way cell's returns begin at RETURN ones)."""
    points, roles, kinds = mission.waypoints_m, mission.roles, mission.leg_kinds
    found = []
    for i, kind in enumerate(kinds):
        if kind == LegKind.PASS and roles[i] == PointRole.PASS_START:
            before = points[i - 1] if i > 0 and roles[i - 1] == PointRole.TURNAROUND else points[i]
            found.append((before, points[i], points[i + 1]))
    return found


def _assert_every_pass_runs_in(mission, allowed) -> None:
    """Each pass is preceded by a straight run-in on its own line, 1.5 settle distances
    long (L1 converged before the pass begins), inside the allowed space."""
    need_m = WING.settle_distance_m * RUN_IN_FACTOR
    slack = allowed.buffer(1e-6)
    short = []
    for before, start, end in _run_ins(mission):
        run_in_m = math.dist(before, start)
        heading = np.subtract(end, start) / math.dist(start, end)
        along = np.subtract(start, before) / max(run_in_m, 1e-9)
        if run_in_m < need_m - 1e-6 or float(np.dot(heading, along)) < 1.0 - 1e-9:
            short.append((tuple(np.round(start)), round(run_in_m, 1)))
        assert slack.covers(LineString([before, start]))
    assert not short, f"passes without a run-in of {need_m:.0f} m: {short}"


def test_every_pass_beside_a_pond_starts_with_a_full_run_in():
    # Issue 8: passes that began at the pond's shore had no room for a run-in, so the
    # plane was still converging on the line along the first 1.5 L1 (bench_flight: the
    # pond field's wing flew 96.6 % of its piece). The cells above and below the pond
    # are now flown one way, every pass toward the shore.
    mission = _wing(FIELD_WITH_POND, turnaround_m=250.0)
    allowed = turn_space_m(FIELD_WITH_POND, 250.0)
    _assert_every_pass_runs_in(mission, allowed)
    e = mission.estimates
    assert e.in_holes_m == 0.0 and e.outside_m == 0.0
    assert e.covered_fraction >= 0.995
    # The returns are there (the one-way cells) and none of them crosses the pond.
    returns = [i for i, role in enumerate(mission.roles) if role == PointRole.RETURN]
    assert len(returns) >= 4
    assert shapely.union_all(_turn_legs(mission)).intersection(POND.buffer(-1e-6)).length == 0.0


def test_a_lap_along_the_ponds_shore_covers_what_the_passes_stop_short_of():
    mission = _wing(FIELD_WITH_POND, turnaround_m=250.0)
    points, roles = mission.waypoints_m, mission.roles
    lap = np.array([p for p, role in zip(points, roles, strict=True)
                    if role == PointRole.BOUNDARY])
    # About half a swath (27 m) off the shore all round, never over the pond, and its
    # footprint reaches the shore everywhere.
    distance = shapely.distance(POND.exterior, shapely.points(lap))
    assert len(lap) >= 8 and np.all((distance > 15.0) & (distance <= 27.0 + 1e-6))
    assert LineString(lap).intersection(POND).length == 0.0
    swept = LineString(lap).buffer(27.0)
    assert swept.covers(POND.buffer(3.0).difference(POND))
    assert mission.estimates.in_holes_m == 0.0 and mission.estimates.outside_m == 0.0


def test_no_lap_where_it_would_cross_a_no_fly_zone():
    farm = box(560, 300, 600, 600)  # 20 m off the pond's west shore
    mission = _wing(FIELD_WITH_POND, turnaround_m=250.0, keep_out_m=farm)
    assert PointRole.BOUNDARY not in mission.roles


@pytest.mark.parametrize("shore", ["outline", "no_fly"])
def test_a_cell_ending_at_a_shore_is_flown_one_way_toward_it(shore):
    # One cell, passes along x from its open west edge to a shore at x = 1000: no room
    # beyond the east edge, or a no-fly zone in the turn room there.
    field = box(0, 0, 1000, 400)
    if shore == "outline":
        allowed = field.union(box(-250.0, -250.0, 0.0, 650.0))
    else:
        allowed = turn_space_m(field, 250.0, keep_out_m=box(1000.0, -300.0, 1100.0, 700.0))
    pattern = WingPattern(RADIUS_M, WING.settle_distance_m * RUN_IN_FACTOR, allowed,
                          area_m=field)
    sweep = ParallelSwaths().generate(field, 54.0, 0.0)
    assert shore_side(sweep, pattern) == 1
    for path in wing_cell_variants(sweep, pattern):
        points, roles, kinds = path.points_m, path.roles, path.leg_kinds
        toward = [points[i + 1] - points[i] for i, kind in enumerate(kinds)
                  if kind == LegKind.PASS and roles[i] == PointRole.PASS_START]
        assert len(toward) == sweep.pass_count
        assert all(d[0] > 0.0 for d in toward)  # every lane flown toward the shore
        assert PointRole.RETURN in roles
        assert pattern.fits(points)


def test_a_field_without_a_shore_keeps_both_ways():
    pattern = WingPattern(RADIUS_M, WING.settle_distance_m * RUN_IN_FACTOR,
                          FIELD.buffer(250.0), area_m=FIELD)
    sweep = ParallelSwaths().generate(FIELD, 54.0, 0.0)
    assert shore_side(sweep, pattern) == 0
    path = wing_cell_variants(sweep, pattern)[0]
    assert PointRole.RETURN not in path.roles


def test_the_demo_wing_runs_in_on_every_pass_around_its_pond():
    path = Path(__file__).parents[2] / "fleet" / "data" / "demo_area.geojson"
    polygons = read_area(path)
    frame = LocalFrame.for_polygons(list(polygons))
    area = shapely.union_all([frame.polygon_to_local(p) for p in polygons])
    start = tuple(np.asarray(polygons_of(area)[0].exterior.coords)[0])
    mission = _wing(area, turnaround_m=250.0, start_m=start, sweep_angle_deg=90.0)
    _assert_every_pass_runs_in(mission, turn_space_m(area, 250.0))
    assert mission.estimates.in_holes_m == 0.0


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_the_wing_covers_its_piece_in_flight_on_every_bench_field():
    # Issue 8's simulator floor on bench_flight's fields (seed 1), above all the pond's,
    # where passes starting at the shore had no run-in and the wing flew 96.6 % of its
    # piece: planned, uploaded over MAVLink and flown by the simulator's L1 wing.
    root = Path(__file__).resolve().parents[2]
    done = subprocess.run(
        [sys.executable, str(root / "tools" / "bench_flight.py"), "--json", "--seed", "1",
         "--fields", "3", "--time-scale", "100"],
        capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=str(root)),
        timeout=850, check=False)
    assert done.returncode == 0, done.stderr
    wings = {r["field"]: r for r in json.loads(done.stdout)["vehicles"]
             if r["airframe"].startswith("fixed_wing")}
    assert set(wings) == {"rectangle", "l_shape", "pond"}
    for row in wings.values():
        assert row["flown_coverage"] >= 0.995, row
        assert 0.9 <= row["time_ratio"] <= 1.1, row
        assert row["ended"] == "landed", row


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_wing_alone_on_a_field_with_a_pond_covers_it_in_flight(tmp_path):
    # The whole of issue 8's pond case, flown: one ArduPlane (stock 45° bank, L1) given
    # a field with a pond in its middle, planned, uploaded over MAVLink to the simulator
    # and flown; the track (the simulator's own, at survey altitude) widened by half a
    # swath must cover >= 99.5 % of the field, in 0.9-1.1 of the predicted time.
    from fleet.config import load_fleet
    from fleet.convert import to_wire_items
    from fleet.coverage import footprint
    from fleet.negotiation_inputs import load_survey, starts_from_config, swath_for
    from fleet.planning import negotiate_ground, plan_missions
    from fleet.simulation import SimOptions, simulated_fleet, with_free_ports
    from fleet.vehicle_calls import start_survey
    from mavlink_io.gcs import GroundStation

    lat0, lon0 = 40.45, -3.75
    m_lon = 111_320.0 * math.cos(math.radians(lat0))

    def lonlat(x: float, y: float) -> list[float]:
        return [lon0 + x / m_lon, lat0 + y / 111_132.0]

    outer = [(0, 0), (900, 0), (900, 600), (0, 600), (0, 0)]
    pond = [(450 + 90 * math.cos(a), 300 + 90 * math.sin(a))
            for a in np.linspace(0, 2 * math.pi, 25)]
    (tmp_path / "field.geojson").write_text(json.dumps(
        {"type": "Polygon", "coordinates": [[lonlat(*p) for p in outer],
                                             [lonlat(*p) for p in pond]]}))
    start = lonlat(-60, -60)
    (tmp_path / "fleet.toml").write_text(
        '[survey]\narea = "field.geojson"\naltitude_m = 60\n\n[[vehicles]]\nname = "wing"\n'
        'connection = "udpout:127.0.0.1:1"\nautopilot = "ardupilot"\ncruise_speed_m_s = 22\n'
        'swath_m = 60\nendurance_s = 3600\nmin_turn_radius_m = 50\nturnaround_m = 250\n'
        f"start = [{start[1]}, {start[0]}]\n")
    config = with_free_ports(load_fleet(tmp_path / "fleet.toml"))
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    plan = plan_missions(config, survey, negotiate_ground(config, survey, starts), starts)
    mission = plan.vehicles["wing"].mission
    assert PointRole.RETURN in mission.roles and PointRole.BOUNDARY in mission.roles
    homes = {n: (p.latitude_deg, p.longitude_deg) for n, p in starts.items()}
    time_scale = 100.0
    with simulated_fleet(config, homes, SimOptions(time_scale=time_scale)) as sims:
        sim = sims.vehicles[0]
        with GroundStation([config.vehicles[0].connection], heartbeat_period_s=0.5) as gcs:
            vehicle = gcs.wait_for_vehicle(config.vehicles[0].system_id, 15.0)
            vehicle.wait_ready(30.0)
            report = vehicle.mission.upload(to_wire_items(mission.items), attempts=2)
            assert getattr(report, "verified", False), report
            start_survey(vehicle, 30.0)
            predicted_s = mission.estimates.flight_time_s
            deadline = time.monotonic() + 3.0 * predicted_s / time_scale + 60.0
            while (not sim.track() or sim.state.armed) and time.monotonic() < deadline:
                time.sleep(0.2)
        track = sim.track()
    assert not sim.state.armed, "the wing did not land within 3x its predicted time"
    flown_s = track[-1].time_s - track[0].time_s
    assert 0.9 <= flown_s / predicted_s <= 1.1, (flown_s, predicted_s)
    track_m = [survey.frame.to_local(p.latitude_deg, p.longitude_deg) for p in track
               if p.relative_altitude_m > 0.5]
    covered = footprint(track_m, swath_for(config, config.vehicles[0])).intersection(
        survey.area_m).area / survey.area_m.area
    assert covered >= 0.995, covered


@pytest.mark.parametrize("slant_m", [0.0, 200.0, 400.0])
def test_lane_changes_m_is_what_the_wing_path_flies_between_its_passes(slant_m):
    """The estimate's lane changes (the planner's pass order, Dubins curves between the
    passes' staggered ends, plus a run-out and a run-in each) are the path's own within
    2 % on a parallelogram whose ends slant ``slant_m`` over 480 m; the mean skipped-line
    U-turn the estimate had was 7 % short of it on the rectangle and 21 % at 400 m."""
    from shapely.geometry import Polygon

    radius, settle, swath = 30.0, 80.0, 40.0
    field = Polygon([(0, 0), (1200, 0), (1200 + slant_m, 480), (slant_m, 480)])
    pattern = WingPattern(radius_m=radius, settle_m=settle, allowed_m=field.buffer(600.0))
    sweep = ParallelSwaths().generate(field, swath, 0.0)
    path = build_wing_cell_path(sweep, True, pattern)
    legs = np.hypot(*np.diff(path.points_m, axis=0).T)
    ends = [i for i, r in enumerate(path.roles) if r == PointRole.PASS_END]
    starts = [i for i, r in enumerate(path.roles) if r == PointRole.PASS_START]
    flown = sum(float(legs[e:s].sum()) for e, s in zip(ends[:-1], starts[1:], strict=True))
    estimated = (float(lane_changes_m(sweep.ys_m, sweep.x_left_m, sweep.x_right_m, radius, swath))
                 + 2.0 * settle * (sweep.pass_count - 1))
    assert sweep.pass_count == 12 and skip_stride(swath, radius) == 3
    assert estimated == pytest.approx(flown, rel=0.02)


def test_run_ins_m_is_how_far_the_wing_path_runs_past_its_passes():
    """With room for the whole run-in the passes run on 1.5 settle distances at every lane
    change; with less, as far as the turn's far side (a radius on) stays in the room."""
    from shapely.geometry import Polygon

    radius, settle = 30.0, 60.0
    field = Polygon([(0, 0), (1000, 0), (1000, 400), (0, 400)])
    for room_m in (400.0, 100.0):
        pattern = WingPattern(radius_m=radius, settle_m=RUN_IN_FACTOR * settle,
                              allowed_m=field.buffer(room_m, join_style="mitre"))
        path = build_wing_cell_path(ParallelSwaths().generate(field, 80.0, 0.0), True, pattern)
        # Each pass end's run-out: the leg from PASS_END to the next point.
        runs = [float(np.hypot(*(path.points_m[i + 1] - path.points_m[i])))
                for i, r in enumerate(path.roles[:-1]) if r == PointRole.PASS_END]
        expected = run_ins_m(radius, settle, room_m)[0]
        assert np.median(runs) == pytest.approx(expected, abs=1.0), room_m


# bench_division's L-37 (3 vehicles): the wing's piece of an L-shaped survey, local metres.
L37_SURVEY_M = [(-215.408934, 248.903460), (-42.158315, 378.264284), (151.882921, 118.388354),
                (281.243745, -54.862266), (107.993125, -184.223090),
                (-151.882805, -378.264325), (-281.243629, -205.013706),
                (-21.367699, -10.972470)]
L37_PIECE_M = [(-180.651349, -339.735134), (-281.243629, -205.013706), (-21.367699, -10.972470),
               (-215.408934, 248.903460), (-182.623291, 273.383476), (140.778769, -159.743074),
               (107.993125, -184.223090), (-151.882805, -378.264325)]


@pytest.mark.parametrize("stepped", [True, False])
def test_a_wing_over_an_l_shaped_piece_flies_its_passes_in_blocks_cut_at_the_step(
        monkeypatch, stepped):
    """Swept along its arm an L is one sweepable cell; a wing flown over it alternates long
    and short passes, its turns at the step do not fit and a wedge is left unflown (99.77 %
    of bench_division's L-37 piece, below the fleet's 99.9 %). Its patterns cut at the
    step as well, a block of passes for each arm, cover all of it, and here quicker."""
    from shapely.geometry import Polygon

    from missions.coverage import MissionEnd, pipeline
    from missions.flight_model import model_for

    if not stepped:
        monkeypatch.setattr(pipeline, "STEPPED_CANDIDATES", 0)
    radius, speed, room = 22.585, 16.797, 67.756
    mission = plan_survey(
        Polygon(L37_PIECE_M), SwathSpacing(44.893), (-313.170119, -229.112309),
        LocalFrame(GeoPoint(47.0, 8.0)), altitude_m=40.0, speed_m_s=speed,
        min_turn_radius_m=radius, turnaround_m=room, end=MissionEnd.LAND,
        flight_model=model_for(speed_m_s=speed, min_turn_radius_m=radius),
        way_out_area_m=turn_space_m(Polygon(L37_SURVEY_M), room))
    covered = mission.estimates.covered_fraction
    if stepped:
        assert covered >= 0.999 and len(mission.cells_m) == 2
    else:
        assert covered < 0.999 and len(mission.cells_m) == 1


def test_a_wings_transit_between_cells_keeps_out_of_a_ponds_core():
    """bench_division's holed-10: a wing's piece wraps round half a pond, and a line of
    its passes ends at the near shore and goes on at the far one. The run-out and the
    next run-in reach over the pond as far as its turn room (``turnaround_m`` off the
    shore, as off the outline); the few metres between them, over the pond's core, were
    judged against the area alone, whose corners round the core were dropped as micro
    legs: 2.5 m beyond the outer limit (the survey grown by its room)."""
    from shapely import wkt

    from missions.coverage import MissionEnd
    from missions.flight_model import model_for

    lines = (Path(__file__).parent / "data" / "holed10_pond_piece.wkt").read_text().split("\n")
    survey, piece = wkt.loads(lines[0]), wkt.loads(lines[1])
    radius, speed, room = 22.718392, 14.597128, 68.155176
    mission = plan_survey(
        piece, SwathSpacing(50.256092), (295.227847, -324.909725),
        LocalFrame(GeoPoint(47.0, 8.0)), altitude_m=40.0, speed_m_s=speed,
        min_turn_radius_m=radius, turnaround_m=room, end=MissionEnd.LAND,
        flight_model=model_for(speed_m_s=speed, min_turn_radius_m=radius),
        way_out_area_m=turn_space_m(survey, room))
    limit = survey.buffer(0.5 + room, join_style="mitre", mitre_limit=2.0)
    assert LineString(mission.waypoints_m[1:-1]).difference(limit).length == 0.0
    assert mission.estimates.covered_fraction >= 0.999
