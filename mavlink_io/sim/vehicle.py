"""The simulated vehicle's body: a protocol-free kinematic model.

It knows positions, modes as *behaviours* (fly the mission, hold, return, land, ...),
the mission as :class:`~mavlink_io.types.MissionItem` values, a battery and the flown
track. It knows nothing of sockets, frames or firmware mode numbers: the endpoint and
the autopilot flavour sit around it (:mod:`mavlink_io.sim.simvehicle`).

Motion is kinematic: straight legs at the cruise speed, climbs and descents at their
rates, exact arrival at every waypoint (so the recorded track has the mission's
corners in it). ``step`` consumes simulated time; a leg finished mid-step hands the rest
of the step to the next item, so a large time scale loses no distance.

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

from mavlink_io.sim import geo
from mavlink_io.sim.flight_plan import Segment, SegmentKind, plan_item
from mavlink_io.sim.vehicle_state import (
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


class VehicleModel:
    """Kinematic vehicle: call the command methods, then ``step(dt_s)`` repeatedly."""

    def __init__(self, params: VehicleParams, home: tuple[float, float, float]) -> None:
        self.params = params
        self._home = (float(home[0]), float(home[1]), float(home[2]))
        self._time_s = 0.0
        self._track: list[TrackPoint] = []
        self._last_track_s = -1e9
        self._power_on()

    def _power_on(self) -> None:
        """Everything a reboot resets (the clock and the recorded track survive)."""
        params = self.params
        self._lat, self._lon = self._home[0], self._home[1]
        self._alt_rel_m = 0.0
        self._heading_deg = 0.0
        self._motion = _Motion()
        self._armed = False
        self._behaviour = Behaviour.MANUAL
        self._speed_m_s = params.cruise_speed_m_s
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
        """A new cruise speed (DO_CHANGE_SPEED), from now on."""
        if not speed_m_s > 0:
            raise VehicleRefused(f"speed must be > 0 m/s, got {speed_m_s}")
        self._speed_m_s = float(speed_m_s)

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
                done, self._plan.on_done = self._plan.on_done, None
                if done is None:
                    break  # nothing to do: waits (or hovers) for the rest of the step
                done(events)
                zero_time_guard += 1
                if zero_time_guard > _MAX_ZERO_TIME_ITEMS:
                    events.append(VehicleEvent("text", text="mission loops without flying"))
                    self._plan = _Plan()
                    break
                continue
            used, finished = self._advance(self._plan.segments[0], remaining, dt_s)
            moved_any = moved_any or used > 0
            remaining -= used
            self._time_s = start_s + (dt_s - remaining)  # track points get their own time
            if finished:
                self._plan.segments.pop(0)
                self._record_track(force=True)
        self._time_s = start_s + dt_s
        if self._armed or was_airborne:
            airborne = was_airborne or self.airborne
            self._flight_time_s += dt_s if airborne else 0.0
            drain = dt_s / self.params.battery_endurance_s * (1.0 if airborne else 0.05)
            self._battery = max(0.0, self._battery - drain)
            self._check_battery(events)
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
        if not self._armed:
            return
        b = self._behaviour
        if b is Behaviour.MISSION:
            if self._mission_state is MissionState.COMPLETE:
                self._jump_left.clear()
                self._seq = self._first_seq() or 0
            self._start_item(self._seq)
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
        alt = max(self._alt_rel_m, self.params.rtl_altitude_m)
        home_lat, home_lon, _ = self._home
        return [Segment(SegmentKind.CLIMB, self._lat, self._lon, alt),
                Segment(SegmentKind.GOTO, home_lat, home_lon, alt),
                Segment(SegmentKind.DESCEND, home_lat, home_lon, 0.0)]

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
        plan = plan_item(item, here=(self._lat, self._lon, self._alt_rel_m), home=self._home,
                         takeoff_altitude_m=self.params.takeoff_altitude_m,
                         rtl_altitude_m=self.params.rtl_altitude_m)
        if plan.speed_m_s is not None:
            self._speed_m_s = plan.speed_m_s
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
        elif end == "land":
            self._change_behaviour(Behaviour.LAND)
        elif end == "rtl":
            self._change_behaviour(Behaviour.RETURN)
        else:
            self._change_behaviour(Behaviour.HOLD)

    # --- track ------------------------------------------------------------------------

    def _record_track(self, force: bool) -> None:
        if not force and self._time_s - self._last_track_s < self.params.track_interval_s:
            return
        point = TrackPoint(self._time_s, self._lat, self._lon, self._alt_rel_m, self._seq)
        if self._track and self._track[-1] == point:
            return
        self._track.append(point)
        self._last_track_s = self._time_s
