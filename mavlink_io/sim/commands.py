"""COMMAND_LONG / COMMAND_INT (and the legacy SET_MODE) as an autopilot answers them.

Each command gets one COMMAND_ACK with a MAV_RESULT: ACCEPTED, FAILED with a STATUSTEXT
saying why (not armed, no mission, already flying; an arm the firmware refuses, with
its own words and result, see :mod:`mavlink_io.sim.arming`), DENIED for parameters that make no
sense (an unknown mode), UNSUPPORTED for commands the simulator does not implement.
A frame that arrives twice within a second (the link duplicated it: same sequence
number, same content) is answered with the first result, not executed twice; a retry
is a new frame and is executed again, as autopilots do.

Flavour differences come from :mod:`mavlink_io.autopilots`: how a mode is encoded in
DO_SET_MODE, and how NAV_TAKEOFF's altitude is meant (PX4: above mean sea level; a NaN
asks for the default height). PX4 takes off in its own TAKEOFF mode; ArduPilot Copter
takes off only from GUIDED.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

from mavlink_io.autopilots import Autopilot, FlightIntent, UnknownModeError
from mavlink_io.sim.arming import ArmRefusal, ModeRefused
from mavlink_io.sim.modes import takeoff_is_own_mode
from mavlink_io.sim.telemetry import ON_REQUEST
from mavlink_io.sim.vehicle_model import VehicleModel, VehicleRefused
from mavlink_io.wire import Message, build_message, const, message_id

ACCEPTED = const("MAV_RESULT_ACCEPTED")
DENIED = const("MAV_RESULT_DENIED")
UNSUPPORTED = const("MAV_RESULT_UNSUPPORTED")
FAILED = const("MAV_RESULT_FAILED")

CMD_ARM_DISARM = const("MAV_CMD_COMPONENT_ARM_DISARM")
CMD_SET_MODE = const("MAV_CMD_DO_SET_MODE")
CMD_TAKEOFF = const("MAV_CMD_NAV_TAKEOFF")
CMD_LAND = const("MAV_CMD_NAV_LAND")
CMD_RTL = const("MAV_CMD_NAV_RETURN_TO_LAUNCH")
CMD_MISSION_START = const("MAV_CMD_MISSION_START")
CMD_SET_MISSION_CURRENT = const("MAV_CMD_DO_SET_MISSION_CURRENT")
CMD_PAUSE_CONTINUE = const("MAV_CMD_DO_PAUSE_CONTINUE")
CMD_CHANGE_SPEED = const("MAV_CMD_DO_CHANGE_SPEED")
CMD_SET_HOME = const("MAV_CMD_DO_SET_HOME")
CMD_SET_MESSAGE_INTERVAL = const("MAV_CMD_SET_MESSAGE_INTERVAL")
CMD_REQUEST_MESSAGE = const("MAV_CMD_REQUEST_MESSAGE")
CMD_REQUEST_CAPABILITIES = const("MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES")
CMD_GET_HOME_POSITION = const("MAV_CMD_GET_HOME_POSITION")
FORCE_DISARM_MAGIC = 21196  # param2 of ARM_DISARM that disarms even in flight
MAX_ALTITUDE_M = 10_000.0  # takeoff and home altitudes beyond this are refused
MAX_SPEED_M_S = 150.0

_REQUESTABLE = {message_id(name): name for name in ON_REQUEST}
_REPEAT_WINDOW_S = 1.0


class CommandTarget(Protocol):
    """What commands act on (the simulated vehicle implements it)."""

    model: VehicleModel
    mode_name: str

    def set_mode(self, name: str) -> None:
        """Switch to a firmware mode by name; raises VehicleRefused."""

    def mode_name_for(self, intent: FlightIntent) -> str: ...

    def send(self, peer: Any, msg: Message) -> None: ...

    def send_telemetry(self, peer: Any, name: str) -> None: ...

    def set_message_interval(self, msg_id: int, interval_us: float) -> bool: ...

    def mission_current_changed(self) -> None: ...

    def gps_fixed(self) -> bool: ...

    def arm_refusal(self) -> ArmRefusal | None: ...

    def text(self, severity: int, text: str) -> None: ...


@dataclass(frozen=True)
class _Params:
    p1: float
    p2: float
    p3: float
    p4: float
    p5: float  # latitude in degrees (COMMAND_INT's degE7 already converted)
    p6: float
    p7: float


@dataclass
class _Recent:
    key: tuple[Any, ...]
    result: int
    at_s: float


class CommandHandler:
    """Answers commands addressed to the vehicle."""

    def __init__(self, target: CommandTarget, autopilot: Autopilot, vehicle_type: int) -> None:
        self._t = target
        self._ap = autopilot
        self._vehicle_type = vehicle_type
        self._recent: _Recent | None = None
        self.handled = 0

    def handle(self, peer: Any, msg: Message, src: tuple[int, int], now_s: float) -> bool:
        kind = msg.get_type()
        if kind == "COMMAND_LONG":
            command = msg.command
            params = _Params(msg.param1, msg.param2, msg.param3, msg.param4, msg.param5,
                             msg.param6, msg.param7)
        elif kind == "COMMAND_INT":
            command = msg.command
            params = _Params(msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7,
                             msg.y * 1e-7, msg.z)
        elif kind == "SET_MODE":
            command = CMD_SET_MODE
            name = self._ap.decode_mode(msg.base_mode, msg.custom_mode, self._vehicle_type)
            self._ack(peer, src, command, self._switch(name, known=not name.startswith("Mode(")))
            return True
        else:
            return False
        # The same frame twice (same sequence number) is a duplicate on the link, not a
        # new request: answer it as before rather than act twice.
        key = (src, msg.get_seq(), command, params)
        recent = self._recent
        if recent is not None and recent.key == key and now_s - recent.at_s < _REPEAT_WINDOW_S:
            self._ack(peer, src, command, recent.result)
            return True
        self.handled += 1
        result = self._execute(peer, command, params)
        self._recent = _Recent(key, result, now_s)
        self._ack(peer, src, command, result)
        if result == ACCEPTED:
            self._after(peer, command, params)
        return True

    def _ack(self, peer: Any, src: tuple[int, int], command: int, result: int) -> None:
        self._t.send(peer, build_message("COMMAND_ACK", command=command, result=result,
                                         progress=0, result_param2=0, target_system=src[0],
                                         target_component=src[1]))

    def _execute(self, peer: Any, command: int, p: _Params) -> int:
        model = self._t.model
        try:
            if command == CMD_ARM_DISARM:
                if p.p1 >= 0.5:
                    if not model.state().armed:
                        refusal = self._t.arm_refusal()
                        if refusal is not None:
                            self._t.text(const("MAV_SEVERITY_CRITICAL"), refusal.text)
                            return refusal.result
                    model.arm()
                else:
                    model.disarm(force=_whole(p.p2) == FORCE_DISARM_MAGIC)
                return ACCEPTED
            if command == CMD_SET_MODE:
                if not all(math.isfinite(v) for v in (p.p1, p.p2, p.p3)):
                    return DENIED  # NaN is "no value": there is no mode in it
                try:
                    name = self._ap.mode_from_command(p.p1, p.p2, p.p3, self._vehicle_type)
                except UnknownModeError as exc:
                    self._t.text(const("MAV_SEVERITY_WARNING"), f"Mode change failed: {exc}")
                    return DENIED
                return self._switch(name, known=True)
            if command == CMD_TAKEOFF:
                return self._takeoff(p.p7)
            if command == CMD_MISSION_START:
                first = _whole(p.p1)
                if first is not None and first >= 1:
                    model.set_current(first)
                self._t.set_mode(self._t.mode_name_for(FlightIntent.MISSION))
                return ACCEPTED
            if command == CMD_SET_MISSION_CURRENT:
                seq = _whole(p.p1)
                if seq is None:
                    return DENIED
                model.set_current(seq)
                return ACCEPTED
            if command == CMD_RTL:
                return self._switch(self._t.mode_name_for(FlightIntent.RETURN), known=True)
            if command == CMD_LAND:
                return self._switch(self._t.mode_name_for(FlightIntent.LAND), known=True)
            if command == CMD_PAUSE_CONTINUE:
                intent = FlightIntent.MISSION if p.p1 >= 0.5 else FlightIntent.HOLD
                return self._switch(self._t.mode_name_for(intent), known=True)
            if command == CMD_CHANGE_SPEED:
                if math.isfinite(p.p2) and p.p2 > 0:
                    if p.p2 > MAX_SPEED_M_S:
                        return DENIED
                    model.set_speed(p.p2)
                return ACCEPTED
            if command == CMD_SET_HOME:
                return self._set_home(p)
            if command == CMD_SET_MESSAGE_INTERVAL:
                msg_id = _whole(p.p1)
                if msg_id is None or not math.isfinite(p.p2):
                    return DENIED
                return ACCEPTED if self._t.set_message_interval(msg_id, p.p2) else UNSUPPORTED
            if (command == CMD_GET_HOME_POSITION and not self._t.gps_fixed()
                    and self._ap.name == "ardupilot"):
                # GCS_Common.cpp: handle_command_get_home_position fails with no home yet.
                # PX4 accepts it (mavlink_receiver.cpp starts the HOME_POSITION stream,
                # which sends nothing until home is set).
                return FAILED
            if command in (CMD_REQUEST_MESSAGE, CMD_REQUEST_CAPABILITIES, CMD_GET_HOME_POSITION):
                requested = self._requested(command, p)
                return ACCEPTED if requested is not None else UNSUPPORTED
        except VehicleRefused as exc:
            self._t.text(const("MAV_SEVERITY_WARNING"), f"Command {command} failed: {exc}")
            return FAILED
        return UNSUPPORTED

    def _after(self, peer: Any, command: int, p: _Params) -> None:
        """What follows the ACK: a requested message, a changed mission current."""
        if command in (CMD_REQUEST_MESSAGE, CMD_REQUEST_CAPABILITIES, CMD_GET_HOME_POSITION):
            name = self._requested(command, p)
            if name is not None:
                self._t.send_telemetry(peer, name)
        elif command in (CMD_SET_MISSION_CURRENT, CMD_MISSION_START):
            self._t.mission_current_changed()
        elif command == CMD_SET_HOME:
            self._t.send_telemetry(None, "HOME_POSITION")

    @staticmethod
    def _requested(command: int, p: _Params) -> str | None:
        if command == CMD_REQUEST_CAPABILITIES:
            return "AUTOPILOT_VERSION"
        if command == CMD_GET_HOME_POSITION:
            return "HOME_POSITION"
        msg_id = _whole(p.p1)
        return None if msg_id is None else _REQUESTABLE.get(msg_id)

    def _switch(self, name: str, known: bool) -> int:
        if not known:
            self._t.text(const("MAV_SEVERITY_WARNING"), f"Mode change failed: unknown mode {name}")
            return DENIED
        try:
            self._t.set_mode(name)
        except VehicleRefused as exc:
            self._t.text(const("MAV_SEVERITY_WARNING"), f"Mode change to {name} failed: {exc}")
            return exc.result if isinstance(exc, ModeRefused) else FAILED
        return ACCEPTED

    def _takeoff(self, param7: float) -> int:
        model = self._t.model
        if not model.state().armed:
            raise VehicleRefused("not armed")
        if model.airborne:
            raise VehicleRefused("already flying")
        relative_m: float | None = None
        if math.isfinite(param7):
            # The autopilot module says how param7 is meant (PX4: AMSL): undo its offset.
            offset = self._ap.takeoff_altitude_param_m(0.0, model.home[2])
            relative_m = param7 - (offset if math.isfinite(offset) else 0.0)
            if not 0 < relative_m <= MAX_ALTITUDE_M:
                raise VehicleRefused(f"takeoff altitude {relative_m:.1f} m above home is out of "
                                     f"range (0..{MAX_ALTITUDE_M:.0f} m)")
        if takeoff_is_own_mode(self._ap, self._vehicle_type):
            self._t.set_mode(self._t.mode_name_for(FlightIntent.TAKEOFF))
        elif self._t.mode_name_for(FlightIntent.GUIDED) != self._t.mode_name:
            raise VehicleRefused(f"takeoff needs {self._t.mode_name_for(FlightIntent.GUIDED)} mode")
        model.takeoff(relative_m)
        return ACCEPTED

    def _set_home(self, p: _Params) -> int:
        model = self._t.model
        s = model.state()
        if p.p1 >= 0.5:
            model.set_home(s.latitude_deg, s.longitude_deg, s.altitude_amsl_m)
        elif -90 <= p.p5 <= 90 and -180 <= p.p6 <= 180 and abs(p.p7) <= MAX_ALTITUDE_M:
            model.set_home(p.p5, p.p6, p.p7)
        else:
            return DENIED
        return ACCEPTED


def _whole(value: float) -> int | None:
    """A float parameter as an integer; None for NaN and infinities ("no value")."""
    return round(value) if math.isfinite(value) else None
