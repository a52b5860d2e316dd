"""Invariants of plan_survey on generated and randomised polygons (hypothesis).

For every shape: each waypoint inside the area (0.1 m), no leg outside it or through a
hole, coverage ≥ 99.9 % for a multicopter, passes exactly one swath apart within a cell,
mission items numbered 0..n-1.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon, box

from missions.coverage import SwathSpacing, SwathWiderThanAreaError, plan_survey
from missions.coverage.geometry import holes_of, to_sweep_frame
from missions.coverage.pipeline import SIMPLIFY_MAX_LOSS, outline_area_m2
from missions.geodesy import GeoPoint, LocalFrame

SETTINGS = settings(
    max_examples=12,
    deadline=None,
    derandomize=True,  # the same examples on every run: deterministic CI
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


@st.composite
def star_polygons(
    draw, min_vertices=4, max_vertices=12, radius_m=(60.0, 250.0), min_area_m2=5000.0
):
    """Simple polygons: vertices at increasing angles around a centre, random radii.

    Angular gaps are at least a tenth of the largest one, so that vertices are metres
    apart: the shapes are concave, spiky and slanted, but not degenerate.
    """
    count = draw(st.integers(min_vertices, max_vertices))
    gaps = draw(st.lists(st.floats(1.0, 10.0), min_size=count, max_size=count))
    angles = np.cumsum(gaps) / sum(gaps) * 2.0 * math.pi
    radii = draw(st.lists(st.floats(*radius_m), min_size=count, max_size=count))
    polygon = Polygon(
        [(r * math.cos(a), r * math.sin(a)) for a, r in zip(angles, radii, strict=True)]
    )
    assume(polygon.is_valid and polygon.area > min_area_m2)
    return polygon


@st.composite
def fields_with_holes(draw):
    """A convex-ish outline with one to three small convex holes well inside it."""
    outer = draw(star_polygons(min_vertices=5, radius_m=(220.0, 300.0)))
    area = outer
    for index in range(draw(st.integers(1, 3))):
        hole = draw(
            star_polygons(min_vertices=3, max_vertices=6, radius_m=(15.0, 40.0), min_area_m2=200.0)
        )
        # Hole centres on a ring around the middle, so that they rarely collide.
        bearing = 2.0 * math.pi * index / 3.0 + draw(st.floats(0.0, 1.0))
        distance = draw(st.floats(0.0, 110.0))
        hole = affinity.translate(
            hole.convex_hull, distance * math.cos(bearing), distance * math.sin(bearing)
        )
        if area.buffer(-8.0).contains(hole):
            area = area.difference(hole)
    assume(area.geom_type == "Polygon" and len(area.interiors) > 0)
    return area


@st.composite
def orthogonal_fields(draw):
    """Unions of axis-aligned boxes, rotated: L, U, T, comb shapes and their mixes."""
    area = Polygon()
    for _ in range(draw(st.integers(2, 5))):
        x, y = draw(st.floats(0.0, 200.0)), draw(st.floats(0.0, 200.0))
        w, h = draw(st.floats(30.0, 150.0)), draw(st.floats(30.0, 150.0))
        area = area.union(box(x, y, x + w, y + h))
    assume(area.geom_type == "Polygon" and area.is_valid)
    return affinity.rotate(area, draw(st.floats(0.0, 180.0)), origin=(0, 0))


def _points_along(points: np.ndarray, step_m: float) -> np.ndarray:
    chunks = [points[:1]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        count = max(1, math.ceil(math.dist(a, b) / step_m))
        chunks.append(a + (b - a) * (np.arange(1, count + 1) / count)[:, None])
    return np.vstack(chunks)


def _check_invariants(area, swath_m, radius_m):
    start = area.representative_point()
    try:
        survey = plan_survey(
            area,
            SwathSpacing(swath_m),
            start_m=(start.x, start.y),
            altitude_m=40.0,
            speed_m_s=10.0,
            min_turn_radius_m=radius_m,
        )
    except SwathWiderThanAreaError:
        assume(False)
    estimates = survey.estimates
    for x, y in survey.waypoints_m:
        assert area.distance(Point(x, y)) <= 0.1
    path = LineString(survey.waypoints_m)
    assert path.difference(area.buffer(1e-6)).length < 1e-6
    # The same, without polygon overlay: points every 0.25 m along every leg.
    samples = _points_along(survey.waypoints_m, step_m=0.25)
    assert float(np.max(shapely.distance(area, shapely.points(samples)))) < 1e-6
    holes = holes_of(area)
    if not holes.is_empty:
        legs = [
            LineString(survey.waypoints_m[i : i + 2]) for i in range(len(survey.waypoints_m) - 1)
        ]
        assert all(leg.intersection(holes.buffer(-1e-6)).length == 0.0 for leg in legs)
    assert estimates.outside_m < 1e-6 and estimates.in_holes_m < 1e-6
    if radius_m == 0.0:
        assert estimates.covered_fraction >= 0.999
    # Passes one swath apart within each cell, and the cells tile the area as planned:
    # without the vertices closer than the vehicle's scale (holes only grow), which drops
    # at most SIMPLIFY_MAX_LOSS of the area.
    planned = shapely.union_all(survey.cells_m)
    assert planned.difference(area.buffer(1e-6)).area < 1e-6
    assert sum(cell.area for cell in survey.cells_m) == pytest.approx(planned.area, rel=1e-6)
    assert outline_area_m2(planned) >= outline_area_m2(area) - SIMPLIFY_MAX_LOSS * area.area - 1e-6
    for cell, angle in zip(survey.cells_m, survey.sweep_angles_deg, strict=True):
        ys = sorted(
            to_sweep_frame(Point(*a), angle).y
            for a, b in survey.passes_m
            if cell.buffer(1e-6).covers(LineString([a, b]))
        )
        gaps = np.diff(ys)
        assert np.allclose(gaps, swath_m, atol=1e-6)
    return survey


@SETTINGS
@given(area=star_polygons(), swath_m=st.floats(5.0, 20.0), angle_deg=st.floats(0.0, 180.0))
def test_star_polygons(area, swath_m, angle_deg):
    _check_invariants(affinity.rotate(area, angle_deg), swath_m, 0.0)


@pytest.mark.slow
@SETTINGS
@given(area=fields_with_holes(), swath_m=st.floats(5.0, 15.0))
def test_fields_with_holes(area, swath_m):
    _check_invariants(area, swath_m, 0.0)


@SETTINGS
@given(area=orthogonal_fields(), swath_m=st.floats(4.0, 15.0), fixed_wing=st.booleans())
def test_orthogonal_fields(area, swath_m, fixed_wing):
    _check_invariants(area, swath_m, 5.0 if fixed_wing else 0.0)


@settings(max_examples=6, deadline=None, derandomize=True)
@given(
    area=star_polygons(max_vertices=8),
    latitude_deg=st.floats(-70.0, 70.0),
    longitude_deg=st.floats(-179.0, 179.0),
)
def test_mission_items_are_contiguous_and_land_in_the_area(area, latitude_deg, longitude_deg):
    frame = LocalFrame(GeoPoint(latitude_deg, longitude_deg))
    start = area.representative_point()
    survey = plan_survey(
        area,
        SwathSpacing(15.0),
        start_m=(start.x, start.y),
        frame=frame,
        altitude_m=60.0,
        speed_m_s=12.0,
    )
    assert [item.seq for item in survey.items] == list(range(len(survey.items)))
    positioned = [item for item in survey.items if item.has_position]
    xs, ys = frame.to_local(
        np.array([i.latitude_deg for i in positioned]),
        np.array([i.longitude_deg for i in positioned]),
    )
    for x, y in zip(np.atleast_1d(xs), np.atleast_1d(ys), strict=True):
        assert area.distance(Point(x, y)) <= 0.1
