"""Session messages between the ground station and the on-board agents.

They travel in the tunnel with the ``CONTROL`` flag (the negotiation's own messages,
:mod:`negotiation.messages`, travel without it). A session goes::

    ground -> every invited agent   Open(participants, task digest, seed, max_steps, timeout)
    agent  -> ground                Join(agent id, task digest)    or Refuse(agent id, reason)
    ground -> every joined agent    Go(participants that joined, in turn order)
    ... the agents negotiate among themselves (negotiation.messages), copying the ground ...
    agent  -> ground                Report(outcome, steps, participants, dropped, claims)
    ground -> an agent whose part grew  Part(low, high)  when merging the repair moved a cut
    agent  -> ground                Verdict(ok): the part is clear of its private zones
    ground -> every joined agent    Close()

Nothing here is private: ids, the public task's digest, the shared settings, and at
the end the claims, which every participant has seen already. Byte layout (after the
``u8 kind``), little-endian, as in ``docs/onboard-wire-format.md``:

======  ==================================================================================
Open    ``8 B task digest, u64 seed, u32 max_steps, f64 agent_timeout_s, u8 n, n × u16 id``
Join    ``u16 agent id, 8 B task digest``
Refuse  ``u16 agent id, u8 reason``
Go      ``u8 n, n × u16 id``
Report  ``u16 agent id, u8 outcome, u32 steps, u8 n, n × u16 participant, u8 d, d × u16
        dropped, u8 c, c × (u16 id, u8 k, k × f32 params), u8 j, j × f64 final claim``
Part    ``f64 low, f64 high``
Verdict ``u8 ok``
Close   (nothing)
======  ==================================================================================

    >>> message = Go(participants=(3, 1, 2))
    >>> decode_control(encode_control(message)) == message
    True
    >>> decode_control(b"\\x09")
    Traceback (most recent call last):
    ...
    mavlink_io.types.TunnelFormatError: unknown session message kind 9; the sender runs another fleet-bridge version
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from mavlink_io.tunnel import TunnelFormatError
from negotiation.events import Outcome


class ControlKind(IntEnum):
    OPEN = 1
    JOIN = 2
    GO = 3
    REPORT = 4
    CLOSE = 5
    REFUSE = 6
    PART = 7
    VERDICT = 8


class RefuseReason(IntEnum):
    """Why an agent does not join a session."""

    #: Its fleet file describes another survey area (the task digests differ).
    TASK_MISMATCH = 1
    #: The session's participants do not include its vehicle.
    NOT_INVITED = 2
    #: It cannot build its agent (its own no-fly zone or capability data is unusable).
    SETUP_FAILED = 3


_OUTCOME_CODES = {Outcome.AGREED: 1, Outcome.STEP_LIMIT: 2, Outcome.FAILED: 3}
_OUTCOMES = {code: outcome for outcome, code in _OUTCOME_CODES.items()}
_OPEN = struct.Struct("<8sQIdB")
_JOIN = struct.Struct("<H8s")
_REFUSE = struct.Struct("<HB")
_REPORT = struct.Struct("<HBI")
_CLAIM = struct.Struct("<HB")
_PART = struct.Struct("<dd")


def _ids(values: tuple[int, ...] | list[int], what: str) -> tuple[int, ...]:
    ids = tuple(int(v) for v in values)
    if len(ids) > 255:
        raise TunnelFormatError(f"{what} lists {len(ids)} agents; at most 255 fit")
    if len(set(ids)) != len(ids):
        raise TunnelFormatError(f"{what} {ids} repeat an agent id")
    for v in ids:
        if not 0 <= v <= 0xFFFF:
            raise TunnelFormatError(f"agent id {v} in {what} does not fit 0..65535")
    return ids


@dataclass(frozen=True)
class Open:
    """The ground station opens a session and invites ``participants`` (turn order)."""

    participants: tuple[int, ...]
    task_digest: bytes
    seed: int
    max_steps: int
    agent_timeout_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "participants", _ids(self.participants, "Open participants"))
        if len(self.task_digest) != 8:
            raise TunnelFormatError("Open task digest must be 8 bytes (Task.digest())")
        if not 0 <= self.seed < 2**64:
            raise TunnelFormatError(f"seed {self.seed} does not fit 0..2**64-1")
        if not 1 <= self.max_steps <= 0xFFFFFFFF:
            raise TunnelFormatError(f"max_steps {self.max_steps} does not fit 1..2**32-1")
        if not (math.isfinite(self.agent_timeout_s) and self.agent_timeout_s > 0):
            raise TunnelFormatError(f"agent timeout {self.agent_timeout_s} s must be positive")


@dataclass(frozen=True)
class Join:
    """An agent takes part; ``task_digest`` is its own task's (it matched the Open's)."""

    agent_id: int
    task_digest: bytes

    def __post_init__(self) -> None:
        _ids((self.agent_id,), "Join")
        if len(self.task_digest) != 8:
            raise TunnelFormatError("Join task digest must be 8 bytes")


@dataclass(frozen=True)
class Refuse:
    """An agent declines the session (see :class:`RefuseReason`)."""

    agent_id: int
    reason: RefuseReason

    def __post_init__(self) -> None:
        _ids((self.agent_id,), "Refuse")
        object.__setattr__(self, "reason", RefuseReason(self.reason))


@dataclass(frozen=True)
class Go:
    """The participants that joined, in turn order: the first one starts."""

    participants: tuple[int, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "participants", _ids(self.participants, "Go participants"))


@dataclass(frozen=True)
class Report:
    """An agent's view of the end: outcome, last step, who is left, and every claim.

    ``final_claim`` is the sender's own part after the exact repair of the agreed claims,
    checked against its own private constraints only (empty if it has none to offer):
    the ground station merges these into the partition without learning the zones.
    """

    agent_id: int
    outcome: Outcome
    steps: int
    participants: tuple[int, ...]
    dropped: tuple[int, ...]
    claims: tuple[tuple[int, tuple[float, ...]], ...]
    final_claim: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        _ids((self.agent_id,), "Report")
        object.__setattr__(self, "outcome", Outcome(self.outcome))
        object.__setattr__(self, "participants", _ids(self.participants, "Report participants"))
        object.__setattr__(self, "dropped", _ids(self.dropped, "Report dropped"))
        claims = tuple(
            (int(agent), tuple(float(v) for v in np.asarray(params, dtype=np.float32)))
            for agent, params in self.claims
        )
        _ids([agent for agent, _ in claims], "Report claims")
        for agent, params in claims:
            if len(params) > 255 or not all(math.isfinite(v) for v in params):
                raise TunnelFormatError(f"claim of agent {agent} must be 0..255 finite numbers")
        object.__setattr__(self, "claims", claims)
        final = tuple(float(v) for v in self.final_claim)
        if len(final) > 255 or not all(math.isfinite(v) for v in final):
            raise TunnelFormatError("a final claim must be 0..255 finite numbers")
        object.__setattr__(self, "final_claim", final)
        if not 0 <= self.steps <= 0xFFFFFFFF:
            raise TunnelFormatError(f"steps {self.steps} does not fit 0..2**32-1")


@dataclass(frozen=True)
class Part:
    """The part the exact repair now gives the receiver (it grew when a neighbour's
    private zone moved their shared cut): the receiver checks it against its own zones."""

    low: float
    high: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and
                self.low <= self.high):
            raise TunnelFormatError(f"part [{self.low}, {self.high}] is not an interval")


@dataclass(frozen=True)
class Verdict:
    """The answer to a :class:`Part`: ``ok`` if no private constraint forbids it."""

    ok: bool


@dataclass(frozen=True)
class Close:
    """The ground station has what it needs: the session is over."""


ControlMessage = Open | Join | Refuse | Go | Report | Part | Verdict | Close


def _pack_ids(ids: tuple[int, ...]) -> bytes:
    return struct.pack(f"<B{len(ids)}H", len(ids), *ids)


def _unpack_ids(data: bytes, offset: int) -> tuple[tuple[int, ...], int]:
    (count,) = struct.unpack_from("<B", data, offset)
    ids = struct.unpack_from(f"<{count}H", data, offset + 1)
    return tuple(ids), offset + 1 + 2 * count


def encode_control(message: ControlMessage) -> bytes:
    """The session message as bytes (``u8 kind`` then its fields, see the module doc)."""
    if isinstance(message, Open):
        return bytes([ControlKind.OPEN]) + _OPEN.pack(
            message.task_digest, message.seed, message.max_steps, message.agent_timeout_s,
            len(message.participants)) + struct.pack(
            f"<{len(message.participants)}H", *message.participants)
    if isinstance(message, Join):
        return bytes([ControlKind.JOIN]) + _JOIN.pack(message.agent_id, message.task_digest)
    if isinstance(message, Refuse):
        return bytes([ControlKind.REFUSE]) + _REFUSE.pack(message.agent_id, int(message.reason))
    if isinstance(message, Go):
        return bytes([ControlKind.GO]) + _pack_ids(message.participants)
    if isinstance(message, Report):
        body = _REPORT.pack(message.agent_id, _OUTCOME_CODES[message.outcome], message.steps)
        body += _pack_ids(message.participants) + _pack_ids(message.dropped)
        body += struct.pack("<B", len(message.claims))
        for agent, params in message.claims:
            body += _CLAIM.pack(agent, len(params)) + np.asarray(params, dtype="<f4").tobytes()
        final = message.final_claim
        body += struct.pack(f"<B{len(final)}d", len(final), *final)
        return bytes([ControlKind.REPORT]) + body
    if isinstance(message, Part):
        return bytes([ControlKind.PART]) + _PART.pack(message.low, message.high)
    if isinstance(message, Verdict):
        return bytes([ControlKind.VERDICT, 1 if message.ok else 0])
    if isinstance(message, Close):
        return bytes([ControlKind.CLOSE])
    raise TunnelFormatError(f"{type(message).__name__} is not a session message")


def decode_control(data: bytes) -> ControlMessage:
    """Parse a session message; raises TunnelFormatError naming what is wrong."""
    data = bytes(data)
    if not data:
        raise TunnelFormatError("empty session message")
    try:
        kind = ControlKind(data[0])
    except ValueError:
        raise TunnelFormatError(
            f"unknown session message kind {data[0]}; the sender runs another fleet-bridge "
            "version") from None
    try:
        message, end = _decode_body(kind, data)
    except (struct.error, ValueError, KeyError) as exc:
        if isinstance(exc, TunnelFormatError):
            raise
        raise TunnelFormatError(
            f"{kind.name} session message of {len(data)} bytes is malformed ({exc})") from None
    if end != len(data):
        raise TunnelFormatError(
            f"{kind.name} session message has {len(data) - end} bytes too many; it was padded "
            "or corrupted in transit")
    return message


def _decode_body(kind: ControlKind, data: bytes) -> tuple[ControlMessage, int]:
    offset = 1
    if kind is ControlKind.OPEN:
        digest, seed, max_steps, timeout_s, count = _OPEN.unpack_from(data, offset)
        offset += _OPEN.size
        ids = struct.unpack_from(f"<{count}H", data, offset)
        return Open(ids, digest, seed, max_steps, timeout_s), offset + 2 * count
    if kind is ControlKind.JOIN:
        agent, digest = _JOIN.unpack_from(data, offset)
        return Join(agent, digest), offset + _JOIN.size
    if kind is ControlKind.REFUSE:
        agent, reason = _REFUSE.unpack_from(data, offset)
        return Refuse(agent, RefuseReason(reason)), offset + _REFUSE.size
    if kind is ControlKind.GO:
        ids, offset = _unpack_ids(data, offset)
        return Go(ids), offset
    if kind is ControlKind.REPORT:
        agent, outcome_code, steps = _REPORT.unpack_from(data, offset)
        offset += _REPORT.size
        participants, offset = _unpack_ids(data, offset)
        dropped, offset = _unpack_ids(data, offset)
        (count,) = struct.unpack_from("<B", data, offset)
        offset += 1
        claims = []
        for _ in range(count):
            claimant, k = _CLAIM.unpack_from(data, offset)
            offset += _CLAIM.size
            params = np.frombuffer(data, dtype="<f4", count=k, offset=offset)
            offset += 4 * k
            claims.append((claimant, tuple(float(v) for v in params)))
        (size,) = struct.unpack_from("<B", data, offset)
        final = struct.unpack_from(f"<{size}d", data, offset + 1)
        offset += 1 + 8 * size
        return Report(agent, _OUTCOMES[outcome_code], steps, participants, dropped,
                      tuple(claims), final), offset
    if kind is ControlKind.PART:
        low, high = _PART.unpack_from(data, offset)
        return Part(low, high), offset + _PART.size
    if kind is ControlKind.VERDICT:
        (ok,) = struct.unpack_from("<B", data, offset)
        if ok not in (0, 1):
            raise TunnelFormatError(f"Verdict carries {ok}; it must be 0 or 1")
        return Verdict(bool(ok)), offset + 1
    return Close(), offset
