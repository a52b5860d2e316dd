"""The lawnmower pipeline: from a sub-area in local metres to a flyable survey mission.

Stages, each an interface with interchangeable algorithms (after Fields2Cover):
:mod:`.spacing` (swath or camera), :mod:`.decomposition` (boustrophedon cells),
:mod:`.swaths` (passes and sweep angle), :mod:`.route` with :mod:`.cell_paths`,
:mod:`.visibility` and :mod:`.ordering` (pass pattern, cell order, transits around
holes), :mod:`.turns` (point turns or Dubins), :mod:`.estimates`, :mod:`.build`
(mission items). :func:`plan_survey` runs them all.

Example:
    >>> from shapely.geometry import box
    >>> survey = plan_survey(box(0, 0, 200, 120), SwathSpacing(10.0), start_m=(0.0, 0.0),
    ...                      altitude_m=40.0, speed_m_s=8.0)
    >>> survey.estimates.passes, survey.estimates.covered_fraction
    (12, 1.0)
"""

from missions.coverage.build import DEFAULT_GLIDE_RATIO, MissionEnd
from missions.coverage.decomposition import BoustrophedonDecomposition, NoDecomposition
from missions.coverage.errors import (
    PlanningInputError,
    SwathWiderThanAreaError,
    UncoverableAreaError,
)
from missions.coverage.estimates import SurveyEstimates
from missions.coverage.geometry import polygons_of
from missions.coverage.pipeline import (
    COVERED_FLOOR,
    narrowest_width_m,
    pass_spacing_m,
    plan_survey,
    turn_space_m,
)
from missions.coverage.spacing import CameraSpacing, ResolvedSpacing, SwathSpacing
from missions.coverage.turns import DubinsTurns, PointTurns
from missions.coverage.visibility import GeodesicDistances
from missions.coverage.wing_paths import lane_changes_m, run_ins_m
from missions.errors import MissionTooLongError

__all__ = [
    "GeodesicDistances",
    "DEFAULT_GLIDE_RATIO",
    "BoustrophedonDecomposition",
    "CameraSpacing",
    "COVERED_FLOOR",
    "DubinsTurns",
    "MissionEnd",
    "MissionTooLongError",
    "NoDecomposition",
    "PlanningInputError",
    "PointTurns",
    "ResolvedSpacing",
    "SurveyEstimates",
    "SwathSpacing",
    "SwathWiderThanAreaError",
    "UncoverableAreaError",
    "lane_changes_m",
    "narrowest_width_m",
    "pass_spacing_m",
    "plan_survey",
    "turn_space_m",
    "polygons_of",
    "run_ins_m",
]
