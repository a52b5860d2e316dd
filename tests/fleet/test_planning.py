"""Planning a fleet without vehicles: the partition, and no-fly zones kept by the paths."""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import pytest
import shapely
from fleet_files import latlon, move_quad, polygon_geojson, write_fleet
from shapely.geometry import LineString, Point

from fleet.config import load_fleet
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.planning import (
    PlanningError,
    negotiate_ground,
    plan_missions,
    plan_summary,
)
from missions.geodesy import GeoPoint
from negotiation.division import Piece


def plan(config):
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    return survey, plan_missions(config, survey, negotiate_ground(config, survey, starts), starts)


def test_partition_is_exact_and_every_path_avoids_its_own_zone(tmp_path):
    config = load_fleet(write_fleet(tmp_path, vehicles=4))
    survey, fleet_plan = plan(config)
    union = shapely.union_all([vp.sub_area_m for vp in fleet_plan.vehicles.values()])
    assert abs(union.area - survey.area_m.area) <= 1e-6 * survey.area_m.area
    for name, vp in fleet_plan.vehicles.items():
        path = LineString(vp.mission.waypoints_m)
        assert all(path.intersection(z).length == 0 for z in survey.no_fly_m[name])
        assert vp.mission.estimates.covered_fraction > 0.99


def test_turnaround_legs_never_enter_the_vehicles_own_zone(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    owner = config.vehicles[-1].name
    config = replace(config, vehicles=tuple(
        replace(v, turnaround_m=25.0) if v.name == owner else v for v in config.vehicles))
    survey, fleet_plan = plan(config)
    path = LineString(fleet_plan.vehicles[owner].mission.waypoints_m)
    assert path.intersection(survey.no_fly_m[owner][0]).length == 0


def test_a_start_inside_the_own_zone_is_a_clear_planning_error(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    owner = config.vehicles[-1].name
    inside = tuple(latlon(265, 55))
    config = replace(config, vehicles=tuple(
        replace(v, start_deg=inside) if v.name == owner else v for v in config.vehicles))
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    assert starts[owner] == GeoPoint(*inside)
    with pytest.raises(PlanningError, match="inside its own no-fly zone"):
        plan_missions(config, survey, negotiate_ground(config, survey, starts), starts)


def test_one_vehicle_plans_the_whole_area_without_a_negotiation(tmp_path):
    config = load_fleet(write_fleet(tmp_path, vehicles=2))  # hexa has no zone of its own
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    agreement = negotiate_ground(config, survey, starts, names=["hexa"])
    summary = plan_summary(plan_missions(config, survey, agreement, starts))
    assert summary["outcome"] == "ok" and summary["steps"] == 0
    (vehicle,) = summary["vehicles"]
    assert vehicle["name"] == "hexa"
    assert vehicle["area_m2"] == pytest.approx(survey.area_m.area, rel=1e-6)
    assert vehicle["flight_time_s"] > 0


def test_a_vehicle_that_cannot_finish_its_part_is_a_planning_error(tmp_path, capsys):
    from fleet.cli import main

    path = write_fleet(tmp_path, vehicles=2)
    text = path.read_text()
    assert "endurance_s = 1500" in text  # hexa's
    path.write_text(text.replace("endurance_s = 1500", "endurance_s = 30"))
    assert main(["plan", str(path), "--out", str(tmp_path / "plans")]) == 5
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "endurance" in err[0]


def test_pieces_are_connected_and_paths_stay_inside_a_c_shaped_field(tmp_path):
    c_shape = [(0, 0), (600, 0), (600, 150), (200, 150), (200, 350), (600, 350), (600, 500),
               (0, 500)]
    (tmp_path / "c.geojson").write_text(polygon_geojson(c_shape))
    config = load_fleet(write_fleet(tmp_path, vehicles=4))
    config = replace(config, survey=replace(config.survey, area=tmp_path / "c.geojson"),
                     vehicles=tuple(replace(v, no_fly_zones=()) for v in config.vehicles))
    survey, fleet_plan = plan(config)
    area = survey.area_m.buffer(0.5)
    for name, vp in fleet_plan.vehicles.items():
        assert vp.sub_area_m.geom_type == "Polygon", name  # one piece
        points = [Point(p) for p in vp.mission.waypoints_m]
        inside = [i for i, p in enumerate(points) if area.covers(p)]
        survey_path = LineString(vp.mission.waypoints_m[inside[0]:inside[-1] + 1])
        assert survey_path.difference(area).length == 0.0, name  # transits inside
    union = shapely.union_all([vp.sub_area_m for vp in fleet_plan.vehicles.values()])
    assert survey.area_m.symmetric_difference(union).area <= 1e-6 * survey.area_m.area


@pytest.mark.parametrize("radius_m", [0.0, 30.0])
def test_piece_estimate_tracks_the_planners_flight_time(tmp_path, radius_m):
    """The agents' private valuation (flight model over the lawnmower it would lay) stays
    close to plan_survey's own flight_time_s for the same piece, slanted ends included."""
    from shapely.geometry import Polygon

    from fleet.planning import piece_time_estimate, plan_vehicle_mission
    from negotiation.division.pieces import Piece

    config = load_fleet(write_fleet(tmp_path, vehicles=2))
    vehicle = replace(config.vehicles[0], min_turn_radius_m=radius_m, cruise_speed_m_s=
                      16.0 if radius_m else 9.0)
    config = replace(config, vehicles=(vehicle,))
    survey = load_survey(config)
    start = starts_from_config(config, survey)[vehicle.name]
    start_m = survey.frame.point_to_local(start)
    estimate = piece_time_estimate(config, vehicle, start_m)
    x, y = start_m
    for piece in (Polygon([(x + 100, y), (x + 700, y), (x + 700, y + 300), (x + 100, y + 300)]),
                  Polygon([(x + 100, y), (x + 800, y), (x + 600, y + 400), (x + 200, y + 400)])):
        planned = plan_vehicle_mission(config, survey, vehicle, piece, start)
        valued = estimate(Piece(piece)).total_s
        assert valued == pytest.approx(planned.estimates.flight_time_s, rel=0.12)


@pytest.mark.parametrize(("slant_m", "off_m"), [(0.0, 150.0), (400.0, 150.0), (500.0, 20.0)])
def test_a_wings_estimate_times_its_turns_between_slanted_ends_and_its_landing(
        tmp_path, slant_m, off_m):
    """A fixed wing with turn room over a parallelogram whose ends slant ``slant_m`` over
    500 m, starting ``off_m`` off its corner: its valuation stays within 5 % of the
    planner's flight time. Timed as the mean skipped-line U-turn, its lane changes
    missed the stagger between the ends of the passes it flies in a row (the planner's
    pass order), and its landing took the whole way home as the leg its approach lies
    on, not the way in from the outer limit: 11.7 % and 6.8 % short at 400 m and 500 m
    of slant."""
    from shapely.geometry import Polygon

    from fleet.planning import piece_time_estimate, plan_vehicle_mission, transit_area_for
    from negotiation.division.pieces import Piece

    path = write_fleet(tmp_path, vehicles=2)
    field = [(0.0, 0.0), (900.0, 0.0), (900.0 + slant_m, 500.0), (slant_m, 500.0)]
    (tmp_path / "field.geojson").write_text(polygon_geojson(field))
    config = load_fleet(path)
    wing = replace(config.vehicles[0], min_turn_radius_m=30.0, cruise_speed_m_s=16.0,
                   turnaround_m=90.0, swath_m=40.0, start_deg=tuple(latlon(-off_m, -off_m)))
    config = replace(config, vehicles=(wing,))
    survey = load_survey(config)
    start = starts_from_config(config, survey)[wing.name]
    estimate = piece_time_estimate(config, wing, survey.frame.point_to_local(start),
                                   transit_area_m=transit_area_for(survey, wing.name))
    piece = Polygon(survey.area_m.exterior)
    planned = plan_vehicle_mission(config, survey, wing, piece, start).estimates.flight_time_s
    assert estimate(Piece(piece)).total_s == pytest.approx(planned, rel=0.05)


@pytest.mark.parametrize("width_m", [45.0, 70.0, 95.0, 120.0])
def test_a_multirotors_estimate_flies_home_from_where_its_lawnmower_ends(tmp_path, width_m):
    """A strip 600 m long beside the start, 2 to 5 passes wide: after an odd number of
    passes the multirotor is at the strip's far end and flies the 600 m home from there.
    Timed as twice the distance to the strip, the estimate was 19 % (3 passes) and 13 %
    (5) short of the planner's flight time."""
    from shapely.geometry import box

    from fleet.planning import piece_time_estimate, plan_vehicle_mission
    from negotiation.division.pieces import Piece

    config = load_fleet(write_fleet(tmp_path, vehicles=2))
    vehicle = replace(config.vehicles[0], cruise_speed_m_s=9.0)
    config = replace(config, vehicles=(vehicle,))
    survey = load_survey(config)
    start = starts_from_config(config, survey)[vehicle.name]
    x, y = survey.frame.point_to_local(start)
    piece = box(x + 40, y - 10, x + 640, y - 10 + width_m)
    planned = plan_vehicle_mission(config, survey, vehicle, piece, start).estimates
    estimate = piece_time_estimate(config, vehicle, (x, y))
    valued = estimate(Piece(piece))
    assert valued.total_s == pytest.approx(planned.flight_time_s, rel=0.05)
    # The way home beyond the way out is the lawnmower's, not fixed time: a coalition
    # member flying a share of a large side does not pay it whole (charged as fixed,
    # bench_division's U-20 left 16 of its 64 vehicles idle and flew 1050 s, not 338 s).
    two_passes = estimate(Piece(box(x + 40, y - 10, x + 640, y + 30)))
    assert valued.fixed_s == pytest.approx(two_passes.fixed_s, abs=1e-9)


def _zoneless(path):
    """The fleet file's vehicles without their zones, its survey, starts, names and the
    cut settings of its seed."""
    from negotiation.division.bargain import CutSettings

    config = load_fleet(path)
    config = replace(config, vehicles=tuple(replace(v, no_fly_zones=())
                                            for v in config.vehicles))
    survey = load_survey(config)
    return (config, survey, starts_from_config(config, survey),
            [v.name for v in config.vehicles], CutSettings(seed=config.negotiation.seed))


def test_local_adjustment_rebargains_the_last_cut_of_the_vehicle_finishing_last(tmp_path):
    """A division valued with a wrong private factor (one vehicle believes itself twice
    as slow) is finished by bargaining the last cut again with calibrated estimates: the
    planned makespan drops and the pieces still tile the area."""
    from fleet.planning import _adjust_last_cuts, _planned_mission, division_specs

    config, survey, starts, names, settings = _zoneless(write_fleet(tmp_path, vehicles=2))
    wrong = division_specs(config, survey, starts, names, {names[0]: 0.5})
    from negotiation.division.recursive import divide_area
    division = divide_area(survey.area_m, wrong, settings)
    planned = {n: _planned_mission(config, survey, config.vehicle(n), piece,
                                   starts[n]).estimates.flight_time_s
               for n, piece in division.pieces.items()}
    before = max(planned.values())
    _adjust_last_cuts(config, survey, starts, division, planned, settings, divide_area)
    assert max(planned.values()) < 0.95 * before
    union = shapely.union_all(list(division.pieces.values()))
    assert abs(union.area - survey.area_m.area) <= 1e-6 * survey.area_m.area
    assert sum(p.area for p in division.pieces.values()) == pytest.approx(
        survey.area_m.area, rel=1e-6)


def test_neighbours_trade_area_by_their_planned_missions(tmp_path):
    """A division valued with a wrong private factor (one vehicle believes itself 40 %
    quicker) is finished by the neighbours' trades: the vehicle planned last and its
    neighbour bargain the cut between them again, each valuing a side by its own planned
    missions. The makespan drops; the pieces are one polygon each and tile the area; each
    time kept is the planner's own for the piece."""
    from fleet.planning import Valuations, _planned_mission, _trade_with_neighbours, division_specs
    from negotiation.division.recursive import divide_area

    config, survey, starts, names, settings = _zoneless(write_fleet(tmp_path, vehicles=2))
    wrong = division_specs(config, survey, starts, names, {names[0]: 0.6})
    division = divide_area(survey.area_m, wrong, settings)

    def mission_s(name, piece):
        return _planned_mission(config, survey, config.vehicle(name), piece,
                                starts[name]).estimates.flight_time_s

    planned = {n: mission_s(n, piece) for n, piece in division.pieces.items()}
    before = max(planned.values())
    _trade_with_neighbours(config, survey, starts, division, planned, settings,
                           Valuations(config, survey, starts))
    assert max(planned.values()) < 0.95 * before
    assert max(planned.values()) <= 1.05 * min(planned.values())
    union = shapely.union_all(list(division.pieces.values()))
    assert survey.area_m.symmetric_difference(union).area <= 1e-6 * survey.area_m.area
    assert sum(p.area for p in division.pieces.values()) == pytest.approx(
        survey.area_m.area, rel=1e-6)
    for name, piece in division.pieces.items():
        assert piece.geom_type == "Polygon"
        assert planned[name] == mission_s(name, piece)


def test_a_trade_never_hands_a_vehicle_part_of_its_own_zone(tmp_path):
    """The quad's private zone (x 230-300 m of the L-shaped field) lies in the slow
    hexa's piece, east of a cut at x = 100 m. Balanced by their rates the cut would
    move to about x = 250 m, handing the quad part of its zone; its side is worth
    infinite seconds to it there, so the cut stops short of the zone."""
    from shapely.geometry import box

    from fleet.planning import Valuations, _planned_times, _trade_with_neighbours
    from negotiation.division.bargain import CutSettings
    from negotiation.division.recursive import Division
    from negotiation.events import Outcome

    config = load_fleet(write_fleet(tmp_path, vehicles=2))
    config = replace(config, vehicles=tuple(
        replace(v, cruise_speed_m_s=2.0) if v.name == "hexa" else v for v in config.vehicles))
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    x0, y0, x1, y1 = survey.area_m.bounds
    west = box(x0 - 1, y0 - 1, x0 + 100, y1 + 1)
    pieces = {"quad": survey.area_m.intersection(west), "hexa": survey.area_m.difference(west)}
    division = Division(Outcome.AGREED, dict(pieces), {n: 0.0 for n in pieces})
    planned = _planned_times(config, survey, starts, division)
    assert planned["hexa"] > 2 * planned["quad"]  # the hexa is last by far
    valuations = Valuations(config, survey, starts)
    _trade_with_neighbours(config, survey, starts, division, planned, CutSettings(seed=1),
                           valuations)
    zone = survey.no_fly_m["quad"][0]
    assert division.pieces["quad"].area > 1.2 * pieces["quad"].area  # it took area...
    assert division.pieces["quad"].intersection(zone).area <= 1e-6  # ...none of its zone
    assert not valuations.times("quad").estimate(Piece(division.pieces["quad"])).partial


@pytest.mark.parametrize("straggler_rule", [True, False])
def test_a_straggler_finishing_last_on_its_transit_is_stood_down(tmp_path, monkeypatch,
                                                                 straggler_rule):
    """A quad waiting 2 km away finishes last, mostly on its way there and back. Its
    group's bargains keep leaving it a sliver (the divider here carves one for it, as an
    estimate that misjudges its transit would): the adjustment also divides the group's
    pieces without it, keeps that, and the quad stays on the ground. Without that
    candidate it keeps a sliver and the makespan stays its transit."""
    import fleet.planning as planning
    from fleet.planning import _adjust_last_cuts, _planned_mission, division_specs
    from negotiation.division.recursive import divide_area

    if not straggler_rule:
        monkeypatch.setattr(planning, "STRAGGLER_FIXED_FRACTION", 2.0)  # never a straggler
    config, survey, starts, names, settings = _zoneless(
        move_quad(write_fleet(tmp_path, vehicles=3), 2340))

    def sliver_for_the_quad(region, specs, settings, *args, **kwargs):
        division = divide_area(region, specs, settings, *args, **kwargs)
        if "quad" in {s.name for s in specs} and len(specs) > 1:
            donor = max((n for n in division.pieces if n != "quad"),
                        key=lambda n: division.pieces[n].area)
            minx, miny, maxx, maxy = division.pieces[donor].bounds
            cut = shapely.box(minx - 1.0, miny - 1.0, minx + 0.02 * (maxx - minx), maxy + 1.0)
            sliver = division.pieces[donor].intersection(cut)
            division.pieces[donor] = division.pieces[donor].difference(cut)
            division.pieces["quad"] = sliver
        return division

    # The quad believes its way out costs nothing: it takes a share as if it were near.
    division = divide_area(survey.area_m, division_specs(config, survey, starts, names,
                                                         {"quad": 0.2}), settings)
    planned = {n: _planned_mission(config, survey, config.vehicle(n), piece,
                                   starts[n]).estimates.flight_time_s
               for n, piece in division.pieces.items()}
    assert max(planned, key=planned.__getitem__) == "quad"
    before = max(planned.values())
    _adjust_last_cuts(config, survey, starts, division, planned, settings, sliver_for_the_quad)
    union = shapely.union_all(list(division.pieces.values()))
    assert abs(union.area - survey.area_m.area) <= 1e-6 * survey.area_m.area
    if straggler_rule:
        assert set(division.pieces) == {"hexa", "wing"} and set(planned) == {"hexa", "wing"}
        assert max(planned.values()) < 0.6 * before
    else:
        assert "quad" in division.pieces and division.pieces["quad"].area < 0.05 * union.area
        assert max(planned, key=planned.__getitem__) == "quad"


@pytest.mark.parametrize("radius_m", [0.0, 30.0])
def test_a_sides_profile_is_its_pieces_estimate(tmp_path, radius_m):
    """What the bargains value (a side of a cut at many offsets at once, from the side's
    lines) stays close to the estimate of the same side's polygon, both ways across a
    rectangle and on a trapezoid's slanted ends, and marks where a zone comes in."""
    import numpy as np
    from shapely.geometry import Polygon, box

    from fleet.planning import VehicleTimes
    from negotiation.division.pieces import CutFamily, Piece

    config = load_fleet(write_fleet(tmp_path, vehicles=2))
    vehicle = replace(config.vehicles[0], min_turn_radius_m=radius_m, cruise_speed_m_s=
                      16.0 if radius_m else 9.0)
    config = replace(config, vehicles=(vehicle,))
    survey = load_survey(config)
    x, y = survey.frame.point_to_local(starts_from_config(config, survey)[vehicle.name])
    zone = box(x + 500, y + 100, x + 560, y + 160)
    times = VehicleTimes(config, vehicle, (x, y), [zone])
    plain = VehicleTimes(config, vehicle, (x, y))
    cuts = np.array([0.2, 0.4, 0.6, 0.8])
    for region in (box(x + 100, y, x + 800, y + 300),
                   Polygon([(x + 100, y), (x + 900, y), (x + 700, y + 400), (x + 300, y + 400)])):
        for direction in (0.0, math.pi / 2):
            family = CutFamily(region, direction)
            for low in (True, False):
                profile = times.profile(family.side_lines(low), family.side_offset_m(cuts, low))
                for k, u in enumerate(cuts):
                    side = family.split(float(u))[0 if low else 1]
                    exact = plain.estimate(Piece(side))
                    assert profile.total_s[k] == pytest.approx(exact.total_s, rel=0.12)
                    assert profile.fixed_s[k] == pytest.approx(exact.fixed_s, rel=0.05, abs=2.0)
                    reaches = side.intersects(times.zones)
                    assert bool(profile.partial[k]) == reaches, (direction, low, u)


@pytest.mark.slow
def test_a_hundred_vehicles_agree_on_one_piece_each(tmp_path):
    """The issue's scale through the fleet layer (flight-model estimates, span profiles,
    calibration): 100 mixed vehicles, every seventh a fixed wing, spread along the rim of
    a 1.5 km² L-shaped field, agree by recursive bargains; every piece connected, the
    pieces tiling the field."""
    from fleet_files import FIELD_M
    from shapely import affinity
    from shapely.geometry import Polygon

    field = affinity.scale(Polygon(FIELD_M), 5.0, 5.0, origin=(0, 0))
    (tmp_path / "big.geojson").write_text(polygon_geojson(list(field.exterior.coords)[:-1]))
    config = load_fleet(write_fleet(tmp_path, vehicles=4))
    rim = field.buffer(30.0).exterior
    vehicles = []
    for i in range(100):
        base = config.vehicles[i % 3]  # the three without a zone
        wing = i % 7 == 0
        start = rim.interpolate((i + 0.5) / 100, normalized=True)
        vehicles.append(replace(
            base, name=f"v{i:03d}", system_id=i + 1, no_fly_zones=(),
            cruise_speed_m_s=15.0 if wing else 6.0 + (i % 5),
            min_turn_radius_m=25.0 if wing else 0.0, start_deg=tuple(latlon(start.x, start.y))))
    config = replace(config, survey=replace(config.survey, area=tmp_path / "big.geojson"),
                     vehicles=tuple(vehicles))
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    agreement = negotiate_ground(config, survey, starts)
    assert agreement.outcome.value == "agreed"
    pieces = [p for p in agreement.sub_areas.values() if p.area > 0]
    # A vehicle whose part would save little (its way in and back as long as the others'
    # whole pieces) is stood down rather than given a sliver: no slivers, most flying.
    assert len(pieces) >= 60
    mean = sum(p.area for p in pieces) / len(pieces)
    assert min(p.area for p in pieces) >= 0.01 * mean  # it was 3 m² of a mean 20,000
    assert all(p.geom_type == "Polygon" for p in pieces)
    union = shapely.union_all(pieces)
    assert survey.area_m.symmetric_difference(union).area <= 1e-6 * survey.area_m.area
    assert sum(p.area for p in pieces) == pytest.approx(survey.area_m.area, rel=1e-6)


def _c_field(tmp_path, vehicles: int):
    """A C open to the east (arms 150 m wide, bay 200 m), vehicles without zones."""
    c_shape = [(0, 0), (600, 0), (600, 150), (200, 150), (200, 350), (600, 350), (600, 500),
               (0, 500)]
    (tmp_path / "c.geojson").write_text(polygon_geojson(c_shape))
    config = load_fleet(write_fleet(tmp_path, vehicles=vehicles))
    return replace(config, survey=replace(config.survey, area=tmp_path / "c.geojson"),
                   vehicles=tuple(replace(v, no_fly_zones=()) for v in config.vehicles))


def test_the_estimate_goes_round_the_bay_as_the_planner_does(tmp_path):
    """A copter starting in the C's lower arm, its piece the tip of the upper arm: the
    straight line crosses the bay; the planner's transit and the estimate's go round
    through the C's back, and the estimate's time stays near the planned one."""
    from shapely.geometry import box

    from fleet.planning import piece_time_estimate, plan_vehicle_mission, transit_area_for
    from negotiation.division.pieces import Piece

    config = _c_field(tmp_path, 1)
    survey = load_survey(config)
    vehicle = config.vehicles[0]
    minx, miny, maxx, maxy = survey.area_m.bounds
    start_m = (maxx - 20.0, miny + 75.0)  # in the lower arm, by its open end
    start = survey.frame.point_to_geodetic(*start_m)
    piece = survey.area_m.intersection(box(maxx - 150.0, maxy - 150.0, maxx, maxy))
    straight = piece_time_estimate(config, vehicle, start_m)(Piece(piece))
    around = piece_time_estimate(config, vehicle, start_m, (),
                                 transit_area_for(survey, vehicle.name))(Piece(piece))
    planned = plan_vehicle_mission(config, survey, vehicle, piece, start)
    flown_transit_m = planned.estimates.path_length_m - planned.estimates.survey_path_length_m
    # Straight across the bay is 200 m; round the back each way about 2 x 400 + 200 m.
    assert flown_transit_m > 1500.0
    assert around.fixed_s > straight.fixed_s + 60.0
    assert abs(around.total_s / planned.estimates.flight_time_s - 1.0) < 0.15
    assert around.total_s / planned.estimates.flight_time_s - 1.0 > (
        straight.total_s / planned.estimates.flight_time_s - 1.0)


def test_rebalance_rounds_keep_the_best_division_by_the_score(tmp_path, monkeypatch):
    """Four vehicles on the C, divided once: the rebalance rounds (each cut bargained
    again at the vehicles' planned rates, the tree kept) return the division of the
    best score (planning._score) among the first and the rounds', never a worse one;
    its pieces tile. Here the wing's planned time rises with less area (its piece's
    shape changes its route: 120,045 m² in 665 s after 125,989 m² in 517 s), so no
    round beats the first. test_a_rebalance_that_keeps_the_fixed_time_fixed_... shows
    the rounds balancing where times follow the area."""
    import fleet.planning as planning
    from negotiation.division.bargain import CutSettings
    from negotiation.division.recursive import divide_area

    config = _c_field(tmp_path, 5)
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    names = [v.name for v in config.vehicles]
    settings = CutSettings(seed=config.negotiation.seed)
    first = divide_area(survey.area_m, planning.division_specs(config, survey, starts, names),
                        settings)
    planned = planning._planned_times(config, survey, starts, first)
    rounds: list[float] = []
    real_score = planning._score

    def score(areas, seconds):
        rounds.append(real_score(areas, seconds))
        return rounds[-1]

    monkeypatch.setattr(planning, "_score", score)
    again, times, _ = planning._rebalance(config, survey, starts, survey.area_m, first,
                                          planned, settings, divide_area, {},
                                          planning.REBALANCE_ROUNDS, profiled=False)
    assert len(rounds) >= 2  # the first division's score and at least one round's
    assert real_score(planning._areas_m2(again), times) == min(rounds)
    union = shapely.union_all(list(again.pieces.values()))
    assert survey.area_m.symmetric_difference(union).area <= 1e-6 * survey.area_m.area


def test_a_rebalance_that_keeps_the_fixed_time_fixed_balances_in_a_round(tmp_path, monkeypatch):
    """Four vehicles whose planned time is exactly their way there and back plus a rate
    per square metre, divided first as if the way took nothing: the rebalance values
    each at its estimate's fixed time plus the rest of its planned time spread over its
    area, and the finish times meet in its first round. Spread over the area, the
    fixed time made a far vehicle look as if half its piece took it half the time: the
    round moved too little off it and stopped short of T*."""
    from types import SimpleNamespace

    from shapely.geometry import box

    import fleet.planning as planning
    from negotiation.division.bargain import CutSettings
    from negotiation.division.pieces import Piece
    from negotiation.division.recursive import DivisionAgentSpec, PieceSeconds, divide_area

    config, survey, _, names, settings = _zoneless(write_fleet(tmp_path, vehicles=4))
    field = box(0, 0, 1000, 400)
    fixed_s = dict(zip(names, (150.0, 20.0, 80.0, 5.0), strict=True))
    rate_m2_s = dict(zip(names, (100.0, 150.0, 400.0, 120.0), strict=True))
    starts_m = dict(zip(names, ((-50.0, 0.0), (1050.0, 0.0), (-50.0, 400.0),
                                (1050.0, 400.0)), strict=True))

    def seconds(name, piece):
        return PieceSeconds(fixed_s[name] + piece.area_m2 / rate_m2_s[name], fixed_s[name])

    times = {n: SimpleNamespace(start_m=starts_m[n], estimate=functools.partial(seconds, n),
                                profile=None) for n in names}
    monkeypatch.setattr(planning.Valuations, "times", lambda self, name: times[name])
    monkeypatch.setattr(planning, "_planned_times", lambda *a, **k: {
        n: seconds(n, Piece(p)).total_s for n, p in a[3].pieces.items()})
    flat = [DivisionAgentSpec(n, starts_m[n], lambda p, n=n: PieceSeconds(
        p.area_m2 / rate_m2_s[n]), 1e6) for n in names]
    first = divide_area(field, flat, CutSettings(seed=settings.seed))
    planned = planning._planned_times(config, survey, {}, first)
    bound = planning.balanced_bound_s(planning._areas_m2(first), planned)
    assert max(planned.values()) > 1.1 * bound

    def rebalanced(fixed_max):
        monkeypatch.setattr(planning, "REBALANCE_FIXED_MAX", fixed_max)
        division, after, _ = planning._rebalance(
            config, survey, {}, field, first, dict(planned), settings, divide_area, {}, 1,
            profiled=False)
        return max(after.values()) / planning.balanced_bound_s(planning._areas_m2(division),
                                                               after)

    # After one round: 1.001 x T* against 1.029.
    assert rebalanced(planning.REBALANCE_FIXED_MAX) < 1.01
    assert rebalanced(0.0) > 1.02  # the fixed time spread over the area


def test_a_planned_rates_profile_is_its_pieces_estimate():
    """A large team's rebalance values sides from PlannedRate's profile (lines, not
    polygons): at every cut it gives the seconds its estimate gives the side's polygon,
    on a concave field too."""
    import numpy as np
    from shapely.geometry import Polygon, box

    from fleet.planning import PlannedRate
    from negotiation.division.pieces import CutFamily, Piece

    # 100 s of its 400 s fixed (its way there and back), the rest 0.015 s/m².
    rate = PlannedRate(None, None, Piece(box(0, 0, 200, 100)), 400.0, 100.0)
    assert rate.estimate(Piece(box(0, 0, 100, 100))).total_s == pytest.approx(250.0)
    assert rate.estimate(Piece(box(0, 0, 100, 100))).fixed_s == pytest.approx(100.0)
    # Never all fixed: a piece's time grows with it.
    capped = PlannedRate(None, None, Piece(box(0, 0, 200, 100)), 400.0, 1000.0)
    assert capped.estimate(Piece(box(0, 0, 100, 100))).total_s == pytest.approx(360.0)
    field = Polygon([(0, 0), (900, 0), (900, 600), (600, 600), (600, 250), (300, 250),
                     (300, 600), (0, 600)])
    family = CutFamily(field, math.radians(20.0))
    us = np.linspace(0.1, 0.9, 9)
    for low in (True, False):
        profile = rate.profile(family.side_lines(low), family.side_offset_m(us, low))
        for u, seconds in zip(us, profile.total_s, strict=True):
            side = family.split(float(u))[0 if low else 1]
            assert seconds == pytest.approx(rate.estimate(Piece(side)).total_s, rel=0.01)
        assert np.all(profile.fixed_s == 100.0)
        assert not profile.partial.any()


def test_a_negotiation_builds_each_vehicles_valuation_once(tmp_path, monkeypatch):
    """Calibration rounds, the rebalance and the adjustments divide again and again with
    the same vehicles and starts: each vehicle's private valuation (its way round the
    area's bends) is built once per negotiation, not once per division."""
    import fleet.planning as planning
    from negotiation.division.recursive import divide_area

    built: list[str] = []
    original = planning.VehicleTimes.__init__

    def counting(self, config, vehicle, *args, **kwargs):
        built.append(vehicle.name)
        original(self, config, vehicle, *args, **kwargs)

    divisions = []

    def counting_divider(*args, **kwargs):
        divisions.append(1)
        return divide_area(*args, **kwargs)

    monkeypatch.setattr(planning.VehicleTimes, "__init__", counting)
    config = load_fleet(write_fleet(tmp_path, vehicles=3))
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    agreement = negotiate_ground(config, survey, starts, divider=counting_divider)
    assert agreement.outcome.value == "agreed"
    assert len(divisions) >= 2
    assert sorted(built) == sorted(v.name for v in config.vehicles)


def test_an_adjustment_never_divides_a_group_whose_pieces_no_longer_meet(tmp_path):
    """A group inside one that an earlier adjustment divided again holds pieces that
    need not meet: dividing them would leave a vehicle a piece in parts (holed-34 of
    bench_division, 64 vehicles: two pieces in two parts each). Here the node of the
    outer two of three strips, the last to finish among them: it is passed over, and
    every piece stays in one part."""
    import fleet.planning as planning
    from negotiation.division.recursive import CutRecord, Division, divide_area
    from negotiation.events import Outcome

    config, survey, starts, names, settings = _zoneless(write_fleet(tmp_path, vehicles=3))
    minx, miny, maxx, maxy = survey.area_m.bounds
    width = (maxx - minx) / 3.0
    strips = [survey.area_m.intersection(shapely.box(minx + k * width, miny - 1.0,
                                                     minx + (k + 1) * width, maxy + 1.0))
              for k in range(3)]
    a, b, c = names
    division = Division(Outcome.AGREED, {a: strips[0], b: strips[1], c: strips[2]},
                        {a: 1.0, b: 1.0, c: 1.0}, cuts=[
                            CutRecord(0, (a, c), (b,), 0.0, 0.5, ((0, 0), (0, 1)), 1, 1, 1),
                            CutRecord(1, (a,), (c,), 0.0, 0.5, ((0, 0), (0, 1)), 1, 1, 1)])
    planned = planning._planned_times(config, survey, starts, division)
    planned[c] = 10.0 * max(planned.values())  # c finishes last: its group {a, c} first
    regions = []

    def recording_divider(region, *args, **kwargs):
        regions.append(region)
        return divide_area(region, *args, **kwargs)

    planning._adjust_last_cuts(config, survey, starts, division, planned, settings,
                               recording_divider)
    assert regions and all(r.geom_type == "Polygon" for r in regions)
    assert all(p.geom_type == "Polygon" for p in division.pieces.values())
