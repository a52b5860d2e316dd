"""The coverage pipeline's stages one at a time: spacing, turns, decomposition, swaths,
visibility, ordering."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon, box

from missions.coverage import CameraSpacing, PlanningInputError, SwathSpacing
from missions.coverage.decomposition import (
    BoustrophedonDecomposition,
    NoDecomposition,
    UncoverableAreaError,
    is_sweepable,
)
from missions.coverage.ordering import VARIANTS, order_cells
from missions.coverage.swaths import ParallelSwaths, ShortestPathSweepAngle
from missions.coverage.turns import (
    DubinsTurns,
    PointTurns,
    dubins_lengths_m,
    sample_dubins,
    shortest_dubins_word,
)
from missions.coverage.visibility import VisibilityGraph

U_SHAPE = Polygon(
    [(0, 0), (200, 0), (200, 120), (140, 120), (140, 40), (60, 40), (60, 120), (0, 120)]
)


# --- spacing ---------------------------------------------------------------------------------


def test_camera_spacing_follows_the_ground_station_formulas():
    camera = CameraSpacing(
        sensor_width_mm=6.17,
        sensor_height_mm=4.55,
        focal_length_mm=4.5,
        image_width_px=4000,
        image_height_px=3000,
        side_overlap=0.6,
        front_overlap=0.75,
    )
    resolved = camera.resolve(altitude_m=50.0)
    gsd = 50.0 * 6.17 / (4000 * 4.5)
    assert resolved.gsd_m_px == pytest.approx(gsd)
    assert resolved.footprint_side_m == pytest.approx(4000 * gsd)
    assert resolved.swath_width_m == pytest.approx(4000 * gsd * 0.4)
    assert resolved.trigger_distance_m == pytest.approx(3000 * gsd * 0.25)
    portrait = CameraSpacing(6.17, 4.55, 4.5, 4000, 3000, 0.6, 0.75, landscape=False)
    assert portrait.resolve(50.0).swath_width_m == pytest.approx(3000 * gsd * 0.4)


@pytest.mark.parametrize(
    "make",
    [
        lambda: SwathSpacing(0.0),
        lambda: SwathSpacing(float("nan")),
        lambda: SwathSpacing(10.0, trigger_distance_m=-1.0),
        lambda: CameraSpacing(6.17, 4.55, 4.5, 4000, 3000, side_overlap=70, front_overlap=0.8),
        lambda: CameraSpacing(6.17, 4.55, 0.0, 4000, 3000),
    ],
)
def test_bad_spacing_is_a_one_line_planning_error(make):
    with pytest.raises(PlanningInputError) as caught:
        make()
    assert "\n" not in str(caught.value)


# --- turns -------------------------------------------------------------------------------------


def test_dubins_u_turn_between_adjacent_passes_is_a_half_circle():
    turns = DubinsTurns(5.0)
    assert turns.length_m((200.0, 5.0, 0.0), (200.0, 15.0, math.pi)) == pytest.approx(5.0 * math.pi)
    # Passes 30 m apart: two quarter circles and a 20 m straight.
    assert turns.length_m((0.0, 0.0, 0.0), (0.0, 30.0, math.pi)) == pytest.approx(
        5.0 * math.pi + 20.0
    )


def test_dubins_samples_end_on_the_target_and_match_the_length():
    rng = np.random.default_rng(7)
    for _ in range(200):
        start = (*rng.uniform(-40, 40, 2), rng.uniform(-math.pi, math.pi))
        end = (*rng.uniform(-40, 40, 2), rng.uniform(-math.pi, math.pi))
        word = shortest_dubins_word(start, end, 5.0)
        points = sample_dubins(start, word, 5.0, step_m=0.05)
        assert np.hypot(*(points[-1] - np.array(end[:2]))) < 1e-6
        sampled = float(np.hypot(*np.diff(points, axis=0).T).sum())
        assert sampled == pytest.approx(word.length_m, rel=1e-4)
        # Never shorter than the straight line, never longer than turn-straight-turn bounds.
        assert word.length_m >= math.dist(start[:2], end[:2]) - 1e-9


def test_vectorised_dubins_lengths_equal_the_scalar_ones():
    rng = np.random.default_rng(3)
    starts = np.column_stack((rng.uniform(-30, 30, (300, 2)), rng.uniform(-7, 7, 300)))
    ends = np.column_stack((rng.uniform(-30, 30, (300, 2)), rng.uniform(-7, 7, 300)))
    scalar = [
        shortest_dubins_word(tuple(a), tuple(b), 4.0).length_m
        for a, b in zip(starts, ends, strict=True)
    ]
    assert np.allclose(dubins_lengths_m(starts, ends, 4.0), scalar, atol=1e-9)
    assert PointTurns().length_m((0, 0, 0), (3, 4, 2)) == 5.0


def test_turn_radius_must_be_positive():
    with pytest.raises(PlanningInputError):
        DubinsTurns(0.0)


# --- decomposition ------------------------------------------------------------------------------


def test_boustrophedon_splits_the_u_across_its_notch_only():
    cells = BoustrophedonDecomposition().decompose(U_SHAPE, 0.0)
    assert sorted(round(cell.area) for cell in cells) == [4800, 4800, 8000]
    assert all(is_sweepable(cell, 0.0) for cell in cells)
    assert len(BoustrophedonDecomposition().decompose(U_SHAPE, 90.0)) == 1


@pytest.mark.parametrize("angle_deg", [0.0, 17.0, 45.0, 90.0, 133.0])
def test_cells_around_holes_are_sweepable_and_tile_the_area(angle_deg):
    field = box(0, 0, 500, 400).difference(box(100, 100, 200, 250))
    field = field.difference(affinity.rotate(box(300, 150, 400, 250), 25.0))
    cells = BoustrophedonDecomposition().decompose(field, angle_deg)
    assert len(cells) >= 4
    assert all(len(cell.interiors) == 0 and is_sweepable(cell, angle_deg) for cell in cells)
    assert sum(cell.area for cell in cells) == pytest.approx(field.area, rel=1e-9)
    for a, b in itertools.combinations(cells, 2):
        assert a.intersection(b).area < 1e-6


def test_no_decomposition_refuses_a_concave_area():
    assert NoDecomposition().decompose(box(0, 0, 10, 10), 0.0)[0].area == 100.0
    with pytest.raises(UncoverableAreaError, match="not sweepable"):
        NoDecomposition().decompose(U_SHAPE, 0.0)


# --- swaths -----------------------------------------------------------------------------------


def test_passes_are_one_swath_apart_and_at_most_half_a_swath_from_the_edges():
    cell = Polygon([(0, 0), (100, 0), (60, 73)])
    sweep = ParallelSwaths().generate(cell, 10.0, 0.0)
    assert np.allclose(np.diff(sweep.ys_m), 10.0)
    assert sweep.pass_count == 8  # ceil(73 / 10)
    inset = sweep.ys_m[0] - 0.0
    assert inset == pytest.approx(73.0 - sweep.ys_m[-1]) and 0.0 < inset <= 5.0
    # Each pass runs from boundary to boundary.
    for y, x0, x1 in zip(sweep.ys_m, sweep.x_left_m, sweep.x_right_m, strict=True):
        assert (
            cell.exterior.distance(Point(x0, y)) < 1e-9
            and cell.exterior.distance(Point(x1, y)) < 1e-9
        )


def test_sweep_angle_follows_the_long_side_of_a_rotated_field():
    field = affinity.rotate(box(0, 0, 300, 60), 35.0, origin=(0, 0))
    angle = ShortestPathSweepAngle().choose(field, 10.0, 125.0, PointTurns())
    assert angle == pytest.approx(35.0, abs=1e-6)


# --- visibility -------------------------------------------------------------------------------


def test_transit_goes_around_a_hole_on_inset_corners():
    field = box(0, 0, 100, 100).difference(box(20, 40, 80, 60))
    graph = VisibilityGraph(field, [(50.0, 10.0), (50.0, 90.0)], inset_m=0.05)
    path = graph.path_m(0, 1)
    line = LineString(path)
    assert field.buffer(1e-9).covers(line)
    assert line.length == pytest.approx(2 * math.hypot(30.05, 30.05) + 20.1, abs=0.2)
    assert line.distance(box(20, 40, 80, 60)) > 0.0


def test_transit_between_disjoint_parts_never_crosses_a_hole():
    from shapely.geometry import MultiPolygon

    left = box(0, 0, 40, 100).difference(box(10, 40, 30, 60))
    right = box(60, 0, 100, 100)
    graph = VisibilityGraph(
        MultiPolygon([left, right]), [(5.0, 50.0), (95.0, 50.0)], allow_outside=True
    )
    line = LineString(graph.path_m(0, 1))
    assert line.intersection(box(10, 40, 30, 60).buffer(-1e-6)).length == 0.0
    assert line.length > 90.0


# --- ordering ---------------------------------------------------------------------------------


def _tour_cost(nodes, start, transit, end, inner):
    return (
        start[nodes[0]]
        + sum(inner[n] for n in nodes)
        + sum(transit[a, b] for a, b in zip(nodes[:-1], nodes[1:], strict=True))
        + end[nodes[-1]]
    )


@pytest.mark.parametrize("cells", [1, 3, 5])
def test_exact_ordering_matches_brute_force(cells):
    rng = np.random.default_rng(cells)
    nodes = cells * VARIANTS
    start, end, inner = (
        rng.uniform(0, 50, nodes),
        rng.uniform(0, 50, nodes),
        rng.uniform(0, 5, nodes),
    )
    transit = rng.uniform(0, 50, (nodes, nodes))
    best = min(
        _tour_cost(
            [c * VARIANTS + v for c, v in zip(order, variants, strict=True)],
            start,
            transit,
            end,
            inner,
        )
        for order in itertools.permutations(range(cells))
        for variants in itertools.product(range(VARIANTS), repeat=cells)
    )
    found = order_cells(start, transit, end, inner)
    assert sorted(n // VARIANTS for n in found) == list(range(cells))
    assert _tour_cost(found, start, transit, end, inner) == pytest.approx(best)


@pytest.mark.timeout(60)
def test_heuristic_ordering_ends_on_cells_whose_two_ways_differ():
    """Beyond the exact limit, on cells whose ways differ (a fixed wing's one-way cells:
    a cell and its reverse cost differently, inside and between): the search ends (it
    had reversed one stretch back and forth for ever, a 24-part piece never planned)
    and its tour is near the exact one."""
    from missions.coverage.ordering import _held_karp, _two_opt

    rng = np.random.default_rng(5)
    for _ in range(10):
        cells = 11
        nodes = cells * VARIANTS
        # Each cell: two patterns, each flown either way (variant ^ 1: the ends swapped).
        ends = rng.uniform(0, 1000, (cells * 2, 2, 2))
        points = np.stack([ends[n // 2] if n % 2 == 0 else ends[n // 2][::-1]
                           for n in range(nodes)])  # each node's entry and exit
        transit = np.hypot(*(points[:, None, 1] - points[None, :, 0]).transpose(2, 0, 1))
        transit *= rng.uniform(1.0, 1.6, transit.shape)  # one way dearer than the other
        start = np.hypot(*points[:, 0].T) * rng.uniform(1.0, 1.3, nodes)
        end = np.hypot(*points[:, 1].T)
        inner = rng.uniform(100.0, 400.0, nodes)
        found = _two_opt(start, transit, end, inner, cells)
        exact = _held_karp(start, transit, end, inner, cells)
        assert sorted(n // VARIANTS for n in found) == list(range(cells))
        assert (_tour_cost(found, start, transit, end, inner)
                <= 1.25 * _tour_cost(exact, start, transit, end, inner))


def test_heuristic_ordering_visits_every_cell_once():
    rng = np.random.default_rng(11)
    cells = 14
    points = rng.uniform(0, 1000, (cells * VARIANTS, 2))
    transit = np.hypot(*(points[:, None] - points[None]).transpose(2, 0, 1))
    start = np.hypot(*points.T)
    found = order_cells(start, transit, start.copy(), np.zeros(cells * VARIANTS))
    assert sorted(n // VARIANTS for n in found) == list(range(cells))
