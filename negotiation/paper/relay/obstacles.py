"""Obstacles for the relay task: line-of-sight and keep-out tests, vectorised, and a route.

Buildings block both ground vehicles and radio links. An :class:`ObstacleField` holds
the obstacle polygons (local metres) *inflated* by a clearance, as plain edge arrays, so
that the hot path of a relay valuation (hundreds of calls per negotiation) runs on a
handful of numpy operations and never calls shapely:

* :meth:`ObstacleField.blocked` — does segment ``p → q`` cross or touch an (inflated)
  obstacle's outline? (a segment wholly inside an obstacle is caught by ``inside`` of its
  ends);
* :meth:`ObstacleField.inside` — is a point inside an (inflated) obstacle? (ray casting,
  holes included: the crossing parity is taken per polygon);
* :meth:`ObstacleField.route` — the shortest obstacle-free polyline between two points
  (visibility graph over the inflated obstacles' corners), used once per task to seed
  the offer search with sensible places.

Inflating by ``clearance_m`` keeps a link that grazes a corner out of the test's blind
spot (collinear touching) and keeps vehicles off the walls.

    >>> from shapely.geometry import box
    >>> field = ObstacleField([box(40, -10, 60, 10)], clearance_m=1.0)
    >>> field.blocked(np.array([[0.0, 0.0], [0.0, 20.0]]), np.array([[100.0, 0.0], [100.0, 20.0]]))
    array([ True, False])
    >>> field.inside(np.array([[50.0, 0.0], [50.0, 10.5], [50.0, 12.0]]))
    array([ True,  True, False])
    >>> round(float(np.sum(np.hypot(*np.diff(field.route([0, 0], [100, 0]), axis=0).T))), 1)
    103.4
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from negotiation.errors import NegotiationInputError


def _cross(ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray) -> np.ndarray:
    return ax * by - ay * bx


def validate_obstacles(obstacles: Sequence[BaseGeometry]) -> list[Polygon]:
    """The obstacles as a list of valid, non-empty polygons (multi-polygons split)."""
    polygons: list[Polygon] = []
    for index, obstacle in enumerate(obstacles):
        if not isinstance(obstacle, Polygon | MultiPolygon):
            raise NegotiationInputError(
                f"relay obstacle {index} must be a shapely Polygon or MultiPolygon in local "
                f"metres, got {type(obstacle).__name__}"
            )
        if obstacle.is_empty:
            raise NegotiationInputError(
                f"relay obstacle {index} is empty; drop it or give its outline"
            )
        if not np.all(np.isfinite(shapely.get_coordinates(obstacle))):
            raise NegotiationInputError(f"relay obstacle {index} has non-finite coordinates")
        if not obstacle.is_valid:
            raise NegotiationInputError(
                f"relay obstacle {index} is not a valid polygon "
                f"({shapely.is_valid_reason(obstacle)}); repair it, e.g. with shapely.make_valid"
            )
        if not obstacle.area > 0.0:
            raise NegotiationInputError(
                f"relay obstacle {index} has zero area; drop it or give its outline"
            )
        polygons.extend(shapely.get_parts(obstacle))
    return polygons


class ObstacleField:
    """Obstacle polygons inflated by ``clearance_m``, as edge arrays for vectorised tests."""

    def __init__(self, obstacles: Sequence[BaseGeometry], clearance_m: float = 2.0) -> None:
        if not (np.isfinite(clearance_m) and clearance_m >= 0.0):
            raise NegotiationInputError(
                f"obstacle clearance {clearance_m} m must be a finite non-negative distance"
            )
        self.clearance_m = float(clearance_m)
        self.polygons = validate_obstacles(obstacles)
        inflated = [
            p.buffer(self.clearance_m, join_style="mitre") if self.clearance_m > 0 else p
            for p in self.polygons
        ]
        self.inflated = [shapely.normalize(p) for p in inflated]
        starts, ends, owner = [], [], []
        for index, polygon in enumerate(self.inflated):
            for ring in [polygon.exterior, *polygon.interiors]:
                xy = np.asarray(ring.coords, dtype=float)[:, :2]
                starts.append(xy[:-1])
                ends.append(xy[1:])
                owner.append(np.full(len(xy) - 1, index))
        if starts:
            self._a = np.vstack(starts)
            self._b = np.vstack(ends)
            owners = np.concatenate(owner)
        else:
            self._a = self._b = np.empty((0, 2))
            owners = np.empty(0, dtype=int)
        self._d = self._b - self._a
        # u × v = u · (v_y, −v_x): columns turning a point into its cross products with
        # every edge start, edge end and edge direction (see blocked_pairs).
        self._cross_matrix = np.hstack([
            np.vstack([v[:, 1], -v[:, 0]]) for v in (self._a, self._b, self._d)
        ]) if len(self._a) else np.empty((2, 0))
        self._a_cross_b = self._a[:, 0] * self._b[:, 1] - self._a[:, 1] * self._b[:, 0]
        # dx/dy per edge for the ray test; horizontal edges never straddle a ray, so their
        # entry is never used (0 avoids a division by zero).
        flat = self._d[:, 1] == 0.0
        rise = np.where(flat, 1.0, self._d[:, 1])
        self._inverse_slope = np.where(flat, 0.0, self._d[:, 0] / rise)
        # (E, P) membership: the parity of ray crossings is counted per polygon, so a
        # point inside a hole of one obstacle is outside it.
        self._membership = np.zeros((len(owners), len(self.inflated)))
        self._membership[np.arange(len(owners)), owners] = 1.0

    @property
    def empty(self) -> bool:
        """True when there is no obstacle at all."""
        return len(self._a) == 0

    def blocked(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Per segment ``p[s] → q[s]`` (arrays ``(..., 2)``): does it cross an obstacle edge?"""
        p = np.asarray(p, dtype=float)
        q = np.asarray(q, dtype=float)
        shape = p.shape[:-1]
        if self.empty:
            return np.zeros(shape, dtype=bool)
        p = p.reshape(-1, 1, 2)
        r = q.reshape(-1, 1, 2) - p
        ap = self._a[None] - p  # edge start relative to the segment start, (S, E, 2)
        # The edge's ends lie on both sides of the segment's line, and the segment's ends
        # on both sides of the edge's line. Touching (a zero) counts as blocked: a link
        # that grazes a corner exactly is not trusted.
        s1 = _cross(r[..., 0], r[..., 1], ap[..., 0], ap[..., 1])
        s2 = s1 + _cross(r[..., 0], r[..., 1], self._d[None, :, 0], self._d[None, :, 1])
        t1 = _cross(self._d[None, :, 0], self._d[None, :, 1], -ap[..., 0], -ap[..., 1])
        t2 = t1 + _cross(self._d[None, :, 0], self._d[None, :, 1], r[..., 0], r[..., 1])
        hit = (s1 * s2 <= 0.0) & (t1 * t2 <= 0.0)
        return hit.any(axis=1).reshape(shape)

    def blocked_pairs(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``blocked`` for every pair ``p[i] → q[j]`` of ``(P, 2)`` and ``(Q, 2)`` points:
        shape ``(P, Q)``. The valuation's hot path, so the cross products are expanded
        (``(q − p) × (a − p) = q×a − q×p − p×a``) and their point-edge parts computed as
        one matrix product per side."""
        if self.empty:
            return np.zeros((len(p), len(q)), dtype=bool)
        count = len(self._a)
        pj = p @ self._cross_matrix  # p×a | p×b | p×d, (P, 3E)
        qj = q @ self._cross_matrix
        qp = (q[None, :, 0] * p[:, None, 1] - q[None, :, 1] * p[:, None, 0])[:, :, None]
        s1 = qj[None, :, :count] - pj[:, None, :count] - qp
        s2 = qj[None, :, count : 2 * count] - pj[:, None, count : 2 * count] - qp
        t1 = self._a_cross_b - pj[:, 2 * count :]  # (b − a) × (p − a) = a×b − p×d
        t2 = self._a_cross_b - qj[:, 2 * count :]
        return ((s1 * s2 <= 0.0) & (t1[:, None, :] * t2[None, :, :] <= 0.0)).any(axis=2)

    def inside(self, points: np.ndarray) -> np.ndarray:
        """Per point (array ``(..., 2)``): is it inside an inflated obstacle?"""
        points = np.asarray(points, dtype=float)
        shape = points.shape[:-1]
        if self.empty:
            return np.zeros(shape, dtype=bool)
        pts = points.reshape(-1, 2)
        py = pts[:, 1:2]
        straddle = (self._a[:, 1] > py) != (self._b[:, 1] > py)
        x_at = self._a[:, 0] + (py - self._a[:, 1]) * self._inverse_slope
        crossing = straddle & (pts[:, 0:1] < x_at)
        if self._membership.shape[1] == 1:  # one obstacle: the common case, kept short
            return (np.count_nonzero(crossing, axis=1) % 2 == 1).reshape(shape)
        counts = crossing.astype(float) @ self._membership
        return (np.mod(counts, 2.0) > 0.5).any(axis=1).reshape(shape)

    def corners(self, margin_m: float) -> np.ndarray:
        """Vertices of the inflated obstacles pushed ``margin_m`` further out, ``(k, 2)``;
        the places a chain or a route bends round a building (those inside another
        obstacle are dropped)."""
        points: list[np.ndarray] = []
        for polygon in self.inflated:
            pushed = polygon.buffer(margin_m, join_style="mitre")
            for ring in [pushed.exterior, *pushed.interiors]:
                points.extend(np.asarray(ring.coords, dtype=float)[:-1, :2])
        if not points:
            return np.empty((0, 2))
        nodes = np.vstack(points)
        return nodes[~self.inside(nodes)]

    def route(
        self, start_m: Sequence[float] | np.ndarray, end_m: Sequence[float] | np.ndarray
    ) -> np.ndarray:
        """Shortest obstacle-free polyline ``start → … → end`` (``(k, 2)``, metres).

        Dijkstra on the visibility graph of the inflated obstacles' corners (pushed out a
        little more, so that the polyline does not run along an inflated edge).
        """
        start = np.asarray(start_m, dtype=float)[:2]
        end = np.asarray(end_m, dtype=float)[:2]
        nodes = np.vstack([start, end, self.corners(max(0.5, 0.5 * self.clearance_m))])
        count = len(nodes)
        i, j = np.triu_indices(count, 1)
        visible = ~self.blocked(nodes[i], nodes[j])
        length = np.hypot(*(nodes[j] - nodes[i]).T)
        neighbours: list[list[tuple[float, int]]] = [[] for _ in range(count)]
        for a, b, d in zip(i[visible], j[visible], length[visible], strict=True):
            neighbours[a].append((float(d), int(b)))
            neighbours[b].append((float(d), int(a)))
        best = [np.inf] * count
        previous = [-1] * count
        best[0] = 0.0
        heap = [(0.0, 0)]
        while heap:
            cost, node = heapq.heappop(heap)
            if node == 1 or cost > best[node]:
                continue
            for step, other in neighbours[node]:
                if cost + step < best[other]:
                    best[other], previous[other] = cost + step, node
                    heapq.heappush(heap, (cost + step, other))
        if not np.isfinite(best[1]):
            raise NegotiationInputError(
                "the obstacles wall the stations off from each other: no obstacle-free route "
                "exists between them; move a station or an obstacle"
            )
        path = [1]
        while path[-1] != 0:
            path.append(previous[path[-1]])
        return nodes[path[::-1]]
