"""The exact cumulative-area function of a polygon along a sweep axis.

Rotate the polygon so the sweep axis is ``u`` (``v`` across it). The width ``w(u)`` of the
polygon on the line ``u = const`` is piecewise *linear* between the ``u`` of consecutive
vertices (each edge's ``v`` is linear in ``u``), so the area left of ``u``,
``A(u) = ∫ w``, is piecewise *quadratic* and its inverse is a closed-form root. This
holds for concave polygons, holes and several parts alike: with the exterior
counter-clockwise and holes clockwise, ``w(u) = Σ_edges −sign(Δu_e) · v_e(u)`` over the
edges spanning ``u`` (Green's theorem, ``area = −∮ v du``).

Built once per task in O(E log E); afterwards ``fraction ↔ u`` conversions are a
``searchsorted`` plus a square root, vectorised over any number of fractions. A claim
``[f_lo, f_hi]`` of area fractions therefore maps to an exact pair of cut lines.

    >>> from shapely.geometry import box
    >>> profile = SweepProfile(box(0, 0, 4, 1), angle_rad=0.0)
    >>> round(profile.total_area, 9)
    4.0
    >>> [round(float(u), 9) for u in profile.u_at_fraction([0.0, 0.25, 1.0])]
    [-2.0, -1.0, 2.0]
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.polygon import orient

from negotiation.errors import NegotiationInputError


def _polygons(geometry: Polygon | MultiPolygon) -> Iterable[Polygon]:
    if isinstance(geometry, Polygon):
        return [geometry]
    return list(geometry.geoms)


class SweepProfile:
    """``A(u)`` and its inverse for ``geometry`` swept along direction ``angle_rad``.

    Coordinates are taken relative to ``origin`` (the polygon's centroid by default) to
    keep the quadratic well conditioned; ``u``/``v`` are in the geometry's units.
    """

    def __init__(
        self,
        geometry: Polygon | MultiPolygon,
        angle_rad: float,
        origin: tuple[float, float] | None = None,
    ) -> None:
        if origin is None:
            centroid = geometry.centroid
            origin = (centroid.x, centroid.y)
        self.origin = (float(origin[0]), float(origin[1]))
        self.angle_rad = float(angle_rad)
        self._cos, self._sin = np.cos(self.angle_rad), np.sin(self.angle_rad)
        starts, ends = [], []
        for polygon in _polygons(geometry):
            oriented = orient(polygon, sign=1.0)  # exterior CCW, holes CW
            for ring in [oriented.exterior, *oriented.interiors]:
                xy = np.asarray(ring.coords, dtype=float)[:, :2]
                uv = self.to_sweep(xy)
                starts.append(uv[:-1])
                ends.append(uv[1:])
        start = np.vstack(starts)
        end = np.vstack(ends)
        breaks = np.unique(np.concatenate([start[:, 0], end[:, 0]]))
        if breaks.size < 2:
            raise NegotiationInputError("the area has no extent along the sweep axis")
        du = end[:, 0] - start[:, 0]
        spanning = du != 0.0
        start, end, du = start[spanning], end[spanning], du[spanning]
        slope_v = (end[:, 1] - start[:, 1]) / du
        sign = np.sign(du)
        first = np.searchsorted(breaks, np.minimum(start[:, 0], end[:, 0]))
        last = np.searchsorted(breaks, np.maximum(start[:, 0], end[:, 0]))
        slabs = breaks.size - 1
        # An edge adds −sign·v_e(u) to w on the slabs it spans. Edges spanning one slab
        # (all nearly vertical ones) are added in local form, exactly: v at the slab's
        # left end is the edge's endpoint there. Longer edges go through difference arrays
        # in global form alpha + beta·u (well conditioned: their slope is moderate).
        single = last - first == 1
        v_left = np.where(start[:, 0] < end[:, 0], start[:, 1], end[:, 1])
        a_single = np.zeros(slabs)
        b_single = np.zeros(slabs)
        np.add.at(a_single, first[single], -sign[single] * v_left[single])
        np.add.at(b_single, first[single], -sign[single] * slope_v[single])
        multi = ~single
        alpha = -sign[multi] * (start[multi, 1] - slope_v[multi] * start[multi, 0])
        beta = -sign[multi] * slope_v[multi]
        d_alpha = np.zeros(slabs + 1)
        d_beta = np.zeros(slabs + 1)
        np.add.at(d_alpha, first[multi], alpha)
        np.add.at(d_alpha, last[multi], -alpha)
        np.add.at(d_beta, first[multi], beta)
        np.add.at(d_beta, last[multi], -beta)
        slab_alpha = np.cumsum(d_alpha)[:slabs]
        slab_beta = np.cumsum(d_beta)[:slabs]
        left = breaks[:-1]
        width = breaks[1:] - left
        # Local form per slab: w(u) = a + b (u − u_k); A adds a h + b h² / 2 over the slab.
        self._a = slab_alpha + slab_beta * left + a_single
        self._b = slab_beta + b_single
        slab_area = self._a * width + 0.5 * self._b * width**2
        self._breaks = breaks
        self._cumulative = np.concatenate([[0.0], np.cumsum(np.clip(slab_area, 0.0, None))])
        self.total_area = float(self._cumulative[-1])
        expected = float(geometry.area)
        if not abs(self.total_area - expected) <= 1e-9 * max(expected, 1e-300):
            raise NegotiationInputError(
                f"sweep profile area {self.total_area} differs from the polygon's {expected}; "
                "the polygon is probably invalid (self-intersecting), fix it with make_valid"
            )

    @property
    def u_min(self) -> float:
        """Smallest ``u`` of the geometry."""
        return float(self._breaks[0])

    @property
    def u_max(self) -> float:
        """Largest ``u`` of the geometry."""
        return float(self._breaks[-1])

    def to_sweep(self, xy: np.ndarray) -> np.ndarray:
        """Local ``(x, y)`` (shape ``(n, 2)``) to sweep ``(u, v)``."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        dx = xy[:, 0] - self.origin[0]
        dy = xy[:, 1] - self.origin[1]
        return np.column_stack([dx * self._cos + dy * self._sin, -dx * self._sin + dy * self._cos])

    def from_sweep(self, uv: np.ndarray) -> np.ndarray:
        """Sweep ``(u, v)`` back to local ``(x, y)``."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        x = uv[:, 0] * self._cos - uv[:, 1] * self._sin + self.origin[0]
        y = uv[:, 0] * self._sin + uv[:, 1] * self._cos + self.origin[1]
        return np.column_stack([x, y])

    def area_below(self, u: np.ndarray) -> np.ndarray:
        """``A(u)``: area of the geometry with sweep coordinate ≤ ``u``."""
        u = np.minimum(np.maximum(np.asarray(u, dtype=float), self._breaks[0]), self._breaks[-1])
        k = np.searchsorted(self._breaks, u, side="right") - 1
        k = np.minimum(np.maximum(k, 0), self._a.size - 1)
        h = u - self._breaks[k]
        return self._cumulative[k] + self._a[k] * h + 0.5 * self._b[k] * h * h

    def fraction_at_u(self, u: np.ndarray) -> np.ndarray:
        """``A(u) / A_total``."""
        return self.area_below(u) / self.total_area

    def u_at_fraction(self, fraction: np.ndarray | Iterable[float]) -> np.ndarray:
        """The cut ``u`` with ``A(u) = fraction · A_total`` (fractions clipped to [0, 1])."""
        # np.minimum/np.maximum, not np.clip: this runs for every scored candidate and
        # np.clip's dispatch costs more than the arithmetic on a few numbers.
        f = np.minimum(np.maximum(np.asarray(fraction, dtype=float), 0.0), 1.0)
        area = f * self.total_area
        k = np.searchsorted(self._cumulative, area, side="right") - 1
        k = np.minimum(np.maximum(k, 0), self._a.size - 1)
        c = area - self._cumulative[k]
        a, b = self._a[k], self._b[k]
        root = np.sqrt(np.maximum(a * a + 2.0 * b * c, 0.0))
        denominator = a + root
        # Stable root of b h²/2 + a h − c = 0; a zero-width slab contributes h = 0.
        safe = np.where(denominator > 0.0, denominator, 1.0)
        h = np.where(denominator > 0.0, 2.0 * c / safe, 0.0)
        width = self._breaks[k + 1] - self._breaks[k]
        return self._breaks[k] + np.minimum(np.maximum(h, 0.0), width)


def long_axis_angle(geometry: Polygon | MultiPolygon) -> float:
    """Direction (radians) of the long side of the minimum rotated rectangle."""
    rectangle = shapely.minimum_rotated_rectangle(geometry)
    # A geometry with an area (area.py: validate_area) has a polygon as its rectangle.
    assert isinstance(rectangle, Polygon), f"{type(rectangle).__name__} has no long side"
    coords = np.asarray(rectangle.exterior.coords, dtype=float)
    sides = np.diff(coords[:3], axis=0)
    longest = sides[np.argmax(np.hypot(sides[:, 0], sides[:, 1]))]
    return float(np.arctan2(longest[1], longest[0]))
