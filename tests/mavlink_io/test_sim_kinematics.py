"""The airframe models: how the simulated vehicle flies like ArduCopter, PX4 and
ArduPlane (mavlink_io/sim/kinematics.py through VehicleModel), without sockets."""

from __future__ import annotations

import math

import pytest

from mavlink_io.sim import geo
from mavlink_io.sim.kinematics import GRAVITY_M_S2, FixedWingFlight, MultirotorFlight
from mavlink_io.sim.vehicle_model import Behaviour, LandedState, VehicleModel, VehicleParams
from mavlink_io.sim.vehicle_types import VehicleState
from mavlink_io.types import MissionItem


def _true_airspeed(state) -> float:
    """AIRSPEED_CRUISE 22 m/s is an equivalent airspeed: flown as TAS (AP_TECS.cpp)."""
    return 22.0 * FixedWingFlight.eas2tas(state.altitude_amsl_m)

HOME = (47.0, 8.0, 400.0)
TAKEOFF, LAND, RTL, LOITER_UNLIM, DO_LAND_START = 22, 21, 20, 17, 189


def wp(seq: int, north_m: float, east_m: float, alt_m: float = 20.0, command: int = 16,
       **kw: float) -> MissionItem:
    lat, lon = geo.moved_deg(HOME[0], HOME[1], north_m, east_m)
    return MissionItem(seq, command, latitude_e7=round(lat * 1e7), longitude_e7=round(lon * 1e7),
                       altitude_m=alt_m, **kw)


def local(s: VehicleState) -> tuple[float, float]:
    return geo.offset_m(HOME[0], HOME[1], s.latitude_deg, s.longitude_deg)


def fly(params: VehicleParams, items: list[MissionItem], seconds: float,
        dt_s: float = 0.1) -> tuple[VehicleModel, list, list[VehicleState]]:
    model = VehicleModel(params, HOME)
    model.load_mission(items)
    model.set_behaviour(Behaviour.MISSION)
    model.arm()
    events, states = [], []
    for _ in range(round(seconds / dt_s)):
        events.extend(model.step(dt_s))
        states.append(model.state())
    return model, events, states


def copter(flight: MultirotorFlight | None = None, **kw: object) -> VehicleParams:
    return VehicleParams(cruise_speed_m_s=10.0, flight=flight or MultirotorFlight.arducopter(),
                         **kw)  # type: ignore[arg-type]


def plane(**kw: object) -> VehicleParams:
    return VehicleParams(cruise_speed_m_s=22.0, flight=FixedWingFlight.arduplane(),
                         takeoff_altitude_m=50.0, rtl_altitude_m=60.0, **kw)  # type: ignore[arg-type]


def test_copter_slows_at_a_right_angle_corner_to_the_corner_speed() -> None:
    flight = MultirotorFlight.arducopter()
    _, events, states = fly(copter(flight, mission_end="hold"),
                            [wp(0, 0, 0), wp(1, 200, 0), wp(2, 200, 200)], 90.0)
    assert [e.seq for e in events if e.kind == "item_reached"] == [0, 1, 2]
    at_corner = min(states, key=lambda s: math.dist(local(s), (200.0, 0.0)))
    mid_leg = min(states, key=lambda s: math.dist(local(s), (100.0, 0.0)))
    v_corner = flight.corner_speed_m_s(90.0, cruise_m_s=10.0)
    assert 3.0 < v_corner < 6.0  # sqrt(WPNAV_ACCEL_C x turn radius), radius from WPNAV_RADIUS
    assert at_corner.ground_speed_m_s == pytest.approx(v_corner, abs=0.3)
    assert mid_leg.ground_speed_m_s == pytest.approx(10.0, abs=1e-6)
    # The turn's apex passes WPNAV_RADIUS from the corner (SCurve.cpp's condition).
    closest = min(math.dist(local(s), (200.0, 0.0)) for s in states)
    assert closest == pytest.approx(flight.waypoint_radius_m, abs=0.05)


def test_copter_leg_time_matches_the_analytic_s_curve() -> None:
    flight = MultirotorFlight.arducopter()
    length_m, v, a, j = 400.0, 10.0, flight.accel_m_s2, flight.jerk_m_s3
    _, _, states = fly(copter(flight, mission_end="hold"), [wp(0, 0, 0), wp(1, length_m, 0)], 80.0)
    start = next(s.sim_time_s for s in states if s.relative_altitude_m >= 20.0 - 1e-9)
    end = next(s.sim_time_s for s in states if local(s)[0] >= length_m - 1e-6)
    # Rest to rest: cruise time plus, per speed change, v/A + A/J, halved over the two.
    analytic_s = length_m / v + v / a + a / j
    assert end - start == pytest.approx(analytic_s, rel=0.02)
    assert end - start > length_m / v + v / a  # slower than the trapezoid: the jerk limit


def test_px4_accepts_a_waypoint_within_nav_acc_rad_and_cuts_the_corner() -> None:
    flight = MultirotorFlight.px4()
    _, events, states = fly(copter(flight, mission_end="hold"),
                            [wp(0, 0, 0), wp(1, 200, 0), wp(2, 200, 200)], 90.0)
    assert [e.seq for e in events if e.kind == "item_reached"] == [0, 1, 2]
    # The turn is the circle tangent to both legs NAV_ACC_RAD from the corner: its apex
    # passes r (1 / sin 45 - 1) = 4.1 m from it; it is reached on entering that turn.
    closest = min(math.dist(local(s), (200.0, 0.0)) for s in states)
    assert closest == pytest.approx(flight.waypoint_radius_m * (math.sqrt(2) - 1), abs=0.05)
    at_corner = min(states, key=lambda s: math.dist(local(s), (200.0, 0.0)))
    assert at_corner.ground_speed_m_s == pytest.approx(flight.corner_speed_m_s(90.0, 10.0))
    entered = next(s for s in states if s.mission_seq == 2)
    assert math.dist(local(entered), (200.0, 0.0)) <= flight.waypoint_radius_m + 1.0


@pytest.mark.parametrize("param2_m", [2.0, 5.5])
def test_px4_takes_a_waypoint_param2_over_nav_acc_rad(param2_m: float) -> None:
    # mission_block.cpp: a rotary wing's item acceptance radius (param2 > 0) replaces
    # NAV_ACC_RAD, for the acceptance and for the corner speed the smoothing plans.
    flight = MultirotorFlight.px4()
    _, events, states = fly(copter(flight, mission_end="hold"),
                            [wp(0, 0, 0), wp(1, 200, 0, param2=param2_m), wp(2, 200, 200)],
                            120.0)
    assert [e.seq for e in events if e.kind == "item_reached"] == [0, 1, 2]
    closest = min(math.dist(local(s), (200.0, 0.0)) for s in states)
    assert closest == pytest.approx(param2_m * (math.sqrt(2) - 1), abs=0.05)
    at_corner = min(states, key=lambda s: math.dist(local(s), (200.0, 0.0)))
    # sqrt(MPC_XY_TRAJ_P * MPC_ACC_HOR * param2 * tan 45 deg)
    assert at_corner.ground_speed_m_s == pytest.approx(math.sqrt(0.5 * 3.0 * param2_m), abs=0.05)
    entered = next(s for s in states if s.mission_seq == 2)
    assert math.dist(local(entered), (200.0, 0.0)) <= param2_m + 1.0


def test_px4_brakes_on_its_trajectory_curve_and_trails_its_trajectory_early_in_a_leg() -> None:
    flight = MultirotorFlight.px4()
    _, _, states = fly(copter(flight, mission_end="hold"), [wp(0, 0, 0), wp(1, 300, 0)], 120.0,
                       dt_s=0.05)
    on_leg = [s for s in states if s.relative_altitude_m >= 20.0 - 1e-9 and local(s)[0] > 0.1]
    # TrajMath computeMaxSpeedFromDistance: 8 m out, v² + 9 v = 2 · 3 · 8 → 3.76 m/s (an
    # S-curve at the same limits would still be at cruise: it needs 8.25 m from 6 m/s).
    at_8m = min(on_leg, key=lambda s: abs(local(s)[0] - (300.0 - 8.0)))
    assert at_8m.ground_speed_m_s == pytest.approx(flight.curve_speed_m_s(8.0, 0.0), abs=0.35)
    assert flight.curve_speed_m_s(8.0, 0.0) == pytest.approx(3.76, abs=0.01)
    # 150 m into the leg it is still short of cruise by the decaying deficit.
    mid = min(on_leg, key=lambda s: abs(local(s)[0] - 150.0))
    assert 10.0 - 0.5 < mid.ground_speed_m_s < 10.0 - 0.01


def test_arducopter_ignores_a_waypoint_param2() -> None:
    flight = MultirotorFlight.arducopter()
    _, _, states = fly(copter(flight, mission_end="hold"),
                       [wp(0, 0, 0), wp(1, 200, 0, param2=8.0), wp(2, 200, 200)], 90.0)
    closest = min(math.dist(local(s), (200.0, 0.0)) for s in states)
    assert closest == pytest.approx(flight.waypoint_radius_m, abs=0.05)  # WPNAV_RADIUS


def test_track_is_the_same_whatever_the_step_length() -> None:
    """The time scale only changes how much simulated time one call steps."""
    items = [wp(0, 0, 0), wp(1, 150, 0), wp(2, 150, 40), wp(3, 0, 40)]

    def final(params: VehicleParams, dt_s: float) -> tuple[float, float, float, float]:
        _, _, states = fly(params, items, 60.0, dt_s)
        s = states[-1]
        return s.latitude_deg, s.longitude_deg, s.relative_altitude_m, s.flight_time_s

    for params in (copter(mission_end="hold"), plane()):
        fine = final(params, 0.02)
        assert final(params, 0.5) == pytest.approx(fine, abs=1e-12)
        assert final(params, 3.0) == pytest.approx(fine, abs=1e-12)


def test_plane_turns_no_tighter_than_its_bank_limit_and_never_slows() -> None:
    params = plane(mission_end="hold")
    flight = params.flight
    assert isinstance(flight, FixedWingFlight)
    items = [MissionItem(0, TAKEOFF, altitude_m=50.0), wp(1, 300, 0, 50), wp(2, 500, 0, 50),
             wp(3, 500, 300, 50), wp(4, 0, 300, 50)]
    _, _, states = fly(params, items, 200.0)
    airborne = [s for s in states if s.relative_altitude_m > 0.5]
    assert all(s.ground_speed_m_s == pytest.approx(_true_airspeed(s), rel=5e-3) for s in airborne)
    radius_m = 22.0 ** 2 / (GRAVITY_M_S2 * math.tan(math.radians(flight.roll_limit_deg)))
    for a, b in zip(airborne, airborne[1:], strict=False):
        turn_rad = abs(math.radians((b.heading_deg - a.heading_deg + 180.0) % 360.0 - 180.0))
        if turn_rad > 1e-9:
            flown_m = 22.0 * (b.sim_time_s - a.sim_time_s)
            assert flown_m / turn_rad >= radius_m * (1 - 1e-6)
    turning = [s for s in airborne if 100 < local(s)[1] < 200 and local(s)[0] > 450]
    assert turning, "it flew the second corner"


def test_plane_turns_early_and_overshoots_lanes_closer_than_two_turn_radii() -> None:
    params = plane()
    flight = params.flight
    assert isinstance(flight, FixedWingFlight)
    spacing_m = 40.0
    assert spacing_m < 2 * flight.min_turn_radius_m(22.0)
    items = [MissionItem(0, TAKEOFF, altitude_m=50.0), wp(1, 300, 0, 50), wp(2, 900, 0, 50),
             wp(3, 900, spacing_m, 50), wp(4, 300, spacing_m, 50)]
    _, events, states = fly(params, items, 120.0)
    assert [e.seq for e in events if e.kind == "item_reached"][:5] == [0, 1, 2, 3, 4]
    on_second_lane = [local(s) for s in states if s.mission_seq == 4]
    # The L1 lead: it leaves the first pass well before its end...
    assert max(local(s)[0] for s in states if s.mission_seq <= 2) < 900.0 - 30.0
    # ...and swings past the next lane before it settles on it.
    overshoot_m = max(e for _, e in on_second_lane) - spacing_m
    assert overshoot_m > 10.0
    settled = [abs(e - spacing_m) for n, e in on_second_lane if 400.0 < n < 600.0]
    assert settled and max(settled) < 2.0  # and it does settle


def test_arduplane_rtl_loiters_over_home_for_good() -> None:
    params = plane()
    flight = params.flight
    assert isinstance(flight, FixedWingFlight)
    items = [MissionItem(0, TAKEOFF, altitude_m=50.0), wp(1, 600, 0, 50), MissionItem(2, RTL)]
    model, events, states = fly(params, items, 900.0, dt_s=0.5)
    kinds = [e.kind for e in events]
    assert "landed" not in kinds and "disarmed" not in kinds
    assert model.behaviour is Behaviour.RETURN
    late = states[-300:]  # the last 150 s
    assert all(s.armed and s.landed_state is LandedState.IN_AIR for s in late)
    assert all(s.ground_speed_m_s == pytest.approx(_true_airspeed(s), rel=5e-3) for s in late)
    radii = [math.hypot(*local(s)) for s in late]
    assert min(radii) > flight.loiter_radius_m - 5 and max(radii) < flight.loiter_radius_m + 5
    assert late[-1].relative_altitude_m == pytest.approx(60.0)  # at the RTL altitude


def test_loiter_unlimited_circles_its_point_at_its_radius() -> None:
    params = plane()
    items = [MissionItem(0, TAKEOFF, altitude_m=50.0),
             wp(1, 400, 0, 50, command=LOITER_UNLIM, param3=120.0)]
    model, _, states = fly(params, items, 600.0, dt_s=0.5)
    radii = [math.dist(local(s), (400.0, 0.0)) for s in states[-200:]]
    assert min(radii) > 115 and max(radii) < 125
    assert model.state().mission_seq == 1 and model.state().armed


def test_plane_takes_off_climbing_then_lands_at_the_end_of_a_landing_sequence() -> None:
    params = plane()
    flight = params.flight
    assert isinstance(flight, FixedWingFlight)
    items = [MissionItem(0, TAKEOFF, altitude_m=50.0), wp(1, 800, 0, 50),
             MissionItem(2, DO_LAND_START), wp(3, 800, 300, 40), wp(4, 0, 300, 40),
             wp(5, -600, 300, 0, command=LAND)]
    model, events, states = fly(params, items, 400.0, dt_s=0.5)
    climbing = [s for s in states if 1.0 < s.relative_altitude_m < 45 and s.mission_seq == 0]
    assert climbing and all(0 < s.climb_rate_m_s <= flight.climb_rate_m_s + 1e-9
                            and s.ground_speed_m_s == pytest.approx(_true_airspeed(s), rel=5e-3) for s in climbing)
    kinds = [e.kind for e in events]
    assert "mission_complete" in kinds and kinds[-2:] == ["landed", "disarmed"]
    touchdown = next(s for s in states if s.mission_seq == 5 and s.relative_altitude_m == 0.0)
    north_m, east_m = local(touchdown)
    assert abs(east_m - 300.0) < 5.0 and -620.0 < north_m < -560.0
    assert not model.state().armed


def test_copter_rtl_climbs_returns_and_lands_then_disarms() -> None:
    for flight in (MultirotorFlight.arducopter(), MultirotorFlight.px4()):
        params = copter(flight, rtl_altitude_m=30.0)
        model, events, states = fly(params, [wp(0, 300, 0, 20.0), MissionItem(1, RTL)], 200.0)
        s = model.state()
        assert not s.armed and s.landed_state is LandedState.ON_GROUND
        assert math.hypot(*local(s)) < 0.01
        assert max(p.relative_altitude_m for p in states) == pytest.approx(30.0)
        assert [e.kind for e in events][-2:] == ["landed", "disarmed"]
        # The last metres at the landing speed (LAND_SPEED / MPC_LAND_SPEED).
        low = [p for p in states if 0 < p.relative_altitude_m < 2.0 and p.climb_rate_m_s < 0]
        assert low and all(p.climb_rate_m_s == pytest.approx(-flight.land_speed_m_s)
                           for p in low[1:-1])


def test_plane_loiter_turns_circles_that_many_times_then_flies_on() -> None:
    params = plane(mission_end="hold")
    flight = params.flight
    assert isinstance(flight, FixedWingFlight)
    items = [MissionItem(0, TAKEOFF, altitude_m=50.0),
             wp(1, 500, 0, 50, command=18, param1=2.0, param3=100.0),  # NAV_LOITER_TURNS
             wp(2, 500, 1500, 50)]
    _, events, states = fly(params, items, 400.0, dt_s=0.5)
    assert [e.seq for e in events if e.kind == "item_reached"][:3] == [0, 1, 2]
    circling = [s for s in states if s.mission_seq == 1 and math.dist(local(s), (500, 0)) < 110]
    circle_s = 2 * math.pi * 100.0 / 22.0
    # Two circles, plus the capture of the circle from the approach.
    assert 1.8 * circle_s < len(circling) * 0.5 < 2.6 * circle_s


def test_copter_told_to_hold_mid_leg_brakes_to_a_stop() -> None:
    flight = MultirotorFlight.arducopter()
    model = VehicleModel(copter(flight), HOME)
    model.load_mission([wp(0, 0, 0), wp(1, 500, 0)])
    model.set_behaviour(Behaviour.MISSION)
    model.arm()
    while model.state().ground_speed_m_s < 10.0 - 1e-9:
        model.step(0.1)
    where = local(model.state())[0]
    model.set_behaviour(Behaviour.HOLD)
    speeds = []
    for _ in range(80):
        model.step(0.1)
        speeds.append(model.state().ground_speed_m_s)
    assert speeds[0] == pytest.approx(10.0 - flight.accel_m_s2 * 0.1)
    assert speeds[-1] == 0.0 and all(b <= a for a, b in zip(speeds, speeds[1:], strict=False))
    stopped_after_m = local(model.state())[0] - where
    assert stopped_after_m == pytest.approx(10.0 ** 2 / (2 * flight.accel_m_s2), abs=1.0)


@pytest.mark.parametrize("flight", [MultirotorFlight.arducopter(), MultirotorFlight.px4()])
@pytest.mark.parametrize(("from_m_s", "to_m_s"), [(10.0, 0.0), (10.0, 4.9), (3.0, 0.0), (1.0, 0.5)])
def test_s_curve_profile_braking_distance_and_speed_limit_agree(
        flight: MultirotorFlight, from_m_s: float, to_m_s: float) -> None:
    from mavlink_io.sim.kinematics import s_curve_speed_m_s

    dt_s, t_s, flown_m = 1e-3, 0.0, 0.0
    speed = from_m_s
    while speed > to_m_s + 1e-9:
        t_s += dt_s
        nxt = s_curve_speed_m_s(flight, from_m_s, to_m_s, t_s)
        assert nxt <= speed + 1e-12  # never speeds up while slowing
        assert (speed - nxt) / dt_s <= flight.accel_m_s2 + 1e-6  # within the acceleration
        flown_m += 0.5 * (speed + nxt) * dt_s
        speed = nxt
    stop_m = flight.braking_distance_m(from_m_s, to_m_s)
    assert flown_m == pytest.approx(stop_m, rel=1e-3)
    # The speed limit before a stop is the inverse of the braking distance.
    assert flight.speed_for_distance_m_s(stop_m, to_m_s) == pytest.approx(from_m_s, rel=1e-6)
