"""The division: recursive cuts bargained between coalitions (negotiation/division)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import Point, Polygon, box

from negotiation.division.bargain import CutSettings
from negotiation.division.pieces import CutFamily, Piece
from negotiation.division.recursive import DivisionAgentSpec, divide_area, oracle_divide
from negotiation.division.time_model import PieceSeconds
from negotiation.events import Outcome


def lawnmower(speed_m_s: float, swath_m: float, start_m: tuple[float, float],
              turn_s: float = 4.0):
    """A vehicle's closed-form time: passes along the piece's long side, a lane change of
    ``turn_s`` per pass, the transit from its start and back (fixed)."""
    start = shapely.points(*start_m)

    def estimate(piece: Piece) -> PieceSeconds:
        _, width = piece.extent_m
        passes = max(1, math.ceil(width / swath_m))
        fixed = 2.0 * float(shapely.distance(piece.geometry, start)) / speed_m_s
        variable = piece.area_m2 / (speed_m_s * swath_m) + (passes - 1) * turn_s
        return PieceSeconds(fixed + variable, fixed)

    return estimate


def team(count: int, field: Polygon, rng: np.random.Generator,
         endurance_s: float = 1e6) -> list[DivisionAgentSpec]:
    rim = field.buffer(30.0).exterior
    agents = []
    for i in range(count):
        p = rim.interpolate(float(rng.uniform()), normalized=True)
        speed, swath = float(rng.uniform(6, 16)), float(rng.uniform(20, 50))
        agents.append(DivisionAgentSpec(f"v{i:03d}", (p.x, p.y),
                                        lawnmower(speed, swath, (p.x, p.y)), endurance_s))
    return agents


SHAPES = {
    "convex": box(0, 0, 900, 500),
    "C": box(0, 0, 800, 800).difference(box(250, 200, 900, 600)),
    "L": box(0, 0, 900, 300).union(box(0, 0, 300, 900)),
    "holed": box(0, 0, 1000, 700).difference(Point(400, 350).buffer(120)),
    "star": Polygon([(500 + r * math.cos(a), 500 + r * math.sin(a)) for a, r in
                     zip(np.linspace(0, 2 * math.pi, 11)[:-1], [500, 250] * 5, strict=True)]),
    "strip": box(0, 0, 3000, 250),
}


def balanced_bound_s(division, area: float) -> float:
    return area / sum(division.pieces[n].area / t for n, t in division.seconds.items())


def assert_exact_partition(division, field: Polygon) -> None:
    pieces = list(division.pieces.values())
    union = shapely.union_all(pieces)
    assert field.symmetric_difference(union).area <= 1e-6 * field.area
    overlap = sum(p.area for p in pieces) - union.area
    assert overlap <= 1e-6 * field.area


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(shape=st.sampled_from(sorted(SHAPES)), count=st.integers(2, 9),
       angle=st.floats(0, 180), seed=st.integers(0, 10_000))
def test_random_fields_and_teams_agree_on_one_balanced_piece_each(shape, count, angle, seed):
    field = affinity.rotate(SHAPES[shape], angle, origin="centroid")
    agents = team(count, field, np.random.default_rng(seed))
    division = divide_area(field, agents, CutSettings(seed=seed))
    assert division.outcome is Outcome.AGREED, division.failure
    assert set(division.pieces) == {a.name for a in agents}
    assert all(isinstance(p, Polygon) for p in division.pieces.values())  # one piece each
    assert_exact_partition(division, field)
    ratio = division.makespan_s / balanced_bound_s(division, field.area)
    assert ratio <= 1.25, ratio
    oracle = oracle_divide(field, agents, CutSettings(seed=seed))
    assert division.makespan_s <= 1.05 * oracle.makespan_s


def test_two_agents_split_by_time_not_area():
    field = box(0, 0, 1200, 400)
    agents = [DivisionAgentSpec("fast", (0, 200), lawnmower(12, 40, (0, 200)), 1e6),
              DivisionAgentSpec("slow", (1200, 200), lawnmower(6, 40, (1200, 200)), 1e6)]
    division = divide_area(field, agents)
    assert division.outcome is Outcome.AGREED
    fast, slow = division.seconds["fast"], division.seconds["slow"]
    assert abs(fast - slow) <= 0.02 * max(fast, slow)
    assert division.pieces["fast"].area > 1.8 * division.pieces["slow"].area
    assert division.pieces["fast"].centroid.x < division.pieces["slow"].centroid.x  # near start


def test_a_c_shaped_field_gives_connected_pieces():
    field = SHAPES["C"]
    agents = team(6, field, np.random.default_rng(3))
    division = divide_area(field, agents)
    assert division.outcome is Outcome.AGREED
    assert all(isinstance(p, Polygon) for p in division.pieces.values())
    assert_exact_partition(division, field)


def test_a_cut_that_disconnects_keeps_the_largest_part_low():
    family = CutFamily(SHAPES["C"], 0.0)  # vertical lines through a C open to the east
    low, high, valid = family.split(0.6)
    assert isinstance(low, Polygon) and not valid  # the two arms east of the line
    assert shapely.union_all([low, high]).symmetric_difference(SHAPES["C"]).area < 1e-6


def test_same_seed_same_division():
    field = SHAPES["holed"]
    runs = [divide_area(field, team(5, field, np.random.default_rng(1)), CutSettings(seed=4))
            for _ in range(2)]
    assert runs[0].steps == runs[1].steps
    for name, piece in runs[0].pieces.items():
        assert piece.equals_exact(runs[1].pieces[name], 0.0)


def test_one_vehicle_takes_the_whole_area_without_a_negotiation():
    field = SHAPES["L"]
    division = divide_area(field, team(1, field, np.random.default_rng(0)))
    assert division.outcome is Outcome.OK and division.steps == 0
    assert division.pieces["v000"].equals(field)


def test_a_bargain_out_of_steps_fails_and_says_which_cut():
    field = SHAPES["convex"]
    division = divide_area(field, team(4, field, np.random.default_rng(2)),
                           CutSettings(max_steps=2))
    assert division.outcome is Outcome.STEP_LIMIT and division.pieces == {}
    assert "ended step_limit" in division.failure and "level 1" in division.failure


def test_endurance_is_a_hard_cap():
    field = SHAPES["convex"]
    agents = team(3, field, np.random.default_rng(5), endurance_s=60.0)
    division = divide_area(field, agents)
    assert division.outcome is not Outcome.AGREED and division.pieces == {}
    assert "endurance" in division.failure or "ended" in division.failure


def test_a_private_zone_keeps_its_owner_off_it():
    field = box(0, 0, 1000, 400)
    zone = box(100, 100, 250, 300)
    plain = lawnmower(10, 40, (0, 200))

    def zoned(piece: Piece) -> PieceSeconds:
        t = plain(piece)
        return PieceSeconds(t.total_s, t.fixed_s, partial=piece.geometry.intersects(zone))

    agents = [DivisionAgentSpec("zoned", (0, 200), zoned, 1e6),
              DivisionAgentSpec("free", (1000, 200), lawnmower(10, 40, (1000, 200)), 1e6)]
    division = divide_area(field, agents)
    assert division.outcome is Outcome.AGREED
    assert division.pieces["zoned"].intersection(zone).area < 1e-6
    assert division.pieces["free"].contains(zone)


@pytest.mark.slow
def test_a_hundred_agents_agree_on_a_hundred_pieces():
    field = affinity.scale(SHAPES["holed"], 2.5, 2.5)  # 4.3 km² with a pond
    agents = team(100, field, np.random.default_rng(9))
    division = divide_area(field, agents, CutSettings(seed=9))
    assert division.outcome is Outcome.AGREED, division.failure
    # A coalition may leave a member idle when its transit alone would outlast the
    # others' finish (every member valued by its own time): most fly.
    assert len(division.pieces) >= 90
    assert all(isinstance(p, Polygon) for p in division.pieces.values())
    assert_exact_partition(division, field)
    assert max(c.depth for c in division.cuts) == 6  # 7 levels of two-party bargains
    assert division.makespan_s <= 1.05 * oracle_divide(field, agents).makespan_s


def with_profile(agent: DivisionAgentSpec, speed_m_s: float, swath_m: float
                 ) -> DivisionAgentSpec:
    """The agent with a span profile of a flat-rate estimate (its side's area over
    speed × swath, from the side's lines): what the bargains value when one is given."""
    from dataclasses import replace

    from negotiation.division.time_model import SideSeconds

    def flat(piece: Piece) -> PieceSeconds:
        return PieceSeconds(piece.area_m2 / (speed_m_s * swath_m))

    def profile(lines, offsets_m):
        seconds = lines.areas_m2(offsets_m) / (speed_m_s * swath_m)
        return SideSeconds(seconds, np.zeros_like(seconds), np.zeros(len(seconds), bool))

    return replace(agent, estimate=flat, profile=profile)


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_profiled_sides_agree_as_the_polygons_do(shape):
    """Valued from span profiles (interpolated between cuts, concave regions checked on
    the polygons), every field still gives one connected piece each, an exact partition
    and finish times as balanced as the oracle's on the same profiles (a flat rate per
    vehicle: the bargains alone decide the balance)."""
    field = SHAPES[shape]
    rng = np.random.default_rng(4)
    agents = [with_profile(a, float(rng.uniform(6, 16)), float(rng.uniform(20, 50)))
              for a in team(7, field, rng)]
    division = divide_area(field, agents, CutSettings(seed=4))
    assert division.outcome is Outcome.AGREED, division.failure
    assert all(isinstance(p, Polygon) for p in division.pieces.values())
    assert_exact_partition(division, field)
    ratio = division.makespan_s / balanced_bound_s(division, field.area)
    assert ratio <= 1.02, ratio  # a flat rate: the cuts alone decide the balance
    assert division.makespan_s <= 1.01 * oracle_divide(field, agents).makespan_s


def test_a_kept_tree_keeps_every_node_and_coalition():
    """A later division handed the tree of an earlier one (the planning's rebalance
    rounds) cuts the same nodes with the same coalitions in the same directions; only
    the cuts move."""
    rng = np.random.default_rng(5)
    field = SHAPES["L"]
    agents = team(9, field, rng)
    first = divide_area(field, agents, CutSettings(seed=5))
    # Every vehicle believes itself up to 30 % slower or faster than it did.
    scaled = [DivisionAgentSpec(a.name, a.position_m, _scaled(a.estimate, f), a.endurance_s)
              for a, f in zip(agents, rng.uniform(0.7, 1.3, len(agents)), strict=True)]
    again = divide_area(field, scaled, CutSettings(seed=5), tree=first.tree)
    assert again.outcome is Outcome.AGREED
    assert_exact_partition(again, field)

    def shape(d):
        return {node: (t.direction_rad, frozenset(t.low)) for node, t in d.tree.items()}

    assert shape(again) == shape(first)
    assert any(abs(a.u - b.u) > 1e-3 for a, b in zip(first.cuts, again.cuts, strict=True))
    # Without the tree the same beliefs choose coalitions afresh (here: another shape).
    fresh = divide_area(field, scaled, CutSettings(seed=5))
    assert fresh.outcome is Outcome.AGREED


def test_a_pruned_tree_keeps_its_uneven_coalitions():
    """A tree with a vehicle taken out (it was left idle) keeps the remaining node's
    uneven coalitions: 2 against 1, not re-split 1 against 2 by start order."""
    rng = np.random.default_rng(2)
    field = box(0, 0, 900, 300)
    agents = team(4, field, rng)
    first = divide_area(field, agents, CutSettings(seed=2))
    root = next(c for c in first.cuts if c.depth == 0)
    assert len(root.low) == len(root.high) == 2
    gone = root.high[0]  # the root's coalitions become 2 (low) against 1
    pruned = {}
    for node, kept in first.tree.items():
        members = frozenset(n for n in node if n != gone)
        low = tuple(n for n in kept.low if n != gone)
        if 0 < len(low) < len(members):
            pruned[members] = type(kept)(kept.direction_rad, low)
    rest = [a for a in agents if a.name != gone]
    again = divide_area(field, rest, CutSettings(seed=2), tree=pruned)
    assert again.outcome is Outcome.AGREED
    assert_exact_partition(again, field)
    assert len(pruned[frozenset(n for n in root.low + root.high if n != gone)].low) == 2
    for node, kept in pruned.items():
        assert again.tree[node].low == kept.low


def _scaled(estimate, factor: float):
    def scaled(piece: Piece) -> PieceSeconds:
        t = estimate(piece)
        return PieceSeconds(t.total_s * factor, t.fixed_s * factor, t.partial)
    return scaled


@pytest.mark.parametrize(("far_m", "both_fly"), [(1200.0, True), (1410.0, False)])
def test_a_vehicle_whose_part_saves_under_two_percent_is_stood_down(far_m, both_fly):
    """A slow vehicle far off: 1200 m away its part still saves 5 % of the near one's
    time and it flies it; 1410 m away the balanced cut would give it 1424 m² (0.8 %) to
    save 4 s of 482: it gets nothing, not a sliver it spends 478 s on."""
    field = box(0, 0, 600, 300)
    far_at = (600.0 + far_m, 150.0)
    agents = [DivisionAgentSpec("near", (-20.0, 150.0), lawnmower(10, 40, (-20.0, 150.0)), 1e6),
              DivisionAgentSpec("far", far_at, lawnmower(6, 30, far_at), 1e6)]
    division = divide_area(field, agents, CutSettings(seed=3))
    assert division.outcome is Outcome.AGREED
    assert set(division.pieces) == ({"near", "far"} if both_fly else {"near"})
    if both_fly:
        assert division.pieces["far"].area > 0.04 * field.area
    else:
        assert division.pieces["near"].equals(field)


def test_a_nodes_second_direction_is_across_its_first_and_none_repeats():
    """An L's two edges along one line gave its first direction twice, and the next ranked
    ones leaned the same way (0°, 0°, 15°, 165°): a vehicle whose zone left it slivers
    across the field never got the cut along it. Now the second is across the first, and
    no direction is tried twice."""
    from negotiation.division.recursive import _node_directions

    region = box(0, 0, 1600, 600).union(box(0, 0, 1000, 1100))
    directions = list(_node_directions(region, 0.5, None))
    assert abs(abs(math.remainder(directions[1] - directions[0], math.pi)) - math.pi / 2) < 1e-9
    gaps = [abs(math.remainder(a - b, math.pi)) for i, a in enumerate(directions)
            for b in directions[:i]]
    assert min(gaps) > 1e-3
    kept = list(_node_directions(region, 0.5, 0.3))
    assert kept[0] == 0.3 and abs(kept[1] - (0.3 + math.pi / 2)) < 1e-12
