"""Telemetry as typed values with units in their names, kept current from received messages.

A :class:`Telemetry` is fed every message from one vehicle (by the ground station's
receiver threads) and holds the latest value of each kind; readers on other threads get
immutable snapshots. :class:`SequenceTracker` turns MAVLink sequence numbers into a
packet-loss figure.

Example:
    >>> from mavlink_io.wire import build_message
    >>> t = Telemetry()
    >>> t.update(build_message("GLOBAL_POSITION_INT", time_boot_ms=0, lat=473977419,
    ...          lon=85455939, alt=488000, relative_alt=40000, vx=300, vy=400, vz=0,
    ...          hdg=9000), now_s=1.0)
    >>> p = t.position
    >>> (p.latitude_deg, p.relative_altitude_m, p.heading_deg, p.ground_speed_m_s)
    (47.3977419, 40.0, 90.0, 5.0)

A position of (0, 0) is what autopilots send before their first fix; it is never taken
as a position (``position`` keeps the last real one, ``null_position_s`` says when the
zeros came):

    >>> t = Telemetry()
    >>> t.update(build_message("GLOBAL_POSITION_INT", time_boot_ms=0, lat=0, lon=0, alt=0,
    ...          relative_alt=0, vx=0, vy=0, vz=0, hdg=65535), now_s=2.0)
    >>> t.position is None, t.null_position_s
    (True, 2.0)

Listeners get each new typed value:

    >>> seen = []
    >>> remove = t.add_listener(lambda value: seen.append(type(value).__name__))
    >>> t.update(build_message("GPS_RAW_INT", time_usec=0, fix_type=3, lat=1, lon=1, alt=0,
    ...          eph=120, epv=65535, vel=0, cog=0, satellites_visible=9), now_s=3.0)
    >>> seen, t.gps.has_3d_fix, t.gps.satellites_visible
    (['GpsFix'], True, 9)
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from mavlink_io.autopilots import Autopilot, autopilot_for
from mavlink_io.autopilots.base import (
    ESTIMATOR_NEEDED_FLAGS,
    MODE_FLAG_SAFETY_ARMED,
)
from mavlink_io.wire import Message

UINT16_UNKNOWN = 0xFFFF
GPS_FIX_TYPE_3D = 3
SYS_STATUS_PREARM_CHECK = 0x10000000  # MAV_SYS_STATUS_PREARM_CHECK
_ESTIMATOR_NAMES = {1: "attitude", 2: "horizontal velocity", 4: "vertical velocity",
                    16: "absolute horizontal position", 32: "absolute vertical position"}
# What makes an estimator unusable differs by message. ArduPilot's EKF_STATUS_REPORT
# (EKF_STATUS_FLAGS): constant-position mode, uninitialised, GPS glitching. PX4's
# ESTIMATOR_STATUS (ESTIMATOR_STATUS_FLAGS): GPS glitch, accelerometer error; PX4 also
# sets CONST_POS_MODE whenever the vehicle is at rest (src/modules/ekf2/EKF/
# ekf_helper.cpp: get_ekf_soln_status), so on PX4 it says nothing about the fix.
_ESTIMATOR_BAD_NAMES = {
    "EKF_STATUS_REPORT": {128: "constant-position mode (no GPS)", 1024: "uninitialised",
                          32768: "GPS glitch"},
    "ESTIMATOR_STATUS": {1024: "GPS glitch", 2048: "accelerometer error"},
}


@dataclass(frozen=True)
class Position:
    """GLOBAL_POSITION_INT: where the vehicle is, and how it moves over ground."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float
    relative_altitude_m: float
    heading_deg: float | None  # None when the vehicle does not know (hdg = UINT16_MAX)
    ground_speed_m_s: float
    climb_rate_m_s: float
    received_s: float  # time.monotonic() at receipt


@dataclass(frozen=True)
class Home:
    """HOME_POSITION: where the vehicle returns to."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float
    received_s: float


@dataclass(frozen=True)
class Attitude:
    """ATTITUDE, in degrees (yaw in -180..180 as sent; ``heading_deg`` in 0..360)."""

    roll_deg: float
    pitch_deg: float
    yaw_deg: float
    received_s: float

    @property
    def heading_deg(self) -> float:
        return self.yaw_deg % 360.0


@dataclass(frozen=True)
class Speed:
    """VFR_HUD: speeds as the vehicle reports them."""

    ground_speed_m_s: float
    air_speed_m_s: float
    climb_rate_m_s: float
    heading_deg: float
    received_s: float


@dataclass(frozen=True)
class Battery:
    """SYS_STATUS (or BATTERY_STATUS) battery figures; None where the vehicle sends 'unknown'."""

    voltage_v: float | None
    current_a: float | None
    remaining_percent: float | None
    received_s: float


@dataclass(frozen=True)
class MissionProgress:
    """MISSION_CURRENT / MISSION_ITEM_REACHED, as indices into the user's item list.

    ArduPilot's home slot (vehicle seq 0) is removed: user index 0 is the first item
    uploaded. ``reached_index`` is None until an item has been reached.
    """

    current_index: int
    reached_index: int | None
    total_items: int | None  # MISSION_CURRENT.total (MAVLink 2 extension), when sent
    received_s: float

    @property
    def finished(self) -> bool:
        return self.total_items is not None and self.reached_index is not None and \
            self.reached_index >= self.total_items - 1


@dataclass(frozen=True)
class StatusText:
    severity: int  # MAV_SEVERITY: 0 emergency .. 7 debug
    text: str
    received_s: float


@dataclass(frozen=True)
class FlightState:
    """From the HEARTBEAT: armed, flight mode (by the autopilot's own names), status."""

    armed: bool
    mode: str
    base_mode: int
    custom_mode: int
    system_status: int
    vehicle_type: int
    autopilot: int
    received_s: float


@dataclass(frozen=True)
class GpsFix:
    """GPS_RAW_INT: the receiver's fix (fix_type: GPS_FIX_TYPE, 3 = 3D, 4+ = DGPS/RTK)."""

    fix_type: int
    satellites_visible: int | None  # None when the receiver says unknown (255)
    horizontal_dilution: float | None  # HDOP; None when unknown (UINT16_MAX)
    received_s: float

    @property
    def has_3d_fix(self) -> bool:
        return self.fix_type >= GPS_FIX_TYPE_3D


@dataclass(frozen=True)
class EstimatorStatus:
    """ArduPilot's EKF_STATUS_REPORT or PX4's ESTIMATOR_STATUS, as their shared flag bits.

    ``healthy``: attitude, velocities and absolute horizontal/vertical position are
    estimated, and it is not in constant-position mode, uninitialised or glitching.
    """

    source: str  # which message it came from
    flags: int
    received_s: float

    @property
    def healthy(self) -> bool:
        bad = sum(_ESTIMATOR_BAD_NAMES.get(self.source, {}))
        return (self.flags & ESTIMATOR_NEEDED_FLAGS == ESTIMATOR_NEEDED_FLAGS
                and not self.flags & bad)

    @property
    def missing(self) -> tuple[str, ...]:
        """What a healthy estimator has and this one lacks (or has but should not).

        >>> EstimatorStatus("ESTIMATOR_STATUS", 0x3FF, 0.0).missing  # PX4 at rest: fine
        ()
        >>> EstimatorStatus("EKF_STATUS_REPORT", 0xA7, 0.0).missing
        ('absolute horizontal position', 'constant-position mode (no GPS)')
        """
        out = [name for bit, name in _ESTIMATOR_NAMES.items() if not self.flags & bit]
        out += [name for bit, name in _ESTIMATOR_BAD_NAMES.get(self.source, {}).items()
                if self.flags & bit]
        return tuple(out)


@dataclass(frozen=True)
class SystemHealth:
    """SYS_STATUS sensor bits: ``prearm_ok`` is the PREARM_CHECK health bit (None when the
    autopilot does not report it), ``unhealthy`` the enabled sensors reported unhealthy."""

    present: int
    enabled: int
    health: int
    received_s: float

    @property
    def prearm_ok(self) -> bool | None:
        if not self.present & SYS_STATUS_PREARM_CHECK:
            return None
        return bool(self.health & SYS_STATUS_PREARM_CHECK)

    @property
    def unhealthy(self) -> int:
        return self.enabled & ~self.health


@dataclass(frozen=True)
class ExtendedState:
    """EXTENDED_SYS_STATE: MAV_LANDED_STATE (1 on ground, 2 in air, 3 taking off, 4 landing;
    0 unknown) and MAV_VTOL_STATE."""

    landed_state: int
    vtol_state: int
    received_s: float

    @property
    def on_ground(self) -> bool | None:
        return None if self.landed_state == 0 else self.landed_state == 1


@dataclass(frozen=True)
class LinkHealth:
    """How well we hear a vehicle: heartbeat age, loss from sequence gaps, rejected frames."""

    heartbeat_age_s: float | None
    packets_received: int
    packets_lost: int
    rejected_frames: int

    @property
    def packet_loss_fraction(self) -> float:
        total = self.packets_received + self.packets_lost
        return self.packets_lost / total if total else 0.0


class SequenceTracker:
    """Packet loss per sender from the MAVLink header's 8-bit sequence number.

    A gap of 1..127 counts as that many frames lost; a "gap" of 128 or more is a
    duplicate or a frame arriving late (reordered), not loss.

    Example:
        >>> t = SequenceTracker()
        >>> for seq in (0, 1, 2, 5, 6):
        ...     t.observe(1, 1, seq)
        >>> t.received, t.lost
        (5, 2)
    """

    def __init__(self) -> None:
        self._last: dict[tuple[int, int], int] = {}
        self.received = 0
        self.lost = 0
        self.out_of_order = 0

    def observe(self, system_id: int, component_id: int, seq: int) -> None:
        key = (system_id, component_id)
        last = self._last.get(key)
        self.received += 1
        if last is not None:
            gap = (seq - last - 1) % 256
            if gap >= 128:
                self.out_of_order += 1
                return  # keep the newest seq as reference
            self.lost += gap
        self._last[key] = seq


class Telemetry:
    """The latest telemetry of one vehicle. Thread-safe: one writer, many readers."""

    def __init__(self, autopilot: Autopilot | None = None, status_history: int = 100,
                 rejected_frames: Callable[[], int] | None = None) -> None:
        self.autopilot = autopilot or autopilot_for(0)
        self._rejected_frames = rejected_frames or (lambda: 0)
        self.position: Position | None = None
        self.null_position_s: float | None = None  # last (0, 0) report, if after the last real one
        self.home: Home | None = None
        self.attitude: Attitude | None = None
        self.speed: Speed | None = None
        self.battery: Battery | None = None
        self.mission_progress: MissionProgress | None = None
        self.flight_state: FlightState | None = None
        self.gps: GpsFix | None = None
        self.estimator: EstimatorStatus | None = None
        self.system_health: SystemHealth | None = None
        self.extended_state: ExtendedState | None = None
        self.status_texts: deque[StatusText] = deque(maxlen=status_history)
        self.sequence = SequenceTracker()
        self.last_heartbeat_s: float | None = None
        self._changed = threading.Condition()
        self._listeners: tuple[Callable[[TelemetryValue], None], ...] = ()

    # --- reading ------------------------------------------------------------------------

    @property
    def armed(self) -> bool | None:
        return None if self.flight_state is None else self.flight_state.armed

    @property
    def mode(self) -> str | None:
        return None if self.flight_state is None else self.flight_state.mode

    @property
    def link_health(self) -> LinkHealth:
        """Heartbeat age now, loss from sequence gaps, and the link's rejected frames."""
        now = time.monotonic()
        age = None if self.last_heartbeat_s is None else max(0.0, now - self.last_heartbeat_s)
        return LinkHealth(age, self.sequence.received, self.sequence.lost,
                          self._rejected_frames())

    def recent_status_texts(self, within_s: float = 30.0,
                            now_s: float | None = None) -> list[StatusText]:
        """The status texts received in the last ``within_s`` seconds, oldest first."""
        now = time.monotonic() if now_s is None else now_s
        return [t for t in list(self.status_texts) if now - t.received_s <= within_s]

    def add_listener(self, listener: Callable[[TelemetryValue], None]) -> Callable[[], None]:
        """Call ``listener(value)`` with each new typed value (a :class:`Position`,
        :class:`StatusText`, :class:`GpsFix`... dispatch with ``isinstance``), on the
        receiver thread; returns a remover."""
        self._listeners = (*self._listeners, listener)

        def remove() -> None:
            self._listeners = tuple(x for x in self._listeners if x is not listener)

        return remove

    def wait_for(self, predicate: Callable[[Telemetry], bool], timeout_s: float) -> bool:
        """Block until ``predicate(self)`` holds after some update, or ``timeout_s`` passes."""
        deadline = time.monotonic() + timeout_s
        with self._changed:
            while not predicate(self):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._changed.wait(remaining)
        return True

    # --- writing ------------------------------------------------------------------------

    def update(self, msg: Message, now_s: float | None = None) -> None:
        """Take in one message from this vehicle (unknown kinds are ignored)."""
        now = time.monotonic() if now_s is None else now_s
        self.sequence.observe(msg.get_srcSystem(), msg.get_srcComponent(), msg.get_seq())
        handler = _HANDLERS.get(msg.get_type())
        if handler is None:
            return
        value = handler(self, msg, now)
        if value is None:
            self._notify()
            return
        if isinstance(value, StatusText):
            self.status_texts.append(value)
        else:
            setattr(self, _ATTRIBUTE[type(value)], value)
        self._notify()
        for listener in self._listeners:
            listener(value)

    def forget_home(self) -> None:
        """Drop the home position (a rebooted autopilot sets it again)."""
        self.home = None
        self._notify()

    def _notify(self) -> None:
        with self._changed:
            self._changed.notify_all()

    def _heartbeat(self, m: Message, now: float) -> FlightState:
        self.last_heartbeat_s = now
        mode = self.autopilot.decode_mode(m.base_mode, m.custom_mode, m.type)
        return FlightState(
            armed=bool(m.base_mode & MODE_FLAG_SAFETY_ARMED), mode=mode, base_mode=m.base_mode,
            custom_mode=m.custom_mode, system_status=m.system_status, vehicle_type=m.type,
            autopilot=m.autopilot, received_s=now)

    def _global_position(self, m: Message, now: float) -> Position | None:
        if m.lat == 0 and m.lon == 0:
            # Before a fix both ArduPilot and PX4 send zeros; the gulf of Guinea is no place.
            self.null_position_s = now
            return None
        self.null_position_s = None
        heading = None if m.hdg == UINT16_UNKNOWN else m.hdg / 100.0
        return Position(
            latitude_deg=m.lat / 1e7, longitude_deg=m.lon / 1e7, altitude_amsl_m=m.alt / 1000.0,
            relative_altitude_m=m.relative_alt / 1000.0, heading_deg=heading,
            ground_speed_m_s=math.hypot(m.vx, m.vy) / 100.0, climb_rate_m_s=-m.vz / 100.0,
            received_s=now)

    def _home(self, m: Message, now: float) -> Home | None:
        if m.latitude == 0 and m.longitude == 0:
            return None  # a home at (0, 0) is an autopilot without one
        return Home(m.latitude / 1e7, m.longitude / 1e7, m.altitude / 1000.0, now)

    def _attitude(self, m: Message, now: float) -> Attitude:
        return Attitude(math.degrees(m.roll), math.degrees(m.pitch), math.degrees(m.yaw), now)

    def _vfr_hud(self, m: Message, now: float) -> Speed:
        return Speed(m.groundspeed, m.airspeed, m.climb, float(m.heading), now)

    def _sys_status(self, m: Message, now: float) -> Battery:
        health = SystemHealth(m.onboard_control_sensors_present,
                              m.onboard_control_sensors_enabled,
                              m.onboard_control_sensors_health, now)
        self.system_health = health
        for listener in self._listeners:
            listener(health)
        voltage = None if m.voltage_battery == UINT16_UNKNOWN else m.voltage_battery / 1000.0
        current = None if m.current_battery == -1 else m.current_battery / 100.0
        remaining = None if m.battery_remaining == -1 else float(m.battery_remaining)
        return Battery(voltage, current, remaining, now)

    def _battery_status(self, m: Message, now: float) -> Battery | None:
        if m.id != 0:
            return None  # the primary battery only; SYS_STATUS carries the same figures
        cells = [v for v in m.voltages if v != UINT16_UNKNOWN]
        voltage = sum(cells) / 1000.0 if cells else None
        current = None if m.current_battery == -1 else m.current_battery / 100.0
        remaining = None if m.battery_remaining == -1 else float(m.battery_remaining)
        return Battery(voltage, current, remaining, now)

    def _gps_raw(self, m: Message, now: float) -> GpsFix:
        sats = None if m.satellites_visible == 255 else int(m.satellites_visible)
        hdop = None if m.eph == UINT16_UNKNOWN else m.eph / 100.0
        return GpsFix(int(m.fix_type), sats, hdop, now)

    def _ekf_status(self, m: Message, now: float) -> EstimatorStatus:
        return EstimatorStatus(m.get_type(), int(m.flags), now)

    def _extended_state(self, m: Message, now: float) -> ExtendedState:
        return ExtendedState(int(m.landed_state), int(m.vtol_state), now)

    def _mission_current(self, m: Message, now: float) -> MissionProgress:
        prev = self.mission_progress
        total = getattr(m, "total", UINT16_UNKNOWN)
        # The spec's MISSION_CURRENT.total leaves a stored home out of the count, and
        # ArduPilot does so (GCS_Common.cpp: send_mission_current, num_commands - 1): it
        # is the number of user items on every autopilot.
        user_total = None if total in (UINT16_UNKNOWN, 0) else int(total)
        return MissionProgress(
            current_index=max(0, self.autopilot.user_seq(m.seq)),
            reached_index=None if prev is None else prev.reached_index,
            total_items=user_total if user_total is not None else
            (None if prev is None else prev.total_items), received_s=now)

    def _item_reached(self, m: Message, now: float) -> MissionProgress:
        prev = self.mission_progress
        reached = self.autopilot.user_seq(m.seq)
        return MissionProgress(
            current_index=prev.current_index if prev else max(0, reached),
            reached_index=reached, total_items=prev.total_items if prev else None,
            received_s=now)

    def _statustext(self, m: Message, now: float) -> StatusText:
        text = m.text if isinstance(m.text, str) else bytes(m.text).decode("utf-8", "replace")
        return StatusText(m.severity, text.rstrip("\x00"), now)


TelemetryValue = (Position | Home | Attitude | Speed | Battery | MissionProgress | StatusText
                  | FlightState | GpsFix | EstimatorStatus | SystemHealth | ExtendedState)
"""Every value a telemetry listener may be handed."""

_ATTRIBUTE: dict[type, str] = {
    Position: "position", Home: "home", Attitude: "attitude", Speed: "speed",
    Battery: "battery", MissionProgress: "mission_progress", FlightState: "flight_state",
    GpsFix: "gps", EstimatorStatus: "estimator", SystemHealth: "system_health",
    ExtendedState: "extended_state",
}

_HANDLERS: dict[str, Callable[[Telemetry, Message, float], TelemetryValue | None]] = {
    "HEARTBEAT": Telemetry._heartbeat,
    "GLOBAL_POSITION_INT": Telemetry._global_position,
    "HOME_POSITION": Telemetry._home,
    "ATTITUDE": Telemetry._attitude,
    "VFR_HUD": Telemetry._vfr_hud,
    "SYS_STATUS": Telemetry._sys_status,
    "BATTERY_STATUS": Telemetry._battery_status,
    "GPS_RAW_INT": Telemetry._gps_raw,
    "EKF_STATUS_REPORT": Telemetry._ekf_status,
    "ESTIMATOR_STATUS": Telemetry._ekf_status,
    "EXTENDED_SYS_STATE": Telemetry._extended_state,
    "MISSION_CURRENT": Telemetry._mission_current,
    "MISSION_ITEM_REACHED": Telemetry._item_reached,
    "STATUSTEXT": Telemetry._statustext,
}
