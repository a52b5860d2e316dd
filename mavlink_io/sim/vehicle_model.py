"""The simulated vehicle's body: a protocol-free kinematic model.

It knows positions, modes as *behaviours* (fly the mission, hold, return, land, ...),
the mission as :class:`~mavlink_io.types.MissionItem` values, a battery and the flown
track. It knows nothing of sockets, frames or firmware mode numbers: the endpoint and
the autopilot flavour sit around it (:mod:`mavlink_io.sim.sim_vehicle`).

How it moves depends on ``VehicleParams.flight``. ``None`` is an ideal point: straight
legs at the cruise speed, climbs and descents at their rates, exact arrival at every
waypoint, any step length. A :class:`~mavlink_io.sim.kinematics.MultirotorFlight` or
:class:`~mavlink_io.sim.kinematics.FixedWingFlight` flies like ArduCopter, PX4 or
ArduPlane (S-curve speeds and rounded corners; constant airspeed, bank-limited L1 turns,
loiters), stepped at a fixed tick of simulated time (``TICK_S``) so that the track does
not depend on how ``step`` is called, i.e. on the time scale. Either way a leg finished
mid-step hands the rest of the step to the next item.

Example:
    >>> from mavlink_io.types import MissionItem
    >>> model = VehicleModel(VehicleParams(cruise_speed_m_s=10.0), home=(47.0, 8.0, 500.0))
    >>> model.load_mission([MissionItem(0, 22, altitude_m=20.0),
    ...                     MissionItem(1, 16, latitude_e7=470009000, longitude_e7=80000000,
    ...                                 altitude_m=20.0)])
    >>> model.set_behaviour(Behaviour.MISSION)
    >>> model.arm()
    >>> events = model.step(60.0)
    >>> [e.kind for e in events if e.kind == "item_reached"]
    ['item_reached', 'item_reached']
    >>> model.state().armed  # the mission ended: it landed and disarmed
    False
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mavlink_io.sim.geo as geo
from mavlink_io.sim.flight_plan import (
    NAV_LOITER_TIME,
    NAV_LOITER_UNLIM,
    NAV_WAYPOINT,
    Segment,
    SegmentKind,
    plan_item,
    return_segments,
)
from mavlink_io.sim.kinematics import (
    GRAVITY_M_S2,
    Fillet,
    FixedWingFlight,
    MultirotorFlight,
    SpeedState,
    l1_loiter_accel_m_s2,
    l1_track_accel_m_s2,
    multirotor_speed_step,
    turn_angle_deg,
)
from mavlink_io.sim.vehicle_types import (
    Behaviour,
    LandedState,
    MissionState,
    TrackPoint,
    VehicleEvent,
    VehicleParams,
    VehicleRefused,
    VehicleState,
)
from mavlink_io.types import MissionItem

__all__ = ["Behaviour", "LandedState", "MissionState", "TrackPoint", "VehicleEvent",
           "VehicleModel", "VehicleParams", "VehicleRefused", "VehicleState"]


@dataclass
class _Motion:
    north_m_s: float = 0.0
    east_m_s: float = 0.0
    up_m_s: float = 0.0


@dataclass
class _Plan:
    """The segments left of what the vehicle is doing, and what finishing them means."""

    segments: list[Segment] = field(default_factory=list)
    on_done: Callable[[list[VehicleEvent]], None] | None = None


_MAX_ZERO_TIME_ITEMS = 1000  # DO_JUMP loops of DO items only must not hang a step
# The airframe models step at a fixed rate of simulated time, whatever the time scale
# or the caller's step: the same mission flies the same track at 1x and at 200x.
TICK_S = 0.1
_FIRST_DO_COMMAND = 112  # MAV_CMD_CONDITION_* and MAV_CMD_DO_* take no flying
_DO_JUMP = 177


class VehicleModel:
    """Kinematic vehicle: call the command methods, then ``step(dt_s)`` repeatedly."""

    def __init__(self, params: VehicleParams, home: tuple[float, float, float]) -> None:
        self.params = params
        self._home = (float(home[0]), float(home[1]), float(home[2]))
        self._origin = self._home[:2]  # the local frame's origin (set_home does not move it)
        self._clock_s = 0.0  # simulated time handed to step(), summed
        self._ticks = 0  # fixed ticks flown of it
        self._time_s = 0.0
        self._track: list[TrackPoint] = []
        self._last_track_s = -1e9
        self._power_on()

    def _power_on(self) -> None:
        """Everything a reboot resets (the clock and the recorded track survive)."""
        params = self.params
        self._lat, self._lon = self._home[0], self._home[1]
        self._n_m, self._e_m = geo.offset_m(*self._origin, self._lat, self._lon)
        self._alt_rel_m = 0.0
        self._heading_deg = 0.0
        self._speed = SpeedState()  # horizontal speed along the path (airframe models)
        self._course_rad = 0.0  # a fixed wing's course
        self._bank_rad = 0.0  # ... and its bank angle (positive: right wing down)
        self._idle_center: tuple[float, float] | None = None  # a fixed wing's loiter centre
        self._prev_target: tuple[float, float] | None = None  # the last waypoint flown to
        self._arc: Fillet | None = None  # a multirotor's corner turn, while in it
        self._arc_done_m = 0.0
        self._arc_owner: Segment | None = None
        self._motion = _Motion()
        self._armed = False
        self._behaviour = Behaviour.MANUAL
        self._speed_m_s = params.cruise_speed_m_s
        self._speed_changed = False  # a DO_CHANGE_SPEED holds the speed, not the param
        self._mission: list[MissionItem] = []
        self._seq = 0
        self._mission_state = MissionState.NO_MISSION
        self._jump_left: dict[int, int] = {}
        self._plan = _Plan()
        self._battery = 1.0
        self._battery_failsafe_done = False
        self._flight_time_s = 0.0
        self._pending: list[VehicleEvent] = []

    # --- queries ----------------------------------------------------------------------

    @property
    def home(self) -> tuple[float, float, float]:
        return self._home

    @property
    def behaviour(self) -> Behaviour:
        return self._behaviour

    @property
    def airborne(self) -> bool:
        return self._alt_rel_m > 0.05

    @property
    def mission(self) -> list[MissionItem]:
        return list(self._mission)

    @property
    def mission_count(self) -> int:
        return len(self._mission)

    @property
    def mission_seq(self) -> int:
        return self._seq

    @property
    def armed(self) -> bool:
        return self._armed

    def mission_item(self, seq: int) -> MissionItem:
        """One stored item without copying the list (downloads ask for them one by one)."""
        return self._mission[seq]

    @property
    def track(self) -> list[TrackPoint]:
        return list(self._track)

    def state(self) -> VehicleState:
        m = self._motion
        cells = self.params.battery_cells
        current_a = 0.0 if not self._armed else (18.0 if self.airborne else 1.0)
        return VehicleState(
            latitude_deg=self._lat, longitude_deg=self._lon,
            altitude_amsl_m=self._home[2] + self._alt_rel_m, relative_altitude_m=self._alt_rel_m,
            heading_deg=self._heading_deg,
            ground_speed_m_s=(m.north_m_s ** 2 + m.east_m_s ** 2) ** 0.5, climb_rate_m_s=m.up_m_s,
            velocity_north_m_s=m.north_m_s, velocity_east_m_s=m.east_m_s,
            armed=self._armed, behaviour=self._behaviour, landed_state=self._landed_state(),
            mission_seq=self._seq, mission_count=len(self._mission),
            mission_state=self._mission_state, cruise_speed_m_s=self._speed_m_s,
            battery_fraction=self._battery,
            battery_voltage_v=cells * (3.3 + 0.9 * self._battery), battery_current_a=current_a,
            battery_consumed_mah=(1.0 - self._battery) * self.params.battery_capacity_mah,
            flight_time_s=self._flight_time_s, sim_time_s=self._time_s,
            home_latitude_deg=self._home[0], home_longitude_deg=self._home[1],
            home_altitude_amsl_m=self._home[2],
        )

    def _landed_state(self) -> LandedState:
        kinds = {s.kind for s in self._plan.segments[:1]}
        if not self.airborne:
            if self._armed and SegmentKind.CLIMB in kinds:
                return LandedState.TAKING_OFF
            return LandedState.ON_GROUND
        if SegmentKind.DESCEND in kinds:
            return LandedState.LANDING
        if SegmentKind.CLIMB in kinds and self._alt_rel_m < 2.0:
            return LandedState.TAKING_OFF
        return LandedState.IN_AIR

    # --- commands ---------------------------------------------------------------------

    def arm(self) -> None:
        if self._armed:
            return
        if self._battery <= 0.0:
            raise VehicleRefused("battery empty")
        self._armed = True
        self._record_track(force=True)
        self._resume_behaviour()

    def disarm(self, force: bool = False) -> None:
        if not self._armed:
            return
        if self.airborne and not force:
            raise VehicleRefused("flying: land first or force the disarm")
        self._alt_rel_m = 0.0  # a forced disarm in flight drops it where it is
        self._disarm_now()

    def set_behaviour(self, behaviour: Behaviour) -> None:
        if behaviour is Behaviour.MISSION and self._first_seq() is None:
            raise VehicleRefused("no mission loaded")
        self._behaviour = behaviour
        self._resume_behaviour()

    def takeoff(self, relative_altitude_m: float | None) -> None:
        """Climb straight up to ``relative_altitude_m`` (default from the params), then hold."""
        if not self._armed:
            raise VehicleRefused("not armed")
        alt = self.params.takeoff_altitude_m if relative_altitude_m is None else relative_altitude_m
        if not alt > 0:
            raise VehicleRefused(f"takeoff altitude must be above home, got {alt} m")
        self._plan = _Plan([Segment(SegmentKind.CLIMB, self._lat, self._lon, alt)],
                           self._after_takeoff)

    def load_mission(self, items: Sequence[MissionItem]) -> None:
        """Replace the mission (vehicle-side numbering: seq 0 is home with a home slot)."""
        self._mission = list(items)
        self._jump_left.clear()
        first = self._first_seq()
        self._seq = first if first is not None else 0
        if first is None:
            self._mission_state = MissionState.NO_MISSION
            if self._behaviour is Behaviour.MISSION and self._armed and self.airborne:
                self._change_behaviour(Behaviour.HOLD)
            return
        self._mission_state = MissionState.NOT_STARTED
        if self._behaviour is Behaviour.MISSION and self._armed:
            self._start_item(self._seq)

    def set_current(self, seq: int) -> None:
        first = self._first_seq()
        if first is None or not 0 <= seq < len(self._mission):
            raise VehicleRefused(f"mission item {seq} does not exist ({len(self._mission)} items)")
        self._seq = max(seq, first)
        self._pending.append(VehicleEvent("current_changed", self._seq))
        if self._behaviour is Behaviour.MISSION and self._armed:
            self._start_item(self._seq)

    def set_speed(self, speed_m_s: float) -> None:
        """A new cruise speed (DO_CHANGE_SPEED), from now on, over the parameter's."""
        if not speed_m_s > 0:
            raise VehicleRefused(f"speed must be > 0 m/s, got {speed_m_s}")
        self._speed_m_s = float(speed_m_s)
        self._speed_changed = True

    def set_params(self, params: VehicleParams, cruise_overrides_change: bool = True) -> None:
        """The airframe's parameters changed (a PARAM_SET): fly ``params`` from now on.

        A new cruise speed replaces the current one unless a DO_CHANGE_SPEED set it and
        ``cruise_overrides_change`` is False (the flavour decides: see
        ``SimVehicle._on_param_change``). What is under way keeps its shape (a corner
        already planned, a loiter already entered); the next item flies the new values.
        """
        if params.fixed_wing != self.params.fixed_wing:
            raise ValueError("a parameter cannot change the airframe type")
        cruise_changed = params.cruise_speed_m_s != self.params.cruise_speed_m_s
        self.params = params
        if cruise_changed and (cruise_overrides_change or not self._speed_changed):
            self._speed_m_s = params.cruise_speed_m_s
            self._speed_changed = False

    def set_home(self, latitude_deg: float, longitude_deg: float, altitude_amsl_m: float) -> None:
        self._alt_rel_m += self._home[2] - altitude_amsl_m
        self._home = (latitude_deg, longitude_deg, altitude_amsl_m)

    def reset(self, keep_mission: bool) -> None:
        """A reboot: on the ground at home, disarmed, mission kept or lost."""
        mission = self._mission if keep_mission else []
        self._power_on()
        self.load_mission(mission)

    def stall(self, distance_m: float = 100_000.0) -> None:
        """Fault (simreal's, for faults.Faults.stall_after_item): stop advancing the
        mission and fly straight on along the current heading at this altitude; the
        current item stays current. Any new behaviour ends it."""
        north_m = distance_m * math.cos(math.radians(self._heading_deg))
        east_m = distance_m * math.sin(math.radians(self._heading_deg))
        lat, lon = geo.moved_deg(self._lat, self._lon, north_m, east_m)
        self._plan = _Plan([Segment(SegmentKind.GOTO, lat, lon, self._alt_rel_m)])

    def failsafe(self, reason: str, behaviour: Behaviour = Behaviour.LAND) -> None:
        self._pending.append(VehicleEvent("text", text=f"Failsafe: {reason}"))
        if self._armed:
            self._change_behaviour(behaviour)

    # --- simulation -------------------------------------------------------------------

    def step(self, dt_s: float) -> list[VehicleEvent]:
        """Advance ``dt_s`` simulated seconds; the events that happened, in order."""
        if self.params.flight is None:
            return self._step_ideal(dt_s)
        events = self._pending
        if dt_s > 0:
            self._clock_s += dt_s
            # Whole ticks only; the rest waits for the next call (1e-6 absorbs the
            # rounding of summed steps, so 10 x 0.01 s is one tick, like 1 x 0.1 s).
            due = math.floor(self._clock_s / TICK_S + 1e-6)
            while self._ticks < due:
                self._ticks += 1
                self._tick(events)
        self._pending = []
        return events

    def _plan_ran_dry(self, events: list[VehicleEvent], zero_time_items: int) -> bool:
        """The plan's segments are flown: run its ``on_done`` (the next mission item, which
        may queue new segments). False when there is nothing more to do this step, or when
        more than ``_MAX_ZERO_TIME_ITEMS`` items in a row took no time (a mission that
        jumps in a loop without flying: it is dropped and said)."""
        done, self._plan.on_done = self._plan.on_done, None
        if done is None:
            return False
        done(events)
        if zero_time_items > _MAX_ZERO_TIME_ITEMS:
            events.append(VehicleEvent("text", text="mission loops without flying"))
            self._plan = _Plan()
            return False
        return True

    def _tick(self, events: list[VehicleEvent]) -> None:
        """One fixed tick of an airframe model."""
        start_s = (self._ticks - 1) * TICK_S
        was_airborne = self.airborne
        self._motion = _Motion()
        remaining = TICK_S
        zero_time_guard = 0
        for _ in range(4 * _MAX_ZERO_TIME_ITEMS):  # bounded: a tick always ends
            if remaining <= 1e-9 or not self._armed:
                break
            if not self._plan.segments:
                zero_time_guard += 1
                if not self._plan_ran_dry(events, zero_time_guard):
                    break
                continue
            self._idle_center = None
            used, finished = self._fly(self._plan.segments[0], remaining)
            remaining -= used
            self._time_s = start_s + (TICK_S - remaining)
            if finished:
                seg = self._plan.segments.pop(0)
                if seg.kind is SegmentKind.GOTO and self._behaviour is Behaviour.MISSION:
                    self._prev_target = self._local(seg.latitude_deg, seg.longitude_deg)
                self._record_track(force=True)
        if remaining > 1e-9 and self._armed and self.airborne and self.params.fixed_wing:
            # A wing cannot stop: with nothing to do it loiters where it is (ArduPlane's
            # LOITER, and what its other modes come down to without a target).
            if self._idle_center is None:
                self._idle_center = (self._n_m, self._e_m)
            self._fly_loiter(self._idle_center, None, self._alt_rel_m, remaining)
        elif remaining > 1e-9 and self.airborne and self._speed.speed_m_s > 0:
            self._brake(remaining)
        elif remaining > 1e-9:
            self._speed = SpeedState()  # a multirotor with nothing to do hovers
        self._time_s = start_s + TICK_S
        self._account(TICK_S, was_airborne, events)
        if self._armed:
            self._record_track(force=False)

    def _account(self, dt_s: float, was_airborne: bool, events: list[VehicleEvent]) -> None:
        """Flight time and battery for ``dt_s`` of simulated time."""
        if self._armed or was_airborne:
            airborne = was_airborne or self.airborne
            self._flight_time_s += dt_s if airborne else 0.0
            drain = dt_s / self.params.battery_endurance_s * (1.0 if airborne else 0.05)
            self._battery = max(0.0, self._battery - drain)
            self._check_battery(events)

    # --- the airframe models ----------------------------------------------------------

    def _local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        return geo.offset_m(*self._origin, lat_deg, lon_deg)

    def _place(self, north_m: float, east_m: float) -> None:
        self._n_m, self._e_m = north_m, east_m
        self._lat, self._lon = geo.moved_deg(*self._origin, north_m, east_m)

    def _fly(self, seg: Segment, budget_s: float) -> tuple[float, bool]:
        """Fly ``seg`` for up to ``budget_s``; (time used, segment finished)."""
        if seg.origin is None:
            seg.origin = (self._n_m, self._e_m, self._alt_rel_m)
            if (seg.kind in (SegmentKind.GOTO, SegmentKind.DESCEND)
                    and self._prev_target is not None):
                # The leg is the line from the previous waypoint (ArduPlane set_next_WP:
                # prev_WP_loc is the last target), not from where it was accepted.
                seg.origin = (*self._prev_target, self._alt_rel_m)
        flight = self.params.flight
        if isinstance(flight, FixedWingFlight):
            return self._fly_wing(flight, seg, budget_s)
        assert isinstance(flight, MultirotorFlight)
        return self._fly_multirotor(flight, seg, budget_s)

    def _fly_multirotor(self, flight: MultirotorFlight, seg: Segment,
                        budget_s: float) -> tuple[float, bool]:
        if self._arc is not None:
            if seg.kind is SegmentKind.GOTO:
                return self._fly_arc(seg, budget_s)
            self._arc = self._arc_owner = None  # the turn's next leg never came
        if seg.kind is SegmentKind.HOLD:
            self._speed = SpeedState()
            if seg.duration_s is None:
                return budget_s, False
            used = min(budget_s, seg.duration_s - seg.elapsed_s)
            seg.elapsed_s += used
            return used, seg.elapsed_s >= seg.duration_s - 1e-9
        tn, te = self._local(seg.latitude_deg, seg.longitude_deg)
        dn, de = tn - self._n_m, te - self._e_m
        d = math.hypot(dn, de)
        dz = seg.relative_altitude_m - self._alt_rel_m
        if seg.kind is SegmentKind.DESCEND and self._alt_rel_m <= flight.land_slow_below_m:
            rate = flight.land_speed_m_s  # ArduCopter LAND_SPEED, PX4 MPC_LAND_SPEED
        else:
            # WPNAV_SPEED_UP / _DN, MPC_Z_V_AUTO_UP / _DN: the vehicle's own rates.
            rate = self.params.climb_rate_m_s if dz > 0 else self.params.descent_rate_m_s
        if d < 1e-3:  # vertical only (takeoff, climb before RTL, landing)
            self._speed = SpeedState()
            if d > 0:
                self._place(tn, te)
            step_m = min(abs(dz), rate * budget_s)
            self._alt_rel_m += math.copysign(step_m, dz)
            self._motion.up_m_s += math.copysign(step_m, dz) / TICK_S
            if step_m >= abs(dz) - 1e-9:
                self._alt_rel_m = seg.relative_altitude_m
                return (step_m / rate if rate > 0 else 0.0), True
            return budget_s, False
        fillet = seg.fillet if seg.kind is SegmentKind.GOTO else None
        if fillet is not None:  # the straight part ends where the turn begins
            tn, te = fillet.entry
            dn, de = tn - self._n_m, te - self._e_m
            d = math.hypot(dn, de)
        if flight.brakes_on_curve and seg.kind is SegmentKind.GOTO:
            # PX4: speed limited by the braking curve toward the waypoint itself, and
            # short of the trajectory's by the settling deficit early in the leg.
            to_wp = math.hypot(*(a - b for a, b in zip(
                self._local(seg.latitude_deg, seg.longitude_deg), (self._n_m, self._e_m),
                strict=True)))
            seg.elapsed_s += budget_s
            cruise = self._speed_m_s - flight.settle_deficit_m_s(self._speed_m_s, seg.elapsed_s)
            # At least half a metre per second, so a stop ends (PX4 takes it within its
            # acceptance radius, below).
            cap = min(cruise, max(flight.curve_speed_m_s(to_wp, seg.end_speed_m_s), 0.5))
            if abs(dz) > 0.01:
                cap = min(cap, rate * d / abs(dz))
            if fillet is None and seg.acceptance_m is not None and to_wp <= seg.acceptance_m:
                self._speed.speed_m_s = min(self._speed.speed_m_s, cap)
                return 0.0, True  # taken within the item's acceptance radius
            flown_m = multirotor_speed_step(flight, self._speed, cap, budget_s)
        else:
            cap = min(self._speed_m_s, flight.speed_for_distance_m_s(d, seg.end_speed_m_s))
            if abs(dz) > 0.01:  # a straight 3-D line: the vertical rate limits the leg
                cap = min(cap, rate * d / abs(dz))
            flown_m = multirotor_speed_step(flight, self._speed, cap, budget_s, d,
                                            seg.end_speed_m_s)
        self._heading_deg = geo.heading_deg(dn, de)
        if flown_m >= d - 1e-9:
            mean_m_s = flown_m / budget_s
            used = min(budget_s, d / mean_m_s) if mean_m_s > 0 else budget_s
            self._place(tn, te)
            self._alt_rel_m = seg.relative_altitude_m
            share = used / TICK_S
            self._motion.north_m_s += dn / used * share if used > 0 else 0.0
            self._motion.east_m_s += de / used * share if used > 0 else 0.0
            self._motion.up_m_s += dz / used * share if used > 0 else 0.0
            self._speed.speed_m_s = min(self._speed.speed_m_s, max(seg.end_speed_m_s, 0.0))
            self._speed.brake = None
            if fillet is not None:
                self._arc, self._arc_done_m, self._arc_owner = fillet, 0.0, seg
                return used, False  # on into the turn
            return used, True
        f = flown_m / d
        self._place(self._n_m + dn * f, self._e_m + de * f)
        self._alt_rel_m += dz * f
        share = budget_s / TICK_S
        self._motion.north_m_s += dn * f / budget_s * share
        self._motion.east_m_s += de * f / budget_s * share
        self._motion.up_m_s += dz * f / budget_s * share
        return budget_s, False

    def _brake(self, dt_s: float) -> None:
        """A multirotor told to hold while moving stops along its course at the
        acceleration limit (ArduCopter's LOITER and BRAKE, PX4's HOLD) instead of
        stopping dead."""
        flight = self.params.flight
        assert isinstance(flight, MultirotorFlight)
        self._arc = self._arc_owner = None
        v0 = self._speed.speed_m_s
        v1 = max(0.0, v0 - flight.accel_m_s2 * dt_s)
        moved_m = 0.5 * (v0 + v1) * dt_s
        course = math.radians(self._heading_deg)
        self._place(self._n_m + moved_m * math.cos(course), self._e_m + moved_m * math.sin(course))
        self._speed = SpeedState(v1, 0.0)
        self._motion.north_m_s += v1 * math.cos(course)
        self._motion.east_m_s += v1 * math.sin(course)

    def _fly_arc(self, seg: Segment, budget_s: float) -> tuple[float, bool]:
        """Along the corner's arc at the corner speed. The leg that began the turn is
        done at the arc's ``reached_at`` share; the next leg flies the rest of it."""
        arc = self._arc
        assert arc is not None
        owner = self._arc_owner is seg
        stop_m = arc.length_m * (arc.reached_at if owner else 1.0)
        v = arc.speed_m_s
        self._speed = SpeedState(v, 0.0)
        step_m = min(max(stop_m - self._arc_done_m, 0.0), v * budget_s)
        self._arc_done_m += step_m
        n, e = arc.point(self._arc_done_m)
        self._place(n, e)
        course = arc.course_rad(self._arc_done_m)
        used = step_m / v if v > 0 else budget_s
        share = used / TICK_S
        self._motion.north_m_s += v * math.cos(course) * share
        self._motion.east_m_s += v * math.sin(course) * share
        self._heading_deg = math.degrees(course) % 360.0
        if self._arc_done_m < stop_m - 1e-9:
            return budget_s, False
        if owner:
            self._arc_owner = None
            return used, True
        self._arc = None  # out of the turn, on the next leg
        return used, False

    def _turn_and_move(self, flight: FixedWingFlight, lateral_m_s2: float, speed_m_s: float,
                       dt_s: float) -> None:
        """A coordinated turn at constant speed: the demanded lateral acceleration is a
        bank angle atan(a / g) within ROLL_LIMIT_DEG (ArduPlane/Attitude.cpp
        calc_nav_roll), reached with the roll loop's time constant
        (libraries/APM_Control/AP_RollController.cpp: RLL2SRV_TCONST 0.5 s); the course
        then turns at g tan(bank) / V."""
        limit_rad = math.radians(flight.roll_limit_deg)
        wanted = max(-limit_rad, min(limit_rad, math.atan(lateral_m_s2 / GRAVITY_M_S2)))
        self._bank_rad += (wanted - self._bank_rad) * min(1.0, dt_s / flight.roll_time_constant_s)
        lateral = GRAVITY_M_S2 * math.tan(self._bank_rad)
        turn = lateral / max(speed_m_s, 0.1) * dt_s
        mid = self._course_rad + 0.5 * turn
        self._course_rad = (self._course_rad + turn) % (2.0 * math.pi)
        vn, ve = speed_m_s * math.cos(mid), speed_m_s * math.sin(mid)
        self._place(self._n_m + vn * dt_s, self._e_m + ve * dt_s)
        self._heading_deg = math.degrees(self._course_rad) % 360.0
        share = dt_s / TICK_S
        self._motion.north_m_s += vn * share
        self._motion.east_m_s += ve * share

    def _climb_toward(self, flight: FixedWingFlight, alt_m: float, dt_s: float) -> None:
        """TECS in short: climb or sink toward ``alt_m`` at TECS_CLMB_MAX / TECS_SINK_MAX."""
        dz = alt_m - self._alt_rel_m
        rate = flight.climb_rate_m_s if dz > 0 else flight.sink_rate_m_s
        step_m = math.copysign(min(abs(dz), rate * dt_s), dz)
        self._alt_rel_m += step_m
        self._motion.up_m_s += step_m / TICK_S

    def _velocity(self) -> tuple[float, float]:
        v = self._speed.speed_m_s
        return v * math.cos(self._course_rad), v * math.sin(self._course_rad)

    def _fly_loiter(self, center: tuple[float, float], radius_m: float | None, alt_m: float,
                    dt_s: float) -> None:
        flight = self.params.flight
        assert isinstance(flight, FixedWingFlight)
        v = self._speed.speed_m_s = self._wing_speed_m_s(flight)
        radius = flight.loiter_circle_radius_m(radius_m, v)
        accel = l1_loiter_accel_m_s2(flight, (self._n_m, self._e_m), self._velocity(), center,
                                     radius)
        self._turn_and_move(flight, accel, v, dt_s)
        self._climb_toward(flight, alt_m, dt_s)

    def _wing_speed_m_s(self, flight: FixedWingFlight) -> float:
        """The true airspeed of the cruise target at the plane's altitude (kinematics)."""
        return flight.true_airspeed_m_s(self._speed_m_s, self._home[2] + self._alt_rel_m)

    def _fly_wing(self, flight: FixedWingFlight, seg: Segment,
                  budget_s: float) -> tuple[float, bool]:
        assert seg.origin is not None
        v = self._wing_speed_m_s(flight)
        if seg.kind is SegmentKind.HOLD:
            center = self._local(seg.latitude_deg, seg.longitude_deg)
            before = math.atan2(self._e_m - center[1], self._n_m - center[0])
            self._fly_loiter(center, seg.radius_m, seg.relative_altitude_m, budget_s)
            if seg.turns is not None:
                after = math.atan2(self._e_m - center[1], self._n_m - center[0])
                seg.swept_rad += abs(math.remainder(after - before, 2.0 * math.pi))
                return budget_s, seg.swept_rad >= seg.turns * 2.0 * math.pi
            if seg.duration_s is None:
                return budget_s, False
            seg.elapsed_s += budget_s
            return budget_s, seg.elapsed_s >= seg.duration_s - 1e-9
        if seg.kind is SegmentKind.CLIMB:
            # NAV_TAKEOFF: full power straight ahead until the altitude is reached.
            self._speed.speed_m_s = v
            self._turn_and_move(flight, 0.0, v, budget_s)
            self._climb_toward(flight, seg.relative_altitude_m, budget_s)
            return budget_s, self._alt_rel_m >= seg.relative_altitude_m - 0.01
        if seg.kind is SegmentKind.DESCEND:
            return self._fly_landing(flight, seg, budget_s)
        # GOTO: L1 along the line from where the leg began to the waypoint.
        self._speed.speed_m_s = v
        a = seg.origin[:2]
        b = self._local(seg.latitude_deg, seg.longitude_deg)
        accel = l1_track_accel_m_s2(flight, (self._n_m, self._e_m), self._velocity(), a, b)
        self._turn_and_move(flight, accel, v, budget_s)
        self._climb_toward(flight, seg.relative_altitude_m, budget_s)
        # ArduPlane/commands_logic.cpp verify_nav_wp: reached within the acceptance
        # distance, or once past the line through the waypoint square to the leg.
        bn, be = b[0] - self._n_m, b[1] - self._e_m
        # Evaluated every step, as verify_nav_wp does, so a new WP_RADIUS counts at once.
        accept = seg.acceptance_m
        if accept is None:
            # WP_RADIUS scales with EAS2TAS² (AP_L1_Control::turn_distance).
            accept = flight.acceptance_m(
                v, 90.0 if seg.next_turn_deg is None else seg.next_turn_deg,
                flight.eas2tas(self._home[2] + self._alt_rel_m))
        if math.hypot(bn, be) <= accept:
            return budget_s, True
        abn, abe = b[0] - a[0], b[1] - a[1]
        return budget_s, (abn * abn + abe * abe > 1e-6 and abn * bn + abe * be <= 0.0)

    def _fly_landing(self, flight: FixedWingFlight, seg: Segment,
                     budget_s: float) -> tuple[float, bool]:
        """NAV_LAND: a straight glide from where the approach began to the touchdown
        point (ArduPlane's landing glide slope from the previous waypoint), a flare at
        LAND_FLARE_ALT, a rollout, and the disarm after LAND_DISARMDELAY."""
        assert seg.origin is not None
        a = seg.origin[:2]
        b = self._local(seg.latitude_deg, seg.longitude_deg)
        if math.hypot(b[0] - a[0], b[1] - a[1]) < 1.0:
            # Land here (no position): glide straight ahead at the sink rate.
            ahead_m = max(seg.origin[2] / flight.sink_rate_m_s * self._speed_m_s, 50.0)
            b = (a[0] + ahead_m * math.cos(self._course_rad), a[1] + ahead_m * math.sin(self._course_rad))
            seg.latitude_deg, seg.longitude_deg = geo.moved_deg(*self._origin, *b)
        if self.airborne:
            v = self._speed.speed_m_s = self._wing_speed_m_s(flight)
            abn, abe = b[0] - a[0], b[1] - a[1]
            length = math.hypot(abn, abe)
            along = ((self._n_m - a[0]) * abn + (self._e_m - a[1]) * abe) / length
            if along < length:
                accel = l1_track_accel_m_s2(flight, (self._n_m, self._e_m), self._velocity(), a, b)
                glide_alt = seg.origin[2] * max(0.0, length - along) / length
            else:
                accel, glide_alt = 0.0, 0.0  # past the point: straight on, down
            self._turn_and_move(flight, accel, v, budget_s)
            target = min(self._alt_rel_m, glide_alt)
            if self._alt_rel_m < flight.flare_altitude_m:
                target = 0.0  # the flare: held off, then down at the sink rate
            self._climb_toward(flight, target, budget_s)
            if self._alt_rel_m <= 0.05:
                self._alt_rel_m = 0.0  # touchdown
            return budget_s, False
        # Rollout on the ground, then the disarm delay.
        speed = max(0.0, self._speed.speed_m_s - flight.rollout_decel_m_s2 * budget_s)
        self._speed.speed_m_s = speed
        if speed > 0:
            self._turn_and_move(flight, 0.0, speed, budget_s)
            return budget_s, False
        seg.elapsed_s += budget_s
        return budget_s, seg.elapsed_s >= flight.disarm_delay_s - 1e-9

    def _step_ideal(self, dt_s: float) -> list[VehicleEvent]:
        """The ideal point model: exact legs at the cruise speed, any step length."""
        # One list for the whole step, in order: what commands queued since the last step,
        # then what happens now (plans append through self._pending as well).
        events = self._pending
        if dt_s <= 0:
            self._pending = []
            return events
        was_airborne = self.airborne
        self._motion = _Motion()
        start_s = self._time_s
        remaining = dt_s
        moved_any = False
        zero_time_guard = 0
        while remaining > 1e-9 and self._armed:
            if not self._plan.segments:
                zero_time_guard += 1
                if not self._plan_ran_dry(events, zero_time_guard):
                    break  # nothing to do: waits (or hovers) for the rest of the step
                continue
            used, finished = self._advance(self._plan.segments[0], remaining, dt_s)
            moved_any = moved_any or used > 0
            remaining -= used
            self._time_s = start_s + (dt_s - remaining)  # track points get their own time
            if finished:
                self._plan.segments.pop(0)
                self._record_track(force=True)
        self._time_s = start_s + dt_s
        self._account(dt_s, was_airborne, events)
        if moved_any:
            self._record_track(force=False)
        self._pending = []
        return events

    def _advance(self, seg: Segment, budget_s: float, step_s: float) -> tuple[float, bool]:
        """Move toward ``seg`` for up to ``budget_s``; (time used, segment finished)."""
        if seg.kind is SegmentKind.HOLD:
            if seg.duration_s is None:
                return budget_s, False
            used = min(budget_s, seg.duration_s - seg.elapsed_s)
            seg.elapsed_s += used
            return used, seg.elapsed_s >= seg.duration_s - 1e-9
        north, east = geo.offset_m(self._lat, self._lon, seg.latitude_deg, seg.longitude_deg)
        horizontal = (north * north + east * east) ** 0.5
        vertical = seg.relative_altitude_m - self._alt_rel_m
        rate = self.params.climb_rate_m_s if vertical > 0 else self.params.descent_rate_m_s
        need_s = max(horizontal / self._speed_m_s, abs(vertical) / rate)
        if horizontal > 0.01:
            self._heading_deg = geo.heading_deg(north, east)
        if need_s <= budget_s:
            self._lat, self._lon = seg.latitude_deg, seg.longitude_deg
            self._alt_rel_m = seg.relative_altitude_m
            used, finished = need_s, True
        else:
            f = budget_s / need_s
            self._lat, self._lon = geo.moved_deg(self._lat, self._lon, north * f, east * f)
            self._alt_rel_m += vertical * f
            used, finished = budget_s, False
        if need_s > 0:
            # Velocity averaged over the whole step: what telemetry reports for it.
            share = used / step_s
            self._motion.north_m_s += north / need_s * share
            self._motion.east_m_s += east / need_s * share
            self._motion.up_m_s += vertical / need_s * share
        return used, finished

    # --- behaviours -------------------------------------------------------------------

    def _resume_behaviour(self) -> None:
        """Start doing what the behaviour means, from where the vehicle is."""
        self._plan = _Plan()
        self._prev_target = None  # a new mode starts its leg where the vehicle is
        self._arc = self._arc_owner = None
        if not self._armed:
            return
        b = self._behaviour
        if b is Behaviour.MISSION:
            if self._mission_state is MissionState.COMPLETE:
                self._jump_left.clear()
                self._seq = self._first_seq() or 0
            self._start_item(self._seq)
        elif b is Behaviour.RETURN and self.airborne and self.params.fixed_wing:
            self._plan = _Plan(self._wing_return_segments())  # loiters at home for good
        elif b is Behaviour.RETURN and self.airborne:
            self._plan = _Plan(self._return_segments(), self._after_landing)
        elif b is Behaviour.LAND and self.airborne:
            self._plan = _Plan([Segment(SegmentKind.DESCEND, self._lat, self._lon, 0.0)],
                               self._after_landing)
        elif b is Behaviour.TAKEOFF:
            alt = max(self.params.takeoff_altitude_m, self._alt_rel_m)
            self._plan = _Plan([Segment(SegmentKind.CLIMB, self._lat, self._lon, alt)],
                               self._after_takeoff)
        if self._mission_state is MissionState.ACTIVE and b is not Behaviour.MISSION:
            self._mission_state = MissionState.PAUSED

    def _change_behaviour(self, behaviour: Behaviour) -> None:
        self._behaviour = behaviour
        self._pending.append(VehicleEvent("behaviour_changed", behaviour=behaviour))
        self._resume_behaviour()

    def _after_takeoff(self, events: list[VehicleEvent]) -> None:
        if self._behaviour is Behaviour.TAKEOFF:
            self._change_behaviour(Behaviour.HOLD)

    def _after_landing(self, events: list[VehicleEvent]) -> None:
        events.append(VehicleEvent("landed"))
        self._disarm_now()

    def _disarm_now(self) -> None:
        self._armed = False
        self._plan = _Plan()
        self._motion = _Motion()
        self._record_track(force=True)
        self._pending.append(VehicleEvent("disarmed"))

    def _return_segments(self) -> list[Segment]:
        flight = self.params.flight
        loiter_s = flight.rtl_loiter_s if isinstance(flight, MultirotorFlight) else 0.0
        return return_segments((self._lat, self._lon, self._alt_rel_m), self._home,
                               self.params.rtl_altitude_m, loiter_s)

    def _wing_return_segments(self) -> list[Segment]:
        """ArduPlane/mode_rtl.cpp: fly home at the RTL altitude and loiter there
        (RTL_RADIUS, 0 = WP_LOITER_RAD) for good; it lands only with RTL_AUTOLAND, which
        is off by default (ArduPlane/Parameters.cpp)."""
        flight = self.params.flight
        assert isinstance(flight, FixedWingFlight)
        lat, lon, _ = self._home
        alt = self.params.rtl_altitude_m
        radius = flight.rtl_radius_m if flight.rtl_radius_m > 0 else None
        goto = Segment(SegmentKind.GOTO, lat, lon, alt)
        goto.acceptance_m = flight.loiter_circle_radius_m(radius, self._speed_m_s)
        return [goto, Segment(SegmentKind.HOLD, lat, lon, alt, duration_s=None, radius_m=radius)]

    def _check_battery(self, events: list[VehicleEvent]) -> None:
        threshold = self.params.battery_failsafe_fraction
        if self._battery_failsafe_done or threshold <= 0 or self._battery > threshold:
            return
        self._battery_failsafe_done = True
        if self.airborne and self._behaviour not in (Behaviour.RETURN, Behaviour.LAND):
            self.failsafe(f"battery at {self._battery:.0%}", Behaviour.RETURN)
        if self._battery <= 0.0 and self.airborne:
            self.failsafe("battery empty", Behaviour.LAND)

    # --- mission ----------------------------------------------------------------------

    def _first_seq(self) -> int | None:
        first = 1 if self.params.home_slot else 0
        return first if len(self._mission) > first else None

    def _start_item(self, seq: int) -> None:
        """Plan item ``seq``; zero-time items (DO_*) finish at once and chain onward."""
        if not 0 <= seq < len(self._mission):
            self._finish_mission()
            return
        self._seq = seq
        self._mission_state = MissionState.ACTIVE
        self._pending.append(VehicleEvent("current_changed", seq))
        item = self._mission[seq]
        flight = self.params.flight
        plan = plan_item(item, here=(self._lat, self._lon, self._alt_rel_m), home=self._home,
                         takeoff_altitude_m=self.params.takeoff_altitude_m,
                         rtl_altitude_m=self.params.rtl_altitude_m,
                         fixed_wing=self.params.fixed_wing,
                         rtl_loiter_s=flight.rtl_loiter_s
                         if isinstance(flight, MultirotorFlight) else 0.0)
        if plan.speed_m_s is not None:
            self._speed_m_s = plan.speed_m_s
            self._speed_changed = True
        if plan.rtl:  # ArduPlane/commands_logic.cpp: NAV_RETURN_TO_LAUNCH sets mode RTL
            self._change_behaviour(Behaviour.RETURN)
            return
        if flight is not None and plan.segments:
            self._prepare_last_leg(seq, plan.segments[-1])
            after = self._next_position(seq)
            if self.params.fixed_wing and not self.airborne and after is not None:
                # Lined up for the takeoff: the pilot points the plane down the mission.
                n, e = self._local(*after)
                self._course_rad = math.atan2(e - self._e_m, n - self._n_m) % (2 * math.pi)
        if plan.jump_to is not None:
            target, repeats = plan.jump_to
            left = self._jump_left.setdefault(seq, repeats)
            if left != 0 and 0 <= target < len(self._mission):
                self._jump_left[seq] = left - 1 if left > 0 else left
                self._plan = _Plan([], lambda _events: self._start_item(target))
                return
        self._plan = _Plan(list(plan.segments), self._item_done(seq, plan.is_nav, plan.lands))

    def _item_done(self, seq: int, is_nav: bool, lands: bool) -> Callable[[list[VehicleEvent]], None]:
        def done(events: list[VehicleEvent]) -> None:
            if is_nav:
                events.append(VehicleEvent("item_reached", seq))
            if lands:
                self._mission_state = MissionState.COMPLETE
                events.append(VehicleEvent("mission_complete", seq))
                self._after_landing(events)
                return
            self._start_item(seq + 1)

        return done

    def _finish_mission(self) -> None:
        self._mission_state = MissionState.COMPLETE
        self._pending.append(VehicleEvent("mission_complete", self._seq))
        end = self.params.mission_end
        if not self.airborne:
            self._disarm_now()
        elif self.params.fixed_wing:
            # ArduPlane/commands_logic.cpp exit_mission_callback: mission over, RTL.
            self._change_behaviour(Behaviour.RETURN)
        elif end == "land":
            self._change_behaviour(Behaviour.LAND)
        elif end == "rtl":
            self._change_behaviour(Behaviour.RETURN)
        else:
            self._change_behaviour(Behaviour.HOLD)

    def _prepare_last_leg(self, seq: int, seg: Segment) -> None:
        """What the next leg changes about this one: a multirotor's corner speed, a fixed
        wing's acceptance distance (both from the turn angle at the waypoint)."""
        if seg.kind is not SegmentKind.GOTO:
            return
        flight = self.params.flight
        here = self._prev_target or (self._n_m, self._e_m)
        target = self._local(seg.latitude_deg, seg.longitude_deg)
        after = self._next_position(seq)
        turn_deg: float | None = None
        if after is not None:
            turn_deg = turn_angle_deg(*here, *target, *self._local(*after))
        if isinstance(flight, MultirotorFlight):
            # ArduCopter: a "fast waypoint" only when a next waypoint follows
            # (AC_WPNav.cpp set_wp_destination_next); otherwise it stops there.
            if after is None or turn_deg is None:
                seg.end_speed_m_s = 0.0
            else:
                item = self._mission[seq]
                # PX4 reads a waypoint's param2 as its acceptance radius (kinematics).
                accept_m = float(item.param2) if item.command == NAV_WAYPOINT else 0.0
                seg.fillet = flight.corner_fillet(here, target, self._local(*after),
                                                  self._speed_m_s, accept_m)
                if seg.fillet is not None:
                    seg.end_speed_m_s = seg.fillet.speed_m_s
                else:  # straight on at speed, or a reversal: stop
                    seg.end_speed_m_s = self._speed_m_s if turn_deg < 90 else 0.0
                    if flight.accepts_at_radius and accept_m > 0 and turn_deg >= 90:
                        seg.acceptance_m = accept_m  # PX4 takes the stop within param2
        elif isinstance(flight, FixedWingFlight):
            # ArduPlane/navigation.cpp: next_turn_angle is 90 when no next waypoint. The
            # distance itself is worked out as it flies (WP_RADIUS may change meanwhile).
            seg.next_turn_deg = turn_deg

    def _next_position(self, seq: int) -> tuple[float, float] | None:
        """The next waypoint the vehicle flies on to after ``seq`` (DO_ items skipped),
        or None if it stops there (a landing, an RTL, a jump, the end)."""
        for item in self._mission[seq + 1:]:
            if item.command in (NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME):
                if item.latitude_e7 == 0 and item.longitude_e7 == 0:
                    return None
                return item.latitude_e7 * 1e-7, item.longitude_e7 * 1e-7
            if item.command == _DO_JUMP or item.command < _FIRST_DO_COMMAND:
                return None
        return None

    # --- track ------------------------------------------------------------------------

    def _record_track(self, force: bool) -> None:
        # The tolerance keeps the sampling the same whatever the clock's offset (float
        # rounding of tick times must not move a sample to the next tick).
        if not force and self._time_s - self._last_track_s < self.params.track_interval_s - 1e-6:
            return
        point = TrackPoint(self._time_s, self._lat, self._lon, self._alt_rel_m, self._seq)
        if self._track and self._track[-1] == point:
            return
        self._track.append(point)
        self._last_track_s = self._time_s
