"""Spacing stage: how far apart the passes are, from a swath width or from a camera.

Two interchangeable inputs resolve to one :class:`ResolvedSpacing`:

* :class:`SwathSpacing`: a sensor swath in metres (sprayer, lidar, a known footprint),
  with an optional side ``overlap`` fraction: passes ``swath × (1 − overlap)`` apart, so
  that a vehicle a few metres off its line still leaves no gap.
* :class:`CameraSpacing`: a camera and the overlaps a photogrammetry survey wants,
  computed as QGroundControl's camera calculator does (``CameraCalc``): ground sample
  distance ``gsd = altitude × sensor_width / (image_width × focal_length)``, image
  footprint on the ground ``image_px × gsd``, transect spacing
  ``footprint_side × (1 − side_overlap)``, trigger distance
  ``footprint_front × (1 − front_overlap)``. In landscape orientation (the default) the
  image's width lies across the flight direction.

Example (a 13.2 × 8.8 mm, 8.8 mm lens, 5472 × 3648 px camera at 100 m, 70 %/80 %):
    >>> camera = CameraSpacing(sensor_width_mm=13.2, sensor_height_mm=8.8, focal_length_mm=8.8,
    ...                        image_width_px=5472, image_height_px=3648,
    ...                        side_overlap=0.7, front_overlap=0.8)
    >>> resolved = camera.resolve(altitude_m=100.0)
    >>> round(resolved.gsd_m_px * 100, 3), round(resolved.swath_width_m, 2)
    (2.741, 45.0)
    >>> round(resolved.trigger_distance_m, 2)
    20.0
    >>> SwathSpacing(10.0).resolve(altitude_m=40.0).swath_width_m
    10.0
    >>> SwathSpacing(40.0, overlap=0.25).resolve(altitude_m=40.0).swath_width_m
    30.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from missions.coverage.errors import PlanningInputError


def _require_positive(name: str, value: float, unit: str) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
        raise PlanningInputError(f"{name} must be a positive number of {unit}, got {value!r}")


def _require_overlap(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and 0.0 <= value < 1.0):
        raise PlanningInputError(
            f"{name} must be a fraction in [0, 1) (0.7 for 70 %), got {value!r}"
        )


@dataclass(frozen=True)
class ResolvedSpacing:
    """What the later stages need: transect spacing, footprint, camera trigger distance.

    ``swath_width_m`` is the distance between adjacent passes and the width counted as
    covered on each side of the path (half of it each side); with a camera it is the
    footprint after side overlap, so "covered" means covered *with* the requested overlap.
    """

    swath_width_m: float
    trigger_distance_m: float | None = None
    gsd_m_px: float | None = None
    footprint_side_m: float | None = None
    footprint_front_m: float | None = None


@runtime_checkable
class Spacing(Protocol):
    """A spacing input: resolves to a :class:`ResolvedSpacing` at a flight altitude."""

    def resolve(self, altitude_m: float) -> ResolvedSpacing: ...


@dataclass(frozen=True)
class SwathSpacing:
    """A swath of fixed width in metres, optionally with a camera trigger distance and a
    side overlap fraction in [0, 1) (the resolved spacing is ``swath × (1 − overlap)``)."""

    swath_width_m: float
    trigger_distance_m: float | None = None
    overlap: float = 0.0

    def __post_init__(self) -> None:
        _require_positive("swath width", self.swath_width_m, "metres")
        if self.trigger_distance_m is not None:
            _require_positive("trigger distance", self.trigger_distance_m, "metres")
        _require_overlap("side overlap", self.overlap)

    def resolve(self, altitude_m: float) -> ResolvedSpacing:
        return ResolvedSpacing(self.swath_width_m * (1.0 - self.overlap), self.trigger_distance_m,
                               footprint_side_m=self.swath_width_m if self.overlap else None)


@dataclass(frozen=True)
class CameraSpacing:
    """A nadir camera and the side/front overlaps (fractions in [0, 1))."""

    sensor_width_mm: float
    sensor_height_mm: float
    focal_length_mm: float
    image_width_px: int
    image_height_px: int
    side_overlap: float = 0.7
    front_overlap: float = 0.8
    landscape: bool = True

    def __post_init__(self) -> None:
        _require_positive("sensor width", self.sensor_width_mm, "millimetres")
        _require_positive("sensor height", self.sensor_height_mm, "millimetres")
        _require_positive("focal length", self.focal_length_mm, "millimetres")
        _require_positive("image width", self.image_width_px, "pixels")
        _require_positive("image height", self.image_height_px, "pixels")
        _require_overlap("side overlap", self.side_overlap)
        _require_overlap("front overlap", self.front_overlap)

    def gsd_m_px(self, altitude_m: float) -> float:
        """Ground sample distance (metres per pixel) at ``altitude_m`` above the ground."""
        _require_positive("altitude", altitude_m, "metres")
        # Square pixels are assumed, as QGroundControl does: width alone sets the GSD.
        return altitude_m * self.sensor_width_mm / (self.image_width_px * self.focal_length_mm)

    def resolve(self, altitude_m: float) -> ResolvedSpacing:
        gsd = self.gsd_m_px(altitude_m)
        across_px, along_px = (
            (self.image_width_px, self.image_height_px)
            if self.landscape
            else (self.image_height_px, self.image_width_px)
        )
        footprint_side_m = across_px * gsd
        footprint_front_m = along_px * gsd
        return ResolvedSpacing(
            swath_width_m=footprint_side_m * (1.0 - self.side_overlap),
            trigger_distance_m=footprint_front_m * (1.0 - self.front_overlap),
            gsd_m_px=gsd,
            footprint_side_m=footprint_side_m,
            footprint_front_m=footprint_front_m,
        )
