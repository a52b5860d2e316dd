"""The protocol's messages: plain value types with a compact, versioned byte encoding.

Five kinds (SPEC §2, the paper's Fig. 3): ``Start`` (startNegotiation(Task)),
``OkToNegotiate``, ``Offer`` (an offer or counteroffer), ``Accept`` and ``Withdraw``
(an agent leaves, or is dropped by the others after a timeout). Every message is
broadcast to all participants. The only task content that ever crosses is a claim's
parameter vector (``params``) and the public task fingerprint: no polygon, no force
limit, no discount factor.

Wire format, version 1, little-endian (what a later issue carries over MAVLink):

========  =====================================================================
header    ``u8 version, u8 kind, u32 negotiation_id, u16 sender, u32 step`` (12 B)
Start     ``8 B task digest, u32 max_steps, u8 n, n × u16 participants``
OK        (nothing more)
Offer     ``u16 turn, u8 k, k × f32 params``
Accept    ``u16 turn, u32 accepted_step, u8 k, k × f32 params``
Withdraw  ``u16 subject, u8 reason``
========  =====================================================================

Parameters travel as float32 (an area fraction to 6e-8, a position of 1 km to 0.1 mm).
To keep the in-process runner and an on-board agent bit-identical, the value types round
their parameters to float32 on construction, so ``decode(encode(m)) == m`` always holds.

    >>> offer = Offer(negotiation_id=7, sender=2, step=5, turn=2, params=(0.0, 0.5))
    >>> data = encode(offer)
    >>> len(data), decode(data) == offer
    (23, True)
    >>> decode(b"\\x09" + data[1:])
    Traceback (most recent call last):
    ...
    negotiation.errors.MessageDecodeError: negotiation message version 9 is not supported (this code speaks version 1); update the sender or the receiver
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from negotiation.errors import MessageDecodeError, NegotiationInputError

WIRE_VERSION = 1
_HEADER = struct.Struct("<BBIHI")
_U16 = struct.Struct("<H")
_START = struct.Struct("<8sIB")
_OFFER = struct.Struct("<HB")
_ACCEPT = struct.Struct("<HIB")
_WITHDRAW = struct.Struct("<HB")
MAX_PARAMS = 255
MAX_PARTICIPANTS = 255


class MessageKind(IntEnum):
    """Wire code of each message kind."""

    START = 1
    OK_TO_NEGOTIATE = 2
    OFFER = 3
    ACCEPT = 4
    WITHDRAW = 5


class WithdrawReason(IntEnum):
    """Why a participant leaves the negotiation."""

    #: The participant itself gives up (shutting down, lost interest).
    VOLUNTARY = 0
    #: The others dropped it: it did not answer within the timeout.
    TIMEOUT = 1
    #: Its task fingerprint differs from the starter's: it negotiates something else.
    TASK_MISMATCH = 2


def _float32_tuple(values: tuple[float, ...] | list[float] | np.ndarray) -> tuple[float, ...]:
    array = np.asarray(values, dtype=float).reshape(-1)
    if array.size > MAX_PARAMS:
        raise NegotiationInputError(f"a claim has {array.size} parameters; at most {MAX_PARAMS}")
    if not np.all(np.isfinite(array)):
        raise NegotiationInputError(f"claim parameters {array.tolist()} are not all finite")
    return tuple(float(v) for v in array.astype(np.float32))


def _check_u16(name: str, value: int) -> None:
    if not 0 <= value <= 0xFFFF:
        raise NegotiationInputError(f"{name}={value} does not fit the wire's 0..65535")


def _check_u32(name: str, value: int) -> None:
    if not 0 <= value <= 0xFFFFFFFF:
        raise NegotiationInputError(f"{name}={value} does not fit the wire's 0..2**32-1")


@dataclass(frozen=True)
class Start:
    """startNegotiation(Task): the starter opens a negotiation (step 0).

    ``participants`` is the turn order, the starter first. ``task_digest`` is
    :meth:`negotiation.task.Task.digest` of the starter's task; a participant whose own
    task differs withdraws with ``TASK_MISMATCH``. ``max_steps`` bounds the number of
    offers and accepts; reaching it ends the negotiation with outcome ``STEP_LIMIT``.
    """

    negotiation_id: int
    sender: int
    participants: tuple[int, ...]
    task_digest: bytes
    max_steps: int
    step: int = 0
    kind: MessageKind = field(default=MessageKind.START, init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "participants", tuple(int(p) for p in self.participants))
        if not 2 <= len(self.participants) <= MAX_PARTICIPANTS:
            raise NegotiationInputError(
                f"a negotiation needs 2..{MAX_PARTICIPANTS} participants, got "
                f"{len(self.participants)}"
            )
        if len(set(self.participants)) != len(self.participants):
            raise NegotiationInputError(f"participant ids {self.participants} repeat")
        for participant in self.participants:
            _check_u16("participant id", participant)
        if len(self.task_digest) != 8:
            raise NegotiationInputError("task_digest must be 8 bytes (Task.digest())")
        _check_u32("max_steps", self.max_steps)


@dataclass(frozen=True)
class OkToNegotiate:
    """A participant's answer to ``Start``: same task, ready to negotiate."""

    negotiation_id: int
    sender: int
    step: int = 0
    kind: MessageKind = field(default=MessageKind.OK_TO_NEGOTIATE, init=False)


@dataclass(frozen=True)
class Offer:
    """An offer or counteroffer: the sender's claim ``params`` at global ``step``.

    ``turn`` counts the sender's own turns (0 for its first claim); with it the others
    estimate the sender's discount factor from successive offer sizes.
    """

    negotiation_id: int
    sender: int
    step: int
    turn: int
    params: tuple[float, ...]
    kind: MessageKind = field(default=MessageKind.OFFER, init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", _float32_tuple(self.params))
        _check_u16("turn", self.turn)


@dataclass(frozen=True)
class Accept:
    """The sender accepts the current configuration and takes ``params`` (its best share
    given the others' claims), answering the message of step ``accepted_step``."""

    negotiation_id: int
    sender: int
    step: int
    turn: int
    accepted_step: int
    params: tuple[float, ...]
    kind: MessageKind = field(default=MessageKind.ACCEPT, init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", _float32_tuple(self.params))
        _check_u16("turn", self.turn)
        _check_u32("accepted_step", self.accepted_step)


@dataclass(frozen=True)
class Withdraw:
    """``subject`` leaves the negotiation (``subject == sender`` when voluntary); the
    others go on with the whole task."""

    negotiation_id: int
    sender: int
    step: int
    subject: int
    reason: WithdrawReason
    kind: MessageKind = field(default=MessageKind.WITHDRAW, init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", WithdrawReason(self.reason))
        _check_u16("subject", self.subject)


Message = Start | OkToNegotiate | Offer | Accept | Withdraw


def encode(message: Message) -> bytes:
    """The message as version-1 wire bytes (see the module docstring for the layout)."""
    _check_u32("negotiation_id", message.negotiation_id)
    _check_u16("sender", message.sender)
    _check_u32("step", message.step)
    header = _HEADER.pack(
        WIRE_VERSION, int(message.kind), message.negotiation_id, message.sender, message.step
    )
    if isinstance(message, Start):
        body = _START.pack(message.task_digest, message.max_steps, len(message.participants))
        body += struct.pack(f"<{len(message.participants)}H", *message.participants)
    elif isinstance(message, OkToNegotiate):
        body = b""
    elif isinstance(message, Offer):
        body = _OFFER.pack(message.turn, len(message.params))
        body += np.asarray(message.params, dtype="<f4").tobytes()
    elif isinstance(message, Accept):
        body = _ACCEPT.pack(message.turn, message.accepted_step, len(message.params))
        body += np.asarray(message.params, dtype="<f4").tobytes()
    elif isinstance(message, Withdraw):
        body = _WITHDRAW.pack(message.subject, int(message.reason))
    else:
        raise NegotiationInputError(f"{type(message).__name__} is not a negotiation message")
    return header + body


def _floats(data: bytes, offset: int, count: int) -> tuple[float, ...]:
    end = offset + 4 * count
    if len(data) != end:
        raise MessageDecodeError(
            f"negotiation message is {len(data)} bytes, its parameter count says {end}; "
            "the bytes were truncated or padded in transit"
        )
    return tuple(float(v) for v in np.frombuffer(data, dtype="<f4", count=count, offset=offset))


def decode(data: bytes) -> Message:
    """Parse version-1 wire bytes back into the message value; raises MessageDecodeError."""
    data = bytes(data)
    if len(data) < _HEADER.size:
        raise MessageDecodeError(
            f"{len(data)} bytes are too short for a negotiation message header "
            f"({_HEADER.size} bytes); the frame was truncated"
        )
    version, kind_code, negotiation_id, sender, step = _HEADER.unpack_from(data)
    if version != WIRE_VERSION:
        raise MessageDecodeError(
            f"negotiation message version {version} is not supported (this code speaks "
            f"version {WIRE_VERSION}); update the sender or the receiver"
        )
    try:
        kind = MessageKind(kind_code)
    except ValueError:
        raise MessageDecodeError(
            f"unknown negotiation message kind {kind_code}; the sender is newer or the "
            "bytes are not a negotiation message"
        ) from None
    offset = _HEADER.size
    try:
        if kind is MessageKind.START:
            digest, max_steps, count = _START.unpack_from(data, offset)
            offset += _START.size
            if len(data) != offset + 2 * count:
                raise MessageDecodeError(
                    f"Start message is {len(data)} bytes, {count} participants need "
                    f"{offset + 2 * count}; the frame was truncated or padded"
                )
            participants = struct.unpack_from(f"<{count}H", data, offset)
            return Start(negotiation_id, sender, participants, digest, max_steps, step)
        if kind is MessageKind.OK_TO_NEGOTIATE:
            if len(data) != offset:
                raise MessageDecodeError("OkToNegotiate message carries unexpected bytes")
            return OkToNegotiate(negotiation_id, sender, step)
        if kind is MessageKind.OFFER:
            turn, count = _OFFER.unpack_from(data, offset)
            params = _floats(data, offset + _OFFER.size, count)
            return Offer(negotiation_id, sender, step, turn, params)
        if kind is MessageKind.ACCEPT:
            turn, accepted_step, count = _ACCEPT.unpack_from(data, offset)
            params = _floats(data, offset + _ACCEPT.size, count)
            return Accept(negotiation_id, sender, step, turn, accepted_step, params)
        subject, reason = _WITHDRAW.unpack_from(data, offset)
        if len(data) != offset + _WITHDRAW.size:
            raise MessageDecodeError("Withdraw message has the wrong length")
        return Withdraw(negotiation_id, sender, step, subject, WithdrawReason(reason))
    except struct.error as exc:
        raise MessageDecodeError(
            f"{kind.name} message of {len(data)} bytes is truncated ({exc})"
        ) from None
    except NegotiationInputError as exc:
        raise MessageDecodeError(f"{kind.name} message has invalid content: {exc}") from None
    except ValueError as exc:
        if isinstance(exc, MessageDecodeError):
            raise
        raise MessageDecodeError(f"{kind.name} message has invalid content: {exc}") from None
