"""Neighbours trading area after the cuts (negotiation.division.trades)."""

from __future__ import annotations

import math

import pytest
import shapely
from shapely.geometry import Polygon, box

from negotiation.division.bargain import CutSettings
from negotiation.division.recursive import oracle_cut
from negotiation.division.trades import SampledSeconds, shared_edge, trade_with_neighbours


def _flat(rates_m2_s, fixed_s=None):
    """Seconds as a piece's area over a rate (m² a second), plus a fixed time."""
    fixed_s = fixed_s or {}

    def seconds(sides):
        return {n: fixed_s.get(n, 0.0) + p.area / rates_m2_s[n] for n, p in sides.items()}

    return seconds


def _tiles(pieces, area):
    union = shapely.union_all(list(pieces.values()))
    overlap = sum(p.area for p in pieces.values()) - union.area
    return area.symmetric_difference(union).area <= 1e-6 * area.area and overlap <= 1e-6 * area.area


def test_the_last_vehicle_trades_with_its_quickest_neighbour_and_then_the_next():
    """Three pieces in a row, the middle one's vehicle three times slower: it trades with
    its quickest neighbour first (c), then the last vehicle again with its quicker one,
    and the makespan comes within a few per cent of the balanced one. The pieces stay
    one polygon each and tile the row, each with the seconds it is worth."""
    area = box(0, 0, 300, 100)
    pieces = {"a": box(0, 0, 100, 100), "b": box(100, 0, 200, 100), "c": box(200, 0, 300, 100)}
    rates = {"a": 1.5, "b": 0.5, "c": 2.0}
    seconds = _flat(rates)
    planned = seconds(pieces)
    report = trade_with_neighbours(pieces, planned, seconds, dict.fromkeys(pieces, 0.95),
                                   CutSettings(seed=3))
    assert report.kept >= 2 and report.messages > 0  # bargained, message by message
    assert max(planned.values()) <= 1.05 * area.area / sum(rates.values())  # from 20000 s
    assert all(isinstance(p, Polygon) for p in pieces.values())
    assert _tiles(pieces, area)
    assert planned == pytest.approx(seconds(pieces))  # the seconds of the pieces kept


def test_a_vehicle_that_cannot_fly_more_keeps_its_piece():
    """A neighbour for which every larger side is infinite (its endurance, its zones)
    takes nothing: no trade is kept and the pieces are the ones given."""
    pieces = {"a": box(0, 0, 100, 100), "b": box(100, 0, 200, 100)}
    base = _flat({"a": 1.0, "b": 4.0})

    def seconds(sides):
        timed = base(sides)
        return {n: math.inf if n == "b" and sides[n].area > 10000.0 + 1e-6 else t
                for n, t in timed.items()}

    planned = base(pieces)
    before = dict(pieces)
    report = trade_with_neighbours(pieces, planned, seconds, {"a": 0.95, "b": 0.95})
    assert report.tried >= 1 and report.kept == 0
    assert all(pieces[n].equals(before[n]) for n in pieces)


def test_pieces_meeting_at_a_corner_do_not_trade():
    """Two pieces touching at one point share no edge: neither is the other's neighbour."""
    pieces = {"a": box(0, 0, 100, 100), "b": box(100, 100, 200, 200)}
    assert shared_edge(pieces["a"], pieces["b"])[0] == 0.0
    seconds = _flat({"a": 1.0, "b": 5.0})
    planned = seconds(pieces)
    assert trade_with_neighbours(pieces, planned, seconds, {"a": 0.95, "b": 0.95}).tried == 0


def test_the_oracle_trades_by_root_finding_to_the_same_balance():
    """With the oracle's cut (regula falsi on the two finish times), a fixed time each
    included, the two finish within the tolerance too."""
    pieces = {"a": Polygon([(0, 0), (150, 0), (120, 100), (0, 100)]),
              "b": Polygon([(150, 0), (300, 0), (300, 100), (120, 100)])}
    seconds = _flat({"a": 1.0, "b": 2.5}, {"a": 600.0, "b": 100.0})
    planned = seconds(pieces)
    trade_with_neighbours(pieces, planned, seconds, {"a": 0.95, "b": 0.95}, finder=oracle_cut)
    low, high = sorted(planned.values())
    assert high - low <= 0.01 * high
    assert _tiles(pieces, box(0, 0, 300, 100))


def test_sampled_seconds_never_fall_with_the_area_and_keep_their_slope_in_range():
    """Between samples a side's seconds interpolate and never fall as it grows (a pattern
    change can make a larger side quicker); beyond them the two nearest samples' slope
    is kept within SLOPE_RANGE of the mission's own rate."""
    side = SampledSeconds(100.0, 100.0, 1.0)
    side.add(200.0, 90.0)  # larger and quicker: held at 100 s
    assert side(150.0) == 100.0 and side(200.0) == 100.0
    side.add(300.0, 1100.0)  # 10 s per m² between the last two: capped at 5
    assert side(310.0) == pytest.approx(1100.0 + 5.0 * 10.0)
    assert side(0.0) >= 0.0


def test_a_sliver_goes_to_the_neighbour_that_flies_both_soonest_unless_that_delays_the_end():
    """A far vehicle's sliver between two neighbours goes to the one that flies the two
    together soonest (c, the quicker), and its vehicle stays on the ground; when either
    would finish after the last vehicle does now, the sliver stays where it is."""
    from negotiation.division.trades import hand_over_slivers

    def team():
        return {"a": box(0, 0, 100, 100), "s": box(100, 0, 102, 100),
                "c": box(102, 0, 202, 100)}

    seconds = _flat({"a": 20.0, "s": 20.0, "c": 25.0}, {"s": 490.0})
    pieces = team()
    planned = seconds(pieces)  # a 500 s, s 500 s, c 400 s
    assert hand_over_slivers(pieces, planned, seconds) == ["s"]
    assert sorted(pieces) == ["a", "c"] and planned["c"] == pytest.approx(408.0)
    assert _tiles(pieces, box(0, 0, 202, 100))

    slow = _flat({"a": 20.0, "s": 20.0, "c": 20.0}, {"s": 0.0})
    pieces = team()
    planned = slow(pieces)  # a 500 s, s 10 s, c 500 s: both would end at 510 s
    assert hand_over_slivers(pieces, planned, slow) == []
    assert sorted(pieces) == ["a", "c", "s"]


def test_a_sliver_is_handed_over_after_a_taker_grew_out_of_being_one():
    """s1 goes to s2, whose piece then is no sliver: s3, larger than s2 was but still a
    sliver of the grown mean, is handed over too (to a) rather than skipped."""
    from negotiation.division.trades import hand_over_slivers

    pieces = {"a": box(0, 0, 100, 100), "s1": box(100, 0, 101, 100),
              "s2": box(101, 0, 103.5, 100), "s3": box(0, 100, 100, 102.6),
              "c": box(200, 0, 300, 100), "d": box(400, 0, 500, 100)}
    seconds = _flat(dict.fromkeys(pieces, 20.0), {"s1": 490.0, "s3": 500.0})
    planned = seconds(pieces)  # s3 last at 513 s
    assert hand_over_slivers(pieces, planned, seconds) == ["s1", "s3"]
    assert planned["s2"] == pytest.approx(17.5) and planned["a"] == pytest.approx(513.0)
