"""One simulated vehicle: a real MAVLink endpoint on loopback that flies its mission.

A background thread runs a small reactor: it waits on the sockets until the next timer
(physics tick, telemetry stream, mission re-request, delayed frame), then handles what
arrived, advances the kinematic model by the elapsed wall time × ``time_scale``, and
sends what is due. Everything runs under one lock, so the Python API (``state``,
``faults``, ``set_mission``...) is safe from any thread.

Sockets, link faults and routing (an autopilot's: what is addressed elsewhere is
forwarded, a broadcast is handled and forwarded) are :mod:`mavlink_io.sim.radio`'s.

Example:
    >>> from mavlink_io.sim import SimVehicle, SimVehicleConfig
    >>> with SimVehicle(SimVehicleConfig(system_id=7, autopilot="px4")) as sim:
    ...     sim.connection_string.startswith("udpout:127.0.0.1:")
    ...     sim.state.mode, sim.state.armed
    True
    ('POSCTL', False)
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import fields, replace

import mavlink_io.sim.telemetry as telemetry
from mavlink_io.autopilots import FlightIntent, UnknownModeError, autopilot_named
from mavlink_io.sim.arming import ArmRefusal, arm_refusal, mode_refusal
from mavlink_io.sim.commands import CommandHandler
from mavlink_io.sim.config import ARDUPILOT_STREAM_GROUPS, SimConfigError, SimVehicleConfig
from mavlink_io.sim.endpoint import Peer
from mavlink_io.sim.faults import DeathRequest, Faults, RebootRequest
from mavlink_io.sim.mission_server import MissionServer
from mavlink_io.sim.modes import behaviour_for_mode, mode_for_behaviour
from mavlink_io.sim.radio import VehicleRadio
from mavlink_io.sim.vehicle_model import Behaviour, TrackPoint, VehicleEvent, VehicleModel
from mavlink_io.sim.vehicle_types import SimEvent, SimState, VehicleState
from mavlink_io.types import MissionItem, MissionType
from mavlink_io.wire import CodecStats, Message, const, message_id

_SEVERITY_INFO = const("MAV_SEVERITY_INFO")
_SEVERITY_WARNING = const("MAV_SEVERITY_WARNING")
_SEVERITY_CRITICAL = const("MAV_SEVERITY_CRITICAL")
_MAX_WAIT_S = 0.1  # the reactor looks at its timers at least this often
_FIXED_WING_TYPES = frozenset({1, 19, 20, 21, 22, 23, 24, 25})


class SimVehicle:
    """A simulated autopilot. Use as a context manager, or ``start()`` / ``close()``."""

    def __init__(self, config: SimVehicleConfig | None = None) -> None:
        self.config = config = config or SimVehicleConfig()
        self.autopilot = autopilot_named(config.autopilot)
        self.faults = Faults(config.seed)
        if config.signing_key is not None:
            self.faults.require_signing(config.signing_key)
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.params = config.param_table()  # the airframe's numbers: the model flies these
        self.model = VehicleModel(config.vehicle_params(self.params), config.home)
        self.params.on_change = self._on_param_change
        self.mode_name = self._initial_mode()
        self._radio = VehicleRadio(config, self.faults, self._silent)
        self._mission = MissionServer(config.mission_server_settings(), self.model,
                                      send=self.send, broadcast=self.broadcast,
                                      on_current_changed=self.mission_current_changed,
                                      on_item=self._on_upload_item,
                                      autopilot=self.autopilot.name,
                                      vehicle_type=config.vehicle_type)
        self._commands = CommandHandler(self, self.autopilot, config.vehicle_type)
        now = time.monotonic()
        self._started_s = now
        self._boot_s = now
        self._now_s = now
        self._telemetry = telemetry.TelemetryScheduler(config.telemetry_rates(), now)
        self._last_physics_s = now
        self._next_physics_s = now
        self._dead = False
        self._failsafe: str | None = None
        self._down_until_s = 0.0
        self._boot_text_due = True
        self._fix_announced = False
        self._saved_stream_hz: dict[int, float] = {}  # ArduPlane's saved SRn_ rates
        self._pending_targets: list[tuple[str, int]] = []
        self._events: deque[SimEvent] = deque(maxlen=5000)
        self.errors: list[str] = []  # handler exceptions: a bug if ever non-empty

    # --- lifecycle --------------------------------------------------------------------

    def start(self) -> SimVehicle:
        if self._thread is not None:
            return self
        self._radio.open()
        self._apply_signing()
        self._thread = threading.Thread(target=self._run, daemon=True,
                                        name=f"sim-vehicle-{self.config.system_id}")
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._radio.endpoint.wake()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        with self._lock:
            self._radio.close()

    def __enter__(self) -> SimVehicle:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- addresses --------------------------------------------------------------------

    @property
    def system_id(self) -> int:
        return self.config.system_id

    @property
    def udp_port(self) -> int | None:
        return self._radio.endpoint.udp_port

    @property
    def tcp_port(self) -> int | None:
        return self._radio.endpoint.tcp_port

    @property
    def udp_connection_string(self) -> str | None:
        """``udpout:HOST:PORT``: what a client passes to talk to this vehicle over UDP."""
        port = self._radio.endpoint.udp_port
        return None if port is None else f"udpout:{self.config.bind_host}:{port}"

    @property
    def tcp_connection_string(self) -> str | None:
        port = self._radio.endpoint.tcp_port
        return None if port is None else f"tcp:{self.config.bind_host}:{port}"

    @property
    def connection_string(self) -> str:
        """The UDP connection string, or the TCP one when there is no UDP server."""
        s = self.udp_connection_string or self.tcp_connection_string
        if s is None:
            raise SimConfigError("this vehicle has no server socket, it only sends to its UDP "
                                 "targets: listen there with udpin:HOST:PORT")
        return s

    def add_udp_target(self, host: str, port: int) -> None:
        """Also send to a ground station listening on ``udpin:HOST:PORT`` (like SITL -> 14550)."""
        with self._lock:
            self._pending_targets.append((host, port))
        self._radio.endpoint.wake()

    # --- Python-side access -----------------------------------------------------------

    @property
    def state(self) -> SimState:
        with self._lock:
            return self._snapshot()

    def track(self) -> list[TrackPoint]:
        """The flown track: positions over simulated time, with every waypoint in it."""
        with self._lock:
            return self.model.track

    def events(self) -> list[SimEvent]:
        with self._lock:
            return list(self._events)

    def mission(self, mission_type: MissionType = MissionType.MISSION) -> list[MissionItem]:
        """A list as a download returns it (vehicle numbering)."""
        with self._lock:
            return self._mission.items(mission_type)

    def set_mission(self, items: Sequence[MissionItem],
                    mission_type: MissionType = MissionType.MISSION) -> None:
        """Load a list directly, numbered as the vehicle numbers it (for a user's list on
        ArduPilot, ``sim.autopilot.to_vehicle_list(items, MissionType.MISSION)`` adds the
        home slot)."""
        with self._lock:
            self._mission.set_items(mission_type, list(items))
            if mission_type is MissionType.MISSION:
                self.mission_current_changed()

    def link_stats(self) -> CodecStats:
        """Frames and rejections (bad CRC, unsigned, bad signature, replay) over all peers."""
        with self._lock:
            return self._radio.stats()

    def peers(self) -> list[str]:
        with self._lock:
            return [p.label for p in self._radio.peers()]

    def wait_for(self, predicate: Callable[[SimState], bool], timeout_s: float) -> bool:
        """Block until ``predicate(state)`` holds (True) or ``timeout_s`` passes (False)."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                if predicate(self._snapshot()):
                    return True
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._cond.wait(min(remaining, _MAX_WAIT_S))

    # --- what commands and the mission server call (under the lock) -------------------

    def set_mode(self, name: str) -> None:
        refused = mode_refusal(self.autopilot.name, self.config.vehicle_type, name,
                               gps_fixed=self.gps_fixed())
        if refused is not None and name != self.mode_name:
            raise refused
        behaviour = behaviour_for_mode(self.autopilot, name, self.config.vehicle_type)
        self.model.set_behaviour(behaviour)
        if name != self.mode_name:
            self._log("mode", f"{self.mode_name} -> {name}")
        self.mode_name = name
        self.send_telemetry(None, "HEARTBEAT")

    def mode_name_for(self, intent: FlightIntent) -> str:
        try:
            return self.autopilot.mode_name_for(intent, self.config.vehicle_type)
        except UnknownModeError:
            return self._initial_mode()

    def send(self, peer: Peer | None, msg: Message) -> None:
        """Send to one peer (``None``: to all)."""
        if peer is None:
            self._radio.broadcast(msg)
        else:
            self._radio.send(peer, msg)

    def broadcast(self, msg: Message) -> None:
        self._radio.broadcast(msg)

    def send_telemetry(self, peer: Peer | None, name: str) -> None:
        msg = telemetry.build(name, self.model.state(), self._context())
        if msg is not None:
            self.send(peer, msg)

    def gps_fixed(self) -> bool:
        """Whether the GPS has its 3D fix (``gps_fix_after_s`` after the last boot)."""
        return self._now_s >= self._boot_s + self.config.gps_fix_after_s

    def arming_ready(self) -> bool:
        """Whether the pre-arm checks pass (the fix, then the estimator's delay)."""
        return self._now_s >= self._boot_s + self.config.arming_ready_after_s()

    def arm_refusal(self) -> ArmRefusal | None:
        """Why the firmware would refuse to arm now (:mod:`mavlink_io.sim.arming`)."""
        names = self.params.names()
        auto_options = int(self.params.value("AUTO_OPTIONS")) if "AUTO_OPTIONS" in names else 0
        return arm_refusal(self.autopilot.name, self.config.vehicle_type, self.mode_name,
                           gps_fixed=self.gps_fixed(), auto_options=auto_options,
                           ready=self.arming_ready())

    def set_message_interval(self, msg_id: int, interval_us: float) -> bool:
        return self._telemetry.set_interval_us(msg_id, interval_us, self._now_s)

    def mission_current_changed(self, seq: int | None = None) -> None:
        """Send MISSION_CURRENT now (``seq``: the item that became current, when the
        model has already moved past it within the same step)."""
        state = self.model.state()
        if seq is not None:
            state = replace(state, mission_seq=seq)
        msg = telemetry.build("MISSION_CURRENT", state, self._context())
        if msg is not None:
            self.broadcast(msg)

    def text(self, severity: int, text: str) -> None:
        self._log("text", text)
        self.broadcast(telemetry.status_text(severity, text))

    # --- reactor ----------------------------------------------------------------------

    def _run(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                now = time.monotonic()
                wait_s = min(self._next_deadline_s(), now + _MAX_WAIT_S) - now
            ready = self._radio.endpoint.wait(max(0.0, wait_s))
            with self._lock:
                self._now_s = self._radio.now_s = time.monotonic()
                try:
                    self._tick(ready, self._now_s)
                except Exception as exc:  # noqa: BLE001 - the vehicle must outlive any bug
                    self._record_error("tick", exc)
                self._cond.notify_all()

    def _next_deadline_s(self) -> float:
        times = [self._next_physics_s, self._radio.next_due_s(),
                 self._telemetry.next_due_s(), self._mission.next_deadline_s()]
        return min(t for t in times if t is not None)

    def _tick(self, ready: list, now: float) -> None:
        for host, port in self._pending_targets:
            self._radio.endpoint.add_udp_target(host, port)
        self._pending_targets.clear()
        self._apply_signing()
        # Frames held back by latency came in earlier than what just arrived: them first.
        for peer, msg in self._radio.due_inbound(now) + self._radio.receive(ready, now):
            self._dispatch_safely(peer, msg, now)
        if now >= self._next_physics_s:
            dt_s = now - self._last_physics_s
            self._last_physics_s = now
            self._next_physics_s = now + 1.0 / self.config.physics_rate_hz
            self._physics(dt_s * self.config.time_scale)
        reboot = self.faults.take_reboot()
        if reboot is not None:
            self._reboot(reboot, now)
        death = self.faults.take_death()
        if death is not None:
            self._die(death)
        due = self._telemetry.due(now)
        if not self._silent(now):
            if self._boot_text_due:
                self._boot_text_due = False
                self.text(_SEVERITY_INFO, f"{self.autopilot.name} simulator ready")
            if not self._fix_announced and self.gps_fixed():
                self._on_gps_fix()
            if due:
                state, ctx = self.model.state(), self._context()
                for name in due:
                    msg = telemetry.build(name, state, ctx)
                    if msg is not None:
                        self.broadcast(msg)
            self._mission.update(now)
        self._radio.endpoint.expire(now)
        self._radio.flush(now)

    def _silent(self, now: float) -> bool:
        return self._dead or now < self._down_until_s or self.faults.in_outage(now)

    def _dispatch_safely(self, peer: Peer, msg: Message, now: float) -> None:
        try:
            self._dispatch(peer, msg, now)
        except Exception as exc:  # noqa: BLE001 - one bad message must not stop the vehicle
            self._record_error(msg.get_type(), exc)

    def _dispatch(self, peer: Peer, msg: Message, now: float) -> None:
        local = self._radio.route(peer, msg)
        if not peer.greeted:
            # Answer a newcomer at once rather than at the next heartbeat tick: ground
            # stations discover the vehicle a second sooner.
            peer.greeted = True
            self.send_telemetry(peer, "HEARTBEAT")
        if local:
            self._handle_local(peer, msg, (msg.get_srcSystem(), msg.get_srcComponent()), now)

    def _handle_local(self, peer: Peer, msg: Message, src: tuple[int, int], now: float) -> None:
        if self._mission.handle(peer, msg, src, now):
            return
        if self.params.handle(peer, msg, self.send, self.broadcast):
            return
        kind = msg.get_type()
        if kind == "REQUEST_DATA_STREAM":
            self._request_data_stream(msg)
        elif kind == "SETUP_SIGNING":
            self._setup_signing(msg)
        else:
            self._commands.handle(peer, msg, src, now)

    def _request_data_stream(self, msg: Message) -> None:
        """ArduPilot's stream-group request (libraries/GCS_MAVLink/GCS_Param.cpp:
        handle_request_data_stream): start_stop 1 sets the group to req_message_rate Hz,
        0 stops it, anything else is ignored, as is an unknown stream id. PX4 ignores it:
        src/modules/mavlink/mavlink_receiver.cpp (MavlinkReceiver::handle_message) has no
        case for it; SET_MESSAGE_INTERVAL is PX4's way."""
        if self.autopilot.name != "ardupilot" or msg.start_stop not in (0, 1):
            return
        names = ARDUPILOT_STREAM_GROUPS.get(msg.req_stream_id)
        if names is None:
            return
        rate_hz = float(msg.req_message_rate) if msg.start_stop == 1 else 0.0
        self._telemetry.set_rate_hz(names, rate_hz, self._now_s)
        if self.config.vehicle_type in _FIXED_WING_TYPES:
            # ArduPlane/GCS_MAVLink_Plane.h: persist_streamrates() is true, so the rate is
            # saved to its SRn_ parameter and survives a reboot; Copter's does not.
            if msg.req_stream_id == 0:
                self._saved_stream_hz = {sid: rate_hz for sid in ARDUPILOT_STREAM_GROUPS if sid}
            else:
                self._saved_stream_hz[msg.req_stream_id] = rate_hz

    def _setup_signing(self, msg: Message) -> None:
        """SETUP_SIGNING (libraries/GCS_MAVLink/GCS_Signing.cpp: handle_setup_signing):
        refused while armed, with a text; otherwise the key is saved and used at once on
        every link, signing what the vehicle sends and requiring signatures on what it
        receives (RADIO_STATUS and RADIO are still taken unsigned: accept_unsigned_callback).
        An all-zero key with a zero timestamp turns signing off (load_signing_key). No
        ACK exists for it: the next frames show the change."""
        if self.model.armed:
            self.text(_SEVERITY_WARNING, "ERROR: Won't setup signing when armed")
            return
        key = bytes(msg.secret_key)
        if not any(key) and msg.initial_timestamp == 0:
            self.faults.require_signing(None)
        else:
            self.faults.require_signing(key, frozenset({message_id("RADIO_STATUS"),
                                                        message_id("RADIO")}))
        self._log("signing", "key set over SETUP_SIGNING" if any(key) else "cleared")

    def _on_param_change(self, name: str, value: float) -> None:
        """A parameter of the airframe changed: the vehicle flies the new table from now
        on (a ValueError refuses the value: the table keeps the old one).

        A new cruise speed: ArduCopter takes it even over a DO_CHANGE_SPEED
        (libraries/AC_WPNav/AC_WPNav.cpp: update_wpnav calls set_speed_xy when
        WPNAV_SPEED differs from the last value it saw); ArduPlane keeps a
        DO_CHANGE_SPEED's airspeed (ArduPlane/navigation.cpp: new_airspeed_cm wins over
        AIRSPEED_CRUISE until a mode change), and so does PX4 (navigator's mission
        cruising speed wins over MPC_XY_CRUISE: src/modules/navigator/navigator_main.cpp,
        Navigator::get_cruising_speed). ArduPilot also drops a DO_CHANGE_SPEED at a mode
        change (ArduPlane/mode.cpp, AC_WPNav::wp_and_spline_init); that is not modelled."""
        if self.params.airframe_setting(name) is None:
            return
        copter = self.autopilot.name == "ardupilot" and not self.model.params.fixed_wing
        self.model.set_params(self.config.vehicle_params(self.params),
                              cruise_overrides_change=copter)

    def _on_gps_fix(self) -> None:
        """The GPS has its fix: home is set where the vehicle is, and announced
        (libraries/AP_AHRS/AP_AHRS.cpp: set_home sends HOME_POSITION)."""
        self._fix_announced = True
        self._log("gps", "3D fix")
        if self.autopilot.name == "ardupilot":
            # What ArduPilot's EKF3 says when it starts using the GPS (AP_NavEKF3).
            self.text(_SEVERITY_INFO, "EKF3 IMU0 is using GPS")
        self.send_telemetry(None, "HOME_POSITION")

    # --- flight -----------------------------------------------------------------------

    def _physics(self, dt_sim_s: float) -> None:
        if self._dead or self._now_s < self._down_until_s:
            return
        for event in self.model.step(dt_sim_s):
            self._on_vehicle_event(event)

    def _on_vehicle_event(self, ev: VehicleEvent) -> None:
        if ev.kind == "current_changed":
            self._log("current", str(ev.seq))
            self.mission_current_changed(ev.seq)
            if ev.seq is not None and self.faults.take_stall(ev.seq):
                self._log("stall", f"item {ev.seq} will never be reached")
                if self.model.mission_seq != ev.seq:
                    # At a large time scale one physics step may have flown past it.
                    self.model.set_current(ev.seq)
                self.model.stall()
            death = self.faults.take_death(current_seq=ev.seq)
            if death is not None:
                self._die(death)
        elif ev.kind == "item_reached":
            self._log("reached", str(ev.seq))
            self.broadcast(telemetry.item_reached(ev.seq or 0))
        elif ev.kind == "behaviour_changed" and ev.behaviour is not None:
            name = mode_for_behaviour(self.autopilot, ev.behaviour, self.config.vehicle_type)
            self._log("mode", f"{self.mode_name} -> {name}")
            self.mode_name = name
            self.send_telemetry(None, "HEARTBEAT")
        elif ev.kind == "mission_complete":
            self.text(_SEVERITY_INFO, "Mission complete")
        elif ev.kind in ("landed", "disarmed"):
            self._log(ev.kind)
            self.send_telemetry(None, "HEARTBEAT")
        elif ev.kind == "text":
            severe = ev.text.startswith("Failsafe")
            self.text(_SEVERITY_CRITICAL if severe else _SEVERITY_WARNING, ev.text)

    # --- faults -----------------------------------------------------------------------

    def _apply_signing(self) -> None:
        change = self._radio.apply_signing()
        if change is not None:
            self._log("signing", change)

    def _on_upload_item(self, mission_type: MissionType, seq: int) -> None:
        req = self.faults.take_reboot(upload_seq=seq)
        if req is not None:
            self._reboot(req, self._now_s)

    def _reboot(self, req: RebootRequest, now: float) -> None:
        self._log("reboot", "mission kept" if req.keep_mission else "mission lost")
        self.model.reset(req.keep_mission)
        self._mission.reset(keep_lists=req.keep_mission)
        self._radio.reboot()
        self._down_until_s = now + req.down_s
        self._boot_s = self._down_until_s
        self._telemetry.reset(self._down_until_s)
        for stream_id, rate_hz in self._saved_stream_hz.items():
            self._telemetry.set_rate_hz(ARDUPILOT_STREAM_GROUPS[stream_id], rate_hz,
                                        self._down_until_s)
        self._failsafe = None
        self._boot_text_due = True
        self._fix_announced = False
        self.mode_name = self._initial_mode()

    def _die(self, req: DeathRequest) -> None:
        if req.mode == "silent":
            self._log("died", f"silent: {req.reason}")
            self._dead = True
            self._radio.drop_in_flight()
            return
        self._log("died", f"failsafe: {req.reason}")
        self._failsafe = req.reason
        self.model.failsafe(req.reason, Behaviour.LAND)

    # --- helpers ----------------------------------------------------------------------

    def _initial_mode(self) -> str:
        return mode_for_behaviour(self.autopilot, Behaviour.MANUAL, self.config.vehicle_type)

    def _context(self) -> telemetry.TelemetryContext:
        s = self.model.state()
        base, custom = self.autopilot.encode_mode(self.mode_name, self.config.vehicle_type)
        if s.armed:
            base |= const("MAV_MODE_FLAG_SAFETY_ARMED")
        if self._failsafe is not None:
            status = const("MAV_STATE_CRITICAL")
        else:
            status = const("MAV_STATE_ACTIVE") if s.armed else const("MAV_STATE_STANDBY")
        return telemetry.TelemetryContext(
            autopilot_name=self.autopilot.name, mav_autopilot=self.autopilot.mav_autopilot,
            vehicle_type=self.config.vehicle_type, base_mode=base, custom_mode=custom,
            system_status=status, in_mission_mode=s.behaviour is Behaviour.MISSION,
            time_boot_s=max(0.0, self._now_s - self._boot_s), system_id=self.config.system_id,
            battery_cells=self.model.params.battery_cells,
            battery_endurance_s=self.model.params.battery_endurance_s,
            # The pre-arm checks pass once ready (ArduCopter's AUTO rule is an arm
            # check, run only when arming, so PREARM_CHECK is healthy in AUTO too).
            gps_fixed=self.gps_fixed(), prearm_ok=self.arming_ready(),
            **self._fence_status())

    def _fence_status(self) -> dict[str, bool]:
        """SYS_STATUS's GEOFENCE bits. ArduPilot (libraries/AC_Fence/AC_Fence.cpp:
        sys_status_present / sys_status_enabled): present when a configured fence type
        exists: Copter's stock FENCE_TYPE has the circle and the altitude ceiling, so it
        is always present; Plane's stock type is the polygon, present once one is
        loaded; enabled only with FENCE_ENABLE = 1. PX4: present and enabled with a
        fence loaded."""
        loaded = bool(self._mission.items(MissionType.FENCE))
        if self.autopilot.name != "ardupilot":
            return {"fence_present": loaded, "fence_enabled": loaded}
        present = loaded or self.config.vehicle_type not in _FIXED_WING_TYPES
        enabled = present and self.params.value("FENCE_ENABLE") >= 1
        return {"fence_present": present, "fence_enabled": enabled}

    def _snapshot(self) -> SimState:
        v = self.model.state()
        base = {f.name: getattr(v, f.name) for f in fields(VehicleState)}
        return SimState(
            **base, system_id=self.config.system_id, autopilot=self.autopilot.name,
            mode=self.mode_name, mission=tuple(self._mission.items(MissionType.MISSION)),
            fence=tuple(self._mission.items(MissionType.FENCE)),
            rally=tuple(self._mission.items(MissionType.RALLY)), alive=not self._dead,
            failsafe=self._failsafe, rebooting=time.monotonic() < self._down_until_s,
            peer_count=len(self._radio.peers()))

    def _log(self, kind: str, detail: str = "") -> None:
        self._events.append(SimEvent(self._now_s - self._started_s, self.model.state().sim_time_s,
                                     kind, detail))

    def _record_error(self, where: str, exc: BaseException) -> None:
        if len(self.errors) < 100:
            self.errors.append(f"{where}: {type(exc).__name__}: {exc}")
        self._log("error", f"{where}: {exc}")

    def __repr__(self) -> str:
        return (f"<SimVehicle {self.config.system_id} {self.autopilot.name} "
                f"{self.udp_connection_string or self.tcp_connection_string}>")

