"""End to end against simulated vehicles on loopback: the whole run, and what goes wrong."""

from __future__ import annotations

import pytest
import shapely
from fleet_files import write_fleet
from shapely.geometry import LineString

from fleet.config import load_fleet
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.recording import Recorder, read_run
from fleet.run import FleetRun, RunOptions
from fleet.run_recorder import RunRecorder
from fleet.simulation import SimOptions, simulated_fleet
from fleet.vehicle_state import VehicleState

pytestmark = pytest.mark.slow

FAST = SimOptions(time_scale=40.0, position_rate_hz=40.0)
# For the longer flights: the models step at a fixed tick of simulated time, so the
# flight is the same at 100x.
FASTER = SimOptions(time_scale=100.0, position_rate_hz=40.0)


def homes(config):
    survey = load_survey(config)
    return {n: (p.latitude_deg, p.longitude_deg)
            for n, p in starts_from_config(config, survey).items()}


def sim_track_m(survey, sim):
    pts = [survey.frame.to_local(p.latitude_deg, p.longitude_deg) for p in sim.track()]
    return [(float(x), float(y)) for x, y in pts]


def test_full_run_flies_every_vehicle_covers_the_area_and_records_it(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    rrd = tmp_path / "run.rrd"
    with simulated_fleet(config, homes(config), FAST) as sims, Recorder(rrd) as recorder:
        run = FleetRun(config, RunRecorder(recorder),
                       options=RunOptions(start=True, connect_timeout_s=10, lost_after_s=2,
                                          survey_timeout_s=90))
        result = run.run()
        survey = run.survey
        tracks = {v.name: sim_track_m(survey, s) for v, s in zip(config.vehicles, sims.vehicles,
                                                                  strict=True)}
    assert result.all_verified
    assert all(r.verified and r.state is VehicleState.DONE for r in result.vehicles.values())
    assert result.outcome == "ok" and not result.timed_out
    assert result.covered_fraction is not None and result.covered_fraction >= 0.99
    # Every sub-area mission was read back intact; the partition is exact.
    union = shapely.union_all([vp.sub_area_m for vp in result.plan.vehicles.values()])
    assert abs(union.area - survey.area_m.area) < 1e-6 * survey.area_m.area
    # The vehicle with the private no-fly zone never flew into it (its own track).
    owner = config.vehicles[-1].name
    zone = survey.no_fly_m[owner][0]
    assert LineString(tracks[owner]).intersection(zone).length == 0.0
    # The recording holds the run.
    review = read_run(rrd)
    assert sorted(review.vehicle_names) == sorted(v.name for v in config.vehicles)
    assert review.negotiation.messages_count > 0
    assert review.negotiation.final_agreement is not None
    assert sorted(review.missions) == sorted(review.vehicle_names)
    assert all(u.verified for u in review.uploads.values()) and len(review.uploads) == 3
    assert all(f.samples > 10 for f in review.flights.values())
    assert review.covered_fraction is not None and review.covered_fraction >= 0.98
    assert review.no_fly_zones == {owner: 1}


def test_vehicle_that_never_answers_is_left_out_and_the_rest_split_the_whole_area(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    silent = config.vehicles[1].name
    live = [v for v in config.vehicles if v.name != silent]
    cfg_live = type(config)(**{**config.__dict__, "vehicles": tuple(live)})
    with simulated_fleet(cfg_live, homes(cfg_live), FAST):
        run = FleetRun(config, RunRecorder(None),
                       options=RunOptions(start=False, connect_timeout_s=2.5))
        result = run.run()
    assert result.vehicles[silent].state is VehicleState.LEFT_OUT
    assert result.vehicles[silent].sm.reason == "never answered"
    assert any(silent in e and "left out" in e for e in result.events)
    assert set(result.plan.vehicles) == {v.name for v in live}
    union = shapely.union_all([vp.sub_area_m for vp in result.plan.vehicles.values()])
    assert abs(union.area - run.survey.area_m.area) < 1e-6 * run.survey.area_m.area
    assert all(result.vehicles[v.name].verified for v in live)
    # Negotiated at the station: it relays nothing between the vehicles' links (relayed,
    # 100 vehicles' telemetry to every other vehicle starved `fleet sim`).
    assert run.gcs is not None and run.gcs.router is None


def test_a_vehicle_the_division_leaves_without_a_piece_is_idle_and_the_run_is_ok(tmp_path):
    """The quad waits 4 km away: its way there and back alone outlasts the hexa's whole
    survey, so it gets no piece. It stays on the ground as `idle`, and says why; the
    run is ok."""
    from fleet_files import move_quad

    config = load_fleet(move_quad(write_fleet(tmp_path, vehicles=2), 4340))
    with simulated_fleet(config, homes(config), FAST):
        run = FleetRun(config, RunRecorder(None),
                       options=RunOptions(start=False, connect_timeout_s=10))
        result = run.run()
    quad = result.vehicles["quad"]
    assert quad.state is VehicleState.IDLE and "no piece" in quad.sm.reason
    assert quad.error is None and not quad.verified
    assert set(result.plan.vehicles) == {"hexa"}
    assert result.all_verified and result.outcome == "ok"
    assert result.summary()["vehicles"][1]["state"] == "idle"


def test_a_vehicle_with_turnaround_room_gets_the_outer_limit_as_its_geofence(tmp_path):
    """The wing turns up to 30 m outside the field: its .plan carries the survey's outer
    limit as an inclusion fence round its whole path (start and home included), and the
    run uploads that fence and reads it back before the mission counts as verified. The
    others have no turnaround room and get no fence."""
    import json

    from mavlink_io.types import MissionType

    config = load_fleet(write_fleet(tmp_path, extra_vehicle_keys={2: "turnaround_m = 30"}))
    with simulated_fleet(config, homes(config), FAST) as sims:
        run = FleetRun(config, RunRecorder(None),
                       options=RunOptions(start=False, connect_timeout_s=10,
                                          out_folder=tmp_path / "out"))
        result = run.run()
        stored = {v.name: s.mission(MissionType.FENCE)
                  for v, s in zip(config.vehicles, sims.vehicles, strict=True)}
    assert result.all_verified
    wing = result.plan.vehicles["wing"]
    assert wing.fence_geo is not None and result.vehicles["wing"].fence_items > 0
    assert len(stored["wing"]) == result.vehicles["wing"].fence_items
    assert stored["hexa"] == [] and result.vehicles["hexa"].fence_items == 0
    plan_file = next(p for p in result.files if p.name == "wing.plan")
    fences = json.loads(plan_file.read_text())["geoFence"]["polygons"]
    assert [f["inclusion"] for f in fences][0] is True
    survey = run.survey
    ring = [survey.frame.to_local(lat, lon) for lat, lon in fences[0]["polygon"]]
    limit = shapely.Polygon([(float(x), float(y)) for x, y in ring])
    path = LineString(wing.mission.waypoints_m)
    assert limit.covers(path) and limit.covers(survey.area_m.buffer(30.0))


@pytest.mark.slow
def test_vehicle_lost_mid_survey_has_its_remainder_flown_by_the_others(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    with simulated_fleet(config, homes(config), FAST) as sims:
        victim = sims.vehicles[2]  # the wing: the largest share
        victim.faults.kill("silent", on_mission_seq=5)
        run = FleetRun(config, RunRecorder(None),
                       options=RunOptions(start=True, connect_timeout_s=10, lost_after_s=1.0,
                                          survey_timeout_s=90))
        result = run.run()
    lost = config.vehicles[2].name
    assert result.vehicles[lost].state is VehicleState.LOST
    assert result.vehicles[lost].sm.reason == "link silent"
    assert result.renegotiations == 1
    assert any("resumed" in e for e in result.events)
    assert result.covered_fraction is not None and result.covered_fraction >= 0.99


def test_signed_fleet_uploads_and_flies(tmp_path):
    config = load_fleet(write_fleet(tmp_path, vehicles=2, signed=True))
    with simulated_fleet(config, homes(config), FAST) as sims:
        run = FleetRun(config, RunRecorder(None),
                       options=RunOptions(start=False, connect_timeout_s=10))
        result = run.run()
        assert all(s.link_stats().unsigned_rejected == 0 for s in sims.vehicles)
    assert result.all_verified


def test_vehicle_whose_upload_cannot_be_verified_is_reported_and_never_started(tmp_path):
    from dataclasses import replace

    from fleet.simulation import sim_config_for
    from mavlink_io.sim import MissionServerSettings, SimFleet

    config = load_fleet(write_fleet(tmp_path, vehicles=2))
    # Without its zone the quad has a real piece of the field (with it, every cut left it
    # a sliver of its side and it stands down: idle, nothing to refuse).
    config = replace(config, vehicles=tuple(replace(v, no_fly_zones=())
                                            for v in config.vehicles))
    h = homes(config)
    # FASTER: the vehicle that can fly surveys the whole field alone.
    configs = [sim_config_for(v, i, h[v.name], FASTER, None)
               for i, v in enumerate(config.vehicles)]
    # The second vehicle has room for 5 items only: its mission is refused (NO_SPACE).
    configs[1] = replace(configs[1], mission_server=MissionServerSettings(mission_capacity=5))
    with SimFleet(configs) as sims:
        result = FleetRun(config, RunRecorder(None),
                          options=RunOptions(start=True, connect_timeout_s=10,
                                             survey_timeout_s=60, upload_attempts=2)).run()
        refused = sims.vehicles[1].state
    good, bad = (result.vehicles[v.name] for v in config.vehicles)
    assert good.verified and good.state is VehicleState.DONE
    assert bad.state is VehicleState.NOT_VERIFIED and not bad.started
    assert "no space" in (bad.upload_error or "") and "no space" in (bad.error or "")
    assert not refused.armed and refused.flight_time_s == 0
    assert not result.all_verified
    # Its part was handed to the vehicle that could fly: the whole field is still covered.
    assert result.renegotiations == 1
    assert result.covered_fraction is not None and result.covered_fraction >= 0.99


def test_a_vehicle_whose_geofence_is_refused_stays_on_the_ground(tmp_path):
    """The wing's autopilot has room for 3 fence items only: its fence is refused, so its
    mission does not count as verified (it would turn outside the area held by nothing);
    the others' missions are unaffected."""
    from dataclasses import replace

    from fleet.simulation import sim_config_for
    from mavlink_io.sim import MissionServerSettings, SimFleet

    config = load_fleet(write_fleet(tmp_path, extra_vehicle_keys={2: "turnaround_m = 30"}))
    h = homes(config)
    configs = [sim_config_for(v, i, h[v.name], FAST, None)
               for i, v in enumerate(config.vehicles)]
    configs[2] = replace(configs[2], mission_server=replace(
        MissionServerSettings.for_autopilot("ardupilot"), fence_capacity=3))
    with SimFleet(configs):
        result = FleetRun(config, RunRecorder(None),
                          options=RunOptions(start=False, connect_timeout_s=10)).run()
    wing = result.vehicles["wing"]
    assert wing.state is VehicleState.NOT_VERIFIED and not wing.verified
    assert "geofence upload failed" in (wing.upload_error or "") and wing.fence_items == 0
    assert all(result.vehicles[n].verified for n in ("hexa", "quad"))
    assert not result.all_verified


def test_tcp_udpin_and_udpout_vehicles_in_one_fleet(tmp_path):
    import re

    from fleet_files import free_udp_port

    path = write_fleet(tmp_path)
    text = path.read_text()
    conns = re.findall(r'connection = "(udpout:127.0.0.1:\d+)"', text)
    text = text.replace(conns[0], f"tcp:127.0.0.1:{free_udp_port()}")
    text = text.replace(conns[1], f"udpin:127.0.0.1:{free_udp_port()}")
    path.write_text(text)
    config = load_fleet(path)
    with simulated_fleet(config, homes(config), FAST):
        result = FleetRun(config, RunRecorder(None),
                          options=RunOptions(start=False, connect_timeout_s=8)).run()
    assert [v.connection.split(":")[0] for v in config.vehicles] == ["tcp", "udpin", "udpout"]
    assert result.all_verified
    assert all(r.state is VehicleState.VERIFIED for r in result.vehicles.values())


def test_a_plane_whose_mission_ends_circling_home_is_done_once_it_got_there(tmp_path):
    path = write_fleet(tmp_path, vehicles=1)
    text = path.read_text().replace('no_fly_zones = ["nofly.geojson"]', "")
    # A wing lands by default; this one ends in RTL, which ArduPlane flies as a loiter.
    path.write_text(text.replace("min_turn_radius_m = 0.0",
                                 'min_turn_radius_m = 20.0\nend = "rtl"'))
    config = load_fleet(path)
    assert config.vehicles[0].min_turn_radius_m == 20.0
    with simulated_fleet(config, homes(config), FASTER):
        result = FleetRun(config, RunRecorder(None),
                          options=RunOptions(start=True, connect_timeout_s=10,
                                             survey_timeout_s=90)).run()
    (plane,) = result.vehicles.values()
    assert plane.state is VehicleState.DONE and plane.sm.reason == "loitering at home"
    assert plane.assignment.ending == 20  # NAV_RETURN_TO_LAUNCH: ArduPlane circles home
    assert any("done (loitering at home)" in e for e in result.events)
    # Flown to the end (its Dubins turns leave a few corners: coverage, not the point
    # here). The track is sampled as telemetry arrives, in wall-clock time at 100x: on a
    # loaded machine (the suite on 2 cores beside a benchmark) it read 0.9794, not 0.98.
    assert result.covered_fraction >= 0.975 and plane.flown_m > 2000


def test_a_vehicle_without_the_key_is_reported_as_a_signing_problem(tmp_path):
    from dataclasses import replace

    from fleet.errors import LinkFailure

    config = load_fleet(write_fleet(tmp_path, vehicles=1, signed=True))
    holds_no_key = replace(config, signing_key_file=None)
    with simulated_fleet(holds_no_key, homes(config), FAST):
        run = FleetRun(config, RunRecorder(None),
                       options=RunOptions(start=False, connect_timeout_s=3))
        with pytest.raises(LinkFailure, match="arrive unsigned.*fleet keys provision"):
            run.run()
    assert "arrive unsigned" in run.runs["hexa"].sm.reason
