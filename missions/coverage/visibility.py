"""Shortest paths inside an area around its holes: a visibility graph (route stage).

A shortest path between two points of a polygonal domain bends only at the domain's
reflex corners (notch corners of the outline, corners of the holes). The graph's nodes
are those corners, moved ``inset_m`` into the free space so that a transit never grazes
a boundary, plus the caller's points; its edges are the straight segments that stay in
the domain. All-pairs distances come from Floyd–Warshall (a few hundred nodes at most).

When the points cannot all be joined inside the area (a MultiPolygon's disjoint parts,
or a start outside it), ``allow_outside=True`` widens the domain to the convex hull
minus the holes, keeps every corner as a node, and charges each metre outside the area
``outside_penalty`` metres: paths still leave the area only where they must, and never
cross a hole. ``link_point`` names a start outside the area whose way in is not charged
up to an allowance (:meth:`VisibilityGraph._link_allowance_m`).

Example (around a square hole in a square field):
    >>> from shapely.geometry import box
    >>> field = box(0, 0, 100, 100).difference(box(40, 40, 60, 60))
    >>> graph = VisibilityGraph(field, [(50.0, 10.0), (50.0, 90.0)], inset_m=0.0)
    >>> round(graph.distance_m(0, 1), 3)  # past two corners of the hole: 2·√(10² + 30²) + 20
    83.246
    >>> graph.path_m(0, 1).round(6).tolist()
    [[50.0, 10.0], [60.0, 40.0], [60.0, 60.0], [50.0, 90.0]]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import cast

import numpy as np
import shapely
from shapely.geometry import MultiPoint, MultiPolygon, Point, Polygon
from shapely.geometry.base import BaseGeometry

from missions.coverage.geometry import GEOMETRY_TOLERANCE_M, holes_of, polygons_of, rings_of

DEFAULT_INSET_M = 0.05
"""How far transit corners sit inside the free space (5 cm: far above rounding, far
below any waypoint acceptance radius)."""


def inset_corners(area: Polygon | MultiPolygon, inset_m: float, reflex_only: bool) -> np.ndarray:
    """Ring corners moved ``inset_m`` into the free space along their bisector."""
    corners: list[np.ndarray] = []
    for part in polygons_of(area):
        for ring in rings_of(part):
            previous = np.roll(ring, 1, axis=0)
            following = np.roll(ring, -1, axis=0)
            e1, e2 = ring - previous, following - ring
            n1 = np.column_stack((-e1[:, 1], e1[:, 0])) / np.hypot(*e1.T)[:, None]
            n2 = np.column_stack((-e2[:, 1], e2[:, 0])) / np.hypot(*e2.T)[:, None]
            # Oriented rings keep the free space on their left: a right turn is reflex.
            cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
            bisector = n1 + n2
            norm = np.hypot(*bisector.T)
            usable = norm > 1e-9
            if reflex_only:
                usable &= cross < 0.0
            # Distance along the bisector that keeps inset_m from both edges, capped
            # so that a needle-sharp corner does not throw the node far away.
            along = np.minimum(inset_m / np.maximum(0.5 * norm, 1e-12), 10.0 * inset_m)
            moved = ring + bisector / np.maximum(norm, 1e-12)[:, None] * along[:, None]
            corners.append(moved[usable])
    return np.vstack(corners) if corners else np.empty((0, 2))


LINK_ALLOWANCE_FACTOR = 2.0
LINK_ALLOWANCE_M = 25.0
"""A start outside the area may reach it by a first stretch outside of up to twice its
distance to the area plus this, at no penalty (:meth:`VisibilityGraph._link_allowance_m`):
an oblique way in, not a way round across a bay."""


def outside_lengths_m(starts_m: np.ndarray, ends_m: np.ndarray,
                      region: Polygon | MultiPolygon) -> np.ndarray:
    """The length of each segment ``starts_m[i] → ends_m[i]`` outside ``region`` (its
    boundary counts as inside), as ``shapely.difference`` gives it, without a polygon
    overlay per segment: each segment is cut where it meets one of the region's edges
    (the edges it may meet found by an STR tree) and each stretch judged by its
    midpoint. A visibility graph among the corners of a piece in 24 parts has some
    45,000 segments leaving it: their differences took minutes.

        >>> from shapely.geometry import box
        >>> region = box(0, 0, 10, 10).union(box(20, 0, 30, 10))
        >>> outside_lengths_m(np.array([[-5.0, 5.0], [5.0, 5.0], [5.0, 0.0]]),
        ...                   np.array([[35.0, 5.0], [8.0, 5.0], [25.0, 0.0]]), region).tolist()
        [20.0, 0.0, 10.0]
    """
    a = np.asarray(starts_m, dtype=float).reshape(-1, 2)
    b = np.asarray(ends_m, dtype=float).reshape(-1, 2)
    if len(a) == 0:
        return np.zeros(0)
    rings = [np.asarray(ring.coords) for part in polygons_of(region)
             for ring in [part.exterior, *part.interiors]]
    edge_a = np.vstack([ring[:-1] for ring in rings])
    edge_b = np.vstack([ring[1:] for ring in rings])
    tree = shapely.STRtree(cast(np.ndarray, shapely.linestrings(np.stack([edge_a, edge_b],
                                                                         axis=1))))
    segment, edge = tree.query(shapely.linestrings(np.stack([a, b], axis=1)),
                               predicate="intersects")
    r = b[segment] - a[segment]
    q, e = edge_a[edge] - a[segment], edge_b[edge] - edge_a[edge]
    cross = r[:, 0] * e[:, 1] - r[:, 1] * e[:, 0]
    length2 = np.maximum(np.einsum("ij,ij->i", r, r), 1e-300)
    crossing = np.abs(cross) > 1e-12 * np.sqrt(length2 * np.einsum("ij,ij->i", e, e))
    with np.errstate(divide="ignore", invalid="ignore"):
        at = np.where(crossing, (q[:, 0] * e[:, 1] - q[:, 1] * e[:, 0]) / cross, np.nan)
    # An edge along the segment: its two ends, where the stretch on the boundary begins
    # and ends.
    along = ~crossing
    near = np.einsum("ij,ij->i", q, r)[along] / length2[along]
    far = np.einsum("ij,ij->i", q + e, r)[along] / length2[along]
    owners = np.concatenate([np.arange(len(a)), segment[crossing], segment[along],
                             segment[along], np.arange(len(a))])
    cuts = np.clip(np.concatenate([np.zeros(len(a)), at[crossing], near, far,
                                   np.ones(len(a))]), 0.0, 1.0)
    order = np.lexsort((cuts, owners))
    owners, cuts = owners[order], cuts[order]
    same = owners[1:] == owners[:-1]
    lo, hi, who = cuts[:-1][same], cuts[1:][same], owners[:-1][same]
    mid = a[who] + 0.5 * (lo + hi)[:, None] * (b[who] - a[who])
    out = ~shapely.intersects_xy(region, mid[:, 0], mid[:, 1])
    span = (hi - lo) * np.hypot(*(b[who] - a[who]).T)
    return np.bincount(who[out], weights=span[out], minlength=len(a))


def way_in_m(area: Polygon | MultiPolygon, point_m: tuple[float, float],
             inset_m: float) -> np.ndarray:
    """For a point outside ``area``: the area's nearest point to it, moved ``inset_m``
    on into the area, as a ``(1, 2)`` node (``(0, 2)`` for a point inside).

    Without it, an outside start whose straight way to a pass runs along the boundary
    (its first stretch outside longer than the link allowance) could only enter at a
    corner of the area: a quad parked 40 m off a strip's long side flew to the strip's
    far corner and back, 2.7 km for a piece 360 m away.

        >>> from shapely.geometry import box
        >>> way_in_m(box(0, 0, 100, 100), (50.0, -40.0), 0.05).round(3).tolist()
        [[50.0, 0.05]]
    """
    origin = Point(float(point_m[0]), float(point_m[1]))
    reach_m = float(shapely.distance(origin, area))
    if reach_m <= 0.0:
        return np.empty((0, 2))
    _, nearest = shapely.shortest_line(origin, area).coords
    toward = (np.asarray(nearest) - np.asarray(point_m, dtype=float)) / reach_m
    return (np.asarray(nearest) + inset_m * toward).reshape(1, 2)


class VisibilityGraph:
    """All-pairs shortest paths among ``points`` (indices 0..k-1) through the free space;
    a ``link_point`` outside the area also has its way in (:func:`way_in_m`) as a node,
    and (``link_allowance``) its first stretch outside uncharged up to the allowance.
    """

    def __init__(
        self,
        area: Polygon | MultiPolygon,
        points: Sequence[tuple[float, float]],
        *,
        allow_outside: bool = False,
        inset_m: float = DEFAULT_INSET_M,
        outside_penalty: float = 1000.0,
        link_point: int | None = None,
        blocked: BaseGeometry | None = None,
        link_allowance: bool = True,
    ) -> None:
        self.point_count = len(points)
        area_slack = area.buffer(GEOMETRY_TOLERANCE_M)
        domain_slack: BaseGeometry
        if allow_outside:
            hull = MultiPoint(list(points)).union(area).convex_hull
            domain = hull.difference(holes_of(area))
            domain_slack = domain.buffer(GEOMETRY_TOLERANCE_M)
        else:
            domain_slack = area_slack
        corners = inset_corners(area, inset_m, reflex_only=not allow_outside)
        if link_point is not None:
            corners = np.vstack([corners, way_in_m(area, points[link_point], inset_m)])
        if blocked is not None and not blocked.is_empty:
            # No-fly zones: never crossed, inside or outside the area; paths bend round
            # their corners (moved off them into the free space).
            domain_slack = domain_slack.difference(blocked)
            frame = MultiPoint(list(points)).union(area).union(blocked).envelope.buffer(1.0)
            around = frame.difference(blocked)
            if isinstance(around, (Polygon, MultiPolygon)):
                corners = np.vstack([corners, inset_corners(around, inset_m, reflex_only=True)])
        if len(corners):
            shapely.prepare(domain_slack)
            corners = corners[shapely.covers(domain_slack, shapely.points(corners))]
        given = np.asarray(points, dtype=float).reshape(-1, 2)
        self.nodes = np.vstack([given, corners])
        count = len(self.nodes)
        first, second = np.triu_indices(count, k=1)
        # (n, 2, 2) coordinates give an array of n lines (the stubs allow one line too).
        segments = cast(np.ndarray, shapely.linestrings(
            np.stack([self.nodes[first], self.nodes[second]], axis=1)))
        shapely.prepare(domain_slack)
        visible = shapely.covers(domain_slack, segments)
        lengths = np.hypot(*(self.nodes[second] - self.nodes[first]).T)
        cost = np.where(visible, lengths, np.inf)
        if allow_outside and np.any(visible):
            shapely.prepare(area_slack)
            outside = np.zeros(len(segments))
            # Only the segments leaving the area have a length outside it (the covers
            # test on the prepared area is far quicker than the difference it spares).
            leaving = np.flatnonzero(visible)
            leaving = leaving[~shapely.covers(area_slack, segments[leaving])]
            outside[leaving] = outside_lengths_m(self.nodes[first[leaving]],
                                                 self.nodes[second[leaving]], area_slack)
            if link_point is not None and link_allowance:
                outside -= self._link_allowance_m(link_point, first, second, segments, lengths,
                                                  visible, area_slack)
            cost = np.where(visible, lengths + outside_penalty * outside, np.inf)
        distance = np.full((count, count), np.inf)
        distance[first, second] = cost
        distance[second, first] = cost
        np.fill_diagonal(distance, 0.0)
        successor = np.where(np.isfinite(distance), np.arange(count)[None, :], -1)
        for k in range(count):
            via = distance[:, k : k + 1] + distance[k : k + 1, :]
            better = via < distance
            distance = np.where(better, via, distance)
            successor = np.where(better, successor[:, k : k + 1], successor)
        self._distance = distance
        self._successor = successor

    def _link_allowance_m(self, point: int, first: np.ndarray, second: np.ndarray,
                          segments: np.ndarray, lengths: np.ndarray, visible: np.ndarray,
                          area_slack: Polygon | MultiPolygon) -> np.ndarray:
        """Per segment, the outside metres not charged: on a segment from ``point`` (a
        start outside the area), its first stretch outside, up to
        :data:`LINK_ALLOWANCE_FACTOR` × the point's distance to the area +
        :data:`LINK_ALLOWANCE_M`. The way in from outside is unavoidable and need not be
        the perpendicular: charging it in full would send a transit hundreds of metres
        round the area to spare a few metres of an oblique way in."""
        allowance = np.zeros(len(segments))
        origin = shapely.points(self.nodes[point])
        reach_m = float(shapely.distance(origin, area_slack))
        if reach_m <= 0.0:
            return allowance
        cap_m = LINK_ALLOWANCE_FACTOR * reach_m + LINK_ALLOWANCE_M
        from_point = np.flatnonzero(visible & ((first == point) | (second == point)))
        if len(from_point) == 0:
            return allowance
        inside = shapely.intersection(segments[from_point], area_slack)
        coords, owner = shapely.get_coordinates(inside, return_index=True)
        # The first stretch outside ends where the segment first meets the area.
        entry_m = np.full(len(from_point), np.inf)
        if len(coords):
            np.minimum.at(entry_m, owner, np.hypot(*(coords - self.nodes[point]).T))
        run_m = np.minimum(entry_m, lengths[from_point])
        allowance[from_point] = np.minimum(run_m, cap_m)
        return allowance

    def costs_from(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Every node of the graph (points, then corners) and the cost of the best path
        from point ``i`` to it."""
        return self.nodes, self._distance[i]

    def distance_m(self, i: int, j: int) -> float:
        """Cost of the best path from point i to point j (metres, penalties included)."""
        return float(self._distance[i, j])

    def distances(self) -> np.ndarray:
        """The ``(k, k)`` matrix of costs among the given points."""
        k = self.point_count
        return self._distance[:k, :k]

    def path_m(self, i: int, j: int) -> np.ndarray:
        """The corner points ``(n, 2)`` of the best path from point i to point j."""
        if not math.isfinite(self._distance[i, j]):
            return np.empty((0, 2))
        order = [i]
        while order[-1] != j:
            order.append(int(self._successor[order[-1], j]))
            if len(order) > len(self.nodes) + 1:
                break
        return self.nodes[order]


class GeodesicDistances:
    """Distances from one origin (a vehicle's start) to any points, the way the route
    stage's transits fly (:func:`.route.plan_route` over the survey area): straight
    where the area allows (an outside start's way in within its link allowance), else
    round the area's corners, the visibility graph's shortest paths from the origin.

    Example (round the inner corner of an L, (50, 50): 2 × √(100² + 25²)):
        >>> from shapely.geometry import box
        >>> field = box(0, 0, 200, 50).union(box(0, 0, 50, 200))
        >>> reach = GeodesicDistances(field, (150.0, 25.0), inset_m=0.0)
        >>> [round(float(d), 1) for d in reach.distances_m(np.array([[150.0, 45.0], [25.0, 150.0]]))]
        [20.0, 206.2]
    """

    def __init__(self, area: Polygon | MultiPolygon, origin_m: tuple[float, float], *,
                 inset_m: float = DEFAULT_INSET_M, blocked: BaseGeometry | None = None) -> None:
        self._origin = np.asarray(origin_m, dtype=float)
        self._area_slack: BaseGeometry = area.buffer(GEOMETRY_TOLERANCE_M)
        if blocked is not None and not blocked.is_empty:
            self._area_slack = self._area_slack.difference(blocked)
        shapely.prepare(self._area_slack)
        origin = Point(float(self._origin[0]), float(self._origin[1]))
        reach_m = float(shapely.distance(origin, self._area_slack))
        # Seen from the origin: the area, and from outside it the disc its way in may
        # cross (the link allowance), less the holes.
        if reach_m > 0:
            disc: BaseGeometry = origin.buffer(LINK_ALLOWANCE_FACTOR * reach_m + LINK_ALLOWANCE_M, 16)
            disc = disc.difference(holes_of(area))
            if blocked is not None and not blocked.is_empty:
                disc = disc.difference(blocked)
            self._seen_from_origin = self._area_slack.union(disc)
            shapely.prepare(self._seen_from_origin)
        else:
            self._seen_from_origin = self._area_slack
        self._convex = (isinstance(area, Polygon) and not area.interiors
                        and area.area >= (1.0 - 1e-9) * area.convex_hull.area
                        and (blocked is None or blocked.is_empty))
        if self._convex:
            self._nodes, self._costs = np.empty((0, 2)), np.empty(0)
            return
        graph = VisibilityGraph(area, [tuple(self._origin)], allow_outside=reach_m > 0,
                                inset_m=inset_m, link_point=0 if reach_m > 0 else None,
                                blocked=blocked)
        nodes, costs = graph.costs_from(0)
        keep = np.isfinite(costs)
        keep[0] = False  # the origin itself: the direct check
        self._nodes, self._costs = nodes[keep], costs[keep]

    def sees(self, segment: BaseGeometry) -> bool:
        """Whether a transit could fly ``segment`` (a line from the origin) straight: it
        stays in the area (or, from outside, in the way-in allowance) and off the
        blocked zones."""
        return self._convex or bool(shapely.covers(self._seen_from_origin, segment))

    def distances_m(self, points_m: np.ndarray, groups: np.ndarray | None = None) -> np.ndarray:
        """Metres from the origin to each of ``points_m`` (n, 2); inf where no way leads.
        A point the origin does not see is reached round the area's corners, or through
        a point of its own group (``groups``, one label per point; None: all one group)
        that the origin sees: a pass's far end through its near one, as the planner's
        graph routes through cell entries."""
        points = np.asarray(points_m, dtype=float).reshape(-1, 2)
        direct = np.hypot(*(points - self._origin).T)
        if self._convex or len(points) == 0:
            return direct
        segments = shapely.linestrings(
            np.stack([np.broadcast_to(self._origin, points.shape), points], axis=1))
        result = np.where(shapely.covers(self._seen_from_origin, segments), direct, np.inf)
        hidden = np.flatnonzero(~np.isfinite(result))
        if len(hidden) == 0:
            return result
        label = np.zeros(len(points), dtype=int) if groups is None else np.asarray(groups)
        seen = np.flatnonzero(np.isfinite(result))
        # Candidate ways: (via, to) pairs, via a corner or a seen point of the same group.
        corner_via = np.repeat(np.arange(len(self._nodes)), len(hidden))
        corner_to = np.tile(hidden, len(self._nodes))
        same = label[seen][:, None] == label[hidden][None, :]
        seen_via, hidden_to = np.nonzero(same)
        via_points = np.vstack([self._nodes[corner_via], points[seen[seen_via]]])
        via_costs = np.concatenate([self._costs[corner_via], result[seen[seen_via]]])
        to = np.concatenate([corner_to, hidden[hidden_to]])
        if len(to) == 0:
            return result
        cost = via_costs + np.hypot(*(points[to] - via_points).T)
        # Each point's ways cheapest first: the first one flyable is its shortest, so
        # the covers test (most of the time spent here) runs on a few ways per point,
        # not on one per corner.
        order = np.lexsort((cost, to))
        to, cost, via_points = to[order], cost[order], via_points[order]
        first = np.flatnonzero(np.r_[True, to[1:] != to[:-1]])
        ends = np.r_[first[1:], len(to)]
        best = np.full(len(points), np.inf)
        # Rounds of 1, 2, 4, … ways per point still unresolved: a few rounds of shapely
        # calls, not one per way tried (a point behind a hole tried a dozen), and at
        # most twice the covers tests of trying them one by one.
        batch = 1
        while len(first):
            count = np.minimum(ends - first, batch)
            owner = np.repeat(np.arange(len(first)), count)
            tried = first[owner] + (np.arange(len(owner)) - np.repeat(np.cumsum(count) - count,
                                                                      count))
            ways = shapely.linestrings(np.stack([via_points[tried], points[to[tried]]], axis=1))
            flyable = shapely.covers(self._area_slack, ways)
            # Each point's first flyable way of its batch is its cheapest.
            hit = np.full(len(first), len(tried))
            np.minimum.at(hit, owner[flyable], np.flatnonzero(flyable))
            found = hit < len(tried)
            best[to[tried[hit[found]]]] = cost[tried[hit[found]]]
            left = ~found & (first + count < ends)
            first, ends = (first + count)[left], ends[left]
            batch *= 2
        result[hidden] = best[hidden]
        return result
