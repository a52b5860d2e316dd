"""Communication relay negotiation: valuations, station/vehicle agents, the paper's row.

The task (stations, radio range, buildings, links, gaps, ``G``) is
:class:`negotiation.paper.relay.task.RelayTask`; read its module docstring first. This
module adds what is private to each agent and how a relay negotiation is set up:

* :class:`RelayValuation`: ``g_i`` rewards linking the stations and the overlap margin
  with one's path neighbours, and charges travel from the agent's position;
* :class:`FixedSite`: a station's hard constraint, its claim is its mast (this is how the
  two stations take part as the paper's agents 1 and 5); :class:`TravelBudget`: a
  vehicle's private limit on how far it may drive;
* :func:`relay_agents` / :func:`negotiate_relay`: station A, the vehicles, station B, in
  that turn order, negotiating with the core protocol;
* :func:`paper_scenario` / :func:`paper_experiment`: Table I's "Comm relay" row.

    >>> outcome = negotiate_relay(*paper_scenario(seed=0), seed=0)
    >>> outcome.result.outcome.value, outcome.chain.connected
    ('agreed', True)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from shapely.geometry import box

from negotiation.agent import NegotiationAgent, check_discount_factor
from negotiation.errors import NegotiationInputError
from negotiation.events import Observer, Outcome
from negotiation.paper.relay.task import RelayChain, RelayLinks, RelayTask, as_point_m
from negotiation.runner import NegotiationResult, run_negotiation
from negotiation.settings import NegotiationSettings
from negotiation.task import as_claims
from negotiation.valuation import Constraint, Valuation, ValuationWeights

__all__ = [
    "FixedSite",
    "RelayChain",
    "RelayLinks",
    "RelayOutcome",
    "RelayTask",
    "RelayValuation",
    "RelayWeights",
    "TravelBudget",
    "negotiate_relay",
    "paper_experiment",
    "paper_scenario",
    "paper_settings",
    "relay_agents",
]

@dataclass(frozen=True)
class FixedSite:
    """A station's constraint: its claim must be its mast's position (hard)."""

    site_m: tuple[float, float]
    scale_m: float
    weight: float = 10.0
    hard: bool = True
    #: Float32 rounding on the wire moves a 1 km coordinate by < 0.1 mm.
    tolerance_m: float = 0.01

    def violations(self, claims: np.ndarray) -> np.ndarray:
        c = as_claims(claims, 2)
        d = np.hypot(c[:, 0] - self.site_m[0], c[:, 1] - self.site_m[1])
        return np.maximum(d - self.tolerance_m, 0.0) / self.scale_m


@dataclass(frozen=True)
class TravelBudget:
    """A vehicle's private limit on how far from its start it can drive (hard)."""

    start_m: tuple[float, float]
    max_travel_m: float
    scale_m: float
    weight: float = 4.0
    hard: bool = True

    def __post_init__(self) -> None:
        if not (np.isfinite(self.max_travel_m) and self.max_travel_m > 0):
            raise NegotiationInputError(
                f"travel budget {self.max_travel_m} m must be a positive distance"
            )

    def violations(self, claims: np.ndarray) -> np.ndarray:
        c = as_claims(claims, 2)
        d = np.hypot(c[:, 0] - self.start_m[0], c[:, 1] - self.start_m[1])
        return np.maximum(d - self.max_travel_m, 0.0) / self.scale_m


@dataclass(frozen=True)
class RelayWeights:
    """Weights of the relay's ``g_i`` (per unit of ``dim(T)``; see the module doc).

    ``link`` must exceed ``2 × margin`` so that closing a gap always beats widening a
    neighbour's overlap; ``margin_scale_m`` is the overlap beyond the requirement at
    which the margin reward saturates.
    """

    link: float = 1.0
    margin: float = 0.3
    margin_scale_m: float = 30.0
    distance: float = 0.02
    obstacle: float = 4.0

    def __post_init__(self) -> None:
        for name in ("link", "margin", "margin_scale_m", "distance", "obstacle"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise NegotiationInputError(f"relay weight {name}={value} must be >= 0")
        if self.margin_scale_m <= 0:
            raise NegotiationInputError("relay weight margin_scale_m must be positive")
        if self.link <= 2 * self.margin:
            raise NegotiationInputError(
                f"relay weight link={self.link} must exceed 2 × margin={self.margin}"
            )


class RelayValuation(Valuation):
    """Agent ``i``'s relay ``g_i``: linking rewarded, overlap margin rewarded (module doc)."""

    def __init__(
        self,
        task: RelayTask,
        position_m: Sequence[float] | np.ndarray,
        constraints: Sequence[Constraint] = (),
        weights: RelayWeights | None = None,
    ) -> None:
        if not isinstance(task, RelayTask):
            raise NegotiationInputError("a RelayValuation needs a RelayTask")
        position = as_point_m(position_m, "agent position")
        super().__init__(task, position, constraints, ValuationWeights())
        self._position = position
        self.relay_task = task
        self.relay_weights = weights or RelayWeights()

    def values(self, claims: np.ndarray, others: np.ndarray) -> np.ndarray:
        """``g_i`` per claim. A claim that breaks a hard private constraint (a station off
        its mast, a vehicle beyond its travel budget) is never chosen while a feasible one
        exists, so its linking terms are not computed: it gets their lower bound (the gap
        of the direct station-to-station hop, no margin, standing in a building). Most
        of a station's search candidates are such claims."""
        task, w = self.relay_task, self.relay_weights
        c = task.canonical(claims)
        distance = task.dim_total
        travel = np.hypot(c[:, 0] - self._position[0], c[:, 1] - self._position[1])
        value = -w.distance * travel / distance
        broken = np.zeros(len(c), dtype=bool)
        if self.constraints:
            value = value - self.constraint_cost(c)
            for constraint in self.constraints:
                if constraint.hard:
                    broken |= constraint.violations(c) > 0.0
        if broken.all():
            worst = w.link * (1.0 - task.direct_gap_m(others) / distance) - w.obstacle
            return value + worst
        rows = ~broken
        links = task.links(c[rows] if broken.any() else c, others)
        scale = w.margin_scale_m
        margin = scale * (1.0 - np.exp(-links.margins_m / scale)).sum(axis=1)
        terms = (
            w.link * (1.0 - links.gap_m / distance)
            + w.margin * margin / distance
            - w.obstacle * links.inside
        )
        if broken.any():
            worst = w.link * (1.0 - task.direct_gap_m(others) / distance) - w.obstacle
            full = np.full(len(c), worst)
            full[rows] = terms
            terms = full
        return value + terms

    def counteroffer_values(
        self, claims: np.ndarray, others: np.ndarray, target_share: float
    ) -> np.ndarray:
        """The relay's counteroffer objective is ``g_i`` itself: a disc's size is fixed by
        the radio, so there is no size to track toward the target (see ``limit_dim``)."""
        return self.values(claims, others)

    def feasible(self, claims: np.ndarray) -> np.ndarray:
        c = self.relay_task.canonical(claims)
        return super().feasible(c) & ~self.relay_task.field.inside(c)

    def exclusive_shares(self, claims: np.ndarray, others: np.ndarray) -> np.ndarray:
        """The bridged fraction ``1 − gap/dim(T)`` (the same for every agent: cooperative)."""
        task = self.relay_task
        gap = task.links(task.canonical(claims), others).gap_m
        return np.clip(1.0 - gap / task.dim_total, 0.0, 1.0)


# --- setting up a relay negotiation ---------------------------------------------------------
STATION_A_ID = 1


@dataclass(frozen=True)
class RelayOutcome:
    """A relay negotiation's result, the agreed position per agent id and the chain."""

    result: NegotiationResult
    positions_m: dict[int, np.ndarray]
    chain: RelayChain


def _starts(
    vehicle_starts_m: Sequence[Sequence[float]] | np.ndarray, task: RelayTask
) -> np.ndarray:
    try:
        starts = np.asarray(vehicle_starts_m, dtype=float)
    except (TypeError, ValueError):
        raise NegotiationInputError("vehicle starts must be (x, y) pairs in metres") from None
    if starts.size == 0:
        return np.empty((0, 2))
    if starts.ndim != 2 or starts.shape[1] != 2 or not np.all(np.isfinite(starts)):
        raise NegotiationInputError(
            f"vehicle starts must be an (n, 2) array of finite metres, got shape {starts.shape}"
        )
    inside = task.field.inside(starts)
    if inside.any():
        first = int(np.flatnonzero(inside)[0])
        raise NegotiationInputError(
            f"vehicle {first} starts at {starts[first].tolist()}, inside a building; start it "
            "in the open"
        )
    return starts


def relay_agents(
    task: RelayTask,
    vehicle_starts_m: Sequence[Sequence[float]] | np.ndarray,
    settings: NegotiationSettings | None = None,
    station_discount: float = 0.99,
    vehicle_discounts: Sequence[float] | None = None,
    vehicle_constraints: Mapping[int, Sequence[Constraint]] | None = None,
    weights: RelayWeights | None = None,
) -> list[NegotiationAgent]:
    """Station A (id 1, the starter), the vehicles (ids 2…n+1, in the given order) and
    station B (id n+2), in turn order.

    ``vehicle_constraints`` maps a vehicle's index (0-based) to its private constraints.
    The default discount factors are mild (0.99): the relay is cooperative, so pressure
    only decides how long the agents hold out for a fully linked chain before accepting
    a partial one.
    """
    starts = _starts(vehicle_starts_m, task)
    settings = settings or NegotiationSettings()
    discounts = [0.99] * len(starts) if vehicle_discounts is None else list(vehicle_discounts)
    if len(discounts) != len(starts):
        raise NegotiationInputError(
            f"{len(discounts)} vehicle discount factors for {len(starts)} vehicles; give one each"
        )
    extra = dict(vehicle_constraints or {})
    unknown = sorted(set(extra) - set(range(len(starts))))
    if unknown:
        raise NegotiationInputError(f"vehicle_constraints name unknown vehicles {unknown}")
    check_discount_factor(station_discount, "the stations")
    scale = task.dim_total
    agents = []
    for agent_id, site in ((STATION_A_ID, task.station_a_m),):
        pin = FixedSite((float(site[0]), float(site[1])), scale)
        agents.append(NegotiationAgent(
            agent_id, task, RelayValuation(task, site, [pin], weights), station_discount, settings
        ))
    for index, start in enumerate(starts):
        valuation = RelayValuation(task, start, extra.get(index, ()), weights)
        agents.append(NegotiationAgent(
            STATION_A_ID + 1 + index, task, valuation, discounts[index], settings
        ))
    site = task.station_b_m
    pin = FixedSite((float(site[0]), float(site[1])), scale)
    agents.append(NegotiationAgent(
        STATION_A_ID + 1 + len(starts), task, RelayValuation(task, site, [pin], weights),
        station_discount, settings,
    ))
    return agents


def negotiate_relay(
    task: RelayTask,
    vehicle_starts_m: Sequence[Sequence[float]] | np.ndarray,
    seed: int = 0,
    settings: NegotiationSettings | None = None,
    observer: Observer | None = None,
    record_steps: bool = False,
    station_discount: float = 0.99,
    vehicle_discounts: Sequence[float] | None = None,
    vehicle_constraints: Mapping[int, Sequence[Constraint]] | None = None,
    weights: RelayWeights | None = None,
) -> RelayOutcome:
    """Run one relay negotiation (the agents of :func:`relay_agents`).

    ``settings`` defaults to the core's with ``seed``; ``record_steps`` adds the per-step
    ``StepSummary`` (G, gap) to the events, at some cost in time.
    """
    settings = settings or NegotiationSettings(seed=seed)
    agents = relay_agents(task, vehicle_starts_m, settings, station_discount,
                          vehicle_discounts, vehicle_constraints, weights)
    result = run_negotiation(agents, observer=observer, record_steps=record_steps)
    positions = {i: np.asarray(c, dtype=float) for i, c in result.claims.items()}
    if positions:
        chain = task.chain(np.vstack([positions[i] for i in sorted(positions)]))
    else:
        chain = task.chain(np.empty((0, 2)))
    return RelayOutcome(result, positions, chain)


# --- the paper's experiment (Table I, "Comm relay") ------------------------------------------
#: Station distance of the scenario. The paper's units are Webots world units; we report
#: kilometres, and with the stations 900 m apart dim(T) reads 0.90 as in the paper's row.
PAPER_STATION_DISTANCE_M = 900.0
_REPORT_UNIT_M = 1000.0


def paper_scenario(seed: int) -> tuple[RelayTask, np.ndarray]:
    """Fig. 7's set-up: two stations 900 m apart, a 240 m × 320 m building block across the
    line between them (150 m to its north, 170 m to its south), three vehicles starting
    south of the line at places jittered by ``seed`` (±20 m). The shortest way round is
    north (1.08 × the station distance), the vehicles' way south 1.10 ×; the agreed
    chains come out at about 1.15 ×, against the paper's 1.02 / 0.90 = 1.13."""
    if int(seed) < 0:
        raise NegotiationInputError(f"seed={seed} must be non-negative")
    task = RelayTask(
        (0.0, 0.0),
        (PAPER_STATION_DISTANCE_M, 0.0),
        signal_range_m=175.0,
        obstacles=[box(330.0, -170.0, 570.0, 150.0)],
        required_overlap_m=35.0,
    )
    rng = np.random.default_rng([int(seed), 7])
    starts = np.array([[180.0, -250.0], [450.0, -280.0], [720.0, -250.0]])
    return task, starts + rng.uniform(-20.0, 20.0, starts.shape)


def paper_settings(seed: int) -> NegotiationSettings:
    """The core's settings with a search budget of 4 generations: the relay's first
    generation already holds the places that matter (the route, the corners, the gaps
    between known discs, see ``RelayTask.suggestions``), so a longer refinement changes
    neither the steps nor G, only the time (10 seeds: 11.1 steps and G/dim(T) 1.151
    with 4 generations, 10.7 and 1.146 with the default 6, 10.3 and 1.150 with 8)."""
    return NegotiationSettings(seed=int(seed), generations=4)


def paper_experiment(seed: int) -> dict[str, float]:
    """One run of the "Comm relay" row: the keys of :mod:`negotiation.task`'s table hook.

    ``dim_T`` and ``G`` are in kilometres (see ``PAPER_STATION_DISTANCE_M``); the relay has
    no repair step, so ``G_repaired`` equals ``G``. ``time_s`` is the negotiation's wall
    time (the runner's clock, without per-step summaries).
    """
    task, starts = paper_scenario(seed)
    outcome = negotiate_relay(task, starts, settings=paper_settings(seed))
    coverage_km = outcome.chain.coverage_m / _REPORT_UNIT_M
    return {
        "steps": int(outcome.result.steps),
        "time_s": float(outcome.result.wall_time_s),
        "dim_T": task.dim_total / _REPORT_UNIT_M,
        "G": coverage_km,
        "G_repaired": coverage_km,
        "agreed": outcome.result.outcome is Outcome.AGREED,
        "connected": outcome.chain.connected,
    }
