"""The survey's outer limit as a vehicle's geofence (missions/outer_limit.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon, box

from missions.outer_limit import outer_limit_m


def test_the_fence_holds_the_room_and_the_path_and_keeps_out_only_inside_the_zone():
    field = box(0, 0, 400, 200).difference(Point(200, 100).buffer(30))  # a pond
    zone = box(300, 40, 360, 120)
    path = [(-80.0, 100.0), (-20.0, 10.0), (420.0, 10.0), (420.0, 190.0), (-20.0, 190.0),
            (-80.0, 100.0)]
    fence = outer_limit_m(field, 25.0, path, margin_m=20.0, keep_out_m=[zone])
    assert fence.covers(LineString(path)) and fence.covers(Point(-80, 100).buffer(19.0))
    assert fence.covers(box(-25, -25, 425, 225).difference(zone).buffer(-0.01))
    assert len(fence.interiors) == 1  # the zone; the pond is flown over, not fenced
    hole = Polygon(fence.interiors[0])
    assert zone.covers(hole) and hole.area > 0.7 * zone.area


def test_a_ragged_outline_is_simplified_within_the_vertex_budget_and_still_holds_all():
    rng = np.random.default_rng(3)
    angles = np.linspace(0, 2 * math.pi, 400, endpoint=False)
    radii = 500 + rng.uniform(-40, 40, len(angles))
    field = Polygon(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]))
    fence = outer_limit_m(field, 60.0, [(0.0, 0.0), (600.0, 0.0)], margin_m=24.0,
                          max_vertices=40)
    assert len(fence.exterior.coords) - 1 <= 40
    assert fence.covers(field.buffer(60.0)) and fence.covers(LineString([(0, 0), (600, 0)]))


def test_a_margin_must_be_positive():
    with pytest.raises(ValueError, match="margin_m"):
        outer_limit_m(box(0, 0, 10, 10), 5.0, [], margin_m=0.0)
