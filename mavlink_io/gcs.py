"""The ground station: links, our heartbeat, vehicle discovery, lost and back.

A :class:`GroundStation` sends its heartbeat (1 Hz) on every link, makes a
:class:`~mavlink_io.vehicle.Vehicle` for each system whose autopilot heartbeat it hears
(several vehicles on one link are told apart by system id; one link per vehicle works
the same), and marks a vehicle *lost* after ``lost_after_s`` of silence and *back* when
it speaks again. Listeners get :class:`VehicleEvent` values.

Example:
    >>> with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2) as gcs:
    ...     gcs.links[0].local_port > 0, gcs.vehicles
    (True, {})
"""

from __future__ import annotations

import concurrent.futures
import logging
import threading
import time
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass

from mavlink_io.commands import CommandConfig
from mavlink_io.links import GCS_COMPONENT_ID, GCS_SYSTEM_ID, Link, open_link
from mavlink_io.mission_transfer import ProgressCallback, TransferConfig
from mavlink_io.router import Router
from mavlink_io.signing_setup import SigningProblem
from mavlink_io.streams import StreamConfig
from mavlink_io.types import MavlinkIoError, MissionError, MissionItem, MissionType
from mavlink_io.vehicle import UploadReport, Vehicle
from mavlink_io.wire import Message, SigningConfig

_log = logging.getLogger(__name__)

MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4


class VehicleNotFoundError(MavlinkIoError, LookupError):
    """No vehicle with that system id has been heard (yet)."""


class SigningProblemError(VehicleNotFoundError):
    """The vehicle is there but its frames are refused by our link's signing
    (``problem`` says whether it sends unsigned frames or signs with another key)."""

    def __init__(self, problem: SigningProblem) -> None:
        self.problem = problem
        super().__init__(problem.text)


@dataclass(frozen=True)
class VehicleEvent:
    """``kind`` is "discovered", "lost" or "back"."""

    kind: str
    vehicle: Vehicle
    time_s: float


class GroundStation:
    """Links, heartbeat, discovery and the vehicles found. Use as a context manager."""

    def __init__(
        self,
        connections: str | Link | Sequence[str | Link],
        *,
        system_id: int = GCS_SYSTEM_ID,
        component_id: int = GCS_COMPONENT_ID,
        signing: SigningConfig | None = None,
        heartbeat_period_s: float = 1.0,
        lost_after_s: float = 3.0,
        transfer_config: TransferConfig | None = None,
        command_config: CommandConfig | None = None,
        route_between_links: bool = False,
        relayed_components: Collection[int] | None = None,
        request_telemetry: bool = True,
        stream_config: StreamConfig | None = None,
    ) -> None:
        if not heartbeat_period_s > 0:
            raise ValueError(f"heartbeat_period_s must be > 0, got {heartbeat_period_s}")
        if not lost_after_s > 0:
            raise ValueError(f"lost_after_s must be > 0, got {lost_after_s}")
        self.system_id = system_id
        self.component_id = component_id
        self.heartbeat_period_s = heartbeat_period_s
        self.lost_after_s = lost_after_s
        self.transfer_config = transfer_config or TransferConfig()
        self.command_config = command_config or CommandConfig()
        #: Ask each vehicle for the streams a run needs (see :mod:`mavlink_io.streams`).
        self.request_telemetry = request_telemetry
        self.stream_config = stream_config
        self._signing = signing
        self._lock = threading.Lock()
        self._vehicles: dict[int, Vehicle] = {}
        self._listeners: tuple[Callable[[VehicleEvent], None], ...] = ()
        self._removers: list[Callable[[], None]] = []
        self._owned_links: list[Link] = []
        self.links: list[Link] = []
        self._stop = threading.Event()
        self._changed = threading.Condition(self._lock)
        items = [connections] if isinstance(connections, (str, Link)) else list(connections)
        if not items:
            raise ValueError("a ground station needs at least one connection string or link")
        try:
            for c in items:
                self.add_link(c)
        except Exception:
            self.close()
            raise
        self.router = Router(self.links, own_system_id=system_id,
                             relayed_components=relayed_components) \
            if route_between_links else None
        self._thread = threading.Thread(target=self._tick_loop, daemon=True,
                                        name=f"gcs {system_id} heartbeat")
        self._thread.start()

    # --- links ------------------------------------------------------------------------

    def add_link(self, connection: str | Link) -> Link:
        """Open (or adopt) another link; the station closes links it opened itself."""
        if isinstance(connection, Link):
            link = connection
        else:
            link = open_link(connection, system_id=self.system_id,
                             component_id=self.component_id, signing=self._signing)
            self._owned_links.append(link)
        self.links.append(link)
        self._removers.append(link.add_listener(self._on_message))
        router = getattr(self, "router", None)  # None before __init__ has made it
        if router is not None:
            router.add_link(link)
        return link

    # --- vehicles ---------------------------------------------------------------------

    @property
    def vehicles(self) -> dict[int, Vehicle]:
        """The vehicles heard so far, by system id (lost ones included)."""
        with self._lock:
            return dict(self._vehicles)

    def vehicle(self, system_id: int) -> Vehicle:
        with self._lock:
            v = self._vehicles.get(system_id)
        if v is None:
            raise VehicleNotFoundError(f"no vehicle with system id {system_id} has been heard; "
                                       f"known: {sorted(self.vehicles) or 'none'}")
        return v

    def wait_for_vehicle(self, system_id: int | None = None, timeout_s: float = 10.0) -> Vehicle:
        """The vehicle with ``system_id`` (or the first one), waiting up to ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        with self._changed:
            while True:
                if system_id is None and self._vehicles:
                    return next(iter(self._vehicles.values()))
                if system_id is not None and system_id in self._vehicles:
                    return self._vehicles[system_id]
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    problem = self._signing_problem_unlocked(system_id)
                    if problem is not None:
                        raise SigningProblemError(problem)
                    which = "any vehicle" if system_id is None else f"vehicle {system_id}"
                    raise VehicleNotFoundError(
                        f"no heartbeat from {which} within {timeout_s:g} s on "
                        f"{', '.join(link.name for link in self.links)}; check the connection "
                        "string and that the vehicle sends to this address")
                self._changed.wait(remaining)

    def signing_problem(self, system_id: int | None = None) -> SigningProblem | None:
        """A vehicle (``system_id``, or any not yet heard) whose frames our signed links
        refuse, the one with the most refused frames; None if there is none. For a
        ``fleet run`` that heard no heartbeat: report this instead of "no heartbeat"."""
        with self._lock:
            return self._signing_problem_unlocked(system_id)

    def wait_for_vehicles(self, count: int, timeout_s: float = 10.0) -> list[Vehicle]:
        """At least ``count`` vehicles (sorted by system id), waiting up to ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        with self._changed:
            while len(self._vehicles) < count:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    problem = self._signing_problem_unlocked(None)
                    if problem is not None:
                        raise SigningProblemError(problem)
                    raise VehicleNotFoundError(f"heard {len(self._vehicles)} of {count} vehicles "
                                               f"within {timeout_s:g} s")
                self._changed.wait(remaining)
            return [self._vehicles[k] for k in sorted(self._vehicles)]

    def add_listener(self, listener: Callable[[VehicleEvent], None]) -> Callable[[], None]:
        """Call ``listener(event)`` on discovered / lost / back; returns a remover."""
        with self._lock:
            self._listeners = (*self._listeners, listener)

        def remove() -> None:
            with self._lock:
                self._listeners = tuple(x for x in self._listeners if x is not listener)

        return remove

    def upload_missions(
        self,
        plans: Mapping[int, Sequence[MissionItem]],
        *,
        verify: bool = True,
        attempts: int = 1,
        progress: Callable[[int], ProgressCallback] | None = None,
        mission_type: MissionType = MissionType.MISSION,
    ) -> dict[int, UploadReport | MissionError]:
        """Upload to several vehicles at once, one thread each, so a slow link holds up
        only its own vehicle. ``progress(system_id)`` may return a callback per vehicle;
        ``mission_type`` names the list (mission, fence or rally). Returns each vehicle's
        report, or the MissionError it ended with."""
        vehicles = {sysid: self.vehicle(sysid) for sysid in plans}

        def one(sysid: int) -> UploadReport:
            cb = progress(sysid) if progress else None
            return vehicles[sysid].list_of(mission_type).upload(
                plans[sysid], verify=verify, progress=cb, attempts=attempts)

        results: dict[int, UploadReport | MissionError] = {}
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, len(plans)),
                                                   thread_name_prefix="upload") as pool:
            futures = {pool.submit(one, s): s for s in plans}
            for fut in concurrent.futures.as_completed(futures):
                sysid = futures[fut]
                try:
                    results[sysid] = fut.result()
                except MissionError as exc:
                    results[sysid] = exc
        return results

    # --- lifecycle --------------------------------------------------------------------

    def close(self) -> None:
        """Stop the heartbeat and close the links this station opened. Idempotent."""
        self._stop.set()
        for v in self.vehicles.values():
            v.streams.stop()
        thread = getattr(self, "_thread", None)
        if thread is not None and thread.is_alive():
            thread.join(timeout=5.0)
        router = getattr(self, "router", None)  # None when __init__ failed first
        if router is not None:
            router.close()
        for remove in self._removers:
            remove()
        self._removers.clear()
        for link in self._owned_links:
            link.close()
        self._owned_links.clear()

    def __enter__(self) -> GroundStation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- internals --------------------------------------------------------------------

    def _signing_problem_unlocked(self, system_id: int | None) -> SigningProblem | None:
        # Called with self._lock held (wait_for_vehicle's condition): read the vehicles
        # without taking it again.
        worst: SigningProblem | None = None
        for link in self.links:
            for sysid, (unsigned, bad) in link.signing_rejects_by_system().items():
                if system_id is not None and sysid != system_id:
                    continue
                if system_id is None and sysid in self._vehicles:
                    continue
                p = SigningProblem(sysid, link.name, unsigned, bad)
                if worst is None or unsigned + bad > worst.unsigned_frames + \
                        worst.badly_signed_frames:
                    worst = p
        return worst

    def _emit(self, kind: str, vehicle: Vehicle) -> None:
        event = VehicleEvent(kind, vehicle, time.monotonic())
        for listener in self._listeners:
            try:
                listener(event)
            except Exception:  # noqa: BLE001 - a listener's bug must not stop discovery
                _log.exception("vehicle event listener failed on %s", kind)

    def _on_message(self, msg: Message, link: Link) -> None:
        sysid = msg.get_srcSystem()
        if sysid == self.system_id and msg.get_srcComponent() == self.component_id:
            return  # our own frames echoed back by a router or a broadcast medium
        vehicle = self._vehicles.get(sysid)
        if vehicle is None:
            if msg.get_type() != "HEARTBEAT" or msg.type == MAV_TYPE_GCS or \
                    msg.autopilot == MAV_AUTOPILOT_INVALID:
                return  # only an autopilot's heartbeat makes a vehicle
            vehicle = Vehicle(system_id=sysid, component_id=msg.get_srcComponent(), link=link,
                              mav_autopilot=msg.autopilot, vehicle_type=msg.type,
                              transfer_config=self.transfer_config,
                              command_config=self.command_config,
                              stream_config=self.stream_config)
            vehicle.streams.enabled = self.request_telemetry
            with self._changed:
                self._vehicles[sysid] = vehicle
                self._changed.notify_all()
            vehicle.handle(msg, link)
            self._emit("discovered", vehicle)
            return
        vehicle.handle(msg, link)
        if vehicle.lost and msg.get_type() == "HEARTBEAT" and \
                msg.get_srcComponent() == vehicle.component_id:
            with self._lock:  # lost/back flips are serialised with the tick thread's check
                back = vehicle.lost
                vehicle.lost = False
            if back:
                vehicle.streams.restart()  # what it streamed before may have stopped
                self._emit("back", vehicle)

    def _heartbeat(self) -> None:
        for link in self.links:
            if not link.closed:
                link.send(link.codec.build("HEARTBEAT", type=MAV_TYPE_GCS,
                                           autopilot=MAV_AUTOPILOT_INVALID, base_mode=0,
                                           custom_mode=0, system_status=MAV_STATE_ACTIVE,
                                           mavlink_version=3))

    def _tick_loop(self) -> None:
        next_heartbeat = time.monotonic()
        tick_s = min(0.1, self.lost_after_s / 4, self.heartbeat_period_s)
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_heartbeat:
                self._heartbeat()
                next_heartbeat = now + self.heartbeat_period_s
            for v in self.vehicles.values():
                with self._lock:
                    seen = v.telemetry.last_heartbeat_s
                    went = not v.lost and seen is not None and \
                        time.monotonic() - seen > self.lost_after_s
                    if went:
                        v.lost = True
                if went:
                    self._emit("lost", v)
                elif not v.lost:
                    v.streams.tick()
            self._stop.wait(tick_s)
