"""The area task: exact sweep profile, measures against shapely, subtasks, geometry."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPolygon, Point, box

from negotiation.tasks.area import AreaSurveyTask
from negotiation.tasks.sweep import SweepProfile


def half_plane_area(task: AreaSurveyTask, u: float) -> float:
    big = 1e6
    corners = np.array([[task.profile.u_min - big, -big], [u, -big], [u, big],
                        [task.profile.u_min - big, big]])
    return task.area.intersection(shapely.Polygon(task.profile.from_sweep(corners))).area


@given(fraction=st.floats(0.0, 1.0), angle=st.floats(-3.2, 3.2))
@settings(max_examples=40, deadline=None)
def test_fraction_cut_lines_are_exact_on_a_holed_concave_area(holed_area_static, fraction, angle):
    task = AreaSurveyTask(holed_area_static, sweep_angle_rad=angle)
    u = float(task.profile.u_at_fraction(np.array([fraction]))[0])
    assert half_plane_area(task, u) / task.dim_total == pytest.approx(fraction, abs=1e-9)


@pytest.fixture(scope="module")
def holed_area_static():
    return shapely.Polygon(
        [(0, 0), (1200, 0), (1200, 500), (800, 500), (800, 200), (500, 200), (500, 800),
         (0, 800)],
        [[(100, 150), (300, 150), (300, 450), (100, 450)]],
    )


def test_profile_handles_several_parts_and_curves():
    parts = MultiPolygon([box(0, 0, 100, 50), box(300, 0, 400, 80)])
    profile = SweepProfile(parts, 0.0)
    assert profile.total_area == pytest.approx(parts.area, rel=1e-12)
    disc = Point(5e5, 4e6).buffer(700.0, 128)  # far from the origin, many near-vertical edges
    assert SweepProfile(disc, 1.1).total_area == pytest.approx(disc.area, rel=1e-12)


def test_measures_match_the_geometries(holed_area):
    task = AreaSurveyTask(holed_area)
    claims = task.canonical(np.array([[0.0, 0.4], [0.3, 0.75], [0.7, 1.0]]))
    geometries = task.partition_geometries(claims)
    assert task.dims(claims) == pytest.approx([g.area for g in geometries], rel=1e-9)
    pair = task.overlaps(claims, claims)
    for i in range(3):
        for j in range(3):
            expected = geometries[i].intersection(geometries[j]).area
            assert pair[i, j] == pytest.approx(expected, rel=1e-6, abs=1e-6)
    union = shapely.union_all(geometries).area
    assert task.uncovered(claims) == pytest.approx(task.dim_total - union, abs=1e-6)
    covered = task.covered_by(claims[:1], claims[1:])[0]
    assert covered == pytest.approx(
        geometries[0].intersection(shapely.union_all(geometries[1:])).area, rel=1e-6)


def test_g_is_spec_formula(holed_area):
    task = AreaSurveyTask(holed_area)
    claims = np.array([[0.0, 0.6], [0.5, 1.0]])
    expected = (0.6 + 0.5 - 0.1) * task.dim_total
    assert task.global_coverage(claims) == pytest.approx(expected, rel=1e-12)


def test_subtask_set_operations(holed_area):
    task = AreaSurveyTask(holed_area)
    a, b = task.subtask(np.array([0.0, 0.6])), task.subtask(np.array([0.5, 1.0]))
    total = task.dim_total
    assert a.intersection(b).dim == pytest.approx(0.1 * total)
    assert a.union(b).dim == pytest.approx(total)
    assert a.difference(b).dim == pytest.approx(0.5 * total)


def test_claims_tile_the_area_exactly(holed_area):
    task = AreaSurveyTask(holed_area)
    cuts = np.array([0.0, 0.13, 0.5, 0.77, 1.0])
    strips = task.partition_geometries(np.column_stack([cuts[:-1], cuts[1:]]))
    union = shapely.union_all(strips)
    assert abs(union.area - holed_area.area) < 1e-9 * holed_area.area
    assert holed_area.symmetric_difference(union).area < 1e-6 * holed_area.area


def test_search_hooks(holed_area):
    task = AreaSurveyTask(holed_area)
    limited = task.limit_dim(np.array([[0.0, 1.0]]), 0.3 * task.dim_total)
    assert task.dims(limited)[0] == pytest.approx(0.3 * task.dim_total)
    gaps = task.free_gaps(np.array([[0.2, 0.4], [0.3, 0.6]]))
    assert gaps.tolist() == [[0.0, 0.2], [0.6, 1.0]]
    placed = task.place_within(np.array([0.0, 0.2]), 0.1 * task.dim_total,
                               np.empty((0, 2)), None)
    assert placed.tolist() == pytest.approx([0.0, 0.1])
