"""The paper's experiments (SPEC §4, Table I and Fig. 6), as deterministic functions.

Each returns a plain dict for ``tools/paper_table.py`` / ``tools/paper_fig6.py``; nothing
here prints. Areas are polygons in local metres whose size equals the paper's dim(T)
read as km² (0.67 and 0.74), concave and with a hole; ``dim_T`` and ``G`` are reported
in km². The seed drives the offer search and jitters the vehicles' start positions by
up to 40 m, so ten seeds are ten different runs of the same scenario.

    >>> row = area_survey_experiment(3, seed=0)
    >>> row["outcome"], round(row["dim_T"], 6), row["G"] >= 0.99 * row["dim_T"]
    ('agreed', 0.74, True)
"""

from __future__ import annotations

import numpy as np
from shapely import affinity
from shapely.geometry import Polygon, box

from negotiation.area_negotiation import AreaAgentSpec, AreaAgreement, negotiate_area
from negotiation.equilibrium import rubinstein_starter_share
from negotiation.events import StepSummary
from negotiation.settings import NegotiationSettings

#: Table I of the paper (means of 10 runs, 2009 hardware, Webots), SPEC §4.
PAPER_TABLE: dict[str, dict[str, float]] = {
    "No fly zone": {"agents": 2, "steps": 28, "time_s": 1.82, "dim_T": 0.67, "G": 0.66},
    "Area Survey-3": {"agents": 3, "steps": 58, "time_s": 2.72, "dim_T": 0.74, "G": 0.73},
    "Area Survey-4": {"agents": 4, "steps": 65, "time_s": 3.53, "dim_T": 0.74, "G": 0.72},
    "Comm relay": {"agents": 5, "steps": 9, "time_s": 0.36, "dim_T": 0.90, "G": 1.02},
}

#: Fig. 6: starter and responder discount factors, both claiming 1 first.
FIG6_DISCOUNTS = (0.945, 0.955)

# Same vehicle for every agent: the paper's experiments compare negotiation, not fleets.
_SPEED_M_S, _ENDURANCE_S, _SWATH_M = 12.0, 3600.0, 40.0
_M2_PER_KM2 = 1e6


def survey_polygon(area_km2: float) -> Polygon:
    """The test area: an L-shaped block with a notch and a courtyard hole, scaled so its
    area is exactly ``area_km2`` km² (origin at its lower-left corner, metres)."""
    exterior = [(0, 0), (1400, 0), (1400, 650), (1000, 650), (1000, 300), (750, 300),
                (750, 900), (0, 900)]
    hole = [(200, 250), (450, 250), (450, 550), (200, 550)]
    base = Polygon(exterior, [hole])
    factor = float(np.sqrt(area_km2 * _M2_PER_KM2 / base.area))
    return affinity.scale(base, factor, factor, origin=(0, 0))


def _jitter(rng: np.random.Generator, point: tuple[float, float]) -> tuple[float, float]:
    dx, dy = rng.uniform(-40.0, 40.0, 2)
    return (point[0] + float(dx), point[1] + float(dy))


def _summary(result: AreaAgreement, started: float | None = None) -> dict:
    return {
        "outcome": result.outcome.value,
        "steps": result.steps,
        "time_s": result.wall_time_s,
        "dim_T": result.dim_total_m2 / _M2_PER_KM2,
        "G": result.global_coverage_m2 / _M2_PER_KM2,
        "G_repaired": result.global_coverage_repaired_m2 / _M2_PER_KM2,
        "shares": dict(result.shares),
        "predicted_shares": dict(result.predicted_shares),
    }


def no_fly_zone_experiment(seed: int) -> dict:
    """Table I "No fly zone": an aerial vehicle (starter, δ = 0.945) privately refuses
    any strip including a block of buildings; a ground vehicle (δ = 0.955) does not.

    Besides the Table I figures the dict has ``zone_kept_out``: True when the aerial
    vehicle's agreed claim and repaired sub-area miss the zone.
    """
    rng = np.random.default_rng(seed)
    area = survey_polygon(PAPER_TABLE["No fly zone"]["dim_T"])
    minx, miny, maxx, maxy = area.bounds
    width, height = maxx - minx, maxy - miny
    # The buildings sit on the aerial vehicle's own side, so the split it would like
    # best ([0, its share] from the west edge) is exactly what it must refuse.
    buildings = box(minx + 0.25 * width, miny + 0.05 * height,
                    minx + 0.33 * width, miny + 0.30 * height)
    uav = AreaAgentSpec(
        "uav", _jitter(rng, (minx, miny + 0.2 * height)),
        _SPEED_M_S, _ENDURANCE_S, _SWATH_M, discount_factor=0.945,
        forbidden_zones=(buildings,),
    )
    rover = AreaAgentSpec(
        "rover", _jitter(rng, (maxx, miny)), _SPEED_M_S, _ENDURANCE_S, _SWATH_M,
        discount_factor=0.955,
    )
    result = negotiate_area(area, [uav, rover], NegotiationSettings(seed=seed))
    row = _summary(result)
    claim = result.task.claim_geometry(np.array(result.claims["uav"]))
    row["zone_kept_out"] = bool(
        claim.intersection(buildings).area <= 1e-9 * area.area
        and result.sub_areas["uav"].intersection(buildings).area <= 1e-9 * area.area
    )
    return row


def area_survey_experiment(agent_count: int, seed: int) -> dict:
    """Table I "Area Survey-3/-4": ``agent_count`` vehicles around the area.

    Discount factors are spread by 0.004 around ``N^(−N/S)``, ``S`` the paper's step
    count for the row (58 and 65: 0.945 for 3, 0.918 for 4 vehicles): the patience at
    which a claim of 1 discounts to the equal share ``1/N`` in ``S/N`` own turns, the
    paper's pace."""
    rng = np.random.default_rng(seed)
    area = survey_polygon(PAPER_TABLE["Area Survey-3"]["dim_T"])
    paper_steps = PAPER_TABLE[f"Area Survey-{agent_count}"]["steps"]
    base = agent_count ** (-agent_count / paper_steps)
    minx, miny, maxx, maxy = area.bounds
    corners = [(minx, miny), (maxx, maxy), (maxx, miny), (minx, maxy),
               ((minx + maxx) / 2, miny), ((minx + maxx) / 2, maxy)]
    agents = [
        AreaAgentSpec(
            f"vehicle-{k + 1}", _jitter(rng, corners[k % len(corners)]), _SPEED_M_S,
            _ENDURANCE_S, _SWATH_M,
            discount_factor=base + 0.004 * (k - (agent_count - 1) / 2),
        )
        for k in range(agent_count)
    ]
    return _summary(negotiate_area(area, agents, NegotiationSettings(seed=seed)))


def fig6_experiment(seed: int) -> dict:
    """Fig. 6: two agents (δ_s = 0.945, δ_r = 0.955) split the survey area; the share
    series of both agents and G per step beside the Rubinstein prediction."""
    rng = np.random.default_rng(seed)
    area = survey_polygon(PAPER_TABLE["Area Survey-3"]["dim_T"])
    minx, miny, maxx, maxy = area.bounds
    starter_delta, responder_delta = FIG6_DISCOUNTS
    agents = [
        AreaAgentSpec("starter", _jitter(rng, (minx, miny)), _SPEED_M_S, _ENDURANCE_S,
                      _SWATH_M, discount_factor=starter_delta),
        AreaAgentSpec("responder", _jitter(rng, (maxx, maxy)), _SPEED_M_S, _ENDURANCE_S,
                      _SWATH_M, discount_factor=responder_delta),
    ]
    result = negotiate_area(area, agents, NegotiationSettings(seed=seed))
    series = []
    for event in result.events:
        if isinstance(event, StepSummary):
            shares = dict(event.shares)
            series.append({
                "step": event.step,
                "share_starter": shares.get(1, 0.0),
                "share_responder": shares.get(2, 0.0),
                "G_over_dim_T": event.global_coverage / event.dim_total,
            })
    return {
        "outcome": result.outcome.value,
        "steps": result.steps,
        "time_s": result.wall_time_s,
        "final_share_starter": result.shares["starter"],
        "final_share_responder": result.shares["responder"],
        "predicted_share_starter": rubinstein_starter_share(starter_delta, responder_delta),
        "min_G_over_dim_T": min(point["G_over_dim_T"] for point in series),
        "series": series,
    }
