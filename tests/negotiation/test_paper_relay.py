"""Communication relay: the agreed chain links the stations around the buildings (checked
with shapely, independently of the task's own numpy geometry), the paper's row, the
obstacle tests against shapely, determinism, private constraints and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon, box

from negotiation.errors import NegotiationInputError
from negotiation.events import Outcome
from negotiation.paper.relay.negotiate import (
    PAPER_STATION_DISTANCE_M,
    RelayTask,
    RelayValuation,
    TravelBudget,
    negotiate_relay,
    paper_experiment,
    paper_scenario,
    relay_agents,
)
from negotiation.paper.relay.obstacles import ObstacleField
from negotiation.task import Task


def assert_linked_chain(task: RelayTask, positions: dict[int, np.ndarray]) -> None:
    """The chain through the agreed positions links A to B: every hop between discs
    overlaps by at least the required amount and crosses no building (raw outlines)."""
    chain = task.chain(np.vstack([positions[i] for i in sorted(positions)]))
    assert chain.connected
    r = task.signal_range_m
    discs = chain.positions_m[1:-1]
    assert np.allclose(discs[0], task.station_a_m) and np.allclose(discs[-1], task.station_b_m)
    for p, q in zip(discs, discs[1:], strict=False):
        distance = float(np.hypot(*(q - p)))
        assert distance < 2 * r, "consecutive range circles must overlap"
        assert 2 * r - distance >= task.required_overlap_m - 1e-6
        hop = LineString([p, q])
        for building in task.field.polygons:
            assert not hop.intersects(building), f"hop {p} -> {q} crosses a building"
    for position in positions.values():
        assert not any(b.contains(Point(position)) for b in task.field.polygons)
    assert chain.coverage_m == pytest.approx(float(np.sum(np.hypot(*np.diff(discs, axis=0).T))))


@pytest.fixture(scope="module")
def paper_outcome():
    task, starts = paper_scenario(seed=0)
    return task, starts, negotiate_relay(task, starts, seed=0)


def test_paper_chain_links_the_stations_around_the_building(paper_outcome) -> None:
    task, _, outcome = paper_outcome
    assert outcome.result.outcome is Outcome.AGREED
    assert len(outcome.positions_m) == 5  # two stations and three vehicles
    assert np.allclose(outcome.positions_m[1], task.station_a_m)
    assert np.allclose(outcome.positions_m[5], task.station_b_m)
    assert_linked_chain(task, outcome.positions_m)
    # The building sits on the straight line: the chain is longer than the distance and
    # no shorter than the shortest obstacle-free route.
    route_m = float(np.sum(np.hypot(*np.diff(task.route_m, axis=0).T)))
    assert outcome.chain.coverage_m > route_m - 1e-6 > task.dim_total


def test_paper_experiment_row_has_the_table_keys_and_scale() -> None:
    rows = [paper_experiment(seed) for seed in (0, 1, 2)]
    for row in rows:
        assert {"steps", "time_s", "dim_T", "G", "G_repaired"} <= set(row)
        assert row["connected"] and row["agreed"]
        assert row["dim_T"] == pytest.approx(PAPER_STATION_DISTANCE_M / 1000.0)
        assert row["G"] == row["G_repaired"]
        assert 1.0 < row["G"] / row["dim_T"] < 1.35  # the paper: 1.02 / 0.90 = 1.13
        assert 5 <= row["steps"] <= 20  # the paper: 9
    # The paper took 0.36 s (2009); the benchmark holds us to 10x faster, this only
    # guards against a gross slowdown on a busy machine.
    assert min(row["time_s"] for row in rows) < 0.36


def test_deterministic_for_a_seed_and_the_seed_matters() -> None:
    first = negotiate_relay(*paper_scenario(seed=3), seed=3)
    again = negotiate_relay(*paper_scenario(seed=3), seed=3)
    assert first.result.steps == again.result.steps
    for agent_id, position in first.positions_m.items():
        assert np.array_equal(position, again.positions_m[agent_id])
    other_starts = paper_scenario(seed=4)[1]
    assert not np.array_equal(paper_scenario(seed=3)[1], other_starts)


def test_overlap_with_neighbours_is_required_and_rewarded_not_penalised() -> None:
    task = RelayTask((0.0, 0.0), (600.0, 0.0), signal_range_m=150.0, required_overlap_m=30.0)
    me = RelayValuation(task, (200.0, 0.0))
    claim = np.array([[200.0, 0.0]])
    stations = np.array([[0.0, 0.0], [600.0, 0.0]])
    close = np.vstack([stations, [[400.0, 0.0]]])  # hops 200, 200, 200: linked
    farther = np.vstack([stations, [[460.0, 0.0]]])  # hops 200, 260, 140: linked, less overlap
    assert me.exclusive_shares(claim, close)[0] == pytest.approx(1.0)
    assert me.exclusive_shares(claim, farther)[0] == pytest.approx(1.0)
    # More overlap with a neighbour is worth more (the area task would charge for it)...
    assert me.values(claim, close)[0] > me.values(claim, farther)[0]
    # ...and circles overlapping by less than the required 30 m are not a link yet.
    thin = np.vstack([stations, [[485.0, 0.0]]])  # hop 285 m: 15 m of overlap
    assert task.overlaps(claim, thin[2:])[0, 0] == pytest.approx(15.0)
    assert me.exclusive_shares(claim, thin)[0] < 1.0
    # Slack is spread evenly: between neighbours at 0 and 400 m the best spot is halfway.
    spots = np.array([[120.0, 0.0], [200.0, 0.0], [280.0, 0.0]])
    values = RelayValuation(task, (200.0, 0.0)).values(spots, np.vstack([stations, [[400.0, 0.0]]]))
    assert values.argmax() == 1


def test_coverage_matches_the_spec_formula_on_a_clean_chain() -> None:
    task = RelayTask((0.0, 0.0), (800.0, 0.0), signal_range_m=130.0, required_overlap_m=20.0)
    claims = np.array([[0.0, 0.0], [200.0, 30.0], [400.0, -20.0], [600.0, 10.0],
                       [800.0, 0.0]])
    spec_g = Task.global_coverage(task, claims)  # Σ f − ½ Σ g(∩) with the relay's measures
    path = float(np.sum(np.hypot(*np.diff(claims, axis=0).T)))
    assert task.global_coverage(claims) == pytest.approx(path)
    assert spec_g == pytest.approx(path)
    assert task.uncovered(claims) == 0.0
    broken = claims.copy()
    broken[2] = [400.0, -200.0]
    chain = task.chain(broken)
    assert not chain.connected and chain.gap_m > 0
    assert task.uncovered(broken) == pytest.approx(chain.gap_m)
    # A broken chain's G is the bridged part of its best path: its length minus the gap.
    assert task.global_coverage(broken) == pytest.approx(chain.length_m - chain.gap_m)


def test_a_chain_that_cannot_link_still_ends_with_an_outcome() -> None:
    task, _ = paper_scenario(seed=0)
    outcome = negotiate_relay(task, [[450.0, -260.0]], seed=0, station_discount=0.9,
                              vehicle_discounts=[0.9])
    assert outcome.result.outcome in (Outcome.AGREED, Outcome.STEP_LIMIT)
    assert outcome.result.steps < 200
    assert not outcome.chain.connected
    assert 0.0 < outcome.chain.coverage_m < task.dim_total


def test_private_travel_budget_is_respected_by_the_agreement() -> None:
    task, starts = paper_scenario(seed=1)
    budget = TravelBudget(tuple(starts[1]), 15.0, task.dim_total)
    outcome = negotiate_relay(task, starts, seed=1, vehicle_constraints={1: [budget]})
    assert outcome.result.outcome is Outcome.AGREED
    assert np.hypot(*(outcome.positions_m[3] - starts[1])) <= 15.0 + 1e-3
    assert_linked_chain(task, outcome.positions_m)


def test_obstacle_tests_agree_with_shapely() -> None:
    rng = np.random.default_rng(11)
    building = Polygon([(0, 0), (60, 0), (60, 60), (30, 60), (30, 25), (0, 25)],
                       [[(40, 10), (50, 10), (50, 20), (40, 20)]])
    field = ObstacleField([building], clearance_m=0.0)
    p = rng.uniform(-20, 80, (400, 2))
    q = rng.uniform(-20, 80, (400, 2))
    inside = field.inside(p)
    assert inside.tolist() == [building.contains(Point(x)) for x in p]
    outside = ~field.inside(p) & ~field.inside(q)
    blocked = field.blocked(p, q)
    expected = [LineString([a, b]).intersects(building) for a, b in zip(p, q, strict=True)]
    assert blocked[outside].tolist() == np.asarray(expected)[outside].tolist()
    assert np.array_equal(field.blocked_pairs(p[:20], q[:30]),
                          field.blocked(p[:20, None, :].repeat(30, 1),
                                        q[None, :30, :].repeat(20, 0)))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"station_b_m": (0.0, 0.0)}, "same place"),
        ({"signal_range_m": 0.0}, "signal range"),
        ({"signal_range_m": float("nan")}, "signal range"),
        ({"required_overlap_m": 400.0}, "required overlap"),
        ({"station_a_m": (1.0, 2.0, 3.0)}, "station A"),
        ({"obstacles": [LineString([(0, 0), (1, 1)])]}, "Polygon"),
        ({"obstacles": [Polygon([(0, 0), (10, 10), (10, 0), (0, 10)])]}, "not a valid"),
        ({"obstacles": [Polygon()]}, "empty"),
        ({"obstacles": [box(-10, -10, 10, 10)]}, "inside a building"),
        ({"clearance_m": -1.0}, "clearance"),
    ],
)
def test_bad_relay_task_input_is_a_clear_error(kwargs: dict, message: str) -> None:
    arguments = {"station_a_m": (0.0, 0.0), "station_b_m": (500.0, 0.0), "signal_range_m": 150.0}
    arguments.update(kwargs)
    with pytest.raises(NegotiationInputError, match=message):
        RelayTask(**arguments)


def test_walled_off_stations_are_a_clear_error() -> None:
    ring = box(-100, -100, 100, 100).difference(box(-80, -80, 80, 80))
    with pytest.raises(NegotiationInputError, match="no obstacle-free route"):
        RelayTask((0.0, 0.0), (500.0, 0.0), 150.0, obstacles=[ring])


def test_bad_agent_input_is_a_clear_error() -> None:
    task, starts = paper_scenario(seed=0)
    with pytest.raises(NegotiationInputError, match="inside a building"):
        relay_agents(task, [[450.0, 0.0]])
    with pytest.raises(NegotiationInputError, match="discount factors for 3 vehicles"):
        relay_agents(task, starts, vehicle_discounts=[0.9])
    with pytest.raises(NegotiationInputError, match=r"outside \(0, 1\]"):
        relay_agents(task, starts, vehicle_discounts=[0.9, 1.2, 0.9])
    with pytest.raises(NegotiationInputError, match=r"outside \(0, 1\]"):
        relay_agents(task, starts, station_discount=0.0)
    with pytest.raises(NegotiationInputError, match=r"\(n, 2\)"):
        relay_agents(task, [[1.0, 2.0, 3.0]])
    with pytest.raises(NegotiationInputError, match="unknown vehicles"):
        relay_agents(task, starts, vehicle_constraints={7: []})
    with pytest.raises(NegotiationInputError, match="agent position"):
        RelayValuation(task, (float("inf"), 0.0))
    with pytest.raises(NegotiationInputError, match="seed"):
        paper_scenario(seed=-1)
