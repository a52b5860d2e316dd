"""A scripted autopilot that behaves like a stock one towards a ground station: it sends
nothing but its heartbeat until asked (SET_MESSAGE_INTERVAL, or ArduPilot's
REQUEST_DATA_STREAM groups), reports zeros before its GPS fix, answers arming by a
script, and forgets every requested rate when it reboots.

Written for the client tests from the behaviour seen on ArduCopter SITL (issue 12),
with none of the client's code: its own socket, codec and tables. Not a test module.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field

from scripted_vehicle import ScriptedVehicle

from mavlink_io.wire import message_id

# ArduPilot's stream groups (GCS_MAVLink_Parameters.cpp), only the messages used here.
GROUPS = {
    2: ("SYS_STATUS", "GPS_RAW_INT", "MISSION_CURRENT"),  # EXTENDED_STATUS
    6: ("GLOBAL_POSITION_INT",),  # POSITION
    10: ("ATTITUDE",),  # EXTRA1
    11: ("VFR_HUD",),  # EXTRA2
    12: ("BATTERY_STATUS", "EKF_STATUS_REPORT"),  # EXTRA3
}
STREAMABLE = ("GLOBAL_POSITION_INT", "GPS_RAW_INT", "SYS_STATUS", "MISSION_CURRENT", "VFR_HUD",
              "ATTITUDE", "BATTERY_STATUS", "EKF_STATUS_REPORT", "EXTENDED_SYS_STATE",
              "HOME_POSITION")
HEALTHY_EKF = 1 | 2 | 4 | 8 | 16 | 32


@dataclass
class Refusal:
    result: int  # MAV_RESULT
    text: str = ""  # a STATUSTEXT sent just before the COMMAND_ACK


@dataclass
class QuietState:
    latitude_e7: int = 0  # zeros until a fix, as ArduPilot and PX4 send them
    longitude_e7: int = 0
    fix_type: int = 1
    ekf_flags: int = 0
    home: tuple[int, int] | None = None
    # Commands (by MAV_CMD number) refused in order, then accepted.
    refusals: dict[int, list[Refusal]] = field(default_factory=dict)
    interval_result: int = 0  # MAV_RESULT for SET_MESSAGE_INTERVAL (3: unsupported)

    def got_fix(self, lat_e7: int = 404547000, lon_e7: int = -37503000) -> None:
        self.latitude_e7, self.longitude_e7, self.fix_type = lat_e7, lon_e7, 3
        self.ekf_flags = HEALTHY_EKF
        self.home = (lat_e7, lon_e7)


class QuietAutopilot(ScriptedVehicle):
    """``state`` says what it reports; ``intervals_s`` what it was asked to stream."""

    def __post_init__(self) -> None:
        self.state = QuietState()
        self.intervals_s: dict[str, float] = {}
        self.commands_seen: list[tuple[int, float, float]] = []
        self.data_streams_seen: list[int] = []
        self.armed = False
        self.custom_mode = 0
        self._next_s: dict[str, float] = {}
        self._boot_s = time.monotonic()
        self._quiet = threading.Event()
        super().__post_init__()
        self._threads.append(threading.Thread(target=self._stream, daemon=True))
        self._threads[-1].start()

    # --- test controls ---------------------------------------------------------------

    def reboot(self) -> None:
        """Forget every requested rate and restart time since boot."""
        self.intervals_s.clear()
        self._next_s.clear()
        self._boot_s = time.monotonic()
        self.armed = False

    def go_silent(self, silent: bool) -> None:
        """Send nothing at all (a lost link) until called with False."""
        self.script.silent = silent
        if silent:
            self._quiet.set()
        else:
            self._quiet.clear()

    # --- the autopilot ----------------------------------------------------------------

    def send(self, name: str, **fields) -> bytes:
        if self._quiet.is_set():
            return b""
        if name == "HEARTBEAT":
            fields.update(base_mode=1 | (128 if self.armed else 0), custom_mode=self.custom_mode)
        return super().send(name, **fields)

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "REQUEST_DATA_STREAM" and msg.start_stop:
            self.data_streams_seen.append(msg.req_stream_id)
            for name in GROUPS.get(msg.req_stream_id, ()):
                self.intervals_s[name] = 1.0 / max(1, msg.req_message_rate)
            return
        if kind != "COMMAND_LONG":
            super()._handle(msg)
            return
        self.commands_seen.append((msg.command, msg.param1, msg.param2))
        result = 0
        if msg.command == 511:  # MAV_CMD_SET_MESSAGE_INTERVAL
            name = _name_of(int(msg.param1))
            result = self.state.interval_result if name in STREAMABLE else 3
            if result == 0:
                self.intervals_s[name] = msg.param2 / 1e6
                self._next_s[name] = 0.0
        elif msg.command == 512:  # MAV_CMD_REQUEST_MESSAGE
            name = _name_of(int(msg.param1))
            if name == "HOME_POSITION" and self.state.home is None:
                result = 4  # FAILED: no home yet
            else:
                self._ack(msg.command, 0)
                self._send_one(name)
                return
        else:
            queue = self.state.refusals.get(msg.command)
            if queue:
                refusal = queue.pop(0)
                if refusal.text:
                    self.send("STATUSTEXT", severity=2, text=refusal.text.encode(), id=0,
                              chunk_seq=0)
                result = refusal.result
            elif msg.command == 400:  # arm/disarm
                self.armed = msg.param1 == 1.0
            elif msg.command == 176:  # DO_SET_MODE
                self.custom_mode = int(msg.param2)
            elif msg.command == 300:  # MISSION_START: ArduCopter switches to AUTO
                self.custom_mode = 3
        self._ack(msg.command, result)

    def _ack(self, command: int, result: int) -> None:
        self.send("COMMAND_ACK", command=command, result=result, progress=0, result_param2=0,
                  target_system=255, target_component=190)

    def _stream(self) -> None:
        while not self._stop.is_set():
            now = time.monotonic()
            for name, period in list(self.intervals_s.items()):
                if period > 0 and now >= self._next_s.get(name, 0.0):
                    self._next_s[name] = now + period
                    self._send_one(name)
            self._stop.wait(0.01)

    def _send_one(self, name: str) -> None:
        s = self.state
        boot_ms = int((time.monotonic() - self._boot_s) * 1000)
        if name == "GLOBAL_POSITION_INT":
            self.send(name, time_boot_ms=boot_ms, lat=s.latitude_e7, lon=s.longitude_e7,
                      alt=600000 if s.latitude_e7 else 0, relative_alt=0, vx=0, vy=0, vz=0,
                      hdg=65535)
        elif name == "GPS_RAW_INT":
            self.send(name, time_usec=boot_ms * 1000, fix_type=s.fix_type, lat=s.latitude_e7,
                      lon=s.longitude_e7, alt=0, eph=120, epv=65535, vel=0, cog=0,
                      satellites_visible=10 if s.fix_type >= 3 else 0)
        elif name == "EKF_STATUS_REPORT":
            self.send(name, flags=s.ekf_flags, velocity_variance=0.0, pos_horiz_variance=0.0,
                      pos_vert_variance=0.0, compass_variance=0.0, terrain_alt_variance=0.0)
        elif name == "HOME_POSITION" and s.home is not None:
            self.send(name, latitude=s.home[0], longitude=s.home[1], altitude=600000, x=0.0,
                      y=0.0, z=0.0, q=[1.0, 0.0, 0.0, 0.0], approach_x=0.0, approach_y=0.0,
                      approach_z=0.0)
        elif name == "SYS_STATUS":
            self.send(name, onboard_control_sensors_present=0, onboard_control_sensors_enabled=0,
                      onboard_control_sensors_health=0, load=0, voltage_battery=12000,
                      current_battery=-1, battery_remaining=80, drop_rate_comm=0, errors_comm=0,
                      errors_count1=0, errors_count2=0, errors_count3=0, errors_count4=0)
        elif name == "ATTITUDE":
            self.send(name, time_boot_ms=boot_ms, roll=0.0, pitch=0.0, yaw=math.pi / 2,
                      rollspeed=0.0, pitchspeed=0.0, yawspeed=0.0)


def _name_of(msg_id: int) -> str:
    for name in STREAMABLE:
        if message_id(name) == msg_id:
            return name
    return f"MSG_{msg_id}"
