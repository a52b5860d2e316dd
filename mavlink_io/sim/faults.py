"""Fault injection for one simulated vehicle, settable while it runs.

:class:`Faults` holds what the test asked for: link impairments per direction (loss,
latency, duplication, reordering, a bandwidth cap), an outage of N seconds, signing
required, a reboot (mission kept or lost), death (silent, or a failsafe report) and a
mission stall (``stall_after_item``).
:class:`ImpairedChannel` applies one direction's impairments to frames. Every random
decision comes from a generator seeded from the vehicle's seed, and each frame draws the
same three numbers whatever is enabled, so a run is reproducible frame by frame and
turning duplication on does not change which frames are lost.

Example:
    >>> faults = Faults(seed=7)
    >>> faults.loss_rate = 0.5           # both directions
    >>> faults.set(direction="out", latency_s=0.2)
    >>> faults.impairment("out").latency_s, faults.impairment("in").latency_s
    (0.2, 0.0)
    >>> def delivered(seed):
    ...     channel = ImpairedChannel(seed, "out")
    ...     half_lost = LinkImpairment(loss_rate=0.5)
    ...     return [len(channel.submit(0.0, half_lost, 40, n)) for n in range(12)]
    >>> delivered(7) == delivered(7)  # same seed, same frames lost
    True
    >>> sum(delivered(7)), sum(delivered(8))
    (8, 9)
"""

from __future__ import annotations

import heapq
import math
import random
import threading
from dataclasses import dataclass, field, replace
from typing import Any, Literal

from mavlink_io.types import MavlinkIoError

Direction = Literal["in", "out", "both"]

#: A 57600-baud serial radio moves about 5760 bytes per second (10 bits per byte).
RADIO_57600_BYTES_S = 5760.0


class FaultConfigError(MavlinkIoError, ValueError):
    """A fault setting out of range (names the setting and the accepted range)."""


@dataclass(frozen=True)
class LinkImpairment:
    """What one direction of the vehicle's link does to frames.

    ``reorder_rate`` holds a frame back by ``reorder_delay_s`` so later ones overtake
    it. ``bandwidth_bytes_s`` serialises frames at that rate (a radio); a frame that
    would wait in the radio's buffer longer than ``max_queue_s`` is dropped, as a full
    radio buffer drops.
    """

    loss_rate: float = 0.0
    latency_s: float = 0.0
    duplicate_rate: float = 0.0
    reorder_rate: float = 0.0
    reorder_delay_s: float = 0.03
    bandwidth_bytes_s: float | None = None
    max_queue_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("loss_rate", "duplicate_rate", "reorder_rate"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise FaultConfigError(f"{name} must be between 0 and 1, got {value}")
        for name in ("latency_s", "reorder_delay_s", "max_queue_s"):
            value = getattr(self, name)
            if not (value >= 0.0 and math.isfinite(value)):
                raise FaultConfigError(f"{name} must be a finite number >= 0 seconds, got {value}")
        bw = self.bandwidth_bytes_s
        if bw is not None and not (bw > 0 and math.isfinite(bw)):
            raise FaultConfigError(
                f"bandwidth_bytes_s must be > 0 bytes/s or None (no cap), got {bw}; "
                f"a 57600-baud radio is about {RADIO_57600_BYTES_S:.0f}"
            )

    @property
    def is_clear(self) -> bool:
        return self == LinkImpairment()


@dataclass(frozen=True)
class RebootRequest:
    keep_mission: bool
    down_s: float
    on_upload_seq: int | None  # reboot when this upload item arrives (None: at once)


@dataclass(frozen=True)
class DeathRequest:
    mode: Literal["silent", "failsafe"]
    on_mission_seq: int | None  # die when this mission item becomes current (None: at once)
    reason: str


@dataclass(frozen=True)
class SigningRequirement:
    secret_key: bytes
    allow_unsigned_ids: frozenset[int] = frozenset()


@dataclass
class _Requests:
    reboot: RebootRequest | None = None
    death: DeathRequest | None = None
    signing: SigningRequirement | None = None
    signing_version: int = 0
    stall_after_item: int | None = None
    outage_until_s: float = 0.0
    outage_pending_s: float | None = None  # asked for from outside the vehicle's clock
    impairments: dict[str, LinkImpairment] = field(
        default_factory=lambda: {"in": LinkImpairment(), "out": LinkImpairment()})


class Faults:
    """Per-vehicle faults. Thread-safe: tests set them while the vehicle runs.

    Link settings (``loss_rate``, ``latency_s``, ``duplicate_rate``, ``reorder_rate``,
    ``bandwidth_bytes_s``) set as attributes apply to both directions; :meth:`set`
    targets one. "in" is toward the vehicle, "out" is what it sends.
    """

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed
        self._lock = threading.Lock()
        self._r = _Requests()

    # --- link impairments -------------------------------------------------------------

    def set(self, direction: Direction = "both", **settings: Any) -> None:
        """Change impairments, e.g. ``set(direction="in", loss_rate=0.2, latency_s=0.05)``."""
        unknown = set(settings) - set(LinkImpairment.__dataclass_fields__)
        if unknown:
            raise FaultConfigError(
                f"unknown link fault {sorted(unknown)[0]!r}; use one of "
                f"{', '.join(LinkImpairment.__dataclass_fields__)}"
            )
        with self._lock:
            for d in _directions(direction):
                self._r.impairments[d] = replace(self._r.impairments[d], **settings)

    def impairment(self, direction: Literal["in", "out"]) -> LinkImpairment:
        _directions(direction)
        return self._r.impairments[direction]

    def clear(self) -> None:
        """Back to a perfect link (no outage, impairments cleared; death and signing stay)."""
        with self._lock:
            self._r.impairments = {"in": LinkImpairment(), "out": LinkImpairment()}
            self._r.outage_until_s = 0.0
            self._r.outage_pending_s = None

    loss_rate = property(lambda self: self._both("loss_rate"),
                         lambda self, v: self.set(loss_rate=v))
    latency_s = property(lambda self: self._both("latency_s"),
                         lambda self, v: self.set(latency_s=v))
    duplicate_rate = property(lambda self: self._both("duplicate_rate"),
                              lambda self, v: self.set(duplicate_rate=v))
    reorder_rate = property(lambda self: self._both("reorder_rate"),
                            lambda self, v: self.set(reorder_rate=v))
    bandwidth_bytes_s = property(lambda self: self._both("bandwidth_bytes_s"),
                                 lambda self, v: self.set(bandwidth_bytes_s=v))

    def _both(self, name: str) -> Any:
        values = {getattr(self._r.impairments[d], name) for d in ("in", "out")}
        return values.pop() if len(values) == 1 else None  # None: the directions differ

    # --- outage -----------------------------------------------------------------------

    def outage(self, duration_s: float) -> None:
        """Drop everything, both ways, for ``duration_s`` seconds from now (wall clock)."""
        if not (duration_s >= 0 and math.isfinite(duration_s)):
            raise FaultConfigError(f"outage duration must be >= 0 seconds, got {duration_s}")
        with self._lock:
            self._r.outage_pending_s = duration_s

    def in_outage(self, now_s: float) -> bool:
        with self._lock:
            if self._r.outage_pending_s is not None:
                self._r.outage_until_s = now_s + self._r.outage_pending_s
                self._r.outage_pending_s = None
            return now_s < self._r.outage_until_s

    # --- signing ----------------------------------------------------------------------

    def require_signing(self, secret_key: bytes | None,
                        allow_unsigned_ids: frozenset[int] = frozenset()) -> None:
        """Reject unsigned and wrongly signed frames (``None`` turns signing off again).
        The vehicle signs what it sends with the same key."""
        if secret_key is not None and len(secret_key) != 32:
            raise FaultConfigError(f"signing key must be 32 bytes, got {len(secret_key)}")
        with self._lock:
            self._r.signing = (None if secret_key is None
                               else SigningRequirement(bytes(secret_key), frozenset(allow_unsigned_ids)))
            self._r.signing_version += 1

    def signing(self) -> tuple[int, SigningRequirement | None]:
        """(version, requirement): the version changes on every :meth:`require_signing`."""
        with self._lock:
            return self._r.signing_version, self._r.signing

    # --- stall ------------------------------------------------------------------------

    @property
    def stall_after_item(self) -> int | None:
        """Once mission item N has been reached, the vehicle stops advancing: item N + 1
        becomes current (MISSION_CURRENT stays there) and is never reached; the vehicle
        flies straight on along its heading at its altitude, still in its mission mode,
        until a new mode (hold, RTL, ...) is commanded. As PX4 did past an out-and-back
        spur (issue 12). One-shot: it clears when it fires. ``None``: no stall."""
        with self._lock:
            return self._r.stall_after_item

    @stall_after_item.setter
    def stall_after_item(self, seq: int | None) -> None:
        if seq is not None and not (isinstance(seq, int) and seq >= 0):
            raise FaultConfigError(f"stall_after_item must be a mission item number >= 0 "
                                   f"or None, got {seq!r}")
        with self._lock:
            self._r.stall_after_item = seq

    def take_stall(self, current_seq: int) -> bool:
        """True (once) when item ``current_seq`` just became current and is the one to
        stall on."""
        with self._lock:
            seq = self._r.stall_after_item
            if seq is None or current_seq != seq + 1:
                return False
            self._r.stall_after_item = None
            return True

    # --- reboot and death -------------------------------------------------------------

    def reboot(self, keep_mission: bool = True, down_s: float = 1.0,
               on_upload_seq: int | None = None) -> None:
        """Reboot now, or when upload item ``on_upload_seq`` arrives (mid-upload).
        It is silent for ``down_s`` seconds, then comes back disarmed at home."""
        if not (down_s >= 0 and math.isfinite(down_s)):
            raise FaultConfigError(f"reboot down time must be >= 0 seconds, got {down_s}")
        with self._lock:
            self._r.reboot = RebootRequest(keep_mission, down_s, on_upload_seq)

    def kill(self, mode: Literal["silent", "failsafe"] = "silent",
             on_mission_seq: int | None = None, reason: str = "vehicle lost") -> None:
        """The vehicle dies: ``"silent"`` stops all output forever; ``"failsafe"`` reports a
        critical failsafe and lands where it is. Now, or when mission item
        ``on_mission_seq`` becomes current."""
        if mode not in ("silent", "failsafe"):
            raise FaultConfigError(f"death mode must be 'silent' or 'failsafe', got {mode!r}")
        with self._lock:
            self._r.death = DeathRequest(mode, on_mission_seq, reason)

    def take_reboot(self, upload_seq: int | None = None) -> RebootRequest | None:
        """The pending reboot if it is due now (``upload_seq``: an upload item just arrived)."""
        with self._lock:
            req = self._r.reboot
            if req is None:
                return None
            if req.on_upload_seq is not None and req.on_upload_seq != upload_seq:
                return None
            self._r.reboot = None
            return req

    def take_death(self, current_seq: int | None = None) -> DeathRequest | None:
        """The pending death if it is due (``current_seq``: a mission item just became current)."""
        with self._lock:
            req = self._r.death
            if req is None:
                return None
            if req.on_mission_seq is not None and req.on_mission_seq != current_seq:
                return None
            self._r.death = None
            return req


def _directions(direction: str) -> tuple[str, ...]:
    if direction == "both":
        return ("in", "out")
    if direction in ("in", "out"):
        return (direction,)
    raise FaultConfigError(f"direction must be 'in', 'out' or 'both', got {direction!r}")


class ImpairedChannel:
    """One direction of a vehicle's link: per frame, drop, duplicate, delay or reorder.

    ``submit`` returns what goes through at once; the rest waits in a time-ordered
    queue for ``due``. Times are the caller's monotonic seconds.
    """

    def __init__(self, seed: int, direction: str) -> None:
        # A string seed is hashed by SHA-512 in random.seed: stable across runs and
        # independent of PYTHONHASHSEED.
        self._rng = random.Random(f"fleet-bridge-sim:{seed}:{direction}")
        self._queue: list[tuple[float, int, Any]] = []
        self._counter = 0
        self._radio_free_at_s = 0.0
        self.dropped = 0
        self.duplicated = 0
        self.reordered = 0
        self.overflowed = 0

    def submit(self, now_s: float, imp: LinkImpairment, size_bytes: int, item: Any) -> list[Any]:
        lost, dup, reorder = self._rng.random(), self._rng.random(), self._rng.random()
        if lost < imp.loss_rate:
            self.dropped += 1
            return []
        copies = 1
        if dup < imp.duplicate_rate:
            copies = 2
            self.duplicated += 1
        now_out: list[Any] = []
        for copy in range(copies):
            release = now_s
            if imp.bandwidth_bytes_s is not None:
                start = max(now_s, self._radio_free_at_s)
                if start - now_s > imp.max_queue_s:
                    self.overflowed += 1
                    continue
                self._radio_free_at_s = start + size_bytes / imp.bandwidth_bytes_s
                release = self._radio_free_at_s
            release += imp.latency_s
            if copy == 0 and reorder < imp.reorder_rate:
                release += imp.reorder_delay_s
                self.reordered += 1
            if release <= now_s and not self._queue:
                now_out.append(item)
            else:
                self._counter += 1
                heapq.heappush(self._queue, (release, self._counter, item))
        return now_out

    def due(self, now_s: float) -> list[Any]:
        out: list[Any] = []
        while self._queue and self._queue[0][0] <= now_s:
            out.append(heapq.heappop(self._queue)[2])
        return out

    def next_due_s(self) -> float | None:
        return self._queue[0][0] if self._queue else None

    def clear(self) -> None:
        self._queue.clear()
        self._radio_free_at_s = 0.0
