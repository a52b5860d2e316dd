"""Area survey: divide a polygon (local metres; concave, holed, several parts) into strips.

Claim parameterisation, and why. A claim is an interval ``x = (f_lo, f_hi)`` of the
*area-fraction coordinate* along one sweep axis: ``f(u) = A(u) / A_total``, where ``A(u)``
is the exact area of the polygon on the low side of the cut line at ``u``
(:class:`negotiation.tasks.sweep.SweepProfile`). The subtask is the part of the polygon
between the two cut lines. This choice

* tiles *any* polygon: consecutive intervals ``[0, f_1], [f_1, f_2], …, [f_{R−1}, 1]`` are
  an exact partition however concave or holed the area is (a strip may have several
  pieces; it is still exactly the polygon between two lines);
* makes every set measure exact and nearly free: ``dim`` is ``(f_hi − f_lo) · A``, ``∩``,
  ``∪``, ``\\`` are interval operations, all vectorised over the λ candidates with no
  geometry call during the negotiation;
* keeps each claim one-dimensional in size, like Rubinstein's good, so a counteroffer of
  exactly ``δ`` times the previous size is a projection, and offer sizes reveal the
  discount factor cleanly;
* yields strip-shaped sub-areas, which lawnmower patterns cover well. The sweep axis is
  the long side of the polygon's minimum rotated rectangle, so strips are cut across
  the long side and stay compact for small teams.

Geometry is only built at the end: :meth:`AreaSurveyTask.claim_geometry` and
:meth:`AreaSurveyTask.partition_geometries` turn fractions into shapely geometries in
local metres (neighbouring strips share their cut line exactly).

    >>> from shapely.geometry import box
    >>> task = AreaSurveyTask(box(0, 0, 400, 100))
    >>> task.dims(np.array([[0.0, 0.25]])).round(6).tolist()
    [10000.0]
    >>> round(task.claim_geometry(np.array([0.0, 0.25])).area, 6)
    10000.0
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely import wkb
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from negotiation.errors import NegotiationInputError
from negotiation.task import Task, as_claims
from negotiation.tasks.intervals import FractionIntervals, merge_intervals
from negotiation.tasks.sweep import SweepProfile, long_axis_angle

AreaGeometry = Polygon | MultiPolygon


def _rows(claims: np.ndarray) -> np.ndarray:
    """Claims as ``(n, 2)`` rows, trusted canonical (see Task: measure methods may)."""
    c = np.asarray(claims, dtype=float)
    return c.reshape(1, 2) if c.ndim == 1 else c


def validate_area(area: object, what: str = "survey area") -> AreaGeometry:
    """``area`` if it is a non-empty, valid, positive-area Polygon/MultiPolygon; else a
    NegotiationInputError saying what is wrong and how to fix it."""
    if not isinstance(area, Polygon | MultiPolygon):
        raise NegotiationInputError(
            f"the {what} must be a shapely Polygon or MultiPolygon in local metres, got "
            f"{type(area).__name__}"
        )
    if area.is_empty:
        raise NegotiationInputError(f"the {what} is empty; give a polygon with an area")
    coords = shapely.get_coordinates(area)
    if not np.all(np.isfinite(coords)):
        raise NegotiationInputError(f"the {what} has non-finite coordinates")
    if not area.is_valid:
        reason = shapely.is_valid_reason(area)
        raise NegotiationInputError(
            f"the {what} is not a valid polygon ({reason}); repair it, e.g. with "
            "shapely.make_valid, or fix the ring order"
        )
    if not area.area > 0.0:
        raise NegotiationInputError(f"the {what} has zero area; give a polygon with an area")
    return area


class AreaSurveyTask(Task):
    """The public area task. ``sweep_angle_rad`` overrides the long-axis sweep direction."""

    kind = "area"
    param_count = 2

    def __init__(self, area: AreaGeometry, sweep_angle_rad: float | None = None) -> None:
        self.area = validate_area(area)
        if sweep_angle_rad is None:
            sweep_angle_rad = long_axis_angle(self.area)
        if not np.isfinite(sweep_angle_rad):
            raise NegotiationInputError(f"sweep angle {sweep_angle_rad} rad is not finite")
        self.profile = SweepProfile(self.area, float(sweep_angle_rad))
        self._dim_total = self.profile.total_area
        self._extent_m = self.profile.u_max - self.profile.u_min
        v = self.profile.to_sweep(shapely.get_coordinates(self.area))[:, 1]
        self._v_range = (float(v.min()), float(v.max()))
        self._lower = np.zeros(2)
        self._upper = np.ones(2)
        # Pure caches (same answer with or without them): see _merged / _position_u.
        self._merged_key: bytes | None = None
        self._merged_value = np.empty((0, 2))
        self._position_cache: dict[tuple[float, float], float] = {}

    # --- parameter space ----------------------------------------------------------------
    def param_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self._lower, self._upper

    def canonical(self, claims: np.ndarray) -> np.ndarray:
        """Clip to [0, 1] and order each interval's ends."""
        c = as_claims(claims, 2)
        # Plain ufuncs: this runs on every candidate of every search generation.
        c = np.minimum(np.maximum(c, 0.0), 1.0)
        c.sort(axis=1)
        return c

    def _merged(self, others: np.ndarray) -> np.ndarray:
        """Union of the others' claims; memoised for the last ``others`` seen, because a
        search scores every generation against the same others."""
        key = np.ascontiguousarray(others, dtype=float).tobytes()
        if self._merged_key != key:
            self._merged_key = key
            self._merged_value = merge_intervals(self.canonical(others))
        return self._merged_value

    def _position_u(self, position_m: Sequence[float]) -> float:
        key = (float(position_m[0]), float(position_m[1]))
        if key not in self._position_cache:
            uv = self.profile.to_sweep(np.asarray(key, dtype=float)[None, :])
            self._position_cache[key] = float(uv[0, 0])
        return self._position_cache[key]

    def whole_claim(self) -> np.ndarray:
        return np.array([0.0, 1.0])

    @property
    def dim_total(self) -> float:
        """Area of the polygon in m²."""
        return self._dim_total

    @property
    def distance_scale_m(self) -> float:
        """The polygon's extent along the sweep axis."""
        return self._extent_m

    # --- measures -----------------------------------------------------------------------
    def dims(self, claims: np.ndarray) -> np.ndarray:
        c = _rows(claims)
        return (c[:, 1] - c[:, 0]) * self._dim_total

    def overlaps(self, claims: np.ndarray, others: np.ndarray) -> np.ndarray:
        c = _rows(claims)
        o = _rows(others) if len(others) else np.empty((0, 2))
        lo = np.maximum(c[:, None, 0], o[None, :, 0])
        hi = np.minimum(c[:, None, 1], o[None, :, 1])
        return np.maximum(hi - lo, 0.0) * self._dim_total

    def covered_by(self, claims: np.ndarray, others: np.ndarray) -> np.ndarray:
        """Exact ``dim(S ∩ ∪ others)``: the others' intervals are merged first."""
        c = _rows(claims)
        if len(others) == 0:
            return np.zeros(c.shape[0])
        merged = self._merged(others)
        lo = np.maximum(c[:, None, 0], merged[None, :, 0])
        hi = np.minimum(c[:, None, 1], merged[None, :, 1])
        return np.maximum(hi - lo, 0.0).sum(axis=1) * self._dim_total

    def start_distances_m(self, claims: np.ndarray, position_m: Sequence[float]) -> np.ndarray:
        """Distance along the sweep axis from the position to the strip's middle.

        The middle, not the nearer edge: with the nearer edge every placement covering
        the agent's position costs the same, and the plateau lets the search park a claim
        anywhere on it, leaving uncovered slivers at the area's ends. The middle is
        strictly increasing in the displacement, so ties resolve toward the agent. The
        across-axis offset is the same for every strip of a convex area and nearly so
        otherwise; it is left out to keep the term vectorised without geometry.
        """
        c = _rows(claims)
        u = self.profile.u_at_fraction(c.reshape(-1)).reshape(-1, 2)
        return np.abs(0.5 * (u[:, 0] + u[:, 1]) - self._position_u(position_m))

    def uncovered(self, claims: np.ndarray) -> float:
        merged = merge_intervals(self.canonical(claims))
        covered = float(np.sum(merged[:, 1] - merged[:, 0]))
        return max(0.0, 1.0 - covered) * self._dim_total

    # --- search hooks -------------------------------------------------------------------
    def limit_dim(self, claims: np.ndarray, max_dim: float) -> np.ndarray:
        """Shrink intervals longer than ``max_dim`` about their centre (kept inside [0, 1])."""
        c = self.canonical(claims)
        length = max(0.0, min(1.0, max_dim / self._dim_total))
        too_long = (c[:, 1] - c[:, 0]) > length
        centre = np.clip(c[:, 0] + c[:, 1], length, 2.0 - length) * 0.5
        out = c.copy()
        out[too_long, 0] = centre[too_long] - 0.5 * length
        out[too_long, 1] = centre[too_long] + 0.5 * length
        return np.clip(out, 0.0, 1.0)

    def suggestions(
        self,
        others: np.ndarray,
        max_dim: float | None,
        position_m: Sequence[float] | None,
    ) -> np.ndarray:
        """Candidates placed against the free gaps left by the others' claims.

        Without a size limit: every free gap whole (the exact best shares). With one: an
        interval of that length flush with either end of every gap (and with either end
        of [0, 1]), and one centred on the agent's own position.
        """
        gaps = self.free_gaps(others)
        if max_dim is None:
            return gaps
        length = max(0.0, min(1.0, max_dim / self._dim_total))
        starts = [gaps[:, 0], gaps[:, 1] - length, np.array([0.0, 1.0 - length])]
        if position_m is not None:
            p = self.profile.fraction_at_u(
                self.profile.to_sweep(np.asarray(position_m, dtype=float)[None, :2])[:, 0]
            )
            starts.append(p - 0.5 * length)
        lo = np.clip(np.concatenate(starts), 0.0, 1.0 - length)
        return np.column_stack([lo, lo + length])

    def place_within(
        self,
        region: np.ndarray,
        max_dim: float,
        others: np.ndarray,
        position_m: Sequence[float] | None,
    ) -> np.ndarray:
        """Flush with one end of the free ``region``, leaving the rest where it is needed.

        At an end of [0, 1] the leftover would be a dead end, so the claim takes that end.
        Otherwise the leftover goes to the side whose claims are most crowded (their total
        size minus the room on that side, public information), where a neighbour still
        overlaps someone and can grow into it; ties go to the agent's own side.
        """
        lo, hi = self.canonical(region)[0]
        length = min(hi - lo, max(0.0, max_dim / self._dim_total))
        flush_low, flush_high = np.array([lo, lo + length]), np.array([hi - length, hi])
        if lo <= 0.0:
            return flush_low
        if hi >= 1.0:
            return flush_high
        o = self.canonical(others) if len(others) else np.empty((0, 2))
        middle = 0.5 * (o[:, 0] + o[:, 1])
        size = o[:, 1] - o[:, 0]
        crowd_low = size[middle < lo].sum() - lo
        crowd_high = size[middle > hi].sum() - (1.0 - hi)
        if abs(crowd_low - crowd_high) > 1e-9:
            return flush_high if crowd_low > crowd_high else flush_low
        if position_m is not None:
            p = float(self.profile.to_sweep(np.asarray(position_m, dtype=float)[None, :2])[0, 0])
            u_lo, u_hi = self.profile.u_at_fraction(np.array([lo, hi]))
            if abs(p - u_hi) < abs(p - u_lo):
                return flush_high
        return flush_low

    def free_gaps(self, others: np.ndarray) -> np.ndarray:
        """The parts of [0, 1] no other claim covers, as ``(g, 2)`` intervals."""
        if len(others) == 0:
            return np.array([[0.0, 1.0]])
        merged = self._merged(others)
        edges = np.concatenate([[0.0], merged.reshape(-1), [1.0]]).reshape(-1, 2)
        return edges[edges[:, 1] - edges[:, 0] > 0.0]

    # --- geometry (after the negotiation) -----------------------------------------------
    def subtask(self, claim: np.ndarray) -> FractionIntervals:
        """The claim as an exact interval set (``∩ ∪ \\`` and ``dim`` in m²)."""
        c = self.canonical(claim)[0]
        return FractionIntervals(np.array([c]), self._dim_total)

    def fraction_spans(self, geometry: BaseGeometry) -> np.ndarray:
        """Fraction intervals of the sweep-axis projections of ``geometry ∩ T``, one per part.

        A strip ``[f_lo, f_hi]`` has a positive-area intersection with the geometry exactly
        when it overlaps one of these intervals with positive length.
        """
        inside = shapely.intersection(self.area, geometry)
        parts = [g for g in shapely.get_parts(inside) if g.area > 0.0]
        spans = []
        for part in parts:
            u = self.profile.to_sweep(shapely.get_coordinates(part))[:, 0]
            spans.append(self.profile.fraction_at_u(np.array([u.min(), u.max()])))
        if not spans:
            return np.empty((0, 2))
        return merge_intervals(np.array(spans))

    def _cut_segment(self, u: float, margin: float) -> np.ndarray:
        """The two ends (local x, y) of the cut line at ``u``, beyond the polygon."""
        low, high = self._v_range
        return self.profile.from_sweep(np.array([[u, low - margin], [u, high + margin]]))

    def _strip(self, cut_low: np.ndarray, cut_high: np.ndarray) -> AreaGeometry:
        ring = np.vstack([cut_low[0], cut_high[0], cut_high[1], cut_low[1]])
        piece = shapely.intersection(self.area, Polygon(ring))
        polygons = [g for g in shapely.get_parts(piece) if isinstance(g, Polygon) and g.area > 0]
        if not polygons:
            return Polygon()
        return polygons[0] if len(polygons) == 1 else MultiPolygon(polygons)

    def claim_geometry(self, claim: np.ndarray) -> AreaGeometry:
        """The polygon part between the claim's two cut lines, in local metres."""
        c = self.canonical(claim)[0]
        if c[1] <= c[0]:
            return Polygon()
        return self.partition_geometries(np.array([c]))[0]

    def partition_geometries(self, intervals: np.ndarray) -> list[AreaGeometry]:
        """Geometry of each ``[f_lo, f_hi]`` row; rows sharing an end share the exact cut.

        Fraction 0 and 1 are cut beyond the polygon, so the union of a tiling of [0, 1]
        is the polygon itself.
        """
        c = self.canonical(intervals)
        margin = 0.01 * self._extent_m + 1.0
        cuts: dict[float, np.ndarray] = {}

        def cut(fraction: float) -> np.ndarray:
            if fraction not in cuts:
                if fraction <= 0.0:
                    u = self.profile.u_min - margin
                elif fraction >= 1.0:
                    u = self.profile.u_max + margin
                else:
                    u = float(self.profile.u_at_fraction(np.array([fraction]))[0])
                cuts[fraction] = self._cut_segment(u, margin)
            return cuts[fraction]

        return [
            Polygon() if hi <= lo else self._strip(cut(float(lo)), cut(float(hi)))
            for lo, hi in c
        ]

    # --- identity -----------------------------------------------------------------------
    def public_description(self) -> bytes:
        angle = np.float64(self.profile.angle_rad).tobytes()
        return wkb.dumps(shapely.normalize(self.area), hex=False) + angle
