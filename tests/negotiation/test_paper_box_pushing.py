"""Box pushing: the heading follows the target after each change, the legged robot pushes
from farther out (because of its private limit, not its turn), the limit never crosses
the wire (one negotiation carried over real UDP sockets on 127.0.0.1), determinism, the
torque measures, and bad input."""

from __future__ import annotations

import dataclasses
import selectors
import socket
import struct

import numpy as np
import pytest

from negotiation.agent import AgentState, NegotiationAgent
from negotiation.errors import NegotiationInputError
from negotiation.events import Outcome
from negotiation.messages import Accept, Offer, Start, decode, encode
from negotiation.paper.box_pushing.dynamics import BoxModel
from negotiation.paper.box_pushing.simulate import (
    LEGGED,
    LEGGED_ID,
    ROVER,
    Pusher,
    PushTask,
    PushValuation,
    push_agents,
    simulate_box_pushing,
)
from negotiation.runner import run_negotiation
from negotiation.settings import NegotiationSettings


@pytest.fixture(scope="module")
def run():
    return simulate_box_pushing(seed=0)


def agreed(result):
    return [p for p in result.periods if p.outcome == Outcome.AGREED.value]


def test_heading_reaches_the_target_within_60_s_of_each_change(run) -> None:
    assert run.target_change_s == 140.0
    assert set(np.unique(run.target_rad)) == {1.5, 3.5}
    for change_s in (0.0, 140.0):
        settle_s = run.settled_after_s(change_s, tolerance_rad=0.1)
        assert settle_s <= 60.0, f"not within 0.1 rad {settle_s} s after t = {change_s} s"
    # ...and it stays there: the last 60 s before each change / the end are all close.
    error = np.abs(run.error_rad())
    for end_s in (140.0, 280.0):
        window = (run.times_s > end_s - 60.0) & (run.times_s <= end_s)
        assert error[window].max() < 0.1


def test_renegotiated_every_period_and_the_agreed_torque_serves_the_demand(run) -> None:
    assert len(run.periods) == 280 // 3
    assert [p.start_s for p in run.periods] == pytest.approx([3.0 * i for i in range(93)])
    busy = agreed(run)
    assert len(busy) >= 4
    assert all(p.outcome in ("agreed", "idle") for p in run.periods)
    for period in busy:
        # G / dim(T): the paper's 1-3 % time-pressure shortfall at most.
        assert abs(period.applied_nm) == pytest.approx(abs(period.demand_nm), rel=0.03)
        assert np.sign(period.applied_nm) == np.sign(period.demand_nm)
        assert period.legged_force_n <= LEGGED.max_force_n
        assert period.rover_force_n <= ROVER.max_force_n
        assert abs(period.rover_point_m - period.legged_point_m) >= 0.4 - 1e-6  # no crowding


def test_legged_robot_pushes_farther_from_the_centre_than_the_rover(run) -> None:
    for period in agreed(run):
        assert abs(period.legged_point_m) > abs(period.rover_point_m)
        assert period.legged_force_n < period.rover_force_n  # ...and pushes less hard
    # It started nearer the centre than the rover: the far end is where it moved to.
    assert abs(LEGGED.start_point_m) < abs(ROVER.start_point_m)


def test_the_far_end_comes_from_the_private_limit_not_the_turn_order() -> None:
    weak_first = simulate_box_pushing(seed=0, legged_starts=True)
    assert all(abs(p.legged_point_m) > abs(p.rover_point_m) for p in agreed(weak_first))
    twin = dataclasses.replace(ROVER, name="legged twin", start_point_m=LEGGED.start_point_m)
    twin_first = simulate_box_pushing(seed=0, legged=twin, legged_starts=True)
    # As strong and as frugal as the rover, it no longer holds out for the far end.
    assert not any(abs(p.legged_point_m) > abs(p.rover_point_m) for p in agreed(twin_first))


def negotiate_over_udp(agents: list[NegotiationAgent]) -> list[bytes]:
    """Drive the agents through real loopback UDP sockets; return every datagram sent."""
    sockets = {}
    for agent in agents:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        sockets[agent.agent_id] = sock
    by_socket = {sockets[a.agent_id]: a for a in agents}
    wire: list[bytes] = []
    selector = selectors.DefaultSelector()
    for sock in sockets.values():
        selector.register(sock, selectors.EVENT_READ)

    def broadcast(sender: NegotiationAgent, messages: list) -> None:
        for message in messages:
            data = encode(message)
            wire.append(data)
            for other in agents:
                if other is not sender:
                    sockets[sender.agent_id].sendto(data, sockets[other.agent_id].getsockname())

    try:
        broadcast(agents[0], agents[0].start([a.agent_id for a in agents]))
        while not all(a.state is AgentState.DONE for a in agents):
            ready = selector.select(timeout=2.0)
            assert ready, "the negotiation stalled on the wire"
            for key, _ in ready:
                agent = by_socket[key.fileobj]
                data, _ = key.fileobj.recvfrom(65535)
                broadcast(agent, agent.handle(decode(data)))
    finally:
        selector.close()
        for sock in sockets.values():
            sock.close()
    return wire


def test_the_legged_robots_force_limit_never_crosses_the_wire() -> None:
    # A heavy push and a legged robot keen to take its part (low effort weight): its share
    # is bounded by its limit, so its offers press against it; the limit itself must still
    # never be sent, nor be readable from the offers.
    task = PushTask(32.0)
    settings = NegotiationSettings(seed=2)
    eager = dataclasses.replace(LEGGED, effort_weight=0.5)
    agents = push_agents(task, ROVER, eager, 0.6, 1.0, settings)
    wire = negotiate_over_udp(agents)
    assert all(a.outcome is Outcome.AGREED for a in agents)
    limit = LEGGED.max_force_n
    patterns = [struct.pack("<f", limit), struct.pack("<d", limit),
                struct.pack("<f", ROVER.max_force_n), struct.pack("<d", ROVER.max_force_n)]
    legged_forces = []
    for data in wire:
        assert not any(pattern in data for pattern in patterns)
        message = decode(data)
        if isinstance(message, Offer | Accept):
            assert len(message.params) == 2  # a push point and a force: nothing else
            if message.sender == LEGGED_ID:
                legged_forces.append(message.params[1])
    assert 0.97 * limit < max(legged_forces) < limit
    # Over the wire or in process, the same agreement (the runner encodes too).
    again = run_negotiation(push_agents(task, ROVER, eager, 0.6, 1.0, settings))
    for agent in agents:
        assert np.array_equal(agent.agreed_claims()[agent.agent_id], again.claims[agent.agent_id])
    # The opening message is the same whatever the legged robot can push.
    stronger = dataclasses.replace(eager, max_force_n=25.0)
    start = push_agents(task, ROVER, stronger, 0.6, 1.0, settings)[0].start([1, 2])
    assert isinstance(decode(wire[0]), Start) and encode(start[0]) == wire[0]


def test_simulation_is_deterministic_for_a_seed(run) -> None:
    again = simulate_box_pushing(seed=0)
    assert np.array_equal(again.heading_rad, run.heading_rad)
    assert again.periods == run.periods


def test_torque_measures() -> None:
    task = PushTask(-10.0)
    claims = np.array([[-1.0, 6.0], [-0.5, 12.0], [0.5, 4.0], [-1.0, 20.0]])
    assert task.dims(claims).tolist() == [6.0, 6.0, 0.0, 10.0]
    assert task.outside(claims).tolist() == [0.0, 0.0, 2.0, 10.0]
    assert task.overlaps(claims[:1], claims[1:2])[0, 0] == pytest.approx(2.0)  # over-push
    assert task.global_coverage(claims[:2]) == pytest.approx(10.0)  # min(6 + 6, 10)
    assert task.uncovered(claims[:1]) == pytest.approx(4.0)
    limited = task.limit_dim(np.array([[-0.5, 30.0]]), 5.0)
    assert limited.tolist() == [[-0.5, 10.0]]
    valuation = PushValuation(task, -0.5, max_force_n=15.0)
    assert valuation.feasible(np.array([[-1.0, 14.0], [-1.0, 16.0]])).tolist() == [True, False]


def test_box_model_turns_toward_the_target_and_holds_still() -> None:
    box = BoxModel()
    assert box.torque_demand(0.0, 0.0, 1.0, 3.0) > 0 > box.torque_demand(0.0, 0.0, -1.0, 3.0)
    assert box.torque_demand(1.0, 0.0, 1.0, 3.0) == 0.0  # on target: nothing to push
    heading, rate = box.advance(0.5, 0.0, box.dry_friction_nm * 0.9, 3.0)
    assert np.all(heading == 0.5) and np.all(rate == 0.0)  # stiction


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: PushTask(0.0), "non-zero"),
        (lambda: PushTask(float("nan")), "non-zero"),
        (lambda: PushTask(5.0, half_side_m=-1.0), "half_side_m"),
        (lambda: PushTask(5.0, robot_width_m=3.0), "cannot both push"),
        (lambda: PushValuation(PushTask(5.0), 1.5, 15.0), "off the side"),
        (lambda: PushValuation(PushTask(5.0), 0.5, 0.0), "maximum push force"),
        (lambda: Pusher("legged", 15.0, 1.5, 0.3), r"outside \(0, 1\]"),
        (lambda: Pusher("legged", -2.0, 0.9, 0.3), "maximum force"),
        (lambda: BoxModel(inertia_kg_m2=0.0), "inertia"),
        (lambda: BoxModel(dry_friction_nm=50.0), "never turn"),
        (lambda: simulate_box_pushing(seed=-1), "seed"),
        (lambda: simulate_box_pushing(seed=0, duration_s=2.0), "shorter than one period"),
        (lambda: simulate_box_pushing(
            seed=0, rover=dataclasses.replace(ROVER, start_point_m=1.4)), "off the"),
    ],
)
def test_bad_input_is_a_clear_error(build, message: str) -> None:
    with pytest.raises(NegotiationInputError, match=message):
        build()
