"""The one place that touches pymavlink: MAVLink 2 frame encoding and decoding.

Everything else in :mod:`mavlink_io` works with :class:`MavCodec` (bytes in,
messages out, and back) and with the message objects it returns (``msg.get_type()``,
fields as attributes). No other module imports pymavlink.

Why not ``pymavlink.mavutil``: it chooses the protocol version and dialect in module
globals at import time, opens its own sockets and switches MAVLink 1 -> 2 on the fly,
silently dropping a signing setup when it does. We use the generated MAVLink 2 dialect
directly, over sockets we own.

Example:
    >>> gcs = MavCodec(system_id=255, component_id=190)
    >>> vehicle = MavCodec(system_id=1, component_id=1)
    >>> frame = gcs.encode(gcs.build("HEARTBEAT", type=6, autopilot=8, base_mode=0,
    ...                               custom_mode=0, system_status=0, mavlink_version=3))
    >>> [m.get_type() for m in vehicle.decode(frame)]
    ['HEARTBEAT']
"""

from __future__ import annotations

import hashlib
import os
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, TypeAlias

# pymavlink reads MAVLINK20 when (and only when) mavutil is first imported; anything in
# this process that later uses mavutil (mavwp in tests, say) must speak MAVLink 2 too.
os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as _dialect  # noqa: E402

# An alias (pymavlink has no stubs, so to mypy it is Any): annotations may name it.
Message: TypeAlias = _dialect.MAVLink_message
"""A decoded MAVLink message (``get_type()``, ``get_srcSystem()``, fields as attributes)."""

MAVLINK_SIGNATURE_BLOCK_LEN = _dialect.MAVLINK_SIGNATURE_BLOCK_LEN
_MIN_V2_FRAME = 12  # header 10 + CRC 2, before payload and signature

# 10 µs ticks between the Unix epoch and the MAVLink signing epoch (2015-01-01 00:00 UTC).
_SIGNING_EPOCH_UNIX_S = 1420070400


def signing_timestamp_now() -> int:
    """The current MAVLink signing timestamp: 10 µs units since 2015-01-01 UTC."""
    return int((time.time() - _SIGNING_EPOCH_UNIX_S) * 100_000)


def const(name: str) -> int:
    """A MAVLink enum value by its name, e.g. ``const("MAV_CMD_NAV_WAYPOINT") == 16``."""
    try:
        value = getattr(_dialect, name)
    except AttributeError:
        raise ValueError(f"unknown MAVLink constant {name!r}") from None
    if not isinstance(value, int):
        raise ValueError(f"{name!r} is not a MAVLink enum value")
    return value


def message_id(name: str) -> int:
    """The numeric id of a message by its name, e.g. ``message_id("TUNNEL") == 385``."""
    try:
        return getattr(_dialect, f"MAVLINK_MSG_ID_{name.upper()}")
    except AttributeError:
        raise ValueError(f"unknown MAVLink message {name!r}") from None


def mode_mapping_ardupilot(vehicle_type: int) -> dict[str, int]:
    """ArduPilot's flight-mode names to custom_mode numbers for a MAV_TYPE."""
    from pymavlink import mavutil  # local: only ArduPilot's mode tables need it

    mapping = mavutil.mode_mapping_bynumber(vehicle_type) or {}
    return {name: number for number, name in mapping.items()}


@dataclass
class SigningConfig:
    """MAVLink 2 signing for one link.

    ``secret_key`` is the 32-byte shared key; ``allow_unsigned_ids`` names message ids
    accepted without a valid signature (RADIO_STATUS from a SiK radio, typically).
    """

    secret_key: bytes
    link_id: int = 0
    sign_outgoing: bool = True
    allow_unsigned_ids: frozenset[int] = field(default_factory=frozenset)

    def __post_init__(self) -> None:
        if len(self.secret_key) != 32:
            raise ValueError(
                f"signing key must be 32 bytes, got {len(self.secret_key)}: "
                "use a key file holding 32 raw bytes or 64 hex digits"
            )
        if not 0 <= self.link_id <= 255:
            raise ValueError(f"signing link id must be 0..255, got {self.link_id}")


@dataclass
class CodecStats:
    """What a codec has seen: frames decoded, and frames rejected and why."""

    frames_in: int = 0
    frames_out: int = 0
    bytes_in: int = 0
    bytes_out: int = 0
    bad_frames: int = 0  # CRC, length or prefix errors: line noise or garbage
    unknown_frames: int = 0  # ids outside the dialect: their CRC cannot be checked
    unsigned_rejected: int = 0
    bad_signature_rejected: int = 0
    replay_rejected: int = 0


class _GuardedMAVLink(_dialect.MAVLink):
    """pymavlink's MAVLink with the signature checked *before* the stream timestamp moves.

    pymavlink stores a frame's timestamp before it compares the signature, so one forged
    frame carrying a timestamp far in the future makes every genuine frame after it look
    like a replay: the real sender is locked out. Here the timestamp only advances for
    frames whose signature is valid.
    """

    def __init__(self, stats: CodecStats, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._stats = stats
        self._signature_failed = False

    def pop_signature_failed(self) -> bool:
        failed, self._signature_failed = self._signature_failed, False
        return failed

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:  # noqa: N803
        assert self.signing.secret_key is not None
        digest = hashlib.sha256(self.signing.secret_key + bytes(msgbuf[:-6])).digest()[:6]
        if digest != bytes(msgbuf[-6:]):
            self._stats.bad_signature_rejected += 1
            self._signature_failed = True
            return False
        tlow, thigh = self.mav_sign_unpacker.unpack(msgbuf[-12:-6])
        timestamp = tlow + (thigh << 32)
        link_id = msgbuf[-13]
        stream_key = (link_id, srcSystem, srcComponent)
        last = self.signing.stream_timestamps.get(stream_key)
        if last is not None:
            if timestamp <= last:
                self._stats.replay_rejected += 1
                self._signature_failed = True
                return False
        elif timestamp + 6_000_000 < self.signing.timestamp:
            # A new stream more than a minute behind our clock: a replay of old traffic.
            self._stats.replay_rejected += 1
            self._signature_failed = True
            return False
        self.signing.stream_timestamps[stream_key] = timestamp
        self.signing.timestamp = max(self.signing.timestamp, timestamp)
        return True


class MavCodec:
    """MAVLink 2 encoder/decoder for one local identity (system id, component id).

    ``decode`` never raises on bad input: garbage, truncated frames, CRC errors and
    rejected signatures are counted in :attr:`stats` and dropped.
    """

    def __init__(
        self,
        system_id: int,
        component_id: int,
        signing: SigningConfig | None = None,
    ) -> None:
        if not 1 <= system_id <= 255:
            raise ValueError(f"system id must be 1..255, got {system_id}")
        if not 0 <= component_id <= 255:
            raise ValueError(f"component id must be 0..255, got {component_id}")
        self.stats = CodecStats()
        #: Frames refused by signing, per sender system id: ``[unsigned, badly signed]``
        #: (a replay counts as badly signed). Tells "this vehicle does not sign" apart
        #: from "this vehicle is not there".
        self.signing_rejects_by_system: dict[int, list[int]] = {}
        self._mav = _GuardedMAVLink(self.stats, None, srcSystem=system_id, srcComponent=component_id)
        self._mav.robust_parsing = True
        self.signing: SigningConfig | None = None
        if signing is not None:
            self.set_signing(signing)

    @property
    def system_id(self) -> int:
        return self._mav.srcSystem

    @property
    def component_id(self) -> int:
        return self._mav.srcComponent

    def set_signing(self, signing: SigningConfig | None) -> None:
        """Turn signing on (or off with ``None``) for both directions."""
        sig = self._mav.signing
        self.signing = signing
        if signing is None:
            sig.secret_key = None
            sig.sign_outgoing = False
            sig.allow_unsigned_callback = None
            return
        sig.secret_key = signing.secret_key
        sig.link_id = signing.link_id
        sig.sign_outgoing = signing.sign_outgoing
        sig.timestamp = max(sig.timestamp, signing_timestamp_now())
        allowed = signing.allow_unsigned_ids
        stats = self.stats

        def allow_unsigned(mav: Any, msg_id: int) -> bool:
            if msg_id in allowed:
                return True
            # pymavlink also asks here after a failed signature; that was counted already.
            if not mav.pop_signature_failed():
                stats.unsigned_rejected += 1
            return False

        sig.allow_unsigned_callback = allow_unsigned

    def build(self, name: str, **fields: Any) -> Message:
        """A message by its MAVLink name and fields, e.g. ``build("PING", ...)``."""
        cls = getattr(_dialect, f"MAVLink_{name.lower()}_message", None)
        if cls is None:
            raise ValueError(f"unknown MAVLink message {name!r}")
        try:
            return cls(**fields)
        except TypeError as exc:
            raise ValueError(f"bad fields for {name}: {exc}") from None

    def encode(self, msg: Message) -> bytes:
        """The wire bytes of ``msg`` from this identity (advances the sequence number)."""
        if self.signing is not None and self.signing.sign_outgoing:
            # Keep our clock ahead of wall time so a restarted peer never sees us replay.
            self._mav.signing.timestamp = max(self._mav.signing.timestamp, signing_timestamp_now())
        buf = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) % 256
        self.stats.frames_out += 1
        self.stats.bytes_out += len(buf)
        return buf

    def decode(self, data: bytes | bytearray) -> list[Message]:
        """The messages completed by ``data`` (partial frames wait for more bytes).

        A frame that fails its CRC (or whose id the dialect does not know, so its CRC
        cannot be checked) is most often a false start inside garbage; pymavlink would
        skip its whole claimed length and lose the good frames inside it, so the bytes
        after its start marker get a second look.
        """
        self.stats.bytes_in += len(data)
        mav = self._mav
        good: list[Message] = []
        chunk: bytes | bytearray = data
        while True:
            try:
                m = mav.parse_char(chunk)
            except Exception:  # noqa: BLE001 - a garbage frame must never escape the parser
                self.stats.bad_frames += 1
                self._reset_parser()
                break
            chunk = b""
            if m is None:
                break
            mtype = m.get_type()
            if mtype == "BAD_DATA" or mtype.startswith("UNKNOWN_"):
                reason = str(getattr(m, "reason", ""))
                if "signature" in reason.lower():
                    self._note_signing_reject(bytes(m.data))
                    continue  # a well-formed frame refused by signing: counted there
                if mtype == "BAD_DATA":
                    self.stats.bad_frames += 1
                else:
                    self.stats.unknown_frames += 1
                if reason != "Bad prefix" and len(m.data) > 1:
                    rest = mav.buf[mav.buf_index :]
                    mav.buf = bytearray(m.data[1:]) + rest
                    mav.buf_index = 0
                    mav.expected_length = _dialect.HEADER_LEN_V1 + 2
                continue
            good.append(m)
        self.stats.frames_in += len(good)
        return good

    def decode_datagram(self, data: bytes | bytearray) -> list[Message]:
        """Decode one UDP datagram: frames never span datagrams, so a partial (or garbage)
        frame left over from the previous datagram is dropped first instead of swallowing
        the good frames that follow."""
        single = self._decode_single_frame(data)
        if single is not None:
            return single
        self._reset_parser()
        out = self.decode(data)
        self._reset_parser()
        return out

    def _decode_single_frame(self, data: bytes | bytearray) -> list[Message] | None:
        """The fast path for the usual datagram: exactly one whole MAVLink 2 frame.

        pymavlink's byte-stream parser costs about as much as the decode itself; a
        datagram holding one frame of the length its header announces skips it (the
        same CRC, signature and replay checks run in ``decode``). ``None``: not such a
        datagram, use the stream parser.
        """
        if len(data) < _MIN_V2_FRAME or data[0] != 0xFD:
            return None
        incompat = data[2]
        if incompat & ~_dialect.MAVLINK_IFLAG_SIGNED:
            return None  # unknown incompatibility flags: let the parser reject it
        signature = MAVLINK_SIGNATURE_BLOCK_LEN if incompat & _dialect.MAVLINK_IFLAG_SIGNED else 0
        if len(data) != _MIN_V2_FRAME + data[1] + signature:
            return None
        self.stats.bytes_in += len(data)
        try:
            m = self._mav.decode(bytearray(data))
        except _dialect.MAVError as exc:
            if "signature" not in str(exc).lower():
                self.stats.bad_frames += 1
            else:
                self._note_signing_reject(bytes(data))
            return []
        except Exception:  # noqa: BLE001 - a garbage frame must never escape the parser
            self.stats.bad_frames += 1
            return []
        if m.get_type().startswith("UNKNOWN_"):
            self.stats.unknown_frames += 1
            return []
        self.stats.frames_in += 1
        return [m]

    def _note_signing_reject(self, frame: bytes) -> None:
        if len(frame) < _MIN_V2_FRAME or frame[0] != 0xFD:
            return
        counts = self.signing_rejects_by_system.setdefault(frame[5], [0, 0])
        counts[1 if frame[2] & _dialect.MAVLINK_IFLAG_SIGNED else 0] += 1

    def _reset_parser(self) -> None:
        self._mav.buf = bytearray()
        self._mav.buf_index = 0
        self._mav.expected_length = _dialect.HEADER_LEN_V1 + 2

    def decode_many(self, chunks: Iterable[bytes]) -> list[Message]:
        """Decode several received chunks in order."""
        out: list[Message] = []
        for c in chunks:
            out.extend(self.decode(c))
        return out


def frame_signed(frame: bytes) -> bool:
    """Whether a raw MAVLink 2 frame carries a signature block."""
    return len(frame) > 2 and frame[0] == 0xFD and bool(frame[2] & _dialect.MAVLINK_IFLAG_SIGNED)


def message_signed(msg: Message) -> bool:
    """Whether a received message came in a signed frame (whatever our key)."""
    return frame_signed(bytes(msg.get_msgbuf()))


def build_message(name: str, **fields: Any) -> Message:
    """A message object without a codec (for value conversion in tests and tools)."""
    cls = getattr(_dialect, f"MAVLink_{name.lower()}_message", None)
    if cls is None:
        raise ValueError(f"unknown MAVLink message {name!r}")
    return cls(**fields)


def command_names() -> dict[int, str]:
    """MAV_CMD numbers to names, e.g. ``command_names()[400] == "MAV_CMD_COMPONENT_ARM_DISARM"``."""
    return {value: entry.name for value, entry in _dialect.enums["MAV_CMD"].items()
            if not entry.name.endswith("ENUM_END")}
