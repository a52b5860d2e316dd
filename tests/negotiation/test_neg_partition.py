"""The exact repair: after agreement the sub-areas partition the task."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from neg_helpers import vehicle
from shapely.geometry import box

from negotiation.area_negotiation import negotiate_area
from negotiation.errors import PartitionError
from negotiation.partition import repair_intervals
from negotiation.settings import NegotiationSettings


def assert_partition(result, area, tolerance_share=0.01):
    parts = [g for g in result.sub_areas.values() if not g.is_empty]
    union = shapely.union_all(parts)
    assert abs(union.area - area.area) / area.area < 1e-6
    assert area.symmetric_difference(union).area / area.area < 1e-6
    for a, b in itertools.combinations(parts, 2):
        assert a.intersection(b).area < 1e-9 * area.area
    for name in result.sub_areas:
        assert abs(result.repaired_shares[name] - result.shares[name]) < tolerance_share
    assert result.global_coverage_repaired_m2 == pytest.approx(area.area, rel=1e-9)


@pytest.mark.parametrize("count", [2, 4, 7])
def test_negotiated_split_repairs_into_an_exact_partition(holed_area, count):
    rng = np.random.default_rng(count)
    team = [vehicle(f"v{k}", *rng.uniform(0, 1200, 2), speed=float(rng.uniform(8, 16)))
            for k in range(count)]
    result = negotiate_area(holed_area, team, NegotiationSettings(seed=count))
    assert_partition(result, holed_area)


def test_time_pressure_gaps_are_closed_without_undoing_the_agreement(holed_area):
    """Impatient agents under a step limit leave gaps; the repair still partitions."""
    team = [vehicle("a", 0, 0, 0.6), vehicle("b", 1200, 0, 0.99), vehicle("c", 600, 800, 0.7)]
    result = negotiate_area(holed_area, team, NegotiationSettings(max_steps=12))
    assert_partition(result, holed_area, tolerance_share=0.5)


def test_forbidden_zone_stays_with_the_other_agent(holed_area):
    zone = box(150, 500, 350, 700)
    team = [vehicle("uav", 0, 600, 0.945, zones=(zone,)), vehicle("rover", 1200, 0, 0.955)]
    result = negotiate_area(holed_area, team)
    assert_partition(result, holed_area)
    assert result.sub_areas["uav"].intersection(zone).area == 0.0
    assert result.sub_areas["rover"].intersection(zone).area > 0.0


def test_repair_moves_cuts_to_the_middle_of_gaps_and_overlaps():
    fixed = repair_intervals(np.array([[0.02, 0.3], [0.32, 0.71], [0.69, 0.97]]))
    np.testing.assert_allclose(fixed, [[0.0, 0.31], [0.31, 0.70], [0.70, 1.0]], atol=1e-12)


def test_repair_respects_forbidden_spans():
    spans = [None, np.array([[0.45, 0.55]])]
    fixed = repair_intervals(np.array([[0.0, 0.56], [0.56, 1.0]]), spans)
    assert fixed[1, 0] >= 0.55
    with pytest.raises(PartitionError, match="both forbid"):
        repair_intervals(np.array([[0.0, 0.4], [0.6, 1.0]]),
                         [np.array([[0.42, 0.58]]), np.array([[0.42, 0.58]])])


@given(st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=2, max_size=12))
@settings(max_examples=60, deadline=None)
def test_repair_always_returns_a_tiling(raw):
    claims = np.sort(np.array(raw), axis=1)
    if np.all(claims[:, 1] - claims[:, 0] <= 1e-12):
        return
    fixed = repair_intervals(claims)
    active = fixed[fixed[:, 1] > fixed[:, 0]]
    ordered = active[np.argsort(active[:, 0])]
    assert ordered[0, 0] == 0.0 and ordered[-1, 1] == 1.0
    assert np.allclose(ordered[1:, 0], ordered[:-1, 1])


def test_float32_rounding_into_a_span_is_not_a_violation():
    """Claims cross the wire as float32: an end cut flush against a zone may land 5e-8
    inside it. The repair must not call that infeasible, and must cut at the span."""
    span_end = 0.18493396043777466
    claims = np.array([[0.0, span_end], [span_end - 5e-8, 1.0]])
    fixed = repair_intervals(claims, [None, np.array([[0.0411, span_end]])])
    assert fixed[1, 0] == pytest.approx(span_end, abs=1e-15)
    assert fixed[0, 1] == fixed[1, 0]
