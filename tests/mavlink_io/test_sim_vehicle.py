"""The kinematic model and flight plans, without sockets: fast and exact."""

from __future__ import annotations

import math

import pytest

from mavlink_io.sim import geo
from mavlink_io.sim.flight_plan import SegmentKind, plan_item
from mavlink_io.sim.vehicle_model import (
    Behaviour,
    LandedState,
    MissionState,
    VehicleModel,
    VehicleParams,
    VehicleRefused,
)
from mavlink_io.types import MissionItem

HOME = (47.0, 8.0, 400.0)


def wp(seq: int, north_m: float, east_m: float, alt_m: float = 20.0, **kw: float) -> MissionItem:
    lat, lon = geo.moved_deg(HOME[0], HOME[1], north_m, east_m)
    return MissionItem(seq, 16, latitude_e7=round(lat * 1e7), longitude_e7=round(lon * 1e7),
                       altitude_m=alt_m, **kw)


def fly(model: VehicleModel, seconds: float, dt_s: float = 0.5) -> list:
    events = []
    for _ in range(round(seconds / dt_s)):
        events.extend(model.step(dt_s))
    return events


def test_geo_agrees_with_the_wgs84_geodesic_over_survey_distances() -> None:
    from pyproj import Geod  # the reference only: mavlink_io itself must not use pyproj

    geod = Geod(ellps="WGS84")
    for north_m, east_m in [(800.0, -600.0), (0.0, 2000.0), (-1500.0, 10.0)]:
        lat, lon = geo.moved_deg(*HOME[:2], north_m=north_m, east_m=east_m)
        _, _, distance_m = geod.inv(HOME[1], HOME[0], lon, lat)
        assert distance_m == pytest.approx(math.hypot(north_m, east_m), abs=0.05)
        north, east = geo.offset_m(*HOME[:2], lat, lon)
        assert (north, east) == pytest.approx((north_m, east_m), abs=0.005)


def test_mission_is_flown_at_cruise_speed_through_every_waypoint() -> None:
    model = VehicleModel(VehicleParams(cruise_speed_m_s=5.0, climb_rate_m_s=2.0,
                                       descent_rate_m_s=1.0, track_interval_s=1.0), HOME)
    items = [MissionItem(0, 22, altitude_m=20.0), wp(1, 100, 0), wp(2, 100, 100), wp(3, 0, 100)]
    model.load_mission(items)
    model.set_behaviour(Behaviour.MISSION)
    model.arm()
    events = fly(model, 120.0)
    reached = [e.seq for e in events if e.kind == "item_reached"]
    assert reached == [0, 1, 2, 3]
    # 10 s climb + 3 legs of 100 m at 5 m/s + 20 s descent, then it disarms on the ground.
    assert model.state().armed is False and model.state().flight_time_s == pytest.approx(90.5, abs=0.6)
    track = model.track
    for item in items[1:]:
        assert any(abs(p.latitude_deg * 1e7 - item.latitude_e7) < 0.5
                   and abs(p.longitude_deg * 1e7 - item.longitude_e7) < 0.5
                   and p.relative_altitude_m == pytest.approx(20.0) for p in track), item
    # Between corners the speed is the cruise speed.
    legs = [(a, b) for a, b in zip(track, track[1:], strict=False)
            if a.mission_seq == b.mission_seq == 2 and b.time_s > a.time_s]
    speeds = [math.hypot(*geo.offset_m(a.latitude_deg, a.longitude_deg, b.latitude_deg,
                                       b.longitude_deg)) / (b.time_s - a.time_s) for a, b in legs]
    assert speeds and all(s == pytest.approx(5.0, rel=1e-3) for s in speeds)


def test_large_steps_lose_no_distance() -> None:
    """One 100 s step flies the same mission as 200 half-second steps."""
    def run(dt_s: float) -> tuple[float, float, float]:
        model = VehicleModel(VehicleParams(mission_end="hold"), HOME)
        model.load_mission([wp(0, 300, 0), wp(1, 300, 300), wp(2, 0, 300), wp(3, 0, 600)])
        model.set_behaviour(Behaviour.MISSION)
        model.arm()
        fly(model, 100.0, dt_s)
        s = model.state()
        return s.latitude_deg, s.longitude_deg, s.flight_time_s

    fine, coarse = run(0.5), run(100.0)
    assert fine == pytest.approx(coarse, abs=1e-9)


def test_change_speed_jump_and_hold_time() -> None:
    model = VehicleModel(VehicleParams(cruise_speed_m_s=10.0, mission_end="hold"), HOME)
    model.load_mission([
        wp(0, 0, 0, 20.0),
        MissionItem(1, 178, param1=1.0, param2=2.0),  # DO_CHANGE_SPEED to 2 m/s
        wp(2, 20, 0, param1=5.0),  # hold 5 s there
        wp(3, 0, 0),
        MissionItem(4, 177, param1=2.0, param2=1.0),  # DO_JUMP back to 2, once
    ])
    model.set_behaviour(Behaviour.MISSION)
    model.arm()
    events = fly(model, 200.0)
    assert [e.seq for e in events if e.kind == "item_reached"] == [0, 2, 3, 2, 3]
    assert model.state().cruise_speed_m_s == 2.0
    assert model.state().mission_state is MissionState.COMPLETE
    assert model.behaviour is Behaviour.HOLD and model.state().armed
    done = next(e for e in events if e.kind == "mission_complete")
    assert done.seq == 4
    # 20 m climb at 3 m/s (6.7 s); 4 legs of 20 m at 2 m/s (40 s); 2 holds of 5 s (10 s):
    # the last corner is recorded at exactly that time.
    last_corner = [p for p in model.track if p.mission_seq == 3][-1]
    assert last_corner.time_s == pytest.approx(20 / 3 + 40 + 10, abs=0.005)  # 1e-7 deg grid


def test_return_to_launch_climbs_flies_home_and_lands() -> None:
    model = VehicleModel(VehicleParams(rtl_altitude_m=25.0), HOME)
    model.load_mission([wp(0, 200, 0, 10.0), MissionItem(1, 20)])
    model.set_behaviour(Behaviour.MISSION)
    model.arm()
    events = fly(model, 200.0)
    s = model.state()
    assert not s.armed and s.landed_state is LandedState.ON_GROUND
    assert (s.latitude_deg, s.longitude_deg) == pytest.approx(HOME[:2], abs=1e-9)
    assert max(p.relative_altitude_m for p in model.track) == pytest.approx(25.0)
    assert [e.kind for e in events][-2:] == ["landed", "disarmed"]


def test_home_slot_is_skipped_and_battery_drains_by_flight_time() -> None:
    params = VehicleParams(home_slot=True, battery_endurance_s=100.0,
                           battery_failsafe_fraction=0.0, mission_end="hold")
    model = VehicleModel(params, HOME)
    model.load_mission([wp(0, 0, 0, 0.0), wp(1, 50, 0)])
    assert model.state().mission_seq == 1  # seq 0 is home, never flown
    model.set_behaviour(Behaviour.MISSION)
    model.arm()
    fly(model, 40.0)
    s = model.state()
    assert s.battery_fraction == pytest.approx(0.6, abs=0.01)  # 40 of 100 s flown
    assert s.battery_voltage_v < 4 * 4.2 and s.battery_consumed_mah > 0


def test_battery_failsafe_returns_home() -> None:
    params = VehicleParams(battery_endurance_s=60.0, battery_failsafe_fraction=0.5,
                           mission_end="hold")
    model = VehicleModel(params, HOME)
    model.load_mission([wp(0, 1000, 0)])
    model.set_behaviour(Behaviour.MISSION)
    model.arm()
    events = fly(model, 40.0)
    assert any(e.kind == "text" and "battery" in e.text for e in events)
    assert model.behaviour is Behaviour.RETURN


def test_refusals_say_why() -> None:
    model = VehicleModel(VehicleParams(), HOME)
    with pytest.raises(VehicleRefused, match="no mission"):
        model.set_behaviour(Behaviour.MISSION)
    with pytest.raises(VehicleRefused, match="not armed"):
        model.takeoff(10.0)
    model.arm()
    model.takeoff(10.0)
    fly(model, 10.0)
    with pytest.raises(VehicleRefused, match="flying"):
        model.disarm()
    model.disarm(force=True)
    assert not model.state().armed
    with pytest.raises(ValueError, match="mission_end"):
        VehicleParams(mission_end="crash")


def test_takeoff_behaviour_climbs_then_holds() -> None:
    model = VehicleModel(VehicleParams(takeoff_altitude_m=12.0), HOME)
    model.arm()
    model.set_behaviour(Behaviour.TAKEOFF)
    assert model.state().landed_state is LandedState.TAKING_OFF
    events = fly(model, 10.0)
    assert model.state().relative_altitude_m == pytest.approx(12.0)
    assert model.behaviour is Behaviour.HOLD
    assert any(e.kind == "behaviour_changed" and e.behaviour is Behaviour.HOLD for e in events)


def test_plan_item_frames_and_zero_position() -> None:
    here = (47.0, 8.0, 30.0)
    amsl = MissionItem(0, 16, frame=0, latitude_e7=470001000, longitude_e7=80000000,
                       altitude_m=450.0)
    plan = plan_item(amsl, here=here, home=HOME, takeoff_altitude_m=10, rtl_altitude_m=15)
    assert plan.segments[0].relative_altitude_m == pytest.approx(50.0)  # 450 AMSL - 400 home
    here_wp = plan_item(MissionItem(0, 16, altitude_m=40.0), here=here, home=HOME,
                        takeoff_altitude_m=10, rtl_altitude_m=15)
    assert (here_wp.segments[0].latitude_deg, here_wp.segments[0].longitude_deg) == here[:2]
    land = plan_item(MissionItem(0, 21), here=here, home=HOME, takeoff_altitude_m=10,
                     rtl_altitude_m=15)
    assert [s.kind for s in land.segments] == [SegmentKind.DESCEND] and land.lands
