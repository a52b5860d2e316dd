"""Telemetry on request: ask a vehicle for the messages a run needs, and ask again when
they stop.

Real autopilots send little until a ground station asks (ArduPilot: HEARTBEAT and the
odd PARAM_VALUE), forget what was asked when they reboot, and a link that was lost may
come back to a vehicle that no longer streams. A :class:`StreamKeeper` per vehicle
follows which of the autopilot module's wanted messages
(:meth:`~mavlink_io.autopilots.base.Autopilot.telemetry_streams`) arrive, and requests
the ones that are missing or have gone stale:

- MAV_CMD_SET_MESSAGE_INTERVAL per message, at the wanted rate;
- when that is refused and the autopilot has one, REQUEST_DATA_STREAM for the stream
  group carrying the message (ArduPilot's fallback);
- HOME_POSITION with MAV_CMD_REQUEST_MESSAGE, every few seconds until it arrives.

A message already arriving is never requested, so a vehicle that streams faster than we
need (PX4's defaults, a simulator at 40x) keeps its rates. Requests run on a worker
thread of their own: they wait for COMMAND_ACKs and must not hold up the receiver.

Example (``vehicle`` from a GroundStation; the station ticks the keeper)::

    vehicle.streams.wait_until_flowing(timeout_s=5.0)
    vehicle.streams.status()["GLOBAL_POSITION_INT"].requests
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

from mavlink_io.autopilots import Autopilot
from mavlink_io.autopilots.base import StreamRequest
from mavlink_io.commands import CommandConfig, CommandError, CommandResult, CommandSender
from mavlink_io.ports import MessagePort
from mavlink_io.wire import Message, const, message_id

_log = logging.getLogger(__name__)

# ArduPilot caps a stream at 50 Hz (GCS_Param.cpp: handle_request_data_stream; and its
# message intervals); nothing a ground station needs goes faster.
MAX_REQUEST_HZ = 50.0


@dataclass(frozen=True)
class StreamConfig:
    """When to (re)request.

    ``first_request_after_s``: how long a new (or rebooted, or returned) vehicle gets to
    send a message unasked before it is requested; ``stale_periods`` / ``stale_min_s``:
    a flowing message is re-requested after this many of its periods (at least
    ``stale_min_s``) without one; ``retry_s``: the least time between two requests of
    one message; ``max_requests``: interval requests per message and boot before giving
    up on it (a message the autopilot does not have). ``rates_hz`` overrides the autopilot
    module's rate for some messages, e.g. ``{"GLOBAL_POSITION_INT": 40.0}`` for a
    simulation run faster than real time (a dense track).
    """

    first_request_after_s: float = 1.5
    stale_periods: float = 4.0
    stale_min_s: float = 3.0
    retry_s: float = 2.0
    max_requests: int = 3
    home_request_every_s: float = 2.0
    command: CommandConfig = CommandConfig(ack_timeout_s=0.5, retries=1)
    rates_hz: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if min(self.first_request_after_s, self.stale_min_s, self.retry_s,
               self.home_request_every_s) < 0 or self.max_requests < 1:
            raise ValueError("StreamConfig times must be >= 0 and max_requests >= 1")
        for name, rate in self.rates_hz.items():
            if not (math.isfinite(rate) and rate > 0):
                raise ValueError(f"stream rate for {name} must be > 0 Hz, got {rate}")


@dataclass(frozen=True)
class StreamStatus:
    """One wanted message: when it last came, how often we asked, what the vehicle said."""

    message: str
    rate_hz: float
    last_received_s: float | None
    observed_hz: float | None  # the smoothed arrival rate while it flows
    requests: int
    data_stream_requests: int
    last_result: str | None  # "accepted", a MAV_RESULT name, or None before any request


class _Want:
    def __init__(self, request: StreamRequest) -> None:
        self.request = request
        self.message_id = message_id(request.message)
        self.last_received_s: float | None = None
        self.interval_s: float | None = None  # smoothed arrival interval while it flows
        self.samples = 0
        self.last_request_s: float | None = None
        self.requests = 0
        self.data_stream_requests = 0
        self.last_result: str | None = None

    def forget(self) -> None:
        self.last_received_s = None
        self.interval_s = None
        self.samples = 0
        self.last_request_s = None
        self.requests = 0
        self.last_result = None


class StreamKeeper:
    """Keeps one vehicle sending what a run needs. ``observe`` runs on the receiver
    thread, ``tick`` on the ground station's timer; requests go out on a worker."""

    def __init__(self, port: MessagePort, autopilot: Autopilot,
                 vehicle_type: Callable[[], int], config: StreamConfig | None = None,
                 has_home: Callable[[], bool] | None = None,
                 supports_data_streams: bool | None = None,
                 busy: Callable[[], bool] | None = None) -> None:
        self.port = port
        self.autopilot = autopilot
        self.config = config or StreamConfig()
        self._vehicle_type = vehicle_type
        self._has_home = has_home or (lambda: False)
        self._busy = busy or (lambda: False)
        self._sender = CommandSender(port, self.config.command)
        rates = self.config.rates_hz
        self._wants = {r.message: _Want(replace(r, rate_hz=rates[r.message])
                                        if r.message in rates else r)
                       for r in autopilot.telemetry_streams(vehicle_type())}
        self._data_streams = (any(w.request.data_stream is not None for w in self._wants_list())
                              if supports_data_streams is None else supports_data_streams)
        self._lock = threading.Lock()
        self._since_s = time.monotonic()
        self._worker: threading.Thread | None = None
        self._flowing = threading.Condition(self._lock)
        self.enabled = True

    # --- fed by the vehicle ---------------------------------------------------------

    def observe(self, msg: Message, now_s: float | None = None) -> None:
        """Note the arrival of one of the vehicle autopilot's messages."""
        want = self._wants.get(msg.get_type())
        if want is None:
            return
        now = time.monotonic() if now_s is None else now_s
        with self._lock:
            if want.last_received_s is not None:
                gap = now - want.last_received_s
                want.interval_s = gap if want.interval_s is None else \
                    0.9 * want.interval_s + 0.1 * gap
                want.samples += 1
            want.last_received_s = now
            self._flowing.notify_all()

    def stop(self) -> None:
        """Ask for nothing more (the station is closing); a running worker stops early."""
        self.enabled = False

    def restart(self, now_s: float | None = None) -> None:
        """Forget what arrived and what was asked: the vehicle rebooted, or its link came
        back. Everything it no longer sends is requested again after the grace time."""
        with self._lock:
            self._since_s = time.monotonic() if now_s is None else now_s
            for want in self._wants.values():
                want.forget()

    def tick(self, now_s: float | None = None) -> None:
        """Start a worker for the requests that are due (no-op while one runs)."""
        if not self.enabled or self._busy():
            return  # a mission transfer in progress goes first (a narrow link, a busy peer)
        now = time.monotonic() if now_s is None else now_s
        with self._lock:
            if self._worker is not None and self._worker.is_alive():
                return
            due = self._due(now)
            if not due:
                return
            for want in due:
                want.last_request_s = now
            self._worker = threading.Thread(target=self._request, args=(due,), daemon=True,
                                            name=f"streams {self.port.system_id}")
            self._worker.start()

    # --- reading ----------------------------------------------------------------------

    def status(self) -> dict[str, StreamStatus]:
        with self._lock:
            return {name: StreamStatus(name, w.request.rate_hz, w.last_received_s,
                                       _observed_hz(w),
                                       w.requests, w.data_stream_requests, w.last_result)
                    for name, w in self._wants.items()}

    def wait_until_flowing(self, timeout_s: float, messages: tuple[str, ...] | None = None
                           ) -> bool:
        """Block until each of ``messages`` (default: every wanted one but those only sent
        on request) has arrived since the last restart; False after ``timeout_s``."""
        names = messages or tuple(n for n, w in self._wants.items() if not w.request.on_request)
        deadline = time.monotonic() + timeout_s
        with self._flowing:
            while not all(self._wants[n].last_received_s is not None for n in names
                          if n in self._wants):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._flowing.wait(remaining)
        return True

    # --- internals --------------------------------------------------------------------

    def _wants_list(self) -> list[_Want]:
        return list(self._wants.values())

    def _rate_for(self, want: _Want) -> float:
        """The wanted rate, or the rate it flowed at before it stopped if that was faster
        (a stall must not slow a vehicle that streamed faster than we need)."""
        return max(want.request.rate_hz, min(_observed_hz(want) or 0.0, MAX_REQUEST_HZ))

    def _due(self, now: float) -> list[_Want]:
        cfg = self.config
        if now - self._since_s < cfg.first_request_after_s:
            return []
        due = []
        for want in self._wants.values():
            r = want.request
            if want.last_request_s is not None:
                wait = cfg.home_request_every_s if r.on_request else cfg.retry_s
                if now - want.last_request_s < wait:
                    continue
            if r.on_request:
                # Asked until it comes; given up only on a vehicle that never answers the
                # request or does not know it (TIMEOUT / UNSUPPORTED each time).
                if not self._has_home() and want.requests < cfg.max_requests:
                    due.append(want)
                continue
            if want.requests >= cfg.max_requests:
                continue
            if want.last_received_s is None:
                due.append(want)
                continue
            stale_s = max(cfg.stale_min_s, cfg.stale_periods / r.rate_hz if r.rate_hz > 0
                          else math.inf)
            if now - want.last_received_s > stale_s:
                due.append(want)
                continue
            # Flowing, but well below what we want (a stock ArduPlane streams its groups
            # at SRn_ rates of 1-4 Hz: GCS_MAVLink_Parameters.cpp): ask for our rate.
            # A burst at start-up only makes a stream look faster, so a few gaps suffice.
            slow_hz = _observed_hz(want, min_samples=_MIN_SLOW_SAMPLES)
            if slow_hz is not None and slow_hz < SLOW_FRACTION * r.rate_hz:
                due.append(want)
        return due

    def _request(self, due: list[_Want]) -> None:
        groups: dict[int, float] = {}
        for want in due:
            if not self.enabled:
                return  # the station closed
            r = want.request
            try:
                if r.on_request:
                    try:
                        self._sender.long(const("MAV_CMD_REQUEST_MESSAGE"),
                                          float(want.message_id))
                    except CommandError as exc:
                        if exc.result in (CommandResult.TIMEOUT, CommandResult.UNSUPPORTED):
                            with self._lock:
                                want.requests += 1
                        raise
                else:
                    with self._lock:
                        want.requests += 1
                        rate_hz = self._rate_for(want)
                    self._sender.long(const("MAV_CMD_SET_MESSAGE_INTERVAL"),
                                      float(want.message_id), 1e6 / rate_hz)
                with self._lock:
                    want.last_result = "accepted"
            except CommandError as exc:
                with self._lock:
                    want.last_result = exc.result.name
                if r.data_stream is not None and self._data_streams and not r.on_request:
                    groups[r.data_stream] = max(groups.get(r.data_stream, 0.0), r.rate_hz)
                    with self._lock:
                        want.data_stream_requests += 1
            except Exception:  # noqa: BLE001 - a request bug must not kill the vehicle
                _log.exception("stream request for %s failed", r.message)
        for stream_id, rate_hz in groups.items():
            # No acknowledgement in this protocol; the stale check asks again if needed.
            self.port.send("REQUEST_DATA_STREAM", target_system=self.port.system_id,
                           target_component=self.port.component_id, req_stream_id=stream_id,
                           req_message_rate=max(1, math.ceil(rate_hz)), start_stop=1)


def _observed_hz(want: _Want, min_samples: int | None = None) -> float | None:
    # The first gaps mix a burst at start-up with the stream; trust the mean after a few.
    if want.samples < (_MIN_SAMPLES if min_samples is None else min_samples) \
            or not want.interval_s:
        return None
    return 1.0 / want.interval_s


_MIN_SAMPLES = 20
_MIN_SLOW_SAMPLES = 3
#: A flowing message arriving at less than this fraction of the wanted rate is asked for.
SLOW_FRACTION = 0.5

__all__ = ["StreamConfig", "StreamKeeper", "StreamStatus"]
