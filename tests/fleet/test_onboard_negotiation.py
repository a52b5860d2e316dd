"""On-board negotiation end to end: agents in threads, each on its own loopback link to the
ground station (through a capturing, optionally lossy UDP relay), the ground routing
their TUNNEL frames. Compared with the ground mode on the same fleet file."""

from __future__ import annotations

import concurrent.futures
import contextlib
import struct
import time
from collections.abc import Iterator

import pytest
from onboard_support import (
    AgentThreads,
    LossyUdpProxy,
    assert_same_agreement,
    find_patterns,
    ground_agreement,
    private_patterns,
    write_fleet,
    zone_vertices_deg,
)

from fleet.negotiation_inputs import agent_spec, agent_specs, load_survey, starts_from_config
from fleet.onboard import AgentStatus, negotiate_onboard
from fleet.onboard.errors import OnboardSetupError
from mavlink_io.links import Link, open_link
from mavlink_io.signing import signing_for_link
from mavlink_io.tunnel import TUNNEL_PAYLOAD_TYPE, RetransmitPolicy
from mavlink_io.wire import MavCodec, SigningConfig, frame_signed
from negotiation.tasks.area import AreaSurveyTask

NAMES = ("hexa", "quad", "wing")


@contextlib.contextmanager
def ground_station(count: int, *, loss: float = 0.0, signing: SigningConfig | None = None
                   ) -> Iterator[tuple[list[Link], list[LossyUdpProxy]]]:
    """One udpin link per vehicle on the ground, each reached through its own relay."""
    links = [open_link("udpin:127.0.0.1:0", signing=signing) for _ in range(count)]
    proxies = [LossyUdpProxy(link.local_port, loss=loss, seed=11 + i)
               for i, link in enumerate(links)]
    try:
        yield links, proxies
    finally:
        for proxy in proxies:
            proxy.close()
        for link in links:
            link.close()


def test_same_seed_gives_the_same_agreement_as_ground_mode(tmp_path):
    config = write_fleet(tmp_path, seed=7)
    with ground_station(3) as (links, proxies), \
            AgentThreads(config, {n: p.connection for n, p in zip(NAMES, proxies, strict=True)}
                         ) as agents:
        result = negotiate_onboard(config, links, join_timeout_s=5.0)
        outcomes = agents.join()
    ground = ground_agreement(config)
    assert result.agreement.outcome.value == "agreed"
    assert_same_agreement(result.agreement, ground)
    assert result.joined == NAMES and result.left_out == () and result.consistent
    assert result.missing_reports == () and result.unverified == ()
    # The agents' session settles who takes part; the cut bargains run at the station
    # (docs/division.md, "On board"), so their own claims are the session's, not the cuts.
    for _name, outcome in outcomes.items():
        assert outcome.status is AgentStatus.AGREED and outcome.exit_code == 0
        assert outcome.session_id == result.session_id


@pytest.mark.slow
def test_converges_over_links_losing_ten_percent_both_ways(tmp_path):
    config = write_fleet(tmp_path, seed=7)
    with ground_station(3, loss=0.10) as (links, proxies), \
            AgentThreads(config, {n: p.connection for n, p in zip(NAMES, proxies, strict=True)}
                         ) as agents:
        result = negotiate_onboard(config, links, join_timeout_s=5.0)
        outcomes = agents.join()
    assert_same_agreement(result.agreement, ground_agreement(config))
    assert all(p.dropped > 0 for p in proxies)  # the loss really happened...
    retransmissions = sum(o.tunnel.retransmissions for o in outcomes.values())
    assert retransmissions > 0  # ...and was repaired by resending
    assert sum(o.tunnel.duplicates for o in outcomes.values()) > 0  # lost ACKs
    assert all(o.tunnel.messages_abandoned == 0 for o in outcomes.values())
    assert {o.status for o in outcomes.values()} == {AgentStatus.AGREED}


def test_signed_fleet_signs_every_frame_and_no_private_byte_crosses(tmp_path):
    key = bytes(range(32))
    config = write_fleet(tmp_path, signing_key=key)
    with ground_station(3, signing=signing_for_link(key)) as (links, proxies), \
            AgentThreads(config, {n: p.connection for n, p in zip(NAMES, proxies, strict=True)}
                         ) as agents:
        result = negotiate_onboard(config, links, join_timeout_s=5.0)
        agents.join()
    assert_same_agreement(result.agreement, ground_agreement(config))
    datagrams = [d for p in proxies for d in p.captured]
    checker = MavCodec(254, 1, SigningConfig(key))
    tunnels = 0
    for datagram in datagrams:
        assert frame_signed(datagram), datagram[:12].hex()
        for message in checker.decode_datagram(datagram):
            tunnels += message.get_type() == "TUNNEL"
    assert tunnels > 100 and checker.stats.bad_signature_rejected == 0
    # The wing's no-fly zone, its position and its flight limit never left it.
    patterns = private_patterns(config, "wing")
    assert len(patterns) > 50
    assert find_patterns(datagrams, patterns) == []
    # Positive control: the same search finds a zone vertex planted in a TUNNEL payload.
    latitude_deg = zone_vertices_deg(config, "wing")[0, 0]
    planted = MavCodec(3, 191).encode(MavCodec(3, 191).build(
        "TUNNEL", target_system=1, target_component=191, payload_type=TUNNEL_PAYLOAD_TYPE,
        payload_length=8, payload=list(struct.pack("<d", latitude_deg).ljust(128, b"\0"))))
    assert find_patterns([planted], patterns) != []


def test_an_unsigned_agent_cannot_take_part_in_a_signed_fleet(tmp_path):
    key = bytes(range(32))
    signed = write_fleet(tmp_path, signing_key=key, agent_timeout_s=1.0)
    (tmp_path / "plain").mkdir()
    unsigned = write_fleet(tmp_path / "plain", agent_timeout_s=1.0)  # same fleet, no key
    with ground_station(3, signing=signing_for_link(key)) as (links, proxies), \
            AgentThreads(signed, {n: p.connection for n, p in
                                  zip(NAMES[:2], proxies[:2], strict=True)}) as agents, \
            AgentThreads(unsigned, {"wing": proxies[2].connection}, timeout_s=2.0) as intruder:
        result = negotiate_onboard(signed, links, join_timeout_s=1.5)
        agents.join()
        (wing,) = intruder.join().values()
    assert result.left_out == ("wing",) and result.joined == ("hexa", "quad")
    assert links[2].stats.unsigned_rejected > 0
    assert wing.status is AgentStatus.NO_SESSION  # it never heard the signed invitation
    assert_same_agreement(result.agreement, ground_agreement(signed, ["hexa", "quad"]))


def test_a_vehicle_that_never_answers_is_left_out_and_the_rest_divide_the_area(tmp_path):
    config = write_fleet(tmp_path)
    with ground_station(3) as (links, proxies), \
            AgentThreads(config, {"hexa": proxies[0].connection,
                                  "wing": proxies[2].connection}) as agents:
        bound: list[tuple[str, ...]] = []
        steps: list = []

        def observer_for(names):
            bound.append(tuple(names))
            return lambda event: steps.append(event) if type(event).__name__ == \
                "StepSummary" else None

        result = negotiate_onboard(config, links, join_timeout_s=1.0,
                                   observer_for=observer_for)
        outcomes = agents.join()
    assert bound == [("hexa", "wing")]  # agent k of the events is bound[0][k - 1]
    # The session's moves reach the observer (agents 1 and 2 are hexa and wing); the
    # division itself is the station's cut bargain among them (docs/division.md).
    assert steps and {i for i, _ in steps[-1].shares} == {1, 2}
    assert result.invited == NAMES and result.left_out == ("quad",)
    assert result.joined == ("hexa", "wing")
    assert "quad: left out" in result.summary()
    agreement = result.agreement
    assert agreement.outcome.value == "agreed"
    assert abs(sum(agreement.repaired_shares.values()) - 1.0) < 1e-9  # the whole area
    assert_same_agreement(agreement, ground_agreement(config, ["hexa", "wing"]))
    assert {o.status for o in outcomes.values()} == {AgentStatus.AGREED}


def test_an_agent_with_another_survey_area_refuses(tmp_path):
    config = write_fleet(tmp_path, agent_timeout_s=1.0)
    other_area = tmp_path / "other.geojson"
    other_area.write_text('{"type": "Polygon", "coordinates": [[[-3.75, 40.45], '
                          '[-3.74, 40.45], [-3.74, 40.455], [-3.75, 40.45]]]}')
    (tmp_path / "other").mkdir()
    other = write_fleet(tmp_path / "other", area=other_area, agent_timeout_s=1.0)
    with ground_station(3) as (links, proxies), \
            AgentThreads(config, {"hexa": proxies[0].connection,
                                  "quad": proxies[1].connection}) as agents, \
            AgentThreads(other, {"wing": proxies[2].connection}) as stranger:
        result = negotiate_onboard(config, links, join_timeout_s=3.0)
        agents.join()
        (wing,) = stranger.join().values()
    assert result.refused == {"wing": "task mismatch"} and result.left_out == ()
    assert wing.status is AgentStatus.REFUSED and wing.exit_code == 5
    assert result.agreement.names == ("hexa", "quad")


def test_an_agent_whose_own_zone_forbids_everything_refuses_and_the_rest_agree(tmp_path):
    everything = tmp_path / "everything.geojson"
    everything.write_text('{"type": "Polygon", "coordinates": [[[-3.76, 40.44], '
                          '[-3.73, 40.44], [-3.73, 40.46], [-3.76, 40.46], [-3.76, 40.44]]]}')
    config = write_fleet(tmp_path, zones={"hexa": everything})
    (tmp_path / "reference").mkdir()
    reference = write_fleet(tmp_path / "reference", names=["quad", "wing"])
    with ground_station(3) as (links, proxies), \
            AgentThreads(config, {n: p.connection for n, p in zip(NAMES, proxies, strict=True)}
                         ) as agents:
        result = negotiate_onboard(config, links, join_timeout_s=5.0)
        outcomes = agents.join()
    assert result.refused == {"hexa": "setup failed"} and result.joined == ("quad", "wing")
    assert outcomes["hexa"].status is AgentStatus.REFUSED
    assert "covers the whole survey area" in outcomes["hexa"].detail
    assert_same_agreement(result.agreement, ground_agreement(reference))


@pytest.mark.slow
def test_an_agent_silent_in_mid_negotiation_is_dropped_and_the_rest_agree(tmp_path):
    config = write_fleet(tmp_path, agent_timeout_s=1.0)
    with ground_station(3) as (links, proxies):
        quad = proxies[1]
        steps_seen: list[int] = []

        def cut_quad_after_step_six(event) -> None:
            step = getattr(event, "step", None)
            if type(event).__name__ == "StepSummary":
                steps_seen.append(step)
                if step >= 6:
                    quad.blackhole.set()

        with AgentThreads(config, {n: p.connection for n, p in
                                   zip(NAMES, proxies, strict=True)}, timeout_s=5.0) as agents:
            result = negotiate_onboard(config, links, join_timeout_s=3.0,
                                       observer=cut_quad_after_step_six)
            outcomes = agents.join()
    agreement = result.agreement
    assert agreement.outcome.value == "agreed" and agreement.dropped == ("quad",)
    assert set(agreement.sub_areas) == {"hexa", "wing"}
    assert abs(sum(agreement.repaired_shares.values()) - 1.0) < 1e-9
    assert outcomes["hexa"].status is AgentStatus.AGREED
    assert outcomes["quad"].status is not AgentStatus.AGREED
    assert max(steps_seen) > 6


def test_links_must_be_signed_when_the_fleet_is(tmp_path):
    config = write_fleet(tmp_path, signing_key=bytes(32))
    with open_link("udpin:127.0.0.1:0") as link, pytest.raises(OnboardSetupError,
                                                             match="unsigned"):
        negotiate_onboard(config, [link])


def test_agents_build_the_ground_modes_public_task_without_reading_other_zones(tmp_path):
    config = write_fleet(tmp_path)
    setup = load_survey(config, zones_of=())
    survey = load_survey(config)
    assert setup.area_m.equals_exact(survey.area_m, 0.0) and setup.no_fly_m == {}
    assert setup.task().digest() == AreaSurveyTask(survey.area_m).digest()
    ground_specs = agent_specs(config, survey, starts_from_config(config, survey))
    for ground_spec in ground_specs:
        own_survey = setup.with_zones_of(config, [ground_spec.name])
        assert set(own_survey.no_fly_m) == {ground_spec.name}
        own = agent_spec(config, own_survey, ground_spec.name)
        public = agent_spec(config, setup, ground_spec.name, private=False)
        assert own.position_m == ground_spec.position_m
        assert own.swath_m == ground_spec.swath_m
        assert len(own.forbidden_zones) == len(ground_spec.forbidden_zones)
        assert all(a.equals_exact(b, 0.0) for a, b in
                   zip(own.forbidden_zones, ground_spec.forbidden_zones, strict=True))
        assert public.forbidden_zones == () and public.discount_factor is None


def test_an_agent_that_boots_after_its_invitation_was_given_up_still_joins(tmp_path):
    config = write_fleet(tmp_path)
    impatient = RetransmitPolicy(first_timeout_s=0.05, min_timeout_s=0.02, max_timeout_s=0.05,
                                 max_sends=3)
    with ground_station(3) as (links, proxies), \
            concurrent.futures.ThreadPoolExecutor(1) as pool:
        future = pool.submit(negotiate_onboard, config, links, join_timeout_s=5.0,
                             policy=impatient)
        time.sleep(0.6)  # every invitation has been given up by now
        with AgentThreads(config, {n: p.connection for n, p in
                                   zip(NAMES, proxies, strict=True)}) as agents:
            result = future.result(timeout=30)
            agents.join()
    assert result.joined == NAMES and result.tunnel.messages_abandoned >= 3
    assert_same_agreement(result.agreement, ground_agreement(config))
