"""The public entry point for the fleet layer: negotiate how to split a survey area.

    >>> from shapely.geometry import box
    >>> area = box(0, 0, 1200, 400)
    >>> agents = [
    ...     AreaAgentSpec("fast", (0, 200), speed_m_s=12, endurance_s=1800, swath_m=40),
    ...     AreaAgentSpec("slow", (1200, 200), speed_m_s=6, endurance_s=1800, swath_m=40),
    ... ]
    >>> result = negotiate_area(area, agents)
    >>> result.outcome.value, round(result.shares["fast"], 2), round(result.shares["slow"], 2)
    ('agreed', 0.67, 0.33)
    >>> abs(sum(g.area for g in result.sub_areas.values()) - area.area) < 1e-6 * area.area
    True

Each :class:`AreaAgentSpec` is private to its vehicle in a real deployment (position,
forbidden zones, discount factor); ``negotiate_area`` runs all agents in one process.
For on-board use build one agent with :func:`build_area_agent` and feed it messages.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import MultiPolygon, Polygon

from negotiation.agent import NegotiationAgent, check_discount_factor
from negotiation.capabilities import capability_shares, flight_capacity_m2
from negotiation.equilibrium import discount_factors_for_shares, equilibrium_shares
from negotiation.errors import NegotiationInputError
from negotiation.events import NegotiationEvent, Observer, Outcome
from negotiation.partition import repair_intervals
from negotiation.runner import run_negotiation
from negotiation.settings import NegotiationSettings
from negotiation.tasks.area import AreaGeometry, AreaSurveyTask
from negotiation.tasks.area_constraints import FlightCapacity, ForbiddenZone
from negotiation.valuation import Valuation, ValuationWeights


@dataclass(frozen=True)
class AreaAgentSpec:
    """One vehicle taking part in an area negotiation (local metres, SI units).

    ``discount_factor`` in (0, 1] is its private patience; ``None`` derives it from the
    team's capabilities (see :mod:`negotiation.capabilities`). ``forbidden_zones`` are
    private no-fly polygons: the vehicle refuses any strip that includes part of one,
    and no message ever carries them.
    """

    name: str
    position_m: tuple[float, float]
    speed_m_s: float
    endurance_s: float
    swath_m: float
    discount_factor: float | None = None
    forbidden_zones: tuple[Polygon | MultiPolygon, ...] = ()
    weights: ValuationWeights | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise NegotiationInputError("every agent needs a non-empty name")
        position = tuple(float(p) for p in self.position_m)
        if len(position) != 2 or not all(np.isfinite(position)):
            raise NegotiationInputError(
                f"agent {self.name!r}: position_m={self.position_m} must be two finite "
                "local coordinates (x, y) in metres"
            )
        object.__setattr__(self, "position_m", position)
        object.__setattr__(self, "forbidden_zones", tuple(self.forbidden_zones))
        flight_capacity_m2(self.speed_m_s, self.swath_m, self.endurance_s, f"agent {self.name!r}")
        if self.discount_factor is not None:
            check_discount_factor(self.discount_factor, f"agent {self.name!r}")

    @property
    def capacity_m2(self) -> float:
        """Area it can cover in one flight: ``speed × swath × endurance``."""
        return self.speed_m_s * self.swath_m * self.endurance_s


@dataclass
class AreaAgreement:
    """The outcome of :func:`negotiate_area`, keyed by agent name.

    ``claims`` are the agreed fraction intervals (the negotiated result, before repair);
    ``sub_areas`` the repaired geometries in local metres: an exact partition of the
    area (union = area, no overlap), no agent's strip touching its own forbidden zones.
    ``shares`` are agreed claim sizes over ``dim(T)``, ``repaired_shares`` the sub-area
    sizes, ``predicted_shares`` the equilibrium of the true discount factors
    (:func:`negotiation.equilibrium.equilibrium_shares`), ``capability_shares`` each
    vehicle's ``speed × swath × endurance`` over the team's sum. ``global_coverage_m2`` is
    SPEC's G of the agreed claims, ``global_coverage_repaired_m2`` that of ``sub_areas``.
    """

    outcome: Outcome
    steps: int
    wall_time_s: float
    messages: int
    wire_bytes: int
    names: tuple[str, ...]
    dropped: tuple[str, ...]
    claims: dict[str, tuple[float, float]]
    sub_areas: dict[str, AreaGeometry]
    shares: dict[str, float]
    repaired_shares: dict[str, float]
    predicted_shares: dict[str, float]
    capability_shares: dict[str, float]
    discount_factors: dict[str, float]
    dim_total_m2: float
    global_coverage_m2: float
    global_coverage_repaired_m2: float
    task: AreaSurveyTask
    events: list[NegotiationEvent] = field(default_factory=list)

    @property
    def coverage_ratio(self) -> float:
        """``G / dim(T)`` of the agreed claims (before repair)."""
        return self.global_coverage_m2 / self.dim_total_m2

    def share_report(self) -> list[dict[str, float | str]]:
        """Per agent: agreed share, repaired share, predicted share, capability share."""
        return [
            {
                "name": name,
                "share": self.shares.get(name, 0.0),
                "repaired_share": self.repaired_shares.get(name, 0.0),
                "predicted_share": self.predicted_shares.get(name, 0.0),
                "capability_share": self.capability_shares[name],
            }
            for name in self.names
        ]


def _check_agents(agents: Sequence[AreaAgentSpec]) -> None:
    if len(agents) < 2:
        raise NegotiationInputError(
            f"an area negotiation needs at least two agents, got {len(agents)}; with one, "
            "give it the whole area"
        )
    if len(agents) > 255:
        raise NegotiationInputError(f"{len(agents)} agents exceed the wire's 255")
    names = [a.name for a in agents]
    if len(set(names)) != len(names):
        raise NegotiationInputError(f"agent names {names} repeat; names must be unique")


def team_discount_factors(
    agents: Sequence[AreaAgentSpec], rounds_to_agree: float = 12.0
) -> list[float]:
    """The discount factor each agent negotiates with: its own if given, otherwise the
    one whose equilibrium yields its capability share (same for every agent missing one).
    """
    shares = capability_shares([(a.speed_m_s, a.swath_m, a.endurance_s) for a in agents])
    derived = discount_factors_for_shares(shares, rounds_to_agree=rounds_to_agree)
    return [
        float(a.discount_factor) if a.discount_factor is not None else float(d)
        for a, d in zip(agents, derived, strict=True)
    ]


def build_area_agent(
    task: AreaSurveyTask,
    spec: AreaAgentSpec,
    agent_id: int,
    discount_factor: float,
    settings: NegotiationSettings | None = None,
    observer: Observer | None = None,
) -> NegotiationAgent:
    """One area agent with its private valuation (forbidden zones, flight capacity)."""
    constraints: list[ForbiddenZone | FlightCapacity] = [
        ForbiddenZone(task, zone, name=f"forbidden zone #{k} of agent {spec.name!r}")
        for k, zone in enumerate(spec.forbidden_zones)
    ]
    constraints.append(FlightCapacity(task, spec.capacity_m2))
    valuation = Valuation(task, spec.position_m, constraints, spec.weights)
    return NegotiationAgent(agent_id, task, valuation, discount_factor, settings, observer)


def negotiate_area(
    area: AreaGeometry,
    agents: Sequence[AreaAgentSpec],
    settings: NegotiationSettings | None = None,
    observer: Observer | None = None,
    *,
    sweep_angle_rad: float | None = None,
    rounds_to_agree: float = 12.0,
    silent_after_step: Mapping[str, int] | None = None,
) -> AreaAgreement:
    """Negotiate a split of ``area`` (local metres) among ``agents`` (turn order, the
    first starts) and repair it into an exact partition.

    ``silent_after_step`` ({name: step}) simulates vehicles that stop answering; they
    are dropped after ``settings.timeout_s`` and the others split the whole area. If a
    single agent remains it gets the whole area (outcome ``FAILED`` all the same).
    """
    settings = settings or NegotiationSettings()
    _check_agents(agents)
    task = AreaSurveyTask(area, sweep_angle_rad)
    deltas = team_discount_factors(agents, rounds_to_agree)
    built = [
        build_area_agent(task, spec, index + 1, delta, settings)
        for index, (spec, delta) in enumerate(zip(agents, deltas, strict=True))
    ]
    ids = {spec.name: index + 1 for index, spec in enumerate(agents)}
    silent = None
    if silent_after_step:
        unknown = set(silent_after_step) - set(ids)
        if unknown:
            raise NegotiationInputError(f"silent_after_step names unknown agents {sorted(unknown)}")
        silent = {ids[name]: int(step) for name, step in silent_after_step.items()}
    result = run_negotiation(built, observer=observer, silent_after_step=silent)
    names = {index + 1: spec.name for index, spec in enumerate(agents)}
    remaining = [names[i] for i in result.participants if i in result.claims]
    claims = {names[i]: result.claims[i] for i in result.participants if i in result.claims}
    spans = {
        spec.name: [c.spans for c in built[ids[spec.name] - 1].valuation.constraints
                    if isinstance(c, ForbiddenZone)]
        for spec in agents
    }
    if len(remaining) == 1:
        repaired = {remaining[0]: np.array([0.0, 1.0])}
    elif remaining:
        matrix = np.vstack([claims[n] for n in remaining])
        forbidden = [np.vstack(spans[n]) if spans[n] else None for n in remaining]
        fixed = repair_intervals(matrix, forbidden)
        repaired = {n: fixed[k] for k, n in enumerate(remaining)}
    else:
        repaired = {}
    return assemble_agreement(
        task, agents, deltas, outcome=result.outcome, steps=result.steps,
        remaining=remaining, dropped=[names[i] for i in result.dropped], claims=claims,
        repaired=repaired, wall_time_s=result.wall_time_s, messages=result.messages,
        wire_bytes=result.wire_bytes, events=result.events)


def assemble_agreement(
    task: AreaSurveyTask,
    specs: Sequence[AreaAgentSpec],
    discount_factors: Sequence[float],
    *,
    outcome: Outcome,
    steps: int,
    remaining: Sequence[str],
    dropped: Sequence[str],
    claims: Mapping[str, Sequence[float] | np.ndarray],
    repaired: Mapping[str, np.ndarray],
    wall_time_s: float,
    messages: int,
    wire_bytes: int,
    events: list[NegotiationEvent],
) -> AreaAgreement:
    """The :class:`AreaAgreement` of an ended negotiation, from the agreed ``claims`` and
    their ``repaired`` intervals (by agent name; ``remaining`` are the participants left
    at the end, ``specs`` all agents in turn order with their ``discount_factors``).

    Used by :func:`negotiate_area` and by a ground station collecting an on-board
    negotiation, which sees only the claims, never the agents' private constraints.
    """
    remaining = [n for n in remaining if n in claims]
    agreed = {n: np.asarray(claims[n], dtype=float) for n in remaining}
    repaired = {n: np.asarray(repaired[n], dtype=float) for n in remaining if n in repaired}
    geometries = task.partition_geometries(np.vstack(list(repaired.values()))) if repaired else []
    sub_areas = dict(zip(repaired, geometries, strict=True))
    dim_total = task.dim_total
    matrix = np.vstack(list(agreed.values())) if agreed else np.empty((0, 2))
    coverage = task.global_coverage(matrix) if agreed else 0.0
    areas = {n: g.area for n, g in sub_areas.items()}
    ordered = sorted(repaired, key=lambda n: float(repaired[n][0]))
    overlap = sum(
        sub_areas[a].intersection(sub_areas[b]).area
        for a, b in zip(ordered, ordered[1:], strict=False)
        if not sub_areas[a].is_empty and not sub_areas[b].is_empty
    )
    deltas = dict(zip((s.name for s in specs), discount_factors, strict=True))
    predicted = (
        dict(zip(remaining, equilibrium_shares([deltas[n] for n in remaining]).tolist(),
                 strict=True))
        if len(remaining) >= 2 else {n: 1.0 for n in remaining}
    )
    capabilities: np.ndarray | list[float] = capability_shares(
        [(s.speed_m_s, s.swath_m, s.endurance_s) for s in specs]) if specs else []
    return AreaAgreement(
        outcome=outcome,
        steps=steps,
        wall_time_s=wall_time_s,
        messages=messages,
        wire_bytes=wire_bytes,
        names=tuple(s.name for s in specs),
        dropped=tuple(dropped),
        claims={n: (float(c[0]), float(c[1])) for n, c in agreed.items()},
        sub_areas=sub_areas,
        shares={n: float(c[1] - c[0]) for n, c in agreed.items()},
        repaired_shares={n: a / dim_total for n, a in areas.items()},
        predicted_shares={n: float(v) for n, v in predicted.items()},
        capability_shares={s.name: float(v) for s, v in zip(specs, capabilities, strict=True)},
        discount_factors=dict(deltas),
        dim_total_m2=dim_total,
        global_coverage_m2=coverage,
        global_coverage_repaired_m2=sum(areas.values()) - overlap,
        task=task,
        events=events,
    )
