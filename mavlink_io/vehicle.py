"""One object per vehicle, with capability objects: ``vehicle.mission``, ``vehicle.fence``,
``vehicle.rally`` (mission lists), ``vehicle.telemetry`` and ``vehicle.action``.

Vehicles are made by :class:`~mavlink_io.gcs.GroundStation` when their heartbeat is
first heard; the station's receiver threads feed them, and their blocking calls (each
with a timeout) may run on any thread, one thread per vehicle for concurrent uploads.

Example (``gcs`` a running GroundStation)::

    v = gcs.wait_for_vehicle(system_id=1, timeout_s=10)
    v.wait_ready(timeout_s=120)  # heartbeat, 3D fix, real position, healthy EKF, home
    report = v.mission.upload(items, progress=lambda p: print(p.items_done, p.items_total))
    assert report.verified  # against what this autopilot stores of each item
    v.fence.upload(fence_items(inclusion=[boundary], exclusion=no_fly_zones))
    v.action.start_survey(timeout_s=60)  # this autopilot's mode / arm / mission start
    print(v.telemetry.position, v.telemetry.battery, v.telemetry.link_health)

The station asks each vehicle for the telemetry a run needs (``v.streams``), and
``v.signing.provision(key)`` / ``v.signing.clear()`` set its MAVLink 2 signing key.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from mavlink_io.autopilots import Autopilot, autopilot_for
from mavlink_io.boot_watch import BootWatch
from mavlink_io.commands import Action, CommandConfig, CommandSender
from mavlink_io.links import Link
from mavlink_io.mission_items import fence_items, readback_difference
from mavlink_io.mission_transfer import (
    ProgressCallback,
    TransferConfig,
    TransferProgress,
    TransferStats,
    clear_items,
    download_items,
    upload_items,
)
from mavlink_io.ports import MessageFilter, RttEstimator, Subscription, SubscriptionTable
from mavlink_io.readiness import Readiness, VehicleNotReadyError, not_ready_error, readiness_of
from mavlink_io.signing_setup import VehicleSigning
from mavlink_io.streams import StreamConfig, StreamKeeper
from mavlink_io.telemetry import MissionProgress, Position, Telemetry, TelemetryValue
from mavlink_io.types import MissionError, MissionItem, MissionResult, MissionType
from mavlink_io.wire import Message


@dataclass(frozen=True)
class UploadReport:
    """A finished upload: ``verified`` only if the list read back matched item by item."""

    system_id: int
    mission_type: MissionType
    items: int
    verified: bool
    upload_s: float
    verify_s: float
    upload: TransferStats
    attempts: int = 1

    @property
    def total_s(self) -> float:
        return self.upload_s + self.verify_s


class MissionList:
    """One of a vehicle's lists (mission, fence or rally): upload, download, clear.

    One transfer at a time per vehicle (autopilots serve one); other vehicles' transfers
    run in parallel on their own threads.
    """

    def __init__(self, vehicle: Vehicle, mission_type: MissionType) -> None:
        self._vehicle = vehicle
        self.mission_type = mission_type
        self._cancel: threading.Event | None = None

    def upload(self, items: Sequence[MissionItem], *, verify: bool = True,
               progress: ProgressCallback | None = None, home: MissionItem | None = None,
               config: TransferConfig | None = None, attempts: int = 1) -> UploadReport:
        """Upload ``items`` (numbered from 0; ArduPilot's home slot is added for you) and,
        with ``verify``, read them back and compare. ``attempts`` > 1 retries the whole
        transfer after a timeout, a read-back mismatch or a vehicle reboot. Raises
        :class:`MissionError`."""
        v = self._vehicle
        cfg = config or v.transfer_config
        last_error: MissionError | None = None
        for attempt in range(1, max(1, attempts) + 1):
            cancel = threading.Event()
            with v._transfer_lock:
                self._cancel = cancel
                try:
                    stats = upload_items(v, items, self.mission_type, v.autopilot, config=cfg,
                                         progress=progress, cancel=cancel, home=home, rtt=v.rtt,
                                         boot=v.boot)
                    verify_s = 0.0
                    if verify or stats.ack_missing:
                        t0 = time.monotonic()
                        back, _home, _ = download_items(
                            v, self.mission_type, v.autopilot, config=cfg, cancel=cancel,
                            rtt=v.rtt, progress=progress, phase="verify", boot=v.boot)
                        verify_s = time.monotonic() - t0
                        diff = readback_difference(
                            _renumbered(items, self.mission_type), back,
                            lambda it: v.autopilot.stored_form(it, v.vehicle_type))
                        if diff is not None:
                            kind = self.mission_type.name.lower()
                            raise MissionError(MissionResult.VERIFY_MISMATCH,
                                               f"vehicle {v.system_id} {kind} read-back: {diff}")
                    return UploadReport(v.system_id, self.mission_type, len(items),
                                        verify or stats.ack_missing, stats.duration_s,
                                        verify_s, stats, attempt)
                except MissionError as exc:
                    last_error = exc
                    if exc.result not in _RETRYABLE:
                        raise
                finally:
                    self._cancel = None
        assert last_error is not None
        raise last_error

    def download(self, *, progress: ProgressCallback | None = None,
                 config: TransferConfig | None = None) -> list[MissionItem]:
        """The vehicle's list (user items from 0; ArduPilot's home slot removed)."""
        v = self._vehicle
        cancel = threading.Event()
        with v._transfer_lock:
            self._cancel = cancel
            try:
                items, home, _ = download_items(v, self.mission_type, v.autopilot,
                                                config=config or v.transfer_config,
                                                progress=progress, cancel=cancel, rtt=v.rtt,
                                                boot=v.boot)
            finally:
                self._cancel = None
        if home is not None:
            v.home_item = home
        return items

    def clear(self, *, config: TransferConfig | None = None) -> None:
        v = self._vehicle
        with v._transfer_lock:
            clear_items(v, self.mission_type, config=config or v.transfer_config)

    def cancel(self) -> None:
        """Cancel the transfer in progress (it raises OPERATION_CANCELLED). No-op if none."""
        cancel = self._cancel
        if cancel is not None:
            cancel.set()


# What another attempt may cure: a lossy link, a read-back spoiled by it, a restart, and
# MAV_MISSION_ERROR, which ArduPilot also answers to a copy of the last item that a lossy
# link delivered after the upload ended (GCS_Common.cpp: any item outside an upload).
_RETRYABLE = frozenset({MissionResult.TIMEOUT, MissionResult.VERIFY_MISMATCH,
                        MissionResult.VEHICLE_REBOOTED, MissionResult.ERROR})


def _renumbered(items: Sequence[MissionItem], mission_type: MissionType) -> list[MissionItem]:
    from dataclasses import replace

    return [it if it.seq == i else replace(it, seq=i) for i, it in enumerate(items)]


class Vehicle:
    """A vehicle (its autopilot component) as the ground station sees it."""

    def __init__(self, *, system_id: int, component_id: int, link: Link, mav_autopilot: int,
                 vehicle_type: int, transfer_config: TransferConfig | None = None,
                 command_config: CommandConfig | None = None,
                 stream_config: StreamConfig | None = None) -> None:
        self.system_id = system_id
        self.component_id = component_id
        self.link = link
        self.mav_autopilot = mav_autopilot
        self.vehicle_type = vehicle_type
        self.autopilot: Autopilot = autopilot_for(mav_autopilot)
        self.transfer_config = transfer_config or TransferConfig()
        self.rtt = RttEstimator(self.transfer_config.count_timeout_s,
                                self.transfer_config.min_retry_s,
                                self.transfer_config.item_timeout_s)
        self.lost = False
        self.boot = BootWatch()  # reboots seen in time_boot_ms; transfers fail on one
        self.components: set[int] = {component_id}
        self.home_item: MissionItem | None = None
        self._subs = SubscriptionTable()
        self._transfer_lock = threading.Lock()
        self.telemetry = Telemetry(self.autopilot,
                                   rejected_frames=lambda: self.link.stats.rejected_frames)
        self.mission = MissionList(self, MissionType.MISSION)
        self.fence = MissionList(self, MissionType.FENCE)
        self.rally = MissionList(self, MissionType.RALLY)
        self.commands = CommandSender(self, command_config)
        self.action = Action(self.commands, self.autopilot, lambda: self.vehicle_type,
                             self._home_amsl_m, self._wait_mission_current,
                             status_texts=self.telemetry.recent_status_texts)
        #: Asks for the telemetry a run needs, and again after a reboot or a lost link.
        self.streams = StreamKeeper(self, self.autopilot, lambda: self.vehicle_type,
                                    stream_config,
                                    has_home=lambda: self.telemetry.home is not None,
                                    busy=self._transfer_lock.locked)
        self.boot.on_reboot(self._rebooted)
        #: Provision or clear the vehicle's MAVLink 2 signing key over SETUP_SIGNING.
        self.signing = VehicleSigning(self)

    def list_of(self, mission_type: MissionType) -> MissionList:
        """The capability object of one list: :attr:`mission`, :attr:`fence` or
        :attr:`rally`."""
        return {MissionType.MISSION: self.mission, MissionType.FENCE: self.fence,
                MissionType.RALLY: self.rally}[mission_type]

    # --- MessagePort ----------------------------------------------------------------

    @property
    def own_system_id(self) -> int:
        """Our (the ground station's) system id on this vehicle's link."""
        return self.link.codec.system_id

    def send(self, name: str, **fields: Any) -> bool:
        """Build and send a message to this vehicle over its current link."""
        link = self.link
        return link.send(link.codec.build(name, **fields), target_system=self.system_id)

    def subscribe(self, *types: str, accept: MessageFilter | None = None,
                  handler: Callable[[Message], None] | None = None) -> Subscription:
        """A queue of this vehicle's messages of ``types`` (optionally filtered), or with
        ``handler`` a callback on the receiver thread."""
        return self._subs.subscribe(*types, accept=accept, handler=handler)

    # --- fed by the ground station -----------------------------------------------------

    def handle(self, msg: Message, link: Link) -> None:
        """Take in one message from this vehicle (any of its components)."""
        if msg.get_srcComponent() == self.component_id:
            if msg.get_type() == "HEARTBEAT":
                self.link = link  # answer on the link it was last heard on
                self.vehicle_type = msg.type
            self.telemetry.update(msg)
            self.streams.observe(msg)
            self.boot.observe(msg)
        else:
            self.components.add(msg.get_srcComponent())
        self._subs.dispatch(msg)

    # --- readiness ------------------------------------------------------------------

    def readiness(self) -> Readiness:
        """What this vehicle reports now about being ready to survey (see
        :class:`~mavlink_io.readiness.Readiness`)."""
        return readiness_of(self.telemetry, self.system_id,
                            estimator_message=self.autopilot.estimator_message)

    def wait_ready(self, timeout_s: float) -> Readiness:
        """Block until :meth:`readiness` is ready, or raise after ``timeout_s``:
        NoHeartbeatError, NoPositionError, or VehicleNotReadyError naming the first
        problem (all VehicleNotReadyError)."""
        deadline = time.monotonic() + timeout_s
        while True:
            r = self.readiness()
            if r.ready:
                return r
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise not_ready_error(r, timeout_s)
            # Woken by any telemetry update; the heartbeat age also moves with time alone.
            self.telemetry.wait_for(lambda _t: self.readiness().ready, min(remaining, 0.5))

    # --- helpers ----------------------------------------------------------------------

    def _rebooted(self) -> None:
        # A new boot has no home yet, and ArduPilot forgets every requested rate.
        self.telemetry.forget_home()
        self.streams.restart()

    def _home_amsl_m(self) -> float | None:
        home = self.telemetry.home
        return None if home is None else home.altitude_amsl_m

    def _wait_mission_current(self, index: int, timeout_s: float) -> bool:
        return self.telemetry.wait_for(
            lambda t: t.mission_progress is not None and t.mission_progress.current_index == index
            and t.mission_progress.received_s > time.monotonic() - timeout_s, timeout_s)

    def __repr__(self) -> str:
        state = "lost" if self.lost else "connected"
        return (f"<Vehicle {self.system_id}/{self.component_id} {self.autopilot.name} "
                f"type {self.vehicle_type} on {self.link.name} {state}>")


# What a caller of a vehicle meets, whichever module of this package defines it.
__all__ = ["MissionList", "MissionProgress", "Position", "StreamConfig", "TelemetryValue", "TransferProgress",
           "UploadReport", "Vehicle", "VehicleNotReadyError", "fence_items"]
