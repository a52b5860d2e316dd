"""A PX4 multicopter's mission writes each waypoint's acceptance radius into param2
(missions/flight_model.py: MultirotorModel.acceptance_radii_m), PX4 keeps it and flies by
it (src/modules/navigator/mission_block.cpp), and the run still verifies on the first
attempt. Against the simulator's PX4 flavour, which rounds each corner by the radius the
item holds (mavlink_io/sim/kinematics.py): with NAV_ACC_RAD's 10 m the lane changes of a
real PX4 SIH quad cut 7 m into the area's edge and the survey covered 99.51 %."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fleet_files import free_udp_port, latlon, polygon_geojson

from fleet.config import load_fleet
from fleet.flight_models import flight_model_for
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.run import FleetRun, RunOptions
from fleet.run_recorder import RunRecorder
from fleet.simulation import SimOptions, simulated_fleet
from fleet.vehicle_state import VehicleState
from missions.items import MavCmd

pytestmark = pytest.mark.slow

FIELD_M = [(0, 0), (240, 0), (240, 100), (160, 100), (160, 180), (0, 180)]  # an L


def write_px4_fleet(folder) -> object:
    (folder / "field.geojson").write_text(polygon_geojson(FIELD_M))
    start = latlon(-20, -20)
    (folder / "fleet.toml").write_text("\n".join([
        "[survey]", 'area = "field.geojson"', "altitude_m = 25", "",
        "[negotiation]", "seed = 3", "", "[output]", 'folder = "out"', "",
        "[[vehicles]]", 'name = "px4quad"',
        f'connection = "udpout:127.0.0.1:{free_udp_port()}"', "system_id = 1",
        'autopilot = "px4"', "cruise_speed_m_s = 10", "endurance_s = 1200", "swath_m = 30",
        f"start = [{start[0]}, {start[1]}]", ""]))
    return load_fleet(folder / "fleet.toml")


def test_a_px4_quad_flies_its_written_acceptance_radii_and_covers_the_field(tmp_path):
    config = write_px4_fleet(tmp_path)
    survey = load_survey(config)
    homes = {n: (p.latitude_deg, p.longitude_deg)
             for n, p in starts_from_config(config, survey).items()}
    with simulated_fleet(config, homes, SimOptions(time_scale=40.0,
                                                   position_rate_hz=40.0)) as sims:
        run = FleetRun(config, RunRecorder(None),
                       options=RunOptions(start=True, connect_timeout_s=10, lost_after_s=2,
                                          survey_timeout_s=120))
        result = run.run()
        (sim,) = sims.vehicles
        track = np.array([survey.frame.to_local(p.latitude_deg, p.longitude_deg)
                          for p in sim.track() if p.relative_altitude_m > 20.0])
    (report,) = result.vehicles.values()
    assert report.verified and report.attempts == 1, report  # param2 reads back as sent
    assert report.state is VehicleState.DONE and result.outcome == "ok"
    assert result.covered_fraction is not None and result.covered_fraction >= 0.999
    # Every waypoint holds the radius the flight model gave its corner; the lane
    # changes get the 2 m floor, and the estimate was costed with the same radii.
    mission = result.plan.vehicles["px4quad"].mission
    model = flight_model_for(config.vehicles[0])
    waypoints = [item for item in mission.items if item.command == MavCmd.NAV_WAYPOINT]
    expected = model.acceptance_radii_m(mission.waypoints_m)[1:-1]
    assert [w.param2 for w in waypoints] == pytest.approx(expected.tolist())
    assert sum(w.param2 == 2.0 for w in waypoints) >= 8
    # The simulated PX4 rounded each corner by that radius (a circle tangent to both
    # legs r from the corner), not by NAV_ACC_RAD: at a 90° lane change its track passes
    # 2 (√2 − 1) = 0.83 m off the corner, where 10 m would give 4.1 m.
    points = [np.array(survey.frame.to_local(w.latitude_deg, w.longitude_deg))
              for w in waypoints]
    checked = 0
    for before, corner, after, w in zip(points, points[1:], points[2:], waypoints[1:],
                                        strict=False):
        u, v = corner - before, after - corner
        turn = math.acos(float(np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1, 1)))
        if not math.radians(60) < turn < math.radians(120) or w.param2 <= 0:
            continue
        if sum(float(np.hypot(*(p - corner))) < 1.0 for p in points) > 1:
            continue  # a spur's root, flown through on the way out
        half = (math.pi - turn) / 2.0
        apex_m = w.param2 / math.cos(half) - w.param2 * math.tan(half)
        stock_apex_m = apex_m * 10.0 / w.param2  # the same corner at NAV_ACC_RAD
        closest = float(np.min(np.hypot(*(track - corner).T)))
        # Track points come once a simulated second, so the closest one lies a little
        # beyond the arc's apex.
        assert apex_m - 0.05 < closest < min(apex_m + 0.4, stock_apex_m - 1.0), (
            corner, w.param2, closest)
        checked += 1
    assert checked >= 4


def test_the_rtl_mode_after_the_last_waypoint_is_the_missions_own_end():
    """PX4 flies its mission's RTL item in its RTL mode, and on real PX4 SIH that
    heartbeat once came before the MISSION_CURRENT naming the item: the run took it for
    a failsafe ("lost ... failsafe (mode RTL) at item 23") after covering 100 %. Once
    the last waypoint is current and reached, the mission is at its end."""
    from shapely.geometry import box

    from fleet.run import FleetRun
    from fleet.vehicle_state import Assignment
    from mavlink_io.telemetry import MissionProgress
    from missions.items import MissionItem

    items = (MissionItem(0, MavCmd.NAV_TAKEOFF, latitude_e7=404500000, longitude_e7=-37500000,
                         altitude_m=25.0),
             MissionItem(1, 178, frame=2, param1=1.0, param2=6.0),
             *(MissionItem(i, MavCmd.NAV_WAYPOINT, param2=2.0, latitude_e7=404500000 + 900 * i,
                           longitude_e7=-37500000, altitude_m=25.0) for i in (2, 3, 4)),
             MissionItem(5, MavCmd.NAV_RETURN_TO_LAUNCH, frame=2))
    a = Assignment(box(0, 0, 10, 10), items, 0)
    assert a.return_index == 5

    def at(current: int, reached: int | None) -> bool:
        return FleetRun._past_last_waypoint(a, MissionProgress(current, reached, 6, 0.0))

    assert at(4, 4)                 # the last waypoint reached: the RTL that follows is ours
    assert not at(4, 3)             # flying the last leg: an RTL now is a failsafe
    assert not at(3, 3) and not at(2, None)
    assert not FleetRun._past_last_waypoint(a, None)
