"""How long a vehicle takes to fly a path: one flight model per airframe.

Every time estimate of the project (the coverage estimates, ``fleet plan``'s
``flight_time_s`` and makespan, the negotiation's valuation) comes from here.

**Multirotor** (:class:`MultirotorModel`). Each straight leg is flown with a jerk-limited
(S-curve) speed profile between the speeds allowed at its two ends; a corner is passed
at the speed at which the autopilot rounds it within its waypoint radius:

* ArduCopter (``libraries/AC_WPNav/AC_WPNav.cpp``, ``libraries/AP_Math/SCurve.cpp``:
  ``SCurve::advance_target_along_track``) blends into the next leg when the mid point
  of the turn lies within ``WPNAV_RADIUS`` of the waypoint and its lateral acceleration
  stays under the corner acceleration (``WPNAV_ACCEL_C``, 0 = 2 × ``WPNAV_ACCEL``).
  The arc whose apex is ``r`` from a corner with heading change θ has the radius
  ``ρ = r cos(θ/2) / (1 − cos(θ/2))``, so the corner speed is ``√(a_c ρ)``.
* PX4 (``FlightTaskAutoLineSmoothVel``, ``TrajMath::computeMaxSpeedInWaypoint``):
  ``√(MPC_XY_TRAJ_P · MPC_ACC_HOR · r · tan(α/2))`` where α = π − θ is the angle between
  the legs and ``r`` the waypoint's acceptance radius. A multicopter takes a waypoint's
  param2 over ``NAV_ACC_RAD`` when it is > 0 (``src/modules/navigator/mission_block.cpp``:
  ``is_mission_item_reached`` and ``mission_item_to_position_setpoint``; the smoothing
  reads it from the setpoint triplet, ``PositionSmoothing::_getMaxXYSpeed``). PX4 starts
  the next leg once within ``r``, so a corner is cut by about ``r sin(θ/2)``: 7 m at a
  90° lane change with the stock 10 m, a strip the swath no longer covers at the area's
  edge. :meth:`MultirotorModel.acceptance_radii_m` is therefore the radius each PX4
  waypoint gets in its param2 (the mission builder writes it; the corner speed above
  uses it): the one that cuts the corner by :data:`PX4_CORNER_CUT_M`, at least
  ``corner_acceptance_m`` (2 m: a vehicle tracking its line within a metre still enters
  it, so the item never stalls), at most ``NAV_ACC_RAD`` and half the shorter leg.
  ArduCopter ignores param2 (it rounds by ``WPNAV_RADIUS``) and gets 0.

Stock values: ArduCopter ``WPNAV_SPEED`` 1000 cm/s, ``WPNAV_ACCEL`` 250 cm/s²,
``WPNAV_JERK`` 1 m/s³, ``WPNAV_RADIUS`` 200 cm, ``WPNAV_SPEED_UP`` 250 cm/s,
``WPNAV_SPEED_DN`` 150 cm/s, ``LAND_SPEED`` 50 cm/s below ``LAND_ALT_LOW`` 1000 cm;
PX4 ``MPC_XY_CRUISE`` 5 m/s, ``MPC_ACC_HOR`` 3 m/s², ``MPC_JERK_AUTO`` 4 m/s³,
``MPC_XY_TRAJ_P`` 0.5, ``NAV_ACC_RAD`` 10 m, ``MPC_Z_V_AUTO_UP`` 3 m/s (``MPC_TKO_SPEED``
1.5 m/s below ``MPC_LAND_ALT1`` 10 m on take-off), ``MPC_Z_V_AUTO_DN`` 1.5 m/s, ramping
to ``MPC_LAND_SPEED`` 0.7 m/s at ``MPC_LAND_ALT2`` 5 m, an RTL at least
``RTL_DESCEND_ALT`` 30 m high. PX4 brakes toward each waypoint on its trajectory's
curve (``TrajMath::computeMaxSpeedFromDistance``) and loses :data:`PX4_LEG_SETTLE_S`
per leg catching up with its trajectory (measured on PX4 SIH).

**Fixed wing** (:class:`FixedWingModel`). Constant airspeed (ArduPlane
``AIRSPEED_CRUISE``, 22 m/s in ``Tools/autotest/models/plane.parm``); a corner of
heading change θ is flown as the arc of the turn radius ``R = V² / (g tan φ)``
(``ROLL_LIMIT_DEG``) tangent to both legs, which *saves* ``2R tan(θ/2) − Rθ`` of the
polyline: a 2° heading change along a shore costs nearly nothing. Where the legs are
too short for the tangent points the vehicle overshoots and comes back (charged
``2(t − a)`` for the missing straight ``t − a`` on each side). Pass-to-pass lane
changes are costed by the coverage estimates as the Dubins curve between the two pass
poses (the vehicle must be on the next line, heading along it). The L1 controller
(``libraries/AP_L1_Control/AP_L1_Control.cpp``) looks ``L1 = damping · period · V / π``
ahead (``NAVL1_DAMPING`` 0.75, ``NAVL1_PERIOD`` 17, 15 in ``plane.parm``):
:attr:`FixedWingModel.settle_distance_m` is the run-in a pass needs to converge on
its line. Climb ``TECS_CLMB_MAX`` 5 m/s, descent ``TECS_SINK_MAX`` 5 m/s.

Example (a 200 m leg, then a right angle, then 200 m, at ArduCopter's defaults):
    >>> import numpy as np
    >>> copter = MultirotorModel.ardupilot()
    >>> path = np.array([[0.0, 0.0], [200.0, 0.0], [200.0, 200.0]])
    >>> round(copter.corner_speed_m_s(np.pi / 2), 2)
    4.91
    >>> 400 / 10 < copter.path_time_s(path) < 400 / 10 + 2 * 7
    True
    >>> wing = FixedWingModel(speed_m_s=22.0, turn_radius_m=49.3)
    >>> shore = np.array([[4.0 * k, 0.05 * k * k] for k in range(50)])
    >>> round(wing.flown_length_m(shore) / float(np.hypot(*np.diff(shore, axis=0).T).sum()), 3)
    1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

GRAVITY_M_S2 = 9.80665

PX4_CORNER_CUT_M = 0.5
"""How far a PX4 multicopter may cut a corner inside its acceptance radius (metres)."""

PX4_CORNER_ACCEPTANCE_M = 2.0
"""The smallest acceptance radius written into a PX4 waypoint's param2 (metres)."""

PX4_LEG_SETTLE_S = 1.4
"""Seconds a stock PX4 multicopter loses on each leg while it catches up with its
trajectory (measured on PX4 SIH, 6 m/s cruise): it reaches 5 m/s as the S-curve says,
then creeps to cruise over some 25 s while its velocity loop's integrator takes up the
drag again (``MPC_XY_VEL_P_ACC`` 1.8, ``MPC_XY_VEL_I_ACC`` 0.4,
multicopter_position_control_gain_params.c), a deficit of about 1 m/s decaying in 8-9 s:
8.5 m behind, 1.4 s per leg. Passes of 180 m flew in 34.5-36 s against 32.9 s
without it, lane changes of 28.5 m in 8-10 s against 7.7 s."""

PX4_LINE_ERROR_M = 0.75
"""How far a stock PX4 multicopter strays off a pass (metres): on PX4 SIH (EKF2 on the
simulated GPS) the offsets along 100-220 m passes at 6 m/s stayed within ±0.7 m (5th
and 95th percentiles), wandering, not biased; passes spaced exactly one swath apart left
0.6 % of the field in slivers between neighbours (measured with
``tests/sitl/test_fleet_on_real_autopilots.py``)."""

ARDUPILOT_LINE_ERROR_M = 0.25
"""How far a stock ArduCopter's *reported* position strays off a pass (metres). It flies
its line within 0.05 m (AC_WPNav's position controller on the SITL truth), but the
GLOBAL_POSITION_INT it reports is the EKF's estimate on a noisy simulated GPS: three
quads with passes exactly one swath apart left 0.3-0.7 m slivers between neighbours and
covered 99.88-99.91 % (tests/sitl/test_fleet_on_real_autopilots.py), at the 99.9 %
floor. Half a metre closer passes cost ~2 % more passes at a 30 m swath. The preset
(the autopilot's own flight) keeps 0; the fleet adds it for each ArduCopter it plans for
(fleet/flight_models.py)."""

CornerRule = Literal["ardupilot", "px4"]


class FlightModel(Protocol):
    """What every estimate asks of an airframe (seconds and metres)."""

    @property
    def speed_m_s(self) -> float: ...

    @property
    def turn_radius_m(self) -> float:
        """0 for a vehicle that turns on the spot."""
        ...

    def path_time_s(self, points_m: np.ndarray) -> float:
        """Horizontal flight along the polyline ``(n, 2)``, from rest to rest (multirotor)
        or at cruise (fixed wing)."""
        ...

    def climb_time_s(self, altitude_m: float) -> float: ...

    def descent_time_s(self, altitude_m: float) -> float: ...

    def return_time_s(self, altitude_m: float) -> float:
        """An RTL's vertical part from ``altitude_m``: any climb to the return altitude,
        the descent and the landing."""
        ...


def _require_positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"flight model: {name} must be a positive number, got {value!r}")


def heading_changes_rad(points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(leg lengths ``(m,)``, heading change at each inner corner ``(m − 1,)`` in [0, π]).

    Zero-length legs are dropped first (they carry no heading).
    """
    points = np.asarray(points_m, dtype=float).reshape(-1, 2)
    deltas = np.diff(points, axis=0)
    lengths = np.hypot(deltas[:, 0], deltas[:, 1])
    keep = lengths > 1e-9
    deltas, lengths = deltas[keep], lengths[keep]
    if len(lengths) < 2:
        return lengths, np.zeros(0)
    headings = np.arctan2(deltas[:, 1], deltas[:, 0])
    change = np.abs((np.diff(headings) + math.pi) % (2.0 * math.pi) - math.pi)
    return lengths, change


@dataclass(frozen=True)
class MultirotorModel:
    """A multirotor on an autopilot's waypoint controller (SI units throughout)."""

    speed_m_s: float = 10.0
    acceleration_m_s2: float = 2.5
    jerk_m_s3: float = 1.0
    waypoint_radius_m: float = 2.0
    corner_acceleration_m_s2: float = 5.0
    climb_m_s: float = 2.5
    descent_m_s: float = 1.5
    land_speed_m_s: float = 0.5
    land_slow_below_m: float = 10.0
    corner_rule: CornerRule = "ardupilot"
    corner_acceptance_m: float = 0.0
    """PX4: the smallest acceptance radius written into a waypoint's param2 (0: none is
    written and every corner is rounded by ``waypoint_radius_m``)."""
    takeoff_speed_m_s: float = 0.0
    """Climb rate near the ground during take-off (PX4 ``MPC_TKO_SPEED`` below
    ``MPC_LAND_ALT1``, FlightTaskAuto.cpp); 0: ``climb_m_s`` all the way."""
    takeoff_slow_below_m: float = 0.0
    land_ramp_from_m: float = 0.0
    """PX4: the descent slows linearly from ``descent_m_s`` at ``MPC_LAND_ALT1`` to
    ``land_speed_m_s`` at ``MPC_LAND_ALT2`` (``land_slow_below_m``); 0: no ramp."""
    return_altitude_m: float = 0.0
    """The least height an RTL climbs to before it comes home (PX4: ``RTL_DESCEND_ALT``
    30 m, what ``RTL_CONE_ANG`` 45° asks for near home, rtl_params.c; ArduCopter's
    ``RTL_ALT`` 15 m is under every survey altitude here, so 0)."""
    leg_settle_s: float = 0.0
    """What each leg costs beyond its speed profile while the vehicle settles on it
    (PX4: :data:`PX4_LEG_SETTLE_S`)."""
    line_error_m: float = 0.0
    """How far off its line the vehicle strays along a pass (its position estimate and
    tracking); passes are planned twice this closer than the swath, so two neighbours
    that stray apart leave no sliver between their footprints."""

    def __post_init__(self) -> None:
        for name in ("speed_m_s", "acceleration_m_s2", "jerk_m_s3", "waypoint_radius_m",
                     "corner_acceleration_m_s2", "climb_m_s", "descent_m_s", "land_speed_m_s"):
            _require_positive(name, getattr(self, name))
        for name in ("corner_acceptance_m", "line_error_m", "leg_settle_s", "takeoff_speed_m_s",
                     "takeoff_slow_below_m", "land_ramp_from_m", "return_altitude_m"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f"flight model: {name} must be zero or more")
        if self.corner_acceptance_m > 0.0 and self.corner_rule != "px4":
            raise ValueError("flight model: only PX4 takes a per-waypoint acceptance radius "
                             "(ArduCopter rounds every corner by WPNAV_RADIUS)")
        if not (math.isfinite(self.land_slow_below_m) and self.land_slow_below_m >= 0.0):
            raise ValueError("flight model: land_slow_below_m must be zero or more")

    @classmethod
    def ardupilot(cls, speed_m_s: float = 10.0, **overrides: float) -> MultirotorModel:
        """ArduCopter's stock ``WPNAV_*`` / ``LAND_*`` values (see the module docstring)."""
        values: dict = dict(acceleration_m_s2=2.5, jerk_m_s3=1.0, waypoint_radius_m=2.0,
                            corner_acceleration_m_s2=None, climb_m_s=2.5, descent_m_s=1.5,
                            land_speed_m_s=0.5, land_slow_below_m=10.0)
        values.update(overrides)
        if values["corner_acceleration_m_s2"] is None:
            # WPNAV_ACCEL_C 0 means 2 × WPNAV_ACCEL (AC_WPNav::get_corner_acceleration_cmss).
            values["corner_acceleration_m_s2"] = 2.0 * values["acceleration_m_s2"]
        return cls(speed_m_s=speed_m_s, corner_rule="ardupilot", **values)

    @classmethod
    def px4(cls, speed_m_s: float = 5.0, **overrides: float) -> MultirotorModel:
        """PX4's stock ``MPC_*`` / ``NAV_ACC_RAD`` values (see the module docstring)."""
        values: dict = dict(acceleration_m_s2=3.0, jerk_m_s3=4.0, waypoint_radius_m=10.0,
                            corner_acceleration_m_s2=None, climb_m_s=3.0, descent_m_s=1.5,
                            land_speed_m_s=0.7, land_slow_below_m=5.0,
                            corner_acceptance_m=PX4_CORNER_ACCEPTANCE_M,
                            line_error_m=PX4_LINE_ERROR_M, takeoff_speed_m_s=1.5,
                            takeoff_slow_below_m=10.0, land_ramp_from_m=10.0,
                            return_altitude_m=30.0, leg_settle_s=PX4_LEG_SETTLE_S)
        values.update(overrides)
        if values["corner_acceleration_m_s2"] is None:
            # MPC_XY_TRAJ_P × MPC_ACC_HOR (FlightTaskAutoLineSmoothVel::_getMaxXYSpeed).
            values["corner_acceleration_m_s2"] = 0.5 * values["acceleration_m_s2"]
        return cls(speed_m_s=speed_m_s, corner_rule="px4", **values)

    @property
    def turn_radius_m(self) -> float:
        return 0.0

    @property
    def simplify_scale_m(self) -> float:
        """The scale the outline is simplified to: the autopilot's own corner rounding
        (``WPNAV_RADIUS`` / ``NAV_ACC_RAD``), whatever radius the mission writes per
        waypoint, so a change of that rule never moves the plan's geometry."""
        return self.waypoint_radius_m

    def _corner_radius_m(self, theta: np.ndarray,
                         room_m: np.ndarray | float = math.inf) -> np.ndarray:
        """The radius each corner is rounded by: ``waypoint_radius_m``, or with
        ``corner_acceptance_m`` the param2 the mission writes (module docstring), for a
        heading change ``theta`` with ``room_m`` of the shorter adjacent leg."""
        theta = np.asarray(theta, dtype=float)
        if self.corner_acceptance_m <= 0.0:
            return np.full_like(theta, self.waypoint_radius_m)
        with np.errstate(divide="ignore"):
            cut = PX4_CORNER_CUT_M / np.sin(np.maximum(theta, 1e-9) / 2.0)
        radius = np.minimum(np.minimum(cut, self.waypoint_radius_m), 0.5 * np.asarray(room_m))
        return np.maximum(radius, min(self.corner_acceptance_m, self.waypoint_radius_m))

    def acceptance_radii_m(self, points_m: np.ndarray) -> np.ndarray:
        """The acceptance radius to write into each point's waypoint (param2), rounded to
        0.1 m; 0 (the autopilot's own) at both ends, at repeated points, and for every
        point of an autopilot that takes none (``corner_acceptance_m`` 0).

        >>> square = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 30.0], [0.0, 30.0]])
        >>> MultirotorModel.px4(8.0).acceptance_radii_m(square).tolist()
        [0.0, 2.0, 2.0, 0.0]
        >>> MultirotorModel.ardupilot().acceptance_radii_m(square).tolist()
        [0.0, 0.0, 0.0, 0.0]
        """
        points = np.asarray(points_m, dtype=float).reshape(-1, 2)
        radii = np.zeros(len(points))
        if self.corner_acceptance_m <= 0.0 or len(points) < 3:
            return radii
        # Corners between distinct neighbours (repeated points carry no heading).
        distinct = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-9])
        index = np.nonzero(distinct)[0]
        lengths, change = heading_changes_rad(points[index])
        if len(change) == 0:
            return radii
        room = np.minimum(lengths[:-1], lengths[1:])
        radii[index[1:-1]] = np.round(self._corner_radius_m(change, room), 1)
        return radii

    def corner_speed_m_s(self, heading_change_rad: float | np.ndarray,
                         room_m: np.ndarray | float = math.inf) -> np.ndarray | float:
        """The speed the autopilot passes a corner at (its cruise speed for a straight one);
        ``room_m``: the shorter of its two legs (PX4's radius is at most half of it)."""
        theta = np.clip(np.asarray(heading_change_rad, dtype=float), 0.0, math.pi)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.corner_rule == "px4":
                alpha = math.pi - theta
                radius = np.round(self._corner_radius_m(theta, room_m), 1)
                speed = np.sqrt(self.corner_acceleration_m_s2 * radius * np.tan(alpha / 2.0))
            else:
                half_cos = np.cos(theta / 2.0)
                rho = self.waypoint_radius_m * half_cos / np.maximum(1.0 - half_cos, 1e-12)
                speed = np.sqrt(self.corner_acceleration_m_s2 * rho)
        speed = np.where(theta < 1e-6, self.speed_m_s, np.minimum(speed, self.speed_m_s))
        speed = np.where(theta > math.pi - 1e-6, 0.0, speed)
        return float(speed) if speed.ndim == 0 else speed

    def _change_time_s(self, delta_v: np.ndarray) -> np.ndarray:
        """Time of a jerk-limited speed change (symmetric S-curve: mean speed × time)."""
        a, j = self.acceleration_m_s2, self.jerk_m_s3
        delta_v = np.abs(delta_v)
        return np.where(delta_v >= a * a / j, delta_v / a + a / j, 2.0 * np.sqrt(delta_v / j))

    def _change_distance_m(self, v0: np.ndarray, v1: np.ndarray) -> np.ndarray:
        return 0.5 * (v0 + v1) * self._change_time_s(v1 - v0)

    def _reachable_m_s(self, v0: float, length_m: float, cap: float) -> float:
        """The highest speed reachable from ``v0`` within ``length_m`` (at most ``cap``).

        Solves ``(2 v0 + Δ)/2 · t(Δ) = L`` for the speed gain Δ: a quadratic when the
        ramp reaches full acceleration (Δ ≥ a²/j), bisection on the short jerk-only ramp.
        """
        if cap <= v0:
            return cap
        a, j = self.acceleration_m_s2, self.jerk_m_s3
        full = a * a / j
        gain = cap - v0
        ramp = gain / a + a / j if gain >= full else 2.0 * math.sqrt(gain / j)
        if 0.5 * (2.0 * v0 + gain) * ramp <= length_m:
            return cap
        b, c = 2.0 * v0 / a + a / j, 2.0 * v0 * a / j - 2.0 * length_m
        gain = a * 0.5 * (-b + math.sqrt(b * b - 4.0 * c / a))
        if gain >= full:
            return min(cap, v0 + gain)
        low, high = 0.0, min(full, cap - v0)
        for _ in range(40):
            mid = 0.5 * (low + high)
            if (2.0 * v0 + mid) * math.sqrt(mid / j) <= length_m:
                low = mid
            else:
                high = mid
        return v0 + low

    def leg_times_s(self, lengths_m: np.ndarray, entry_m_s: np.ndarray,
                    exit_m_s: np.ndarray) -> np.ndarray:
        """Time of each leg flown from its entry to its exit speed, peaking at most at cruise
        (PX4: braking on its curve, each waypoint taken at ``corner_acceptance_m``, and
        ``leg_settle_s`` per leg, as :meth:`path_time_s`)."""
        lengths = np.asarray(lengths_m, dtype=float)
        u, w = np.asarray(entry_m_s, dtype=float), np.asarray(exit_m_s, dtype=float)
        if self.corner_rule == "px4" and self.corner_acceptance_m > 0.0:
            lengths, u, w = np.broadcast_arrays(lengths, u, w)
            radius = np.full(lengths.shape, min(self.corner_acceptance_m,
                                                self.waypoint_radius_m))
            return self._px4_leg_times_s(lengths, u, w, radius, radius)
        lengths, u, w = np.broadcast_arrays(lengths, u, w)
        shape = lengths.shape
        lengths, u, w = lengths.ravel(), u.ravel(), w.ravel()
        cap = np.full(lengths.shape, self.speed_m_s)
        full = self._change_distance_m(u, cap) + self._change_distance_m(cap, w)
        peak = cap.copy()
        # The peak of a leg too short to reach cruise, by bisection (only those: in a
        # lawnmower most legs are passes that reach it).
        short = np.nonzero(~(full <= lengths))[0]
        if len(short):
            su, sw, sl = u[short], w[short], lengths[short]
            low, high = np.maximum(su, sw), cap[short]
            for _ in range(40):
                mid = 0.5 * (low + high)
                fits = self._change_distance_m(su, mid) + self._change_distance_m(mid, sw) <= sl
                low, high = np.where(fits, mid, low), np.where(fits, high, mid)
            peak[short] = low
        ramps = self._change_time_s(peak - u) + self._change_time_s(peak - w)
        ramp_distance = self._change_distance_m(u, peak) + self._change_distance_m(peak, w)
        with np.errstate(divide="ignore", invalid="ignore"):
            cruise = np.where(peak > 0.0, np.maximum(lengths - ramp_distance, 0.0) / peak, 0.0)
        return (ramps + cruise).reshape(shape)

    def path_time_s(self, points_m: np.ndarray) -> float:
        """From rest at the first point to rest at the last, through every corner."""
        lengths, change = heading_changes_rad(points_m)
        if len(lengths) == 0:
            return 0.0
        room = np.minimum(lengths[:-1], lengths[1:])
        limit = np.concatenate([[0.0], np.atleast_1d(self.corner_speed_m_s(change, room)),
                                [0.0]])
        # Forward then backward: a corner cannot be passed faster than the vehicle can
        # speed up to (or brake from) within the legs around it.
        speeds, legs = limit.tolist(), lengths.tolist()
        for index in range(1, len(speeds)):
            if speeds[index] > speeds[index - 1]:
                speeds[index] = self._reachable_m_s(speeds[index - 1], legs[index - 1],
                                                    speeds[index])
        for index in range(len(speeds) - 2, -1, -1):
            if speeds[index] > speeds[index + 1]:
                speeds[index] = self._reachable_m_s(speeds[index + 1], legs[index],
                                                    speeds[index])
        limit = np.array(speeds)
        if self.corner_rule == "px4" and self.corner_acceptance_m > 0.0:
            return self._px4_path_time_s(lengths, change, room, limit)
        return float(self.leg_times_s(lengths, limit[:-1], limit[1:]).sum())

    def _px4_path_time_s(self, lengths: np.ndarray, change: np.ndarray, room: np.ndarray,
                         limit: np.ndarray) -> float:
        """PX4's way through the corners (module docstring), leg by leg.

        PX4 brakes toward each waypoint on ``TrajMath::computeMaxSpeedFromDistance``:
        the speed allowed at distance d from it solves ``v² + (4a²/j) v = 2ad + v_c²``
        (a = ``MPC_ACC_HOR``, j = ``MPC_JERK_AUTO``, v_c its corner speed), so it starts
        braking about twice as far out as an S-curve would, and it takes the next leg
        once within the acceptance radius r (``mission_block.cpp``), at the speed that
        curve allows there. Only the part of that velocity along the next leg carries
        on (``PositionSmoothing``: the trajectory then heads for the next line); a
        corner beyond 90° first brakes the rest to zero. Each leg is flown from r
        before its first corner to r before its last, peaking at cruise when it can.
        """
        corner_v = limit[1:]                      # at each leg's end
        radius = np.concatenate([np.round(self._corner_radius_m(change, room), 1),
                                 [min(self.corner_acceptance_m, self.waypoint_radius_m)]])
        leave = self._px4_curve_m_s(radius, corner_v)   # speed when the waypoint is taken
        along = leave[:-1] * np.cos(change)
        entry = np.concatenate([[0.0], np.maximum(along, 0.0)])
        reverse_s = float(np.sum(2.0 * np.maximum(-along, 0.0) / self.acceleration_m_s2))
        start_r = np.concatenate([[0.0], radius[:-1]])
        legs_s = self._px4_leg_times_s(lengths, entry, corner_v, radius, start_r)
        return float(legs_s.sum() + reverse_s)

    def _px4_curve_m_s(self, distance_m: np.ndarray, corner_v: np.ndarray) -> np.ndarray:
        """PX4's speed limit ``distance_m`` from a waypoint passed at ``corner_v``."""
        a, j = self.acceleration_m_s2, self.jerk_m_s3
        b = 4.0 * a * a / j
        root = np.sqrt(b * b + 8.0 * a * distance_m + 4.0 * corner_v * corner_v)
        return np.maximum(0.5 * (root - b), corner_v)

    def _px4_leg_times_s(self, lengths: np.ndarray, entry: np.ndarray, corner_v: np.ndarray,
                         radius: np.ndarray, start_r: np.ndarray) -> np.ndarray:
        """Each leg from ``start_r`` before its first waypoint (at ``entry``) to ``radius``
        before its last (passed at ``corner_v``), with ``leg_settle_s`` added."""
        a, j, cap = self.acceleration_m_s2, self.jerk_m_s3, self.speed_m_s
        b = 4.0 * a * a / j

        def braking_from_m(speed: np.ndarray) -> np.ndarray:
            return (speed * speed + b * speed - corner_v * corner_v) / (2.0 * a)

        leave = self._px4_curve_m_s(radius, corner_v)
        distance = np.maximum(start_r + lengths - radius, 1e-6)
        # The highest peak whose ramp up and braking curve fit in the leg.
        floor = np.maximum(entry, leave)
        top = np.maximum(np.full_like(floor, cap), floor)
        low, high = floor.copy(), top.copy()

        def need_m(peak: np.ndarray) -> np.ndarray:
            return (self._change_distance_m(entry, peak)
                    + np.maximum(braking_from_m(peak) - radius, 0.0))

        fits_cap = need_m(high) <= distance
        for _ in range(40):
            mid = 0.5 * (low + high)
            fits = need_m(mid) <= distance
            low, high = np.where(fits, mid, low), np.where(fits, high, mid)
        peak = np.where(fits_cap, top, low)
        ramp_m = self._change_distance_m(entry, peak)
        brake_start_m = np.maximum(braking_from_m(peak), radius)
        cruise_m = np.maximum(distance - ramp_m - (brake_start_m - radius), 0.0)

        def curve(distance_m: np.ndarray) -> np.ndarray:
            root = np.sqrt(b * b + 8.0 * a * distance_m + 4.0 * corner_v * corner_v)
            return root + b * np.log(np.maximum(root - b, 1e-9))

        braking_s = (curve(brake_start_m) - curve(radius)) / (2.0 * a)
        short = ~(need_m(floor) <= distance)      # too short to reach even the floor speed
        leg_s = np.where(short, distance / np.maximum(0.5 * (entry + leave), 0.1),
                         self._change_time_s(peak - entry) + cruise_m / np.maximum(peak, 1e-9)
                         + braking_s)
        return leg_s + self.leg_settle_s

    def climb_time_s(self, altitude_m: float) -> float:
        """Take-off climb to ``altitude_m`` (``WPNAV_SPEED_UP`` / ``MPC_Z_V_AUTO_UP``; PX4
        ``MPC_TKO_SPEED`` below ``MPC_LAND_ALT1``)."""
        altitude_m = max(altitude_m, 0.0)
        if self.takeoff_speed_m_s <= 0.0:
            return altitude_m / self.climb_m_s
        slow = min(altitude_m, self.takeoff_slow_below_m)
        return slow / self.takeoff_speed_m_s + (altitude_m - slow) / self.climb_m_s

    def descent_time_s(self, altitude_m: float) -> float:
        """Descent and landing from ``altitude_m``: fast, then ``LAND_SPEED`` near the
        ground (PX4: a linear ramp down to ``MPC_LAND_SPEED`` between ``MPC_LAND_ALT1``
        and ``MPC_LAND_ALT2``, mc_pos_control's multicopter_takeoff_land_params.c)."""
        altitude_m = max(altitude_m, 0.0)
        slow = min(altitude_m, self.land_slow_below_m)
        ramp_top = min(altitude_m, max(self.land_ramp_from_m, self.land_slow_below_m))
        fast_s = (altitude_m - ramp_top) / self.descent_m_s
        ramp_m = ramp_top - slow
        v_top, v_low = self.descent_m_s, self.land_speed_m_s
        span = self.land_ramp_from_m - self.land_slow_below_m
        ramp_s = 0.0
        if ramp_m > 0.0 and span > 0.0:
            # v(h) linear in height: the time is span/(v_top − v_low) · ln(v(h1)/v(h0)).
            v_at = v_low + (v_top - v_low) * ramp_m / span
            ramp_s = (span / (v_top - v_low) * math.log(v_at / v_low)
                      if abs(v_top - v_low) > 1e-9 else ramp_m / v_low)
        return fast_s + ramp_s + slow / self.land_speed_m_s

    def return_time_s(self, altitude_m: float) -> float:
        """An RTL's climb to ``return_altitude_m`` (if below), then descent and landing."""
        altitude_m = max(altitude_m, 0.0)
        top = max(altitude_m, self.return_altitude_m)
        return (top - altitude_m) / self.climb_m_s + self.descent_time_s(top)


def turn_radius_for(speed_m_s: float, bank_deg: float = 45.0) -> float:
    """Level-turn radius ``V² / (g tan φ)`` (ArduPlane's ``ROLL_LIMIT_DEG`` is 45 stock).

    >>> round(turn_radius_for(22.0), 1)
    49.4
    """
    _require_positive("speed", speed_m_s)
    if not 0.0 < bank_deg < 90.0:
        raise ValueError(f"flight model: bank angle must be in (0, 90) degrees, got {bank_deg}")
    return speed_m_s * speed_m_s / (GRAVITY_M_S2 * math.tan(math.radians(bank_deg)))


@dataclass(frozen=True)
class FixedWingModel:
    """A fixed wing at constant airspeed turning at ``turn_radius_m`` (SI units)."""

    speed_m_s: float = 22.0
    turn_radius_m: float = 49.4
    waypoint_radius_m: float = 50.0
    l1_period_s: float = 17.0
    l1_damping: float = 0.75
    climb_m_s: float = 5.0
    descent_m_s: float = 5.0

    def __post_init__(self) -> None:
        for name in ("speed_m_s", "turn_radius_m", "waypoint_radius_m", "l1_period_s",
                     "l1_damping", "climb_m_s", "descent_m_s"):
            _require_positive(name, getattr(self, name))

    @property
    def l1_distance_m(self) -> float:
        """AP_L1_Control's look-ahead: ``damping · period · V / π``."""
        return self.l1_damping * self.l1_period_s * self.speed_m_s / math.pi

    @property
    def settle_distance_m(self) -> float:
        """Straight run a pass needs before the vehicle is on its line (one L1 distance,
        at least one turn radius)."""
        return max(self.l1_distance_m, self.turn_radius_m)

    def corner_extra_m(self, lengths_m: np.ndarray, change_rad: np.ndarray) -> np.ndarray:
        """What each inner corner adds to (negative: saves from) the polyline's length."""
        lengths = np.asarray(lengths_m, dtype=float)
        change = np.asarray(change_rad, dtype=float)
        if len(change) == 0:
            return np.zeros(0)
        radius = self.turn_radius_m
        tangent = radius * np.tan(np.minimum(change, math.pi - 1e-6) / 2.0)
        # Each leg lends half its length to each of its corners; the end legs all of it.
        share = lengths.copy()
        share[1:-1] *= 0.5
        room = np.minimum(share[:-1], share[1:])
        fits = tangent <= room
        arc = radius * change
        extra = np.where(fits, arc - 2.0 * tangent, arc + 2.0 * tangent - 4.0 * room)
        # However sharp and cramped, a corner never costs more than one full loop.
        return np.minimum(extra, 2.0 * math.pi * radius)

    def flown_length_m(self, points_m: np.ndarray) -> float:
        """Length flown along the polyline with every corner rounded at the turn radius."""
        lengths, change = heading_changes_rad(points_m)
        return float(lengths.sum() + self.corner_extra_m(lengths, change).sum())

    def path_time_s(self, points_m: np.ndarray) -> float:
        return self.flown_length_m(points_m) / self.speed_m_s

    def climb_time_s(self, altitude_m: float) -> float:
        return max(altitude_m, 0.0) / self.climb_m_s

    def descent_time_s(self, altitude_m: float) -> float:
        return max(altitude_m, 0.0) / self.descent_m_s

    def return_time_s(self, altitude_m: float) -> float:
        return self.descent_time_s(altitude_m)


def model_for(
    *,
    speed_m_s: float,
    min_turn_radius_m: float = 0.0,
    autopilot: str = "ardupilot",
    acceleration_m_s2: float | None = None,
    waypoint_radius_m: float | None = None,
    climb_m_s: float | None = None,
    descent_m_s: float | None = None,
) -> MultirotorModel | FixedWingModel:
    """The flight model of one vehicle: stock values of its autopilot, overridden by
    whatever is given (None = the autopilot's default).

    >>> model_for(speed_m_s=8.0, autopilot="px4").waypoint_radius_m
    10.0
    >>> model_for(speed_m_s=22.0, min_turn_radius_m=50.0).settle_distance_m > 50.0
    True
    """
    given = {key: value for key, value in (("acceleration_m_s2", acceleration_m_s2),
                                          ("waypoint_radius_m", waypoint_radius_m),
                                          ("climb_m_s", climb_m_s),
                                          ("descent_m_s", descent_m_s)) if value is not None}
    if min_turn_radius_m > 0.0:
        given.pop("acceleration_m_s2", None)
        return FixedWingModel(speed_m_s=speed_m_s, turn_radius_m=min_turn_radius_m, **given)
    if autopilot == "px4":
        return MultirotorModel.px4(speed_m_s, **given)
    return MultirotorModel.ardupilot(speed_m_s, **given)


def lawnmower_time_s(
    model: MultirotorModel | FixedWingModel,
    pass_lengths_m: np.ndarray | list[float],
    spacing_m: float,
    *,
    transit_m: float = 0.0,
    altitude_m: float = 0.0,
    run_in_m: float = 0.0,
    timed_lane_changes_m: float = 0.0,
    timed_lane_changes: int = 0,
) -> float:
    """A quick estimate of a lawnmower's flight time without planning it (seconds).

    For valuations that score thousands of candidate pieces (the negotiation): passes
    of ``pass_lengths_m`` joined by lane changes ``spacing_m`` wide, plus ``transit_m``
    of straight flight, the climb to ``altitude_m`` and the descent. A multirotor slows
    to its 90° corner speed at both ends of each pass and each lane change; a fixed wing
    flies each pass with ``run_in_m`` at both ends and each lane change as a U-turn at
    its radius (the skipped-line pattern's lane change when passes are closer than
    ``2R``: the mean jump of ``k − ½`` lanes); ``timed_lane_changes`` of them are
    ``timed_lane_changes_m`` long in all when the caller knows the passes' ends
    (``missions.coverage.lane_changes_m``: the planner's pass order, its turns between
    staggered ends). ``plan_survey``'s estimate
    is the reference; this stays within about 10 % of it on convex fields.

    >>> copter = MultirotorModel.ardupilot(8.0)
    >>> round(lawnmower_time_s(copter, [400.0] * 10, 30.0, altitude_m=40.0))
    616
    """
    lengths = np.asarray(pass_lengths_m, dtype=float)
    passes = len(lengths)
    if passes == 0:
        return 0.0
    lane_changes = passes - 1
    if isinstance(model, FixedWingModel):
        radius = model.turn_radius_m
        lanes = math.ceil(2.0 * radius / spacing_m - 1e-9)
        jump = spacing_m if lanes <= 1 else (lanes + 0.5) * spacing_m
        if jump >= 2.0 * radius:
            turn = math.pi * radius + jump - 2.0 * radius
        else:  # a bulb: out, round and back in (about a 240° loop)
            turn = (4.0 * math.pi / 3.0) * radius + jump
        timed = min(timed_lane_changes, lane_changes)
        turns = timed_lane_changes_m + turn * (lane_changes - timed)
        flown = lengths.sum() + 2.0 * run_in_m * passes + turns + transit_m
        horizontal = flown / model.speed_m_s
        end = 0.0
    else:
        corner = float(model.corner_speed_m_s(math.pi / 2.0))
        pass_s = model.leg_times_s(lengths, np.full(passes, corner), np.full(passes, corner))
        change_s = model.leg_times_s(np.full(lane_changes, spacing_m),
                                     np.full(lane_changes, corner), np.full(lane_changes, corner))
        transit_s = model.path_time_s(np.array([[0.0, 0.0], [transit_m, 0.0]])) if transit_m else 0.0
        horizontal = float(pass_s.sum() + change_s.sum() + transit_s)
        end = model.descent_time_s(altitude_m)
    return horizontal + model.climb_time_s(altitude_m) + end
