"""Neighbours trade area: the division's last stage, judged on planned missions.

The recursive cuts are bargained on estimates, and the planner's time for a piece is
not a smooth function of its area: a piece 1 % larger may take another pattern, and a
wing's turns depend on the slant of its ends. So after the cuts, the vehicle planned to
finish last and a neighbour (a piece that shares an edge with its own, the quickest
first) divide the union of their two pieces again: one cut bargain of the paper's
bilateral protocol (:func:`negotiation.division.recursive.negotiated_cut`) across the
line they share, each party valuing its side from its own planned missions
(:class:`SampledSeconds`: the planner's seconds for the sides it has planned,
interpolated by area). Each agreed cut is planned by both; its seconds join their
samples, and they bargain again until their missions finish within
:data:`TRADE_WITHIN` of each other or :data:`TRADE_BARGAINS` bargains. The trade is
kept when the later of the two new missions finishes before the last vehicle's did;
then the new last vehicle trades, until it cannot. (Letting the next latest trade
when the last one cannot, so the load passes on, shortened no makespan on
bench_division's 30 teams of 2-16 and tripled the trades' time.)

Each vehicle's seconds stay private to it: the other party sees only its bids, as in
every cut bargain. The pieces stay one each, connected, and tile the area exactly (a
union of two pieces cut by one line, each side checked for parts).

    >>> from shapely.geometry import box
    >>> pieces = {"a": box(0, 0, 100, 100), "b": box(100, 0, 200, 100)}
    >>> speed = {"a": 2.0, "b": 1.0}  # a flies 2 m² a second, b 1 m²
    >>> seconds = lambda sides: {n: p.area / speed[n] for n, p in sides.items()}
    >>> planned = seconds(pieces)
    >>> report = trade_with_neighbours(pieces, planned, seconds, {"a": 0.95, "b": 0.95})
    >>> report.kept, round(planned["a"]), round(planned["b"])
    (1, 6667, 6667)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, MultiLineString, Polygon

from negotiation.division.bargain import CutResult, CutSettings
from negotiation.division.pieces import CutFamily, Region, as_region
from negotiation.division.recursive import negotiated_cut
from negotiation.events import Outcome

TRADE_WITHIN = 0.005
"""Two traders' planned finish times this close (a share of the later) end their trade."""

TRADE_BARGAINS = 4
"""Cut bargains at most in one trade (each one planned by both vehicles)."""

TRADES_PER_VEHICLE = 2
"""Trades tried at most per vehicle of the team."""

TRADE_NEIGHBOURS = 2
"""Neighbours the last vehicle tries, the quickest first, before the trades stop."""

SHARED_EDGE_MIN_M = 20.0
"""The shortest edge two pieces must share to trade across it (a corner is no edge)."""

TRADE_GAIN_MIN_S = 0.5
"""The least a trade must bring the last vehicle's finish forward to be kept."""

SLOPE_RANGE = (0.2, 5.0)
"""A vehicle's seconds per square metre beyond its samples, from the two nearest, is
kept within this range of its mission's own seconds per square metre (two samples a
pattern change apart can give any slope)."""

PieceSecondsOf = Callable[[Mapping[str, Region]], dict[str, float]]
"""``{vehicle: piece}`` to the seconds each one's planner gives its piece (each vehicle
plans its own, in parallel where it can): infinite for a piece it cannot fly (its
zones, its endurance, a pattern that leaves part of it uncovered)."""

CutFinder = Callable[..., CutResult]
"""As :data:`negotiation.division.recursive.CutFinder`."""


@dataclass
class TradeReport:
    """What the trades did: ``kept`` trades of ``tried``, their bargains' traffic."""

    tried: int = 0
    kept: int = 0
    bargains: int = 0
    steps: int = 0
    messages: int = 0
    wire_bytes: int = 0
    wall_time_s: float = 0.0


class SampledSeconds:
    """A vehicle's seconds for a side of area ``a`` (m²), from the sides it has planned:
    interpolated between them (never decreasing with the area), and beyond them along
    the slope of the two nearest (within :data:`SLOPE_RANGE` of ``seconds_per_m2``);
    infinite towards the smallest side it could not fly (:meth:`rule_out`).

        >>> side = SampledSeconds(100.0, 200.0, 1.5)  # its piece: 100 m² in 200 s
        >>> side(120.0)  # one sample: its mission's own seconds per m²
        230.0
        >>> side.add(150.0, 260.0)
        >>> side(125.0), side(170.0)  # between the samples, beyond along their slope
        (230.0, 284.0)
        >>> side.rule_out(170.0)  # from halfway between 150 and 170 m²: infinite
        >>> side(155.0), side(160.0)
        (266.0, inf)
    """

    def __init__(self, area_m2: float, seconds: float, seconds_per_m2: float) -> None:
        self._areas = [float(area_m2)]
        self._seconds = [float(seconds)]
        self._rate = max(float(seconds_per_m2), 1e-12)
        self._ceiling_m2 = math.inf
        self._table = self._build()

    def rule_out(self, area_m2: float) -> None:
        """The vehicle cannot fly a side of ``area_m2``: sides from halfway between it and
        the largest smaller one it has flown are infinite (where its zone begins is not
        known; the next bargain, landing at that bound, bisects it)."""
        flown = [a for a in self._areas if a < area_m2]
        bound = 0.5 * (max(flown) + area_m2) if flown else float(area_m2)
        self._ceiling_m2 = min(self._ceiling_m2, bound)

    def add(self, area_m2: float, seconds: float) -> None:
        self._areas.append(float(area_m2))
        self._seconds.append(float(seconds))
        self._table = self._build()

    def _build(self) -> tuple[np.ndarray, np.ndarray, float, float]:
        order = np.argsort(self._areas, kind="stable")
        areas = np.asarray(self._areas)[order]
        seconds = np.maximum.accumulate(np.asarray(self._seconds)[order])
        low, high = self._rate, self._rate
        if len(areas) >= 2:
            low = self._clamped(areas[0], areas[1], seconds[0], seconds[1])
            high = self._clamped(areas[-2], areas[-1], seconds[-2], seconds[-1])
        return areas, seconds, low, high

    def _clamped(self, a0: float, a1: float, s0: float, s1: float) -> float:
        slope = (s1 - s0) / (a1 - a0) if a1 - a0 > 1e-9 else self._rate
        return min(max(slope, SLOPE_RANGE[0] * self._rate), SLOPE_RANGE[1] * self._rate)

    def __call__(self, area_m2: float) -> float:
        areas, seconds, low, high = self._table
        if area_m2 >= self._ceiling_m2:
            return math.inf
        if area_m2 <= areas[0]:
            return max(float(seconds[0] + low * (area_m2 - areas[0])), 0.0)
        if area_m2 >= areas[-1]:
            return float(seconds[-1] + high * (area_m2 - areas[-1]))
        return float(np.interp(area_m2, areas, seconds))


def shared_edge(a: Region, b: Region) -> tuple[float, float]:
    """The edge pieces ``a`` and ``b`` share: its length (m) and the cut direction
    across it (radians in [0, π), the normal of its principal axis).

        >>> from shapely.geometry import box
        >>> length, direction = shared_edge(box(0, 0, 10, 30), box(10, 0, 20, 30))
        >>> round(length), round(math.degrees(direction))
        (30, 0)
    """
    line = shapely.intersection(a.boundary, b.boundary)
    segments = [g for g in getattr(line, "geoms", [line])
                if isinstance(g, LineString | MultiLineString) and not g.is_empty]
    if not segments:
        return 0.0, 0.0
    xy = np.vstack([np.asarray(shapely.get_coordinates(g)) for g in segments])
    centred = xy - xy.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    along = vectors[:, -1]
    return (float(sum(g.length for g in segments)),
            math.atan2(float(along[0]), float(-along[1])) % math.pi)


SNAP_RAD = math.radians(10.0)
"""A trade's cut within this of being parallel or square to one of the union's long
edges is turned to be so (see :func:`snapped_direction`)."""

LONG_EDGE_SHARE = 0.25
"""Edges at least this share of the union's longest edge count as its long edges."""


def snapped_direction(union: Polygon, direction: float) -> float:
    """``direction`` (a cut's normal, radians), turned to be parallel or square to the
    nearest long edge of ``union`` when within :data:`SNAP_RAD` of it. A multirotor's
    passes run along a piece's long edges: a cut a few degrees off them leaves its pass
    ends staggered along it, each with a spur (a quad's piece took 209 s cut square to
    the field's edge and 266-270 s for 5 % more area cut 1-6° off it).

        >>> from shapely.geometry import box
        >>> round(math.degrees(snapped_direction(box(0, 0, 300, 100), math.radians(84))))
        90
        >>> round(math.degrees(snapped_direction(box(0, 0, 300, 100), math.radians(60))))
        60
    """
    ring = np.asarray(union.exterior.coords)
    edges = ring[1:] - ring[:-1]
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    best, gap = direction, SNAP_RAD
    for edge, length in zip(edges, lengths, strict=True):
        if length < LONG_EDGE_SHARE * lengths.max():
            continue
        along = math.atan2(float(edge[1]), float(edge[0]))
        for normal in (along, along + math.pi / 2.0):  # cut square to it, or along it
            off = abs(math.remainder(direction - normal, math.pi))
            if off < gap:
                best, gap = normal % math.pi, off
    return best


def trade_with_neighbours(pieces: dict[str, Region], planned: dict[str, float],
                          seconds_of: PieceSecondsOf, discount: Mapping[str, float],
                          settings: CutSettings | None = None, *,
                          attempts_max: int | None = None,
                          finder: CutFinder | None = None,
                          seconds_per_m2: Mapping[str, float] | None = None) -> TradeReport:
    """Trade area between neighbours until the last vehicle can finish no sooner (see
    the module docstring); ``pieces`` and ``planned`` (seconds, by vehicle) are updated
    in place. ``discount``: each vehicle's discount factor for its bargains;
    ``attempts_max``: trades tried at most (at most :data:`TRADES_PER_VEHICLE` per
    vehicle either way); ``finder``: the
    cut bargain (:func:`~negotiation.division.recursive.negotiated_cut`, or the oracle's
    root finding); ``seconds_per_m2``: each vehicle's marginal seconds per square metre
    (its mission's area rate, less its fixed time; its planned seconds over its area by
    default)."""
    began = time.perf_counter()
    settings = settings or CutSettings()
    finder = finder or negotiated_cut
    report = TradeReport()
    budget = TRADES_PER_VEHICLE * len(pieces)
    if attempts_max is not None:
        budget = min(budget, attempts_max)
    tried: set[tuple[str, str, float, float]] = set()
    while report.tried < budget:
        last = max(planned, key=lambda n: planned[n])
        neighbours = []
        for name, piece in pieces.items():
            if name == last or planned[name] >= (1.0 - TRADE_WITHIN) * planned[last]:
                continue
            length, direction = shared_edge(pieces[last], piece)
            if length >= SHARED_EDGE_MIN_M:
                neighbours.append((planned[name], name, direction))
        kept = False
        for _, name, direction in sorted(neighbours)[:TRADE_NEIGHBOURS]:
            key = (last, name, planned[last], planned[name])
            if key in tried or report.tried >= budget:
                continue
            tried.add(key)
            report.tried += 1
            traded = _trade(pieces, planned, last, name, direction, seconds_of, discount,
                            settings, finder, seconds_per_m2, report)
            if traded is not None and max(traded[1].values()) < planned[last] - TRADE_GAIN_MIN_S:
                pieces.update(traded[0])
                planned.update(traded[1])
                report.kept += 1
                kept = True
                break
        if not kept:
            break
    report.wall_time_s = time.perf_counter() - began
    return report


SLIVER_SHARE = 0.05
"""A piece under this share of the mean piece is a sliver: see :func:`hand_over_slivers`."""


def hand_over_slivers(pieces: dict[str, Region], planned: dict[str, float],
                      seconds_of: PieceSecondsOf) -> list[str]:
    """Each sliver's vehicle (its piece under :data:`SLIVER_SHARE` of the mean) hands its
    piece to the neighbour that flies the two together soonest, when that neighbour is
    done no later than the last vehicle is now; the vehicles left without a piece are
    returned (they stay on the ground). ``pieces`` and ``planned`` are updated in place.
    A far vehicle's transit can cost as much as a piece: a 100-vehicle division left one
    225 m² flown in 632 s (holed-42), which no cut's stand-down saw.

        >>> from shapely.geometry import box
        >>> pieces = {"a": box(0, 0, 100, 100), "b": box(100, 0, 101, 100)}
        >>> far = {"a": 0.0, "b": 500.0}  # b flies from far away
        >>> seconds = lambda sides: {n: far[n] + p.area / 20.0 for n, p in sides.items()}
        >>> planned = seconds(pieces)
        >>> hand_over_slivers(pieces, planned, seconds), sorted(pieces), round(planned["a"])
        (['b'], ['a'], 505)
    """
    idle: list[str] = []
    for name in sorted(planned, key=lambda n: pieces[n].area):
        if len(pieces) < 2:
            break
        # The mean grows as slivers go, and a taker's piece grows: every piece is looked
        # at again, none skipped because an earlier one is no sliver any more.
        mean = sum(p.area for p in pieces.values()) / len(pieces)
        if pieces[name].area >= SLIVER_SHARE * mean:
            continue
        offers = {}
        for other, piece in pieces.items():
            if other == name or shared_edge(pieces[name], piece)[0] <= 0.0:
                continue
            union = as_region(shapely.union(pieces[name], piece))
            if isinstance(union, Polygon):
                offers[other] = union
        if not offers:
            continue
        timed = seconds_of(offers)
        taker = min(offers, key=lambda n: timed[n])
        if timed[taker] <= max(planned.values()):
            pieces[taker], planned[taker] = offers[taker], timed[taker]
            del pieces[name], planned[name]
            idle.append(name)
    return idle


def _trade(pieces: Mapping[str, Region], planned: Mapping[str, float], a: str, b: str,
           direction: float, seconds_of: PieceSecondsOf, discount: Mapping[str, float],
           settings: CutSettings, finder: CutFinder,
           seconds_per_m2: Mapping[str, float] | None, report: TradeReport
           ) -> tuple[dict[str, Region], dict[str, float]] | None:
    """The best cut of ``a`` and ``b``'s union their bargains found, with its planned
    seconds (None when no bargain gave two pieces both can fly)."""
    union = as_region(shapely.union(pieces[a], pieces[b]))
    if not isinstance(union, Polygon):
        return None  # two pieces meeting at a corner, or an area in parts
    family = CutFamily(union, snapped_direction(union, direction))
    along = {n: float(np.asarray(pieces[n].centroid.coords[0]) @ family.d) for n in (a, b)}
    low, high = (a, b) if along[a] <= along[b] else (b, a)
    total = union.area
    sides = {}
    for n in (low, high):
        area = pieces[n].area
        rate = (seconds_per_m2 or {}).get(n, planned[n] / max(area, 1e-9))
        sides[n] = SampledSeconds(area, planned[n], rate)

    def low_at(u: float) -> float:
        return 0.0 if u <= 0.0 else sides[low](family.low_fraction(u) * total)

    def high_at(u: float) -> float:
        return 0.0 if u >= 1.0 else sides[high]((1.0 - family.low_fraction(u)) * total)

    best: tuple[float, dict[str, Region], dict[str, float]] | None = None
    for _ in range(TRADE_BARGAINS):
        result = finder(family, low_at, high_at, discount[low], discount[high],
                        report.bargains + 1, settings)
        report.bargains += 1
        report.steps += result.steps
        report.messages += result.messages
        report.wire_bytes += result.wire_bytes
        if result.outcome is not Outcome.AGREED or result.u is None:
            break
        low_side, high_side, valid = family.split(result.u)
        if not valid or low_side.is_empty or high_side.is_empty:
            break
        low_piece, high_piece = family.pieces(result.u)
        timed = seconds_of({low: low_piece, high: high_piece})
        low_s, high_s = timed[low], timed[high]
        for n, piece, seconds in ((low, low_piece, low_s), (high, high_piece, high_s)):
            if math.isfinite(seconds):
                sides[n].add(piece.area, seconds)
            else:  # it cannot fly this side: nor any larger (its zone, its endurance)
                sides[n].rule_out(piece.area)
        if not (math.isfinite(low_s) and math.isfinite(high_s)):
            continue
        later = max(low_s, high_s)
        if best is None or later < best[0]:
            best = (later, {low: low_piece, high: high_piece}, {low: low_s, high: high_s})
        if abs(low_s - high_s) <= TRADE_WITHIN * later:
            break
    return None if best is None else (best[1], best[2])
