"""Transits: the way from the start to a vehicle's piece, between its cells and home.

Issue 9: "Transits stay inside the survey area and out of the vehicle's own no-fly
zones, including between pieces and around concave bends", without detours.
"""

from __future__ import annotations

import numpy as np
from shapely import wkt
from shapely.geometry import LineString, Point, Polygon, box

from missions.coverage import SwathSpacing, plan_survey, turn_space_m
from missions.coverage.visibility import VisibilityGraph
from missions.flight_model import FixedWingModel

# A C-shaped survey area: the lower arm, the back (x < 200) and the upper arm.
C_FIELD = Polygon([(0, 0), (600, 0), (600, 150), (200, 150), (200, 350), (600, 350),
                   (600, 500), (0, 500)])
UPPER_ARM = box(300, 350, 600, 500)
IN_LOWER_ARM = (500.0, 75.0)


def test_a_start_outside_its_piece_goes_in_obliquely_instead_of_round_the_piece():
    # A piece from bench_division's U-04 whose start is 40 m off its slanted west edge.
    # Charging the oblique way home's few extra metres outside the piece at 1000x sent
    # it 220 m east to the far corner and back, 757 m of transit in all.
    piece = Polygon([(-689.0, 2.0), (-480.0, -36.0), (-621.0, -281.0), (-712.0, -124.0),
                     (-709.0, -106.0)])
    start = (-739.9, -53.5)
    mission = plan_survey(piece, SwathSpacing(42.0), start, altitude_m=40.0, speed_m_s=7.0)
    e = mission.estimates
    assert e.path_length_m - e.survey_path_length_m < 320.0
    points = mission.waypoints_m
    assert np.hypot(*(points[1] - points[0])) < 60.0  # straight in
    assert np.hypot(*(points[-1] - points[-2])) < 260.0  # straight home


def test_a_start_off_a_long_side_goes_in_across_it_not_round_a_far_corner():
    """A quad parked 40 m off a strip's long side, its piece 500 m down the strip: the
    straight way to the piece runs outside along the side (far beyond the link
    allowance), so it goes in across the side and on inside. With only the area's corners
    to bend at, it flew to the strip's far corner and back (bench_division's strip-07:
    2.7 km of transit for a piece 360 m away, twice its estimated time)."""
    strip = box(0, 0, 2000, 200)
    piece = box(1000, 0, 1300, 30)  # along the side: no oblique way in within allowance
    start = (1800.0, -40.0)
    mission = plan_survey(piece, SwathSpacing(10.0), start, altitude_m=40.0, speed_m_s=8.0,
                          transit_area_m=strip)
    e = mission.estimates
    # Out 540 m and home from the piece's far end 840 m (round the far corner: 2365 m).
    assert e.path_length_m - e.survey_path_length_m < 1400.0
    assert mission.waypoints_m[:, 0].max() <= 1800.0 + 1.0  # never towards the far corner
    assert np.hypot(*(mission.waypoints_m[1] - mission.waypoints_m[0])) < 41.0  # in across
    assert LineString(mission.waypoints_m).difference(strip.buffer(0.5)).length < 2 * 41.0


def test_the_link_allowance_does_not_let_a_transit_cross_a_bay():
    # A start in the C's bay 20 m below the upper arm: the straight way to the lower
    # arm crosses 180 m of the bay, beyond the way-in allowance (2 x 20 + 25 m), so it
    # goes in to the upper arm and round the C's back.
    graph = VisibilityGraph(C_FIELD, [(400.0, 330.0), (590.0, 75.0)], allow_outside=True,
                            link_point=0)
    path = LineString(graph.path_m(0, 1))
    assert path.difference(C_FIELD.buffer(0.5)).length < 2.0 * 20.0 + 25.0
    assert path.length > 600.0


def test_transits_run_over_the_survey_and_round_its_bends():
    """A vehicle starting in the lower arm of a C whose piece is the upper arm flies
    round the C's back with the survey area as its transit area; without it (its piece
    alone) the way in crosses the bay, outside the survey."""
    def outside_m(transit_area: Polygon | None) -> float:
        mission = plan_survey(UPPER_ARM, SwathSpacing(30.0), IN_LOWER_ARM, altitude_m=40.0,
                              speed_m_s=8.0, transit_area_m=transit_area)
        return float(LineString(mission.waypoints_m).difference(C_FIELD.buffer(0.5)).length)

    assert outside_m(C_FIELD) == 0.0
    assert outside_m(None) > 100.0


def test_a_wings_way_out_and_home_go_round_the_surveys_bay_not_across_it():
    """A fixed wing parked 40 m past the tip of a U's left arm, its piece the right
    arm: its transits between passes stay in its piece, but its way out and home run
    over the survey (``way_out_area_m``), down the left arm, across the bottom and up.
    Seen from its piece alone the straight way home crossed the bay, outside the survey
    (bench_division's U-20: 42.8 m, C-35: 479 m)."""
    u_field = box(0, 0, 600, 600).difference(box(200, 200, 400, 600))
    right_arm = box(400, 0, 600, 600)
    start = (100.0, 640.0)
    wing = FixedWingModel(speed_m_s=16.0, turn_radius_m=30.0)

    def outside_m(way_out_area: Polygon | None) -> float:
        mission = plan_survey(right_arm, SwathSpacing(40.0), start, altitude_m=60.0,
                              speed_m_s=16.0, min_turn_radius_m=30.0, turnaround_m=0.0,
                              flight_model=wing, way_out_area_m=way_out_area)
        path = LineString(mission.waypoints_m)
        return float(path.difference(u_field.buffer(0.5)).length)

    # Only the 40 m from the start to the left arm's tip (and back) is outside.
    assert outside_m(u_field) <= 2 * 40.0 + 1.0
    assert outside_m(None) > 2 * 40.0 + 100.0


def test_a_wings_way_home_keeps_the_corner_beside_its_start_that_keeps_it_inside():
    """bench_division's star-14: a wing's way home over the star and its turnaround room
    bends at a corner 4 m before its start, outside its own piece. Merged away as a
    micro-leg (judged against the piece, which neither leg is in), the last leg cut
    across the notch between two of the star's points, 42 m beyond the outer limit."""
    star = wkt.loads(
        "POLYGON ((-1646.9 844.4, -1000.3 -139.5, -1444.2 -1229.9, -308.7 -919.0, "
        "591.2 -1678.2, 646.4 -502.2, 1646.5 119.1, 545.1 535.0, 263.3 1678.2, "
        "-472.6 759.2, -1646.9 844.4))")
    piece = wkt.loads("POLYGON ((-308.7 -919.0, -316.2 -921.1, -205.4 -417.8, 20.5 -467.6, "
                      "-114.9 -1082.5, -308.7 -919.0))")
    turnaround_m = 72.4
    mission = plan_survey(piece, SwathSpacing(44.9), (86.5, -1304.8), altitude_m=40.0,
                          speed_m_s=16.86, min_turn_radius_m=24.14, turnaround_m=turnaround_m,
                          flight_model=FixedWingModel(speed_m_s=16.86, turn_radius_m=24.14),
                          way_out_area_m=turn_space_m(star, turnaround_m))
    limit = star.buffer(turnaround_m + 0.5, join_style="mitre", mitre_limit=2.0)
    assert LineString(mission.waypoints_m).difference(limit).length == 0.0


def test_a_wings_turns_stay_inside_the_surveys_outer_limit_at_its_pieces_corners():
    """bench_division's convex-24: a wing's piece whose cut meets the outline at a
    slant. Its own turn room (the piece grown by its turnaround distance, mitred) reaches
    past the survey's at that corner, and the turn onto its first pass, from the way in
    at the limit, ran 10 m beyond the survey's outer limit. The room is the piece's
    within the survey's outline grown by the room (the outer limit)."""
    survey = wkt.loads("POLYGON ((231.7 237.8, 308.9 -237.7, -72.4 -170.3, -308.9 35.6, "
                       "-108.6 193.4, 231.7 237.8))")
    piece = wkt.loads("POLYGON ((130.8 224.6, 178.0 -138.0, -71.1 -170.5, -72.4 -170.3, "
                      "-117.3 -131.2, -154.9 157.0, -108.6 193.4, 130.8 224.6))")
    turnaround_m = 62.2
    mission = plan_survey(piece, SwathSpacing(50.96), (-346.6, -265.5), altitude_m=40.0,
                          speed_m_s=16.92, min_turn_radius_m=20.73, turnaround_m=turnaround_m,
                          flight_model=FixedWingModel(speed_m_s=16.92, turn_radius_m=20.73),
                          way_out_area_m=turn_space_m(survey, turnaround_m))
    limit = survey.buffer(turnaround_m + 0.5, join_style="mitre", mitre_limit=2.0)
    inside = [i for i, p in enumerate(mission.waypoints_m) if limit.covers(Point(p))]
    # From where the way in meets the limit to where the way home leaves it.
    flown = LineString(mission.waypoints_m[inside[0]:inside[-1] + 1])
    assert flown.difference(limit).length == 0.0
    assert mission.estimates.covered_fraction >= 0.999


def test_no_transit_crosses_the_vehicles_own_zone_even_outside_the_area():
    """A zone straddling the area's edge between the start and the area: the way in
    bends round it, in and out of the area alike."""
    area = box(0, 0, 300, 200)
    zone = box(100, -60, 200, 40)
    start = (150.0, -100.0)
    mission = plan_survey(area.difference(zone), SwathSpacing(25.0), start, altitude_m=40.0,
                          speed_m_s=8.0, keep_out_m=zone, transit_area_m=area.difference(zone))
    assert LineString(mission.waypoints_m).intersection(zone.buffer(-0.01)).length == 0.0


def test_geodesic_distances_round_a_hole_are_the_shortest_flyable_ways():
    """Behind a square pond the way goes round its nearer corners; a point seen straight
    is its straight distance; a point in no free space has no way (inf). Every way is
    the shortest over all the corners, checked against a brute-force search."""
    from missions.coverage.visibility import GeodesicDistances

    field = box(0, 0, 200, 100).difference(box(80, 30, 120, 70))
    reach = GeodesicDistances(field, (10.0, 50.0), inset_m=0.0)
    rng = np.random.default_rng(4)
    targets = np.vstack([[[190.0, 50.0], [10.0, 90.0], [100.0, 50.0]],
                         rng.uniform((0, 0), (200, 100), (60, 2))])
    got = reach.distances_m(targets)
    behind = 2 * np.hypot(70.0, 20.0) + 40.0  # (10, 50) -> (80, 30) -> (120, 30) -> (190, 50)
    assert abs(got[0] - behind) < 1e-6
    assert abs(got[1] - 40.0) < 1e-9
    assert np.isinf(got[2])  # inside the pond
    graph = VisibilityGraph(field, [(10.0, 50.0)], inset_m=0.0)
    nodes, costs = graph.costs_from(0)
    slack = field.buffer(1e-6)
    for point, way in zip(targets, got, strict=True):
        options = [c + float(np.hypot(*(point - n))) for n, c in zip(nodes, costs, strict=True)
                   if np.isfinite(c) and slack.covers(LineString([tuple(n), tuple(point)]))]
        best = min(options, default=np.inf)
        assert (np.isinf(way) and np.isinf(best)) or abs(way - best) < 1e-6, (point, way, best)


def test_the_length_outside_is_the_differences_on_random_regions_and_segments():
    """outside_lengths_m (segments cut at the region's edges) against shapely's
    difference, segment by segment: random unions of boxes and discs, some holed,
    segments crossing them, along their edges and through their corners."""
    import shapely
    from shapely.geometry import Point

    from missions.coverage.visibility import outside_lengths_m

    rng = np.random.default_rng(3)
    for trial in range(12):
        corners = rng.uniform(0, 200, (int(rng.integers(1, 9)), 2))
        parts = [box(*c, *(c + rng.uniform(5, 40, 2))) for c in corners]
        region = shapely.union_all([*parts, Point(rng.uniform(0, 200, 2)).buffer(20.0)])
        if trial % 3 == 0:
            region = region.difference(Point(100, 100).buffer(15.0))
        a = rng.uniform(-20, 220, (400, 2))
        b = rng.uniform(-20, 220, (400, 2))
        ring = np.asarray(parts[0].exterior.coords)
        a[:4], b[:4] = ring[:4], ring[1:5]  # along the first box's edges
        a[4], b[4] = ring[0] - 10.0, ring[2] + 10.0  # through two of its corners
        expected = shapely.length(shapely.difference(
            shapely.linestrings(np.stack([a, b], axis=1)), region))
        assert np.allclose(outside_lengths_m(a, b, region), expected, atol=1e-6)
