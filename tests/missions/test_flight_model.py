"""The flight model: corner speeds, S-curve legs, climbs, fixed-wing corners, and the
estimates and mission ends that use it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Point, box

from missions.coverage import MissionEnd, PlanningInputError, SwathSpacing, plan_survey
from missions.flight_model import (
    PX4_LEG_SETTLE_S,
    FixedWingModel,
    MultirotorModel,
    model_for,
    turn_radius_for,
)
from missions.geodesy import GeoPoint, LocalFrame
from missions.items import MavCmd

FRAME = LocalFrame(GeoPoint(40.45, -3.75))


def test_stock_values_are_the_autopilots():
    copter = MultirotorModel.ardupilot()
    # WPNAV_SPEED 1000 cm/s, WPNAV_ACCEL 250 cm/s², WPNAV_RADIUS 200 cm, SPEED_UP/DN 250/150.
    assert (copter.speed_m_s, copter.acceleration_m_s2, copter.waypoint_radius_m) == (10, 2.5, 2)
    assert (copter.climb_m_s, copter.descent_m_s) == (2.5, 1.5)
    assert copter.corner_acceleration_m_s2 == 5.0  # WPNAV_ACCEL_C 0 → 2 × WPNAV_ACCEL
    px4 = MultirotorModel.px4()
    # MPC_XY_CRUISE 5, MPC_ACC_HOR 3, NAV_ACC_RAD 10, MPC_Z_V_AUTO_UP/DN 3/1.5.
    assert (px4.speed_m_s, px4.acceleration_m_s2, px4.waypoint_radius_m) == (5, 3, 10)
    assert (px4.climb_m_s, px4.descent_m_s) == (3, 1.5)
    assert turn_radius_for(22.0, 45.0) == pytest.approx(22.0**2 / 9.80665)


def test_corner_speed_falls_with_the_turn_angle():
    for model in (MultirotorModel.ardupilot(), MultirotorModel.px4(speed_m_s=10.0)):
        angles = np.radians([0.0, 5.0, 30.0, 60.0, 90.0, 135.0, 180.0])
        speeds = np.asarray(model.corner_speed_m_s(angles))
        assert speeds[0] == model.speed_m_s and speeds[-1] == 0.0
        assert np.all(np.diff(speeds) <= 1e-12)
        assert 0.0 < speeds[4] < model.speed_m_s
    # PX4: √(MPC_XY_TRAJ_P · MPC_ACC_HOR · r · tan(α/2)) with α = 90° and r the 2 m the
    # mission writes into param2; NAV_ACC_RAD (10 m) when no radius is written.
    assert MultirotorModel.px4(speed_m_s=20.0).corner_speed_m_s(math.pi / 2) == pytest.approx(
        math.sqrt(0.5 * 3.0 * 2.0 * 1.0)
    )
    stock = MultirotorModel.px4(speed_m_s=20.0, corner_acceptance_m=0.0)
    assert stock.corner_speed_m_s(math.pi / 2) == pytest.approx(math.sqrt(0.5 * 3.0 * 10.0))
    # A larger waypoint radius lets the vehicle carry more speed through the corner.
    wide = MultirotorModel.ardupilot(waypoint_radius_m=8.0)
    assert wide.corner_speed_m_s(math.pi / 2) > MultirotorModel.ardupilot().corner_speed_m_s(
        math.pi / 2
    )


def test_a_straight_leg_pays_the_s_curve_ramps():
    copter = MultirotorModel.ardupilot()
    # 0 → 10 m/s at 2.5 m/s² with 1 m/s³ of jerk: 10/2.5 + 2.5/1 = 6.5 s over 32.5 m,
    # the same to stop: a 200 m leg takes 20 s + 6.5 s.
    assert copter.path_time_s(np.array([[0.0, 0.0], [200.0, 0.0]])) == pytest.approx(26.5)
    # A 10 m hop never reaches cruise: two 5 m jerk-limited ramps, a mean of ~1.5 m/s.
    short = copter.path_time_s(np.array([[0.0, 0.0], [10.0, 0.0]]))
    assert 10.0 / short < 2.0 and short < 10.0


def test_corners_cost_time_in_proportion_to_their_sharpness():
    copter = MultirotorModel.ardupilot()
    straight = copter.path_time_s(np.array([[0.0, 0.0], [200.0, 0.0], [400.0, 0.0]]))
    times = []
    for degrees in (10.0, 60.0, 90.0, 170.0):
        heading = math.radians(degrees)
        corner = np.array([[0.0, 0.0], [200.0, 0.0],
                           [200.0 + 200.0 * math.cos(heading), 200.0 * math.sin(heading)]])
        times.append(copter.path_time_s(corner))
    # At WPNAV_RADIUS 2 m a 10° corner is flown at cruise (its arc allows 51 m/s).
    assert straight == pytest.approx(times[0]) and times[0] < times[1] < times[2] < times[3]
    # A near reversal costs about a full stop and start (6.5 s) against a straight line.
    assert times[3] - straight == pytest.approx(6.5, abs=1.0)


def test_many_tiny_corners_cost_a_multirotor_speed():
    # 50 points 4 m apart along a circle of radius 30 m (a pond shore): at WPNAV_RADIUS
    # 2 m the copter cannot hold 10 m/s around it; its mean speed drops.
    copter = MultirotorModel.ardupilot()
    angles = np.linspace(0.0, 200.0 / 30.0, 51)
    shore = np.column_stack([30.0 * np.cos(angles), 30.0 * np.sin(angles)])
    length = float(np.hypot(*np.diff(shore, axis=0).T).sum())
    assert copter.path_time_s(shore) > 1.3 * (length / 10.0 + 6.5)


def test_fixed_wing_corners_round_at_the_turn_radius():
    wing = FixedWingModel(speed_m_s=22.0, turn_radius_m=50.0)
    # A right angle between long legs: the arc replaces 2R of polyline with πR/2.
    right = np.array([[0.0, 0.0], [500.0, 0.0], [500.0, 500.0]])
    assert wing.flown_length_m(right) == pytest.approx(1000.0 - 100.0 + 25.0 * math.pi)
    # A shoreline of 50 points 4 m apart, each turning 2°: about its own length, not a
    # Dubins loop per point (issue 8: 1,525 m costed as 17,336 m).
    headings = np.radians(2.0) * np.arange(50)
    steps = 4.0 * np.column_stack([np.cos(headings), np.sin(headings)])
    shore = np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
    length = float(np.hypot(*np.diff(shore, axis=0).T).sum())
    assert wing.flown_length_m(shore) == pytest.approx(length, rel=0.02)
    # A reversal through one point is never charged more than a full loop.
    back = np.array([[0.0, 0.0], [300.0, 0.0], [0.0, 0.0]])
    assert 600.0 < wing.flown_length_m(back) <= 600.0 + 2.0 * math.pi * 50.0 + 1e-6
    # L1 look-ahead: NAVL1_DAMPING · NAVL1_PERIOD · V / π.
    assert wing.l1_distance_m == pytest.approx(0.75 * 17.0 * 22.0 / math.pi)


def test_model_for_picks_the_airframe_and_rejects_nonsense():
    assert isinstance(model_for(speed_m_s=8.0), MultirotorModel)
    assert model_for(speed_m_s=8.0, autopilot="px4").corner_rule == "px4"
    wing = model_for(speed_m_s=22.0, min_turn_radius_m=60.0, climb_m_s=3.0)
    assert isinstance(wing, FixedWingModel) and wing.climb_m_s == 3.0
    with pytest.raises(ValueError, match="acceleration_m_s2"):
        MultirotorModel(acceleration_m_s2=0.0)
    with pytest.raises(ValueError, match="bank angle"):
        turn_radius_for(20.0, 95.0)


def test_estimates_use_the_given_model():
    field = box(0, 0, 400, 300)
    slow = MultirotorModel.ardupilot(speed_m_s=10.0, acceleration_m_s2=1.0)
    fast = MultirotorModel.ardupilot(speed_m_s=10.0, acceleration_m_s2=5.0)
    times = [
        plan_survey(field, SwathSpacing(20.0), (0.0, 0.0), altitude_m=40.0, speed_m_s=10.0,
                    flight_model=model).estimates
        for model in (slow, fast)
    ]
    assert times[0].flight_time_s > times[1].flight_time_s
    assert times[0].path_length_m == times[1].path_length_m
    # Climb at WPNAV_SPEED_UP and the RTL descent: 38 m at 1.5 m/s, 2 m... at LAND_SPEED.
    assert times[1].climb_time_s == pytest.approx(40.0 / 2.5)
    assert times[1].end_time_s == pytest.approx(30.0 / 1.5 + 10.0 / 0.5)
    with pytest.raises(PlanningInputError, match="disagree"):
        plan_survey(field, SwathSpacing(20.0), (0.0, 0.0), altitude_m=40.0, speed_m_s=10.0,
                    flight_model=FixedWingModel())


def _wing_mission(end: MissionEnd, **options):
    return plan_survey(box(0, 0, 1200, 800), SwathSpacing(60.0), (0.0, 0.0), FRAME,
                       altitude_m=50.0, speed_m_s=22.0, min_turn_radius_m=50.0, end=end,
                       **options)


def test_fixed_wing_landing_sequence_approaches_along_the_way_home():
    mission = _wing_mission(MissionEnd.LAND, approach_m=300.0)
    commands = [item.command for item in mission.items]
    assert commands[-2:] == [MavCmd.NAV_WAYPOINT, MavCmd.NAV_LAND]
    assert MavCmd.DO_LAND_START not in commands  # stock RTL_AUTOLAND 0 would refuse to arm
    approach, land = mission.items[-2], mission.items[-1]
    assert approach.altitude_m == 50.0 and land.altitude_m == 0.0
    home = mission.home
    assert home is not None
    x, y = FRAME.point_to_local(GeoPoint(approach.latitude_deg, approach.longitude_deg))
    hx, hy = FRAME.point_to_local(home)
    assert math.hypot(x - hx, y - hy) == pytest.approx(300.0, abs=0.05)
    # On the last leg home: the approach point lies on the path's final segment.
    last = mission.waypoints_m[-2]
    cross = (x - hx) * (last[1] - hy) - (y - hy) * (last[0] - hx)
    assert abs(cross) / math.hypot(last[0] - hx, last[1] - hy) < 0.05
    marked = _wing_mission(MissionEnd.LAND, approach_m=300.0, land_start=True)
    assert [item.command for item in marked.items][-3] == MavCmd.DO_LAND_START


def test_fixed_wing_loiter_end_and_rtl():
    loiter = _wing_mission(MissionEnd.LOITER)
    last = loiter.items[-1]
    assert last.command == MavCmd.NAV_LOITER_UNLIM and last.altitude_m == 50.0
    assert loiter.home is not None
    assert Point(last.latitude_deg, last.longitude_deg).distance(
        Point(loiter.home.latitude_deg, loiter.home.longitude_deg)) < 1e-6
    assert _wing_mission(MissionEnd.RTL).items[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH
    with pytest.raises(PlanningInputError, match="end must be one of"):
        _wing_mission("hover")  # type: ignore[arg-type]


def test_copter_ends_cost_their_descent():
    field = box(0, 0, 300, 200)
    ends = {
        end: plan_survey(field, SwathSpacing(20.0), (0.0, 0.0), FRAME, altitude_m=40.0,
                         speed_m_s=8.0, end=end)
        for end in MissionEnd
    }
    assert ends[MissionEnd.LAND].items[-1].command == MavCmd.NAV_LAND
    assert ends[MissionEnd.RTL].items[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH
    assert ends[MissionEnd.LOITER].estimates.end_time_s == 0.0
    assert ends[MissionEnd.LAND].estimates.end_time_s == ends[MissionEnd.RTL].estimates.end_time_s
    assert ends[MissionEnd.LAND].estimates.end_time_s > 0.0


@pytest.mark.parametrize(
    ("model", "swath_m", "turnaround_m"),
    [
        (MultirotorModel.ardupilot(8.0), 30.0, 0.0),
        (MultirotorModel.px4(10.0), 35.0, 0.0),
        (FixedWingModel(speed_m_s=22.0, turn_radius_m=turn_radius_for(22.0)), 60.0, 150.0),
        (FixedWingModel(speed_m_s=16.0, turn_radius_m=20.0), 45.0, 100.0),
    ],
)
def test_quick_lawnmower_time_agrees_with_the_planned_estimate(model, swath_m, turnaround_m):
    from missions.flight_model import lawnmower_time_s

    radius = model.turn_radius_m
    mission = plan_survey(box(0, 0, 2000, 800), SwathSpacing(swath_m), (0.0, 0.0),
                          altitude_m=40.0, speed_m_s=model.speed_m_s, min_turn_radius_m=radius,
                          turnaround_m=turnaround_m, flight_model=model)
    lengths = [math.dist(a, b) for a, b in mission.passes_m]
    points, roles = mission.waypoints_m, [str(role) for role in mission.roles]
    survey = [i for i, role in enumerate(roles) if role in ("turnaround", "pass_start",
                                                            "pass_end")]
    transit = float(np.hypot(*np.diff(points[: survey[0] + 1], axis=0).T).sum()
                    + np.hypot(*np.diff(points[survey[-1]:], axis=0).T).sum())
    quick = lawnmower_time_s(model, lengths, mission.swath_width_m, transit_m=transit,
                             altitude_m=40.0,
                             run_in_m=getattr(model, "settle_distance_m", 0.0))
    assert quick == pytest.approx(mission.estimates.flight_time_s, rel=0.1)


def test_px4_acceptance_radii_cut_each_corner_by_half_a_metre_within_their_bounds():
    px4 = MultirotorModel.px4(8.0)
    # Two lane changes (90°), a shallow shore bend (10°), a straight-on point, then a 90°
    # corner after a 3 m leg.
    bend = math.radians(10.0)
    heading = np.array([-math.cos(bend), math.sin(bend)])
    p3 = np.array([140.0, 30.0])
    p4 = p3 + 60.0 * heading
    p5 = p4 + 3.0 * heading
    p6 = p5 + 40.0 * np.array([heading[1], -heading[0]])
    points = np.array([[0.0, 0.0], [200.0, 0.0], [200.0, 30.0], p3, p4, p5, p6])
    radii = px4.acceptance_radii_m(points)
    assert radii[0] == 0.0 and radii[-1] == 0.0
    assert radii[1] == 2.0 and radii[2] == 2.0                   # lane changes: the floor
    assert radii[3] == pytest.approx(0.5 / math.sin(bend / 2), abs=0.05)   # 5.7 m
    assert radii[4] == 2.0 and radii[5] == 2.0   # half the 3 m leg is under the floor
    # The corner speed is the one PX4 computes from the radius written there.
    change, r = math.radians(10.0), float(radii[3])
    assert px4.corner_speed_m_s(change) == pytest.approx(
        min(8.0, math.sqrt(1.5 * r * math.tan((math.pi - change) / 2))), rel=1e-3)
    # Repeated points get no radius and do not shift the others.
    doubled = np.vstack([points[:2], points[1:2], points[2:]])
    assert px4.acceptance_radii_m(doubled).tolist() == [radii[0], radii[1], 0.0,
                                                        *radii[2:].tolist()]
    # ArduCopter rounds by WPNAV_RADIUS whatever param2 holds, so nothing is written.
    assert not MultirotorModel.ardupilot().acceptance_radii_m(points).any()
    with pytest.raises(ValueError, match="only PX4"):
        MultirotorModel.ardupilot(corner_acceptance_m=2.0)


def test_px4_lane_changes_cost_the_time_of_their_written_radius():
    # A lawnmower: the 2 m radius slows each lane change further than NAV_ACC_RAD would.
    rows = [[x, 30.0 * k] for k in range(6) for x in ((0.0, 200.0) if k % 2 == 0
                                                      else (200.0, 0.0))]
    path = np.array(rows)
    written = MultirotorModel.px4(8.0).path_time_s(path)
    stock = MultirotorModel.px4(8.0, corner_acceptance_m=0.0).path_time_s(path)
    assert written > stock + 5.0
    # The outline is simplified to the autopilot's own rounding either way.
    assert MultirotorModel.px4(8.0).simplify_scale_m == 10.0


def test_px4_climbs_descends_and_returns_at_its_stock_rates():
    px4 = MultirotorModel.px4(6.0)
    # MPC_TKO_SPEED 1.5 m/s below MPC_LAND_ALT1 10 m, then MPC_Z_V_AUTO_UP 3 m/s.
    assert px4.climb_time_s(25.0) == pytest.approx(10.0 / 1.5 + 15.0 / 3.0)
    # MPC_Z_V_AUTO_DN 1.5 down to 10 m, a linear ramp to MPC_LAND_SPEED 0.7 at 5 m, then 0.7.
    ramp_s = 5.0 / 0.8 * math.log(1.5 / 0.7)
    assert px4.descent_time_s(30.0) == pytest.approx(20.0 / 1.5 + ramp_s + 5.0 / 0.7)
    # RTL climbs to RTL_DESCEND_ALT 30 m first when lower (RTL_CONE_ANG near home).
    assert px4.return_time_s(25.0) == pytest.approx(5.0 / 3.0 + px4.descent_time_s(30.0))
    assert px4.return_time_s(40.0) == pytest.approx(px4.descent_time_s(40.0))
    copter = MultirotorModel.ardupilot()
    assert copter.climb_time_s(25.0) == pytest.approx(10.0)
    assert copter.return_time_s(25.0) == copter.descent_time_s(25.0)


def test_px4_brakes_on_its_trajectory_curve_and_takes_the_waypoint_at_its_radius():
    px4 = MultirotorModel.px4(6.0)
    a, j, b = 3.0, 4.0, 4.0 * 9.0 / 4.0
    # One 200 m leg from rest: S-curve up to 6 m/s, cruise, then braking on
    # computeMaxSpeedFromDistance (v² + b v = 2 a d) down to the 2 m acceptance radius.
    ramp_s, ramp_m = 6.0 / a + a / j, 0.5 * 6.0 * (6.0 / a + a / j)
    brake_from_m = (36.0 + b * 6.0) / (2.0 * a)
    curve = lambda d: math.sqrt(b * b + 8 * a * d) + b * math.log(math.sqrt(b * b + 8 * a * d) - b)  # noqa: E731
    expected = (ramp_s + (200.0 - 2.0 - ramp_m - (brake_from_m - 2.0)) / 6.0
                + (curve(brake_from_m) - curve(2.0)) / (2.0 * a)
                + PX4_LEG_SETTLE_S)   # the measured catch-up after each leg's start
    leg = np.array([[0.0, 0.0], [200.0, 0.0]])
    assert px4.path_time_s(leg) == pytest.approx(expected, rel=1e-6)
    # Braking twice as far out costs more than an S-curve at the same limits, although
    # the leg ends 2 m short of its waypoint.
    scurve = MultirotorModel.px4(6.0, corner_acceptance_m=0.0).path_time_s(leg)
    assert px4.path_time_s(leg) > scurve
    # A reversal stops and comes back; a straight-on point costs nothing.
    spur = np.array([[0.0, 0.0], [100.0, 0.0], [60.0, 0.0]])
    straight = np.array([[0.0, 0.0], [100.0, 0.0], [140.0, 0.0]])
    assert px4.path_time_s(spur) > px4.path_time_s(straight) + 3.0
