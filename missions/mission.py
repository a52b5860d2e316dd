"""The result of planning one vehicle's survey: mission items, local path and estimates.

:func:`missions.coverage.plan_survey` returns a :class:`SurveyMission`. Without a
geodetic frame it holds the local-metre path and estimates only (``items`` is empty and
``home`` is None); with one it also holds the MAVLink mission items, ready for the
mission-transfer code and the file writers (which take ``items`` and ``home``).

Example:
    >>> from shapely.geometry import box
    >>> from missions.coverage import SwathSpacing, plan_survey
    >>> survey = plan_survey(box(0, 0, 200, 120), SwathSpacing(10.0), start_m=(0.0, 0.0),
    ...                      altitude_m=40.0, speed_m_s=8.0)
    >>> survey.estimates.passes, len(survey.passes_m), survey.items
    (12, 12, ())
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    # Annotations only: missions.coverage imports this module, not the other way round.
    import numpy as np
    from shapely.geometry import Polygon

    from missions.coverage.cell_paths import LegKind, PointRole
    from missions.coverage.estimates import SurveyEstimates
    from missions.coverage.spacing import ResolvedSpacing
    from missions.geodesy import GeoPoint
    from missions.items import MissionItem


@dataclass(frozen=True)
class SurveyMission:
    """One vehicle's survey.

    * ``items``: the mission, seq 0..n-1 contiguous (no home item: ArduPilot's seq-0
      home slot is the uploader's business), empty without a frame;
    * ``home``: the start as a geodetic point (takeoff and return), None without a frame;
    * ``waypoints_m``: the local path ``(n, 2)`` from the start back to the start, with
      ``roles`` per point and ``leg_kinds`` per straight leg;
    * ``passes_m``: each pass as ``((x0, y0), (x1, y1))`` in flying order;
    * ``cells_m`` and ``sweep_angles_deg``: the decomposition and each cell's sweep angle
      (degrees counter-clockwise from east), in flying order;
    * ``spacing``: swath, trigger distance and camera figures; ``estimates``: the figures.
    """

    items: tuple[MissionItem, ...]
    home: GeoPoint | None
    waypoints_m: np.ndarray
    roles: tuple[PointRole, ...]
    leg_kinds: tuple[LegKind, ...]
    passes_m: tuple[tuple[tuple[float, float], tuple[float, float]], ...]
    cells_m: tuple[Polygon, ...]
    sweep_angles_deg: tuple[float, ...]
    spacing: ResolvedSpacing
    estimates: SurveyEstimates
    altitude_m: float
    speed_m_s: float
    end_item_count: int = 1
    """How many of the last ``items`` are the end sequence (RTL, LAND, LOITER, or a fixed
    wing's approach waypoint and NAV_LAND with an optional DO_LAND_START): a takeover
    that splices missions cuts them off the old mission here."""

    @property
    def trigger_distance_m(self) -> float | None:
        return self.spacing.trigger_distance_m

    @property
    def swath_width_m(self) -> float:
        return self.spacing.swath_width_m
