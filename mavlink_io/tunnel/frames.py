"""The bytes of the on-board negotiation inside a MAVLink ``TUNNEL`` payload.

Every TUNNEL message we send has ``payload_type`` :data:`TUNNEL_PAYLOAD_TYPE` (from the
private range 32768..65535 the MAVLink spec leaves to applications) and a payload that
starts with this 16-byte header, little-endian (``docs/onboard-wire-format.md`` has the
full description)::

    u8  version          1
    u8  flags            DATA 0x01 | ACK 0x02, CONTROL 0x04 (with DATA only)
    u32 session_id       the negotiation session (1..2**32-1), chosen by the ground station
    u32 sequence         per sender->receiver stream and session, from 1
    u32 base_sequence    DATA: every sequence below it is settled (delivered or given up)
    u8  fragment_index   0..fragment_count-1
    u8  fragment_count   1..255
    ... data             DATA: up to 112 bytes of the message; ACK: nothing

A message longer than one payload is cut into ``fragment_count`` fragments of
:data:`MAX_FRAGMENT_DATA` bytes (the last one shorter). ``CONTROL`` marks a session
message (:mod:`fleet.onboard.control`) instead of a negotiation message
(:mod:`negotiation.messages`).

    >>> frames = fragment(session_id=7, sequence=1, base_sequence=1, data=b"x" * 150)
    >>> [(f.fragment_index, f.fragment_count, len(f.data)) for f in frames]
    [(0, 2, 112), (1, 2, 38)]
    >>> TunnelFrame.decode(frames[1].encode()) == frames[1]
    True
    >>> TunnelFrame.decode(b"\\x02" + frames[1].encode()[1:])
    Traceback (most recent call last):
    ...
    mavlink_io.types.TunnelFormatError: tunnel frame version 2 is not supported (this code speaks version 1); run the same fleet-bridge version on the ground and on board
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntFlag

from mavlink_io.types import TunnelFormatError

#: TUNNEL ``payload_type`` of fleet-bridge negotiation traffic (0xA11C, "alloc").
TUNNEL_PAYLOAD_TYPE = 0xA11C
#: Bytes in one TUNNEL payload (the MAVLink field is ``uint8_t payload[128]``).
TUNNEL_PAYLOAD_BYTES = 128
FRAME_VERSION = 1
_HEADER = struct.Struct("<BBIIIBB")
HEADER_BYTES = _HEADER.size
#: Message bytes carried by one DATA fragment.
MAX_FRAGMENT_DATA = TUNNEL_PAYLOAD_BYTES - HEADER_BYTES
MAX_FRAGMENTS = 255
#: The longest message one transfer can carry (255 full fragments).
MAX_MESSAGE_BYTES = MAX_FRAGMENTS * MAX_FRAGMENT_DATA
_U32_MAX = 0xFFFFFFFF


class FrameFlags(IntFlag):
    """Bits of the header's ``flags`` byte."""

    DATA = 0x01
    ACK = 0x02
    CONTROL = 0x04


@dataclass(frozen=True)
class TunnelFrame:
    """One TUNNEL payload: a DATA fragment of a message, or the ACK of one.

    An ACK echoes the ``session_id``, ``sequence``, ``fragment_index`` and
    ``fragment_count`` of the fragment it acknowledges and carries no data.
    """

    flags: FrameFlags
    session_id: int
    sequence: int
    fragment_index: int = 0
    fragment_count: int = 1
    base_sequence: int = 0
    data: bytes = b""

    def __post_init__(self) -> None:
        object.__setattr__(self, "flags", FrameFlags(self.flags))
        object.__setattr__(self, "data", bytes(self.data))
        problem = _problem(self)
        if problem:
            raise TunnelFormatError(problem)

    @property
    def is_ack(self) -> bool:
        return bool(self.flags & FrameFlags.ACK)

    @property
    def is_control(self) -> bool:
        return bool(self.flags & FrameFlags.CONTROL)

    def encode(self) -> bytes:
        """The payload bytes (header + data), at most 128."""
        return _HEADER.pack(FRAME_VERSION, int(self.flags), self.session_id, self.sequence,
                            self.base_sequence, self.fragment_index,
                            self.fragment_count) + self.data

    @classmethod
    def decode(cls, payload: bytes) -> TunnelFrame:
        """Parse a payload (already cut to ``payload_length``); raises TunnelFormatError."""
        payload = bytes(payload)
        if len(payload) > TUNNEL_PAYLOAD_BYTES:
            raise TunnelFormatError(
                f"tunnel payload of {len(payload)} bytes exceeds {TUNNEL_PAYLOAD_BYTES}"
            )
        if len(payload) < HEADER_BYTES:
            raise TunnelFormatError(
                f"tunnel payload of {len(payload)} bytes is shorter than the "
                f"{HEADER_BYTES}-byte header; the frame was truncated"
            )
        version, flags, session, sequence, base, index, count = _HEADER.unpack_from(payload)
        if version != FRAME_VERSION:
            raise TunnelFormatError(
                f"tunnel frame version {version} is not supported (this code speaks version "
                f"{FRAME_VERSION}); run the same fleet-bridge version on the ground and on board"
            )
        if flags & ~int(FrameFlags.DATA | FrameFlags.ACK | FrameFlags.CONTROL):
            raise TunnelFormatError(f"tunnel frame has unknown flag bits 0x{flags:02x}")
        return cls(FrameFlags(flags), session, sequence, index, count, base,
                   payload[HEADER_BYTES:])

    def ack(self) -> TunnelFrame:
        """The ACK that acknowledges this DATA fragment."""
        return TunnelFrame(FrameFlags.ACK, self.session_id, self.sequence,
                           self.fragment_index, self.fragment_count)


def _problem(frame: TunnelFrame) -> str | None:
    kind = frame.flags & (FrameFlags.DATA | FrameFlags.ACK)
    if kind not in (FrameFlags.DATA, FrameFlags.ACK):
        return f"tunnel frame flags 0x{int(frame.flags):02x} must set exactly one of DATA, ACK"
    if kind is FrameFlags.ACK and frame.flags & FrameFlags.CONTROL:
        return "tunnel ACK frames cannot carry the CONTROL flag"
    if not 1 <= frame.session_id <= _U32_MAX:
        return f"tunnel session id {frame.session_id} must be in 1..2**32-1 (0 means none)"
    if not 1 <= frame.sequence <= _U32_MAX:
        return f"tunnel sequence {frame.sequence} must be in 1..2**32-1"
    if not 0 <= frame.base_sequence <= frame.sequence:
        return (f"tunnel base sequence {frame.base_sequence} must be in 0..sequence "
                f"({frame.sequence})")
    if not 1 <= frame.fragment_count <= MAX_FRAGMENTS:
        return f"tunnel fragment count {frame.fragment_count} must be in 1..{MAX_FRAGMENTS}"
    if not 0 <= frame.fragment_index < frame.fragment_count:
        return (f"tunnel fragment index {frame.fragment_index} is outside 0.."
                f"{frame.fragment_count - 1}")
    size = len(frame.data)
    if kind is FrameFlags.ACK:
        return f"tunnel ACK frame carries {size} data bytes; it must carry none" if size else None
    if size == 0 or size > MAX_FRAGMENT_DATA:
        return f"tunnel DATA fragment carries {size} bytes; it must carry 1..{MAX_FRAGMENT_DATA}"
    last = frame.fragment_index == frame.fragment_count - 1
    if not last and size != MAX_FRAGMENT_DATA:
        return (f"tunnel fragment {frame.fragment_index} of {frame.fragment_count} carries "
                f"{size} bytes; every fragment but the last carries {MAX_FRAGMENT_DATA}")
    return None


def fragment(session_id: int, sequence: int, base_sequence: int, data: bytes,
             control: bool = False) -> list[TunnelFrame]:
    """Cut one message into the DATA frames that carry it (at least one)."""
    data = bytes(data)
    if not data:
        raise TunnelFormatError("cannot send an empty message over the tunnel")
    if len(data) > MAX_MESSAGE_BYTES:
        raise TunnelFormatError(
            f"a {len(data)}-byte message exceeds the tunnel's {MAX_MESSAGE_BYTES} bytes "
            f"({MAX_FRAGMENTS} fragments); send less at a time"
        )
    flags = FrameFlags.DATA | (FrameFlags.CONTROL if control else FrameFlags(0))
    chunks = [data[i:i + MAX_FRAGMENT_DATA] for i in range(0, len(data), MAX_FRAGMENT_DATA)]
    return [TunnelFrame(flags, session_id, sequence, index, len(chunks), base_sequence, chunk)
            for index, chunk in enumerate(chunks)]


class Reassembly:
    """The fragments of one message as they arrive (any order, duplicates ignored).

    >>> parts = fragment(1, 5, 1, bytes(range(200)))
    >>> whole = Reassembly(parts[1])
    >>> whole.add(parts[1]), whole.add(parts[0])
    (False, True)
    >>> whole.message() == bytes(range(200))
    True
    """

    def __init__(self, first: TunnelFrame) -> None:
        self.sequence = first.sequence
        self.fragment_count = first.fragment_count
        self.control = first.is_control
        self._parts: dict[int, bytes] = {}
        self.add(first)

    def add(self, frame: TunnelFrame) -> bool:
        """Take one fragment; True when it completed the message (False for a duplicate).

        A fragment whose count or channel disagrees with the first one seen raises
        TunnelFormatError: the sender reused a sequence number for another message.
        """
        if frame.fragment_count != self.fragment_count or frame.is_control != self.control:
            raise TunnelFormatError(
                f"fragment {frame.fragment_index} of message {frame.sequence} says "
                f"{frame.fragment_count} fragments ({'control' if frame.is_control else 'data'}"
                f"), an earlier one said {self.fragment_count}; the sender reused the sequence"
            )
        if frame.fragment_index in self._parts:
            return False
        self._parts[frame.fragment_index] = frame.data
        return self.complete

    @property
    def complete(self) -> bool:
        return len(self._parts) == self.fragment_count

    def message(self) -> bytes:
        if not self.complete:
            raise TunnelFormatError(
                f"message {self.sequence} has {len(self._parts)} of {self.fragment_count} "
                "fragments; wait for the rest"
            )
        return b"".join(self._parts[i] for i in range(self.fragment_count))
