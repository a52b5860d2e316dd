"""How real autopilots fly a leg: the airframe models of the simulated vehicle.

Two airframes, each built from the parameters of the firmware it imitates (the
vehicle's table in :mod:`mavlink_io.sim.params`, the one place their values live;
names quoted so they can be compared with a real vehicle's parameter list):

* :class:`MultirotorFlight` flies straight lines with a jerk- and acceleration-limited
  (S-curve) speed profile and rounds each corner on an arc flown at the corner speed
  the turn angle and the waypoint radius allow; it counts a waypoint as reached the way
  its autopilot does (ArduCopter half way through the turn, whose apex passes
  WPNAV_RADIUS from the corner; PX4 on entering it, NAV_ACC_RAD from the corner).
* :class:`FixedWingFlight` flies at constant airspeed, turns with a bank-limited lateral
  acceleration, steers with an L1 guidance law (so it turns early and overshoots lane
  changes) and never stops or hovers: holding means loitering on a circle.

The functions here are pure: they take a state and a time step and return the motion,
so :mod:`mavlink_io.sim.vehicle_model` can step them at a fixed rate whatever the time scale.

Example:
    >>> copter = MultirotorFlight.arducopter()
    >>> round(copter.corner_speed_m_s(90.0, cruise_m_s=10.0), 2)  # 90 degree corner
    4.91
    >>> plane = FixedWingFlight.arduplane()
    >>> round(plane.min_turn_radius_m(22.0), 1)  # V^2 / (g tan 45 deg)
    49.4
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from mavlink_io.sim.params import stock_settings

GRAVITY_M_S2 = 9.80665

PX4_SETTLE_S = 1.4
"""Seconds a PX4 multicopter loses per leg trailing its trajectory (measured on PX4 SIH:
180 m passes at 6 m/s took 34.5-36 s, 2.6 s more than the braking curve alone gives)."""

SETTLE_TIME_CONSTANT_S = 8.5
"""How fast that deficit decays (the same flights: 1 m/s after the ramp, 0.5 at 12 s)."""


def wrap_pi(angle_rad: float) -> float:
    """An angle in -pi..pi."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def turn_angle_deg(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    """How far the course turns at B going A -> B -> C: 0 straight on, 180 a reversal.

    >>> turn_angle_deg(0, 0, 10, 0, 10, 10)
    90.0
    """
    h1 = math.atan2(by - ay, bx - ax)
    h2 = math.atan2(cy - by, cx - bx)
    return round(abs(math.degrees(wrap_pi(h2 - h1))), 9)


@dataclass(frozen=True)
class MultirotorFlight:
    """A multirotor's waypoint navigation (speeds come from the vehicle's cruise speed).

    ``corner_accel_m_s2`` is the lateral acceleration allowed in a corner;
    ``waypoint_radius_m`` places the corner's turn: how far from the corner its apex
    passes (ArduCopter) or, with ``accepts_at_radius``, where it meets the legs and the
    waypoint counts as reached (PX4).
    """

    accel_m_s2: float
    jerk_m_s3: float
    corner_accel_m_s2: float
    waypoint_radius_m: float
    accepts_at_radius: bool
    land_speed_m_s: float  # the last metres of a landing
    land_slow_below_m: float  # ... below this height
    rtl_loiter_s: float  # hover over home before descending at the end of an RTL
    brakes_on_curve: bool = False  # PX4: computeMaxSpeedFromDistance, not an S-curve
    settle_s: float = 0.0  # PX4: time lost per leg catching up with the trajectory

    @classmethod
    def arducopter(cls, settings: Mapping[str, float] | None = None) -> MultirotorFlight:
        """ArduCopter's waypoint navigation from its parameters' ``settings`` (SI, from
        :meth:`mavlink_io.sim.params.ParamTable.settings`; None: the stock table).

        libraries/AC_WPNav/AC_WPNav.cpp: WPNAV_ACCEL, WPNAV_JERK, WPNAV_RADIUS, and
        WPNAV_ACCEL_C whose 0 means 2 x WPNAV_ACCEL (AC_WPNav.h:
        get_corner_acceleration_cmss). The corner: libraries/AP_Math/SCurve.cpp
        (SCurve::advance_target_along_track) starts the next leg while this one brakes,
        if the turn's mid point stays within WPNAV_RADIUS and its lateral acceleration
        below the corner acceleration; the leg counts as done half way through that
        turn. ArduCopter/Parameters.cpp: LAND_SPEED below LAND_ALT_LOW, RTL_LOIT_TIME.
        Climb and descent (WPNAV_SPEED_UP / _DN) are the vehicle's ``climb_rate_m_s`` /
        ``descent_rate_m_s``, from the same table."""
        s = _settings("ardupilot", False, settings)
        corner = s["corner_accel_m_s2"] if s["corner_accel_m_s2"] > 0 else 2.0 * s["accel_m_s2"]
        return cls(accel_m_s2=s["accel_m_s2"], jerk_m_s3=s["jerk_m_s3"],
                   corner_accel_m_s2=corner, waypoint_radius_m=s["waypoint_radius_m"],
                   accepts_at_radius=False, land_speed_m_s=s["land_speed_m_s"],
                   land_slow_below_m=s["land_slow_below_m"], rtl_loiter_s=s["rtl_loiter_s"])

    @classmethod
    def px4(cls, settings: Mapping[str, float] | None = None) -> MultirotorFlight:
        """PX4's, from its parameters' ``settings`` (None: the stock table).

        src/modules/mc_pos_control/multicopter_autonomous_params.c: MPC_ACC_HOR,
        MPC_JERK_AUTO, MPC_XY_TRAJ_P (the share of MPC_ACC_HOR used in a corner,
        FlightTaskAuto's computeMaxSpeedInWaypoint call; MPC_Z_V_AUTO_UP / _DN are the
        vehicle's climb and descent rates); navigator_params.c: NAV_ACC_RAD
        (src/modules/navigator/mission_block.cpp: is_mission_item_reached accepts a
        waypoint within it); MPC_LAND_SPEED below MPC_LAND_ALT2 (the ramp between
        MPC_LAND_ALT1 and ALT2 is left out); RTL_LAND_DELAY: how long it waits over home
        before landing (rtl_params.c; a negative value, loiter at RTL_DESCEND_ALT for
        good, is flown as 0).

        Braking toward a waypoint follows src/lib/mathlib/math/TrajMath.hpp
        computeMaxSpeedFromDistance (:meth:`curve_speed_m_s`), and after each leg's
        start the vehicle trails its trajectory by a speed deficit that its velocity
        loop's integrator takes up (MPC_XY_VEL_I_ACC against the drag; measured on PX4
        SIH: about 1 m/s at 6 m/s decaying in 8.5 s, :data:`PX4_SETTLE_S` per leg)."""
        s = _settings("px4", False, settings)
        return cls(accel_m_s2=s["accel_m_s2"], jerk_m_s3=s["jerk_m_s3"],
                   corner_accel_m_s2=s["corner_accel_share"] * s["accel_m_s2"],
                   waypoint_radius_m=s["waypoint_radius_m"], accepts_at_radius=True,
                   land_speed_m_s=s["land_speed_m_s"], land_slow_below_m=s["land_slow_below_m"],
                   rtl_loiter_s=max(0.0, s["rtl_loiter_s"]), brakes_on_curve=True,
                   settle_s=PX4_SETTLE_S)

    def curve_speed_m_s(self, distance_m: float, end_speed_m_s: float) -> float:
        """PX4's speed limit ``distance_m`` from its waypoint, to pass it at
        ``end_speed_m_s``: v² + (4a²/j) v = 2 a d + v_end² (TrajMath.hpp
        computeMaxSpeedFromDistance), never below the end speed.

        >>> round(MultirotorFlight.px4().curve_speed_m_s(15.0, 0.0), 3)  # MPC_ACC_HOR 3, JERK 4
        6.0
        """
        a, j = self.accel_m_s2, self.jerk_m_s3
        b = 4.0 * a * a / j
        ve = max(end_speed_m_s, 0.0)
        root = math.sqrt(b * b + 8.0 * a * max(distance_m, 0.0) + 4.0 * ve * ve)
        return max(0.5 * (root - b), ve)

    def settle_deficit_m_s(self, cruise_m_s: float, leg_time_s: float) -> float:
        """How far below its trajectory's speed the vehicle is ``leg_time_s`` into a leg:
        a deficit decaying in :data:`SETTLE_TIME_CONSTANT_S` that loses ``settle_s``
        seconds of cruise in all."""
        if self.settle_s <= 0.0:
            return 0.0
        start_m_s = self.settle_s * cruise_m_s / SETTLE_TIME_CONSTANT_S
        return start_m_s * math.exp(-max(leg_time_s, 0.0) / SETTLE_TIME_CONSTANT_S)

    def __post_init__(self) -> None:
        for name in ("accel_m_s2", "jerk_m_s3", "corner_accel_m_s2", "waypoint_radius_m",
                     "land_speed_m_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"multirotor {name} must be > 0, got {getattr(self, name)}")

    def corner_speed_m_s(self, turn_deg: float, cruise_m_s: float) -> float:
        """The speed through a corner that turns the course by ``turn_deg`` (legs long
        enough not to shrink the turn): sqrt(corner acceleration x turn radius)."""
        fillet = self.corner_fillet((-1e3, 0.0), (0.0, 0.0),
                                    (1e3 * math.cos(math.radians(turn_deg)),
                                     1e3 * math.sin(math.radians(turn_deg))), cruise_m_s)
        if fillet is None:
            return cruise_m_s if turn_deg < 90 else 0.0
        return fillet.speed_m_s

    def corner_fillet(self, before: tuple[float, float], corner: tuple[float, float],
                      after: tuple[float, float], cruise_m_s: float,
                      item_acceptance_m: float = 0.0) -> Fillet | None:
        """The turn flown through ``corner`` between the legs from ``before`` and to
        ``after`` (north/east metres): a circle tangent to both legs, flown at
        sqrt(a r); None when the course goes straight on or reverses (it stops there).

        ArduCopter: the apex passes WPNAV_RADIUS from the corner (the SCurve condition),
        r = R sin(h) / (1 - sin(h)) with h half the angle between the legs. PX4: the
        tangent points lie the acceptance radius d from the corner, r = d tan(h) (TrajMath
        computeMaxSpeedInWaypoint draws the same circle); d is ``item_acceptance_m``, the
        waypoint's param2, when it is > 0, else NAV_ACC_RAD
        (src/modules/navigator/mission_block.cpp: is_mission_item_reached takes
        _mission_item.acceptance_radius over the parameter for a rotary wing, and
        mission_item_to_position_setpoint hands it to the smoothing through the setpoint
        triplet). ArduCopter ignores param2. On short legs the turn shrinks to start no
        earlier than half way along either leg.
        """
        turn_deg = turn_angle_deg(*before, *corner, *after)
        if turn_deg < 0.5 or turn_deg > 179.0:
            return None
        len_in = math.dist(before, corner)
        len_out = math.dist(corner, after)
        if len_in < 1e-6 or len_out < 1e-6:
            return None
        half = math.radians(180.0 - turn_deg) / 2.0
        if self.accepts_at_radius:
            finite = math.isfinite(item_acceptance_m) and item_acceptance_m > 0.0
            tangent_m = item_acceptance_m if finite else self.waypoint_radius_m
        else:
            s = math.sin(half)
            tangent_m = self.waypoint_radius_m * s / (1.0 - s) / math.tan(half)
        tangent_m = min(tangent_m, 0.5 * len_in, 0.5 * len_out)
        radius_m = tangent_m * math.tan(half)
        uin = ((corner[0] - before[0]) / len_in, (corner[1] - before[1]) / len_in)
        uout = ((after[0] - corner[0]) / len_out, (after[1] - corner[1]) / len_out)
        side = 1.0 if uin[0] * uout[1] - uin[1] * uout[0] > 0 else -1.0  # 1: turning right
        entry = (corner[0] - uin[0] * tangent_m, corner[1] - uin[1] * tangent_m)
        center = (entry[0] - side * uin[1] * radius_m, entry[1] + side * uin[0] * radius_m)
        start = math.atan2(entry[1] - center[1], entry[0] - center[0])
        speed = min(cruise_m_s, math.sqrt(self.corner_accel_m_s2 * radius_m))
        return Fillet(center, radius_m, start, side * math.radians(turn_deg), speed,
                      0.0 if self.accepts_at_radius else 0.5)

    def braking_distance_m(self, from_m_s: float, to_m_s: float) -> float:
        """How far a symmetric S-curve from ``from_m_s`` down to ``to_m_s`` flies.

        >>> MultirotorFlight.arducopter().braking_distance_m(10.0, 0.0)  # 5 m/s x 6.5 s
        32.5
        """
        dv = from_m_s - to_m_s
        if dv <= 0:
            return 0.0
        a, j = self.accel_m_s2, self.jerk_m_s3
        if dv >= a * a / j:
            return 0.5 * (from_m_s + to_m_s) * (dv / a + a / j)
        return (from_m_s + to_m_s) * math.sqrt(dv / j)

    def speed_for_distance_m_s(self, distance_m: float, end_speed_m_s: float) -> float:
        """The highest speed from which an S-curve (jerk then acceleration limited)
        slows to ``end_speed_m_s`` within ``distance_m``.

        A symmetric S-curve from v to v_e has a mean speed of (v + v_e)/2 and lasts
        (v - v_e)/A + A/J when the change reaches full acceleration (v - v_e >= A^2/J),
        2 sqrt((v - v_e)/J) when it does not; solved for v (the braking phase of
        libraries/AP_Math/SCurve.cpp; PX4's TrajMath computeMaxSpeedFromDistance is a
        conservative form of the first case).

        >>> round(MultirotorFlight.arducopter().speed_for_distance_m_s(1.0, 0.0), 3)
        1.0
        """
        a, j = self.accel_m_s2, self.jerk_m_s3
        k = a * a / j  # the speed change that just reaches full acceleration
        d = max(distance_m, 0.0)
        ve = max(end_speed_m_s, 0.0)
        if d >= (2.0 * ve + k) * a / j:
            return 0.5 * (-k + math.sqrt((k - 2.0 * ve) ** 2 + 8.0 * a * d))
        lo, hi = ve, ve + k  # (v + v_e) sqrt((v - v_e) / J) = d, increasing in v
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if (mid + ve) * math.sqrt((mid - ve) / j) > d:
                hi = mid
            else:
                lo = mid
        return lo


@dataclass(frozen=True)
class Fillet:
    """A multirotor's turn through a corner: an arc of ``radius_m`` about ``center``
    (north/east metres) from angle ``start_rad`` (measured like a heading) through
    ``sweep_rad`` (positive: clockwise), flown at ``speed_m_s``. ``reached_at`` is the
    share of the arc after which the waypoint counts as reached (ArduCopter half way
    through the turn, SCurve.cpp; PX4 on entering it, within NAV_ACC_RAD)."""

    center: tuple[float, float]
    radius_m: float
    start_rad: float
    sweep_rad: float
    speed_m_s: float
    reached_at: float

    @property
    def length_m(self) -> float:
        return self.radius_m * abs(self.sweep_rad)

    def point(self, along_m: float) -> tuple[float, float]:
        """The point ``along_m`` metres into the arc."""
        angle = self.start_rad + math.copysign(along_m / self.radius_m, self.sweep_rad)
        return (self.center[0] + self.radius_m * math.cos(angle),
                self.center[1] + self.radius_m * math.sin(angle))

    def course_rad(self, along_m: float) -> float:
        angle = self.start_rad + math.copysign(along_m / self.radius_m, self.sweep_rad)
        return angle + math.copysign(math.pi / 2, self.sweep_rad)

    @property
    def entry(self) -> tuple[float, float]:
        return self.point(0.0)


@dataclass
class SpeedState:
    """Horizontal speed along the path and its rate of change (the S-curve's state);
    ``brake`` is a slow-down under way: (from speed, to speed, seconds into it)."""

    speed_m_s: float = 0.0
    accel_m_s2: float = 0.0
    brake: tuple[float, float, float] | None = None


def s_curve_speed_m_s(flight: MultirotorFlight, from_m_s: float, to_m_s: float,
                      t_s: float) -> float:
    """The speed ``t_s`` into a symmetric S-curve from ``from_m_s`` to ``to_m_s``: the
    acceleration ramps at the jerk limit, holds at the acceleration limit if the change
    is large enough, and ramps back (the shape of AP_Math/SCurve.cpp's segments).

    >>> f = MultirotorFlight.arducopter()
    >>> s_curve_speed_m_s(f, 10.0, 0.0, 0.0), s_curve_speed_m_s(f, 10.0, 0.0, 99.0)
    (10.0, 0.0)
    """
    a, j = flight.accel_m_s2, flight.jerk_m_s3
    dv = from_m_s - to_m_s
    sign = 1.0 if dv >= 0 else -1.0
    dv = abs(dv)
    if dv < 1e-12:
        return to_m_s
    peak = min(a, math.sqrt(dv * j))
    ramp_s = peak / j
    hold_s = max(0.0, dv / peak - ramp_s)
    total_s = 2.0 * ramp_s + hold_s
    if t_s <= 0:
        change = 0.0
    elif t_s < ramp_s:
        change = 0.5 * j * t_s * t_s
    elif t_s < ramp_s + hold_s:
        change = 0.5 * j * ramp_s * ramp_s + peak * (t_s - ramp_s)
    elif t_s < total_s:
        change = dv - 0.5 * j * (total_s - t_s) ** 2
    else:
        change = dv
    return from_m_s - sign * change


def multirotor_speed_step(flight: MultirotorFlight, state: SpeedState, cap_m_s: float,
                          dt_s: float, distance_m: float | None = None,
                          end_speed_m_s: float | None = None) -> float:
    """Advance ``state`` by one step; returns the distance flown.

    Speeding up toward ``cap_m_s``, the acceleration ramps at the jerk limit up to the
    acceleration limit and back down as the cap nears (the S-curve's first phases).
    With a stop ahead (``end_speed_m_s`` at ``distance_m``) the slow-down is an S-curve
    begun at the exact moment within the step when the braking distance is reached,
    then followed to its end, so the leg's time is the S-curve's. A cap below the speed
    (a lower cruise speed) is taken at once.
    """
    v0 = state.speed_m_s
    if state.brake is not None:
        v_from, v_to, t_s = state.brake
        t_s += dt_s
        v1 = s_curve_speed_m_s(flight, v_from, v_to, t_s)
        state.brake = None if v1 <= v_to + 1e-9 else (v_from, v_to, t_s)
        state.speed_m_s, state.accel_m_s2 = v1, 0.0
        return 0.5 * (v0 + v1) * dt_s
    if distance_m is not None and end_speed_m_s is not None and v0 > end_speed_m_s + 1e-9:
        stop_m = flight.braking_distance_m(v0, end_speed_m_s)
        if distance_m - v0 * dt_s <= stop_m:  # the slow-down begins within this step
            before_s = min(dt_s, max(0.0, (distance_m - stop_m) / v0))
            into_s = dt_s - before_s
            v1 = s_curve_speed_m_s(flight, v0, end_speed_m_s, into_s)
            state.brake = None if v1 <= end_speed_m_s + 1e-9 else (v0, end_speed_m_s, into_s)
            state.speed_m_s, state.accel_m_s2 = v1, 0.0
            return v0 * before_s + 0.5 * (v0 + v1) * into_s
    if cap_m_s > v0:
        a = min(flight.accel_m_s2, state.accel_m_s2 + flight.jerk_m_s3 * dt_s)
        # Ease off as the cap comes near, so the acceleration ramps down too.
        a = min(a, math.sqrt(2.0 * flight.jerk_m_s3 * (cap_m_s - v0)))
        v1 = min(cap_m_s, v0 + a * dt_s)
        state.accel_m_s2 = a
    else:
        v1 = cap_m_s
        state.accel_m_s2 = 0.0
    state.speed_m_s = v1
    return 0.5 * (v0 + v1) * dt_s


ISA_SEA_LEVEL_K = 288.15
ISA_LAPSE_K_M = 0.0065
ISA_DENSITY_EXPONENT = 4.2559  # g / (R · lapse) − 1 for dry air


@dataclass(frozen=True)
class FixedWingFlight:
    """A fixed wing's navigation: constant airspeed (the vehicle's cruise speed),
    bank-limited turns, L1 guidance, loiters for holds.

    The first eight come from the parameters (:meth:`arduplane`); the landing's are
    ArduPlane's constants: libraries/AP_Landing/AP_Landing.cpp LAND_FLARE_ALT 3 m,
    LAND_DISARMDELAY 20 s, RLL2SRV_TCONST 0.5 s (APM_Control/AP_RollController.cpp).
    """

    roll_limit_deg: float
    l1_period_s: float
    l1_damping: float
    waypoint_radius_m: float
    loiter_radius_m: float
    rtl_radius_m: float  # 0: WP_LOITER_RAD
    climb_rate_m_s: float
    sink_rate_m_s: float
    flare_altitude_m: float = 3.0
    rollout_decel_m_s2: float = 2.0  # braking on the ground after touchdown
    disarm_delay_s: float = 20.0
    roll_time_constant_s: float = 0.5

    @classmethod
    def arduplane(cls, settings: Mapping[str, float] | None = None) -> FixedWingFlight:
        """ArduPlane's L1 navigation from its parameters' ``settings`` (SI; None: the
        stock table): ROLL_LIMIT_DEG, WP_RADIUS, WP_LOITER_RAD (its sign is the loiter
        direction, the size its radius), RTL_RADIUS (ArduPlane/Parameters.cpp),
        NAVL1_PERIOD, NAVL1_DAMPING (libraries/AP_L1_Control/AP_L1_Control.cpp),
        TECS_CLMB_MAX, TECS_SINK_MAX (libraries/AP_TECS/AP_TECS.cpp). A setting missing
        from ``settings`` (a PX4 fixed wing's table has no L1 parameters) is ArduPlane's
        stock one."""
        s = stock_settings("ardupilot", fixed_wing=True) | dict(settings or {})
        return cls(roll_limit_deg=s["roll_limit_deg"], l1_period_s=s["l1_period_s"],
                   l1_damping=s["l1_damping"], waypoint_radius_m=s["waypoint_radius_m"],
                   loiter_radius_m=abs(s["loiter_radius_m"]), rtl_radius_m=abs(s["rtl_radius_m"]),
                   climb_rate_m_s=s["climb_rate_m_s"], sink_rate_m_s=s["descent_rate_m_s"])

    def __post_init__(self) -> None:
        if not 0 < self.roll_limit_deg < 89:
            raise ValueError(f"fixed wing roll_limit_deg must be 0..89, got {self.roll_limit_deg}")
        for name in ("l1_period_s", "l1_damping", "waypoint_radius_m", "loiter_radius_m",
                     "climb_rate_m_s", "sink_rate_m_s", "roll_time_constant_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"fixed wing {name} must be > 0, got {getattr(self, name)}")

    @property
    def max_lateral_accel_m_s2(self) -> float:
        """g tan(ROLL_LIMIT_DEG): the most a coordinated turn can pull sideways."""
        return GRAVITY_M_S2 * math.tan(math.radians(self.roll_limit_deg))

    def min_turn_radius_m(self, airspeed_m_s: float) -> float:
        return airspeed_m_s ** 2 / self.max_lateral_accel_m_s2

    def l1_distance_m(self, airspeed_m_s: float) -> float:
        """AP_L1_Control.cpp: L1 = damping * period * V / pi."""
        return self.l1_damping * self.l1_period_s * airspeed_m_s / math.pi

    def acceptance_m(self, airspeed_m_s: float, next_turn_deg: float,
                     eas2tas: float = 1.0) -> float:
        """ArduPlane/commands_logic.cpp verify_nav_wp with AP_L1_Control::turn_distance:
        min(WP_RADIUS · EAS2TAS², L1 distance), scaled down linearly for turns under 90
        degrees (``airspeed_m_s`` is the true airspeed)."""
        distance_90 = min(self.waypoint_radius_m * eas2tas * eas2tas,
                          self.l1_distance_m(airspeed_m_s))
        return distance_90 if next_turn_deg >= 90.0 else distance_90 * next_turn_deg / 90.0

    @staticmethod
    def eas2tas(altitude_amsl_m: float) -> float:
        """True over equivalent airspeed at an altitude, ISA troposphere:
        ``sqrt(ρ0 / ρ)`` (libraries/AP_Baro/AP_Baro_atmosphere.cpp
        get_EAS2TAS_for_alt_amsl, the factor SITL's atmosphere gives the autopilot).
        AIRSPEED_CRUISE is an equivalent airspeed: AP_TECS.cpp flies
        ``_TAS_dem = _EAS_dem * EAS2TAS``, so a plane at 660 m AMSL set to 22 m/s flies
        22.7 m/s through the air (a stock ArduPlane SITL at 600 m home, 60 m up: 23.3 m/s
        median ground speed, no wind, against the 22 m/s this simulator flew before).

        >>> round(FixedWingFlight.eas2tas(0.0), 4), round(FixedWingFlight.eas2tas(660.0), 3)
        (1.0, 1.032)
        """
        ratio = max(1.0 - ISA_LAPSE_K_M * max(altitude_amsl_m, -500.0) / ISA_SEA_LEVEL_K, 0.1)
        return 1.0 / math.sqrt(ratio ** ISA_DENSITY_EXPONENT)

    def true_airspeed_m_s(self, equivalent_m_s: float, altitude_amsl_m: float) -> float:
        """What the plane flies at for an airspeed target (AIRSPEED_CRUISE, DO_CHANGE_SPEED)."""
        return equivalent_m_s * self.eas2tas(altitude_amsl_m)

    def loiter_circle_radius_m(self, requested_m: float | None, airspeed_m_s: float) -> float:
        """The circle a loiter flies: the requested radius (0/None: WP_LOITER_RAD), which
        ArduPlane keeps as asked (AP_L1_Control::loiter_radius with NAVL1_LIM_BANK 0), but
        which no plane flies tighter than its bank limit allows."""
        radius = requested_m if requested_m and requested_m > 0 else self.loiter_radius_m
        return max(radius, self.min_turn_radius_m(airspeed_m_s))


def l1_track_accel_m_s2(flight: FixedWingFlight, pos: tuple[float, float], vel: tuple[float, float],
                        a: tuple[float, float], b: tuple[float, float]) -> float:
    """Lateral acceleration (positive: turn right) to follow the line A -> B.

    The law of AP_L1_Control::update_waypoint (north/east metres): the L1 point lies L1
    metres ahead on the line; Nu is the angle from the velocity to it; the demand is
    4 damping^2 V^2 / L1 sin(Nu). Far behind A it flies to A first; well past B it
    turns back to B.
    """
    px, py = pos
    vx, vy = vel
    speed = max(math.hypot(vx, vy), 0.1)
    l1 = flight.l1_distance_m(speed)
    abx, aby = b[0] - a[0], b[1] - a[1]
    ab_len = math.hypot(abx, aby)
    if ab_len < 1e-6:
        abx, aby, ab_len = b[0] - px, b[1] - py, math.hypot(b[0] - px, b[1] - py)
        if ab_len < 1e-6:
            return 0.0
    ux, uy = abx / ab_len, aby / ab_len
    ax_, ay_ = px - a[0], py - a[1]  # A to aircraft
    wp_a_dist = math.hypot(ax_, ay_)
    along = ax_ * ux + ay_ * uy
    cross = ax_ * uy - ay_ * ux  # < 0: right of the line (north/east frame)
    if wp_a_dist > l1 and along / max(wp_a_dist, 1.0) < -0.7071:
        tx, ty = -ax_ / wp_a_dist, -ay_ / wp_a_dist  # head for A
        nu = math.atan2(vx * ty - vy * tx, vx * tx + vy * ty)
    elif along > ab_len + speed * 3.0:
        bx_, by_ = px - b[0], py - b[1]
        dist = max(math.hypot(bx_, by_), 1e-6)
        tx, ty = -bx_ / dist, -by_ / dist  # head back for B
        nu = math.atan2(vx * ty - vy * tx, vx * tx + vy * ty)
    else:
        nu2 = math.atan2(vx * uy - vy * ux, vx * ux + vy * uy)  # velocity vs the line
        nu1 = math.asin(max(-0.7071, min(0.7071, cross / max(l1, 0.1))))
        nu = nu1 + nu2
    # In the north/east frame the firmware's signs hold as they are: Nu > 0 rolls right.
    nu = max(-math.pi / 2, min(math.pi / 2, nu))
    k_l1 = 4.0 * flight.l1_damping ** 2
    return k_l1 * speed * speed / l1 * math.sin(nu)


def l1_loiter_accel_m_s2(flight: FixedWingFlight, pos: tuple[float, float], vel: tuple[float, float],
                         center: tuple[float, float], radius_m: float, direction: int = 1) -> float:
    """Lateral acceleration (positive: right) to capture and hold a loiter circle.

    AP_L1_Control::update_loiter: a PD law on the distance from the circle plus the
    centripetal term V^2/r, or the L1 capture toward the centre while outside the circle
    and the capture asks for less. ``direction`` 1 is clockwise (ArduPlane's default).
    """
    px, py = pos
    vx, vy = vel
    speed = max(math.hypot(vx, vy), 1.0)
    omega = 2.0 * math.pi / flight.l1_period_s
    kx, kv = omega * omega, 2.0 * flight.l1_damping * omega
    l1 = flight.l1_distance_m(speed)
    rx, ry = px - center[0], py - center[1]
    dist = math.hypot(rx, ry)
    if dist > 0.1:
        ux, uy = rx / dist, ry / dist
    else:
        ux, uy = vx / speed, vy / speed
    xtrack_vel_cap = ux * vy - uy * vx  # velocity across the radial, > 0 clockwise
    ltrack_vel_cap = -(vx * ux + vy * uy)  # inbound velocity along the radial
    nu = max(-math.pi / 2, min(math.pi / 2, math.atan2(xtrack_vel_cap, ltrack_vel_cap)))
    k_l1 = 4.0 * flight.l1_damping ** 2
    accel_capture = k_l1 * speed * speed / l1 * math.sin(nu)
    err = dist - radius_m
    accel_pd = err * kx + (-ltrack_vel_cap) * kv
    vel_tangent = xtrack_vel_cap * direction
    if ltrack_vel_cap < 0.0 and vel_tangent < 0.0:
        accel_pd = max(accel_pd, 0.0)
    accel_ctr = vel_tangent * vel_tangent / max(0.5 * radius_m, radius_m + err)
    accel_circle = direction * (accel_pd + accel_ctr)
    if err > 0.0 and direction * accel_capture < direction * accel_circle:
        return accel_capture
    return accel_circle


def _settings(autopilot: str, fixed_wing: bool,
              settings: Mapping[str, float] | None) -> Mapping[str, float]:
    return stock_settings(autopilot, fixed_wing) if settings is None else settings


def flight_for(autopilot: str, fixed_wing: bool, settings: Mapping[str, float] | None = None
               ) -> MultirotorFlight | FixedWingFlight:
    """The flight model of an autopilot and airframe, from the vehicle's parameter
    ``settings`` (:meth:`mavlink_io.sim.params.ParamTable.settings`; None: stock). PX4
    fixed wings fly the same L1-like guidance here; their RTL is not modelled apart
    from ArduPlane's.

    >>> flight_for("px4", fixed_wing=False).waypoint_radius_m  # NAV_ACC_RAD
    10.0
    >>> flight_for("ardupilot", False, {**stock_settings("ardupilot", False),
    ...                                 "waypoint_radius_m": 5.0}).waypoint_radius_m
    5.0
    """
    if fixed_wing:
        return FixedWingFlight.arduplane(settings if settings is not None
                                         else stock_settings(autopilot, fixed_wing=True))
    if autopilot == "px4":
        return MultirotorFlight.px4(settings)
    return MultirotorFlight.arducopter(settings)
