"""Commands with acknowledgement and retries (COMMAND_LONG and COMMAND_INT), and the
vehicle actions built on them: arm, disarm, mode changes, takeoff, mission start, set
current item, return to launch.

A command is sent, and re-sent (COMMAND_LONG with ``confirmation`` counting up, as the
spec asks) until its COMMAND_ACK arrives; MAV_RESULT_IN_PROGRESS extends the wait.
Defaults follow MAVSDK and QGroundControl: 1 s per attempt, 3 retries.

Example (``vehicle`` from :class:`~mavlink_io.gcs.GroundStation`)::

    vehicle.action.set_mode("GUIDED")
    vehicle.action.arm()
    vehicle.action.takeoff(altitude_m=30.0)
    vehicle.action.start_mission()
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

from mavlink_io.autopilots import Autopilot, FlightIntent
from mavlink_io.ports import MessagePort
from mavlink_io.types import MavlinkIoError
from mavlink_io.wire import Message, const

if TYPE_CHECKING:
    from mavlink_io.telemetry import StatusText


class CommandResult(IntEnum):
    """MAV_RESULT, plus TIMEOUT (no acknowledgement at all)."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5
    CANCELLED = 6
    COMMAND_LONG_ONLY = 7
    COMMAND_INT_ONLY = 8
    COMMAND_UNSUPPORTED_MAV_FRAME = 9
    TIMEOUT = 1000


_RESULT_TEXT = {
    CommandResult.TEMPORARILY_REJECTED: "temporarily rejected it (not now: e.g. not ready to "
    "arm, or no position yet); wait and retry",
    CommandResult.DENIED: "denied it (not allowed in this state); check the mode and pre-arm "
    "status text",
    CommandResult.UNSUPPORTED: "does not support it",
    CommandResult.FAILED: "tried and failed; see the vehicle's status text",
    CommandResult.CANCELLED: "cancelled it",
    CommandResult.COMMAND_LONG_ONLY: "accepts it only as COMMAND_LONG",
    CommandResult.COMMAND_INT_ONLY: "accepts it only as COMMAND_INT",
    CommandResult.COMMAND_UNSUPPORTED_MAV_FRAME: "does not support the command's frame",
    CommandResult.TIMEOUT: "never acknowledged it (timeout); check the link",
}


class CommandError(MavlinkIoError):
    """A command the vehicle did not accept (``result`` says how).

    ``status_texts``: what the vehicle said around the refusal (its STATUSTEXT lines,
    e.g. "Arm: AUTO mode not armable"); ``action``: the step it refused, in words.
    """

    def __init__(self, command_name: str, result: CommandResult, system_id: int,
                 status_texts: Sequence[str] = (), action: str | None = None) -> None:
        self.command_name = command_name
        self.result = result
        self.system_id = system_id
        self.status_texts = tuple(status_texts)
        self.action = action
        if action is not None:
            said = ": " + " | ".join(self.status_texts) if self.status_texts else \
                f"; the vehicle {_RESULT_TEXT.get(result, result.name)}"
            text = (f"vehicle {system_id}: {action} refused ({result.name}){said} "
                    f"({command_name}, MAV_RESULT_{result.name})")
        else:
            text = (f"vehicle {system_id} {_RESULT_TEXT.get(result, result.name)} "
                    f"({command_name}, MAV_RESULT_{result.name})")
            if self.status_texts:
                text += ": " + " | ".join(self.status_texts)
        super().__init__(text)


@dataclass(frozen=True)
class CommandConfig:
    ack_timeout_s: float = 1.0  # per attempt
    retries: int = 3
    in_progress_timeout_s: float = 30.0  # how long IN_PROGRESS may keep a command open

    def __post_init__(self) -> None:
        if not self.ack_timeout_s > 0 or self.retries < 0 or not self.in_progress_timeout_s > 0:
            raise ValueError("CommandConfig needs ack_timeout_s > 0, retries >= 0 and "
                             "in_progress_timeout_s > 0")


_COMMAND_NAMES: dict[int, str] = {}


def command_name(command: int) -> str:
    """``"MAV_CMD_..."`` for a command number (``"MAV_CMD_<n>"`` if unknown)."""
    if not _COMMAND_NAMES:
        from mavlink_io import wire

        _COMMAND_NAMES.update(wire.command_names())
    return _COMMAND_NAMES.get(command, f"MAV_CMD_{command}")


class CommandSender:
    """Sends commands to one vehicle component and waits for their acknowledgement."""

    def __init__(self, port: MessagePort, config: CommandConfig | None = None) -> None:
        self.port = port
        self.config = config or CommandConfig()

    def _wait_ack(self, command: int, send: Callable[[int], None]) -> Message:
        cfg = self.config
        name = command_name(command)

        def mine(msg: Message) -> bool:
            return (msg.command == command and msg.get_srcSystem() == self.port.system_id
                    and getattr(msg, "target_system", 0) in (0, getattr(self.port,
                                                                        "own_system_id", 0)))

        with self.port.subscribe("COMMAND_ACK", accept=mine) as acks:
            in_progress_until: float | None = None
            for attempt in range(cfg.retries + 1):
                send(attempt)
                deadline = time.monotonic() + cfg.ack_timeout_s
                while True:
                    ack = acks.get_until(deadline)
                    if ack is None:
                        if in_progress_until is not None and time.monotonic() < in_progress_until:
                            deadline = min(in_progress_until, time.monotonic() + cfg.ack_timeout_s)
                            continue
                        break
                    result = _result(ack.result)
                    if result is CommandResult.IN_PROGRESS:
                        in_progress_until = time.monotonic() + cfg.in_progress_timeout_s
                        deadline = in_progress_until
                        continue
                    if result is CommandResult.ACCEPTED:
                        return ack
                    raise CommandError(name, result, self.port.system_id)
                if in_progress_until is not None:
                    break  # it was being worked on and went quiet: do not start it again
        raise CommandError(name, CommandResult.TIMEOUT, self.port.system_id)

    def long(self, command: int, *params: float, component_id: int | None = None) -> Message:
        """COMMAND_LONG with up to 7 params; the accepting COMMAND_ACK, or CommandError."""
        p = _seven(params)
        comp = self.port.component_id if component_id is None else component_id

        def send(attempt: int) -> None:
            self.port.send("COMMAND_LONG", target_system=self.port.system_id,
                           target_component=comp, command=command,
                           confirmation=min(attempt, 255), param1=p[0], param2=p[1], param3=p[2],
                           param4=p[3], param5=p[4], param6=p[5], param7=p[6])

        return self._wait_ack(command, send)

    def int_(self, command: int, *, frame: int = 6, param1: float = 0.0, param2: float = 0.0,
             param3: float = 0.0, param4: float = 0.0, latitude_e7: int = 0,
             longitude_e7: int = 0, altitude_m: float = 0.0, current: int = 0,
             autocontinue: int = 0) -> Message:
        """COMMAND_INT (positions as 1e-7 degree integers); the accepting ack, or CommandError."""

        def send(_attempt: int) -> None:
            self.port.send("COMMAND_INT", target_system=self.port.system_id,
                           target_component=self.port.component_id, frame=frame,
                           command=command, current=current, autocontinue=autocontinue,
                           param1=param1, param2=param2, param3=param3, param4=param4,
                           x=latitude_e7, y=longitude_e7, z=altitude_m)

        return self._wait_ack(command, send)


def _seven(params: tuple[float, ...]) -> list[float]:
    if len(params) > 7:
        raise ValueError(f"COMMAND_LONG takes at most 7 params, got {len(params)}")
    return [float(x) for x in params] + [0.0] * (7 - len(params))


def _result(value: int) -> CommandResult:
    try:
        return CommandResult(value)
    except ValueError:
        return CommandResult.FAILED


ARM_FORCE_MAGIC = 21196  # param2 of COMPONENT_ARM_DISARM that skips pre-arm checks


class Action:
    """Vehicle actions. ``vehicle_type`` and ``home_amsl_m`` come from the vehicle object."""

    def __init__(self, sender: CommandSender, autopilot: Autopilot,
                 vehicle_type: Callable[[], int], home_amsl_m: Callable[[], float | None],
                 wait_mission_current: Callable[[int, float], bool] | None = None,
                 status_texts: Callable[[float], list[StatusText]] | None = None) -> None:
        self.sender = sender
        self.autopilot = autopilot
        self._vehicle_type = vehicle_type
        self._home_amsl_m = home_amsl_m
        self._wait_mission_current = wait_mission_current
        self._status_texts = status_texts

    def start_survey(self, timeout_s: float = 30.0, retry_every_s: float = 1.0) -> list[str]:
        """Take off and fly the uploaded mission, the way this autopilot wants it started
        (:meth:`~mavlink_io.autopilots.base.Autopilot.start_sequence`: ArduCopter GUIDED,
        arm, MAV_CMD_MISSION_START; ArduPlane AUTO, arm; PX4 AUTO.MISSION, arm,
        MAV_CMD_MISSION_START).

        A temporary refusal (TEMPORARILY_REJECTED, or a refusal while the vehicle says
        its pre-arm checks fail or it is not ready) is retried every ``retry_every_s``
        until ``timeout_s`` from now; a final one raises CommandError whose message
        quotes the vehicle's status text. Returns the steps done, e.g.
        ``["mode GUIDED", "arm", "mission start"]``.
        """
        deadline = time.monotonic() + timeout_s
        seq = self.autopilot.start_sequence(self._vehicle_type())
        done: list[str] = []
        if seq.mode_before_arming is not None:
            mode = seq.mode_before_arming
            self._until(deadline, f"mode {mode}", lambda: self.set_mode(mode), retry_every_s)
            done.append(f"mode {mode}")
        if seq.arm:
            self._until(deadline, "arm", self.arm, retry_every_s)
            done.append("arm")
        if seq.mission_start:
            try:
                self._until(deadline, "mission start", self.start_mission, retry_every_s)
            except CommandError:
                # Never leave it armed on the ground in a mode nobody meant to fly in.
                with contextlib.suppress(CommandError):
                    self.disarm()
                raise
            done.append("mission start")
        return done

    def _quoted(self, action: str, step: Callable[[], object]) -> None:
        """Run ``step`` once; a refusal raises CommandError with the vehicle's words."""
        self._until(time.monotonic(), action, step, 0.0)

    def _until(self, deadline: float, action: str, step: Callable[[], object],
               retry_every_s: float) -> None:
        while True:
            sent_s = time.monotonic()
            try:
                step()
                return
            except CommandError as exc:
                texts = list(exc.status_texts) if exc.action is not None else \
                    self._texts_since(sent_s)
                temporary = self.autopilot.refusal_is_temporary(int(exc.result), texts)
                if temporary and time.monotonic() + retry_every_s < deadline:
                    time.sleep(retry_every_s)
                    continue
                raise CommandError(exc.command_name, exc.result, exc.system_id, texts,
                                   action) from None

    def _texts_since(self, sent_s: float, settle_s: float = 0.3) -> list[str]:
        """The vehicle's status texts since just before ``sent_s`` (its STATUSTEXT may
        trail the COMMAND_ACK by a moment)."""
        if self._status_texts is None:
            return []
        time.sleep(settle_s)
        window_s = time.monotonic() - sent_s + 0.5
        return [t.text for t in self._status_texts(window_s)]

    def arm(self, force: bool = False) -> None:
        """Arm; a refusal raises CommandError quoting the vehicle's status text."""
        self._quoted("arm", lambda: self.sender.long(
            const("MAV_CMD_COMPONENT_ARM_DISARM"), 1.0, ARM_FORCE_MAGIC if force else 0.0))

    def disarm(self, force: bool = False) -> None:
        self._quoted("disarm", lambda: self.sender.long(
            const("MAV_CMD_COMPONENT_ARM_DISARM"), 0.0, ARM_FORCE_MAGIC if force else 0.0))

    def set_mode(self, mode: str) -> None:
        """Switch to a mode by this autopilot's name for it (``"AUTO"``, ``"MISSION"``...)."""
        cmd = self.autopilot.set_mode_command(mode, self._vehicle_type())
        self._quoted(f"mode {mode}", lambda: self.sender.long(
            const("MAV_CMD_DO_SET_MODE"), cmd.param1, cmd.param2, cmd.param3))

    def set_intent(self, intent: FlightIntent) -> str:
        """Switch to the autopilot's mode for ``intent``; returns the mode's name."""
        mode = self.autopilot.mode_name_for(intent, self._vehicle_type())
        self.set_mode(mode)
        return mode

    def hold(self) -> str:
        return self.set_intent(FlightIntent.HOLD)

    def takeoff(self, altitude_m: float) -> None:
        """Climb to ``altitude_m`` above home (switching first to the mode this autopilot
        wants for a commanded takeoff, e.g. ArduCopter's GUIDED)."""
        if not altitude_m > 0:
            raise ValueError(f"takeoff altitude must be > 0 m, got {altitude_m}")
        mode = self.autopilot.mode_before_takeoff(self._vehicle_type())
        if mode is not None:
            self.set_mode(mode)
        param7 = self.autopilot.takeoff_altitude_param_m(altitude_m, self._home_amsl_m())
        self._quoted("takeoff", lambda: self.sender.long(
            const("MAV_CMD_NAV_TAKEOFF"), 0.0, 0.0, 0.0, math.nan, math.nan, math.nan, param7))

    def start_mission(self, first_index: int = 0) -> None:
        """Fly the uploaded mission from user item ``first_index`` (MAV_CMD_MISSION_START)."""
        if first_index:
            self.set_current_item(first_index)
        self._quoted("mission start",
                     lambda: self.sender.long(const("MAV_CMD_MISSION_START"), 0.0, 0.0))

    def set_current_item(self, index: int, timeout_s: float = 2.0) -> None:
        """Make user item ``index`` the next one flown.

        Tries MAV_CMD_DO_SET_MISSION_CURRENT; vehicles without it get the older
        MISSION_SET_CURRENT message, confirmed by MISSION_CURRENT.
        """
        if index < 0:
            raise ValueError(f"mission item index must be >= 0, got {index}")
        seq = self.autopilot.vehicle_seq(index)
        try:
            self.sender.long(const("MAV_CMD_DO_SET_MISSION_CURRENT"), float(seq))
            return
        except CommandError as exc:
            if exc.result not in (CommandResult.UNSUPPORTED, CommandResult.TIMEOUT) or \
                    self._wait_mission_current is None:
                raise
        port = self.sender.port
        for _ in range(self.sender.config.retries + 1):
            port.send("MISSION_SET_CURRENT", target_system=port.system_id,
                      target_component=port.component_id, seq=seq)
            if self._wait_mission_current(index, timeout_s / (self.sender.config.retries + 1)):
                return
        raise CommandError("MISSION_SET_CURRENT", CommandResult.TIMEOUT, port.system_id)

    def return_to_launch(self) -> None:
        self.sender.long(const("MAV_CMD_NAV_RETURN_TO_LAUNCH"))

    def land(self) -> None:
        self.sender.long(const("MAV_CMD_NAV_LAND"), 0.0, 0.0, 0.0, math.nan, math.nan,
                         math.nan, math.nan)

    def request_message(self, message_id: int) -> None:
        """Ask for one message now (MAV_CMD_REQUEST_MESSAGE), e.g. HOME_POSITION."""
        self.sender.long(const("MAV_CMD_REQUEST_MESSAGE"), float(message_id))

    def set_message_rate(self, message_id: int, rate_hz: float) -> None:
        """Stream a message at ``rate_hz`` (0 stops it) via MAV_CMD_SET_MESSAGE_INTERVAL."""
        interval_us = -1.0 if rate_hz == 0 else 1e6 / rate_hz
        self.sender.long(const("MAV_CMD_SET_MESSAGE_INTERVAL"), float(message_id), interval_us)
