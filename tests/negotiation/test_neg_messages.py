"""The messages' value types and their versioned byte encoding."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from negotiation.errors import MessageDecodeError, NegotiationInputError
from negotiation.messages import (
    WIRE_VERSION,
    Accept,
    Offer,
    OkToNegotiate,
    Start,
    Withdraw,
    WithdrawReason,
    decode,
    encode,
)

EXAMPLES = [
    Start(7, 1, (1, 2, 3), b"\x01" * 8, 500),
    OkToNegotiate(7, 2),
    Offer(7, 1, 1, 0, (0.0, 1.0)),
    Accept(7, 2, 2, 0, 1, (0.25, 1.0)),
    Withdraw(7, 3, 9, 2, WithdrawReason.TIMEOUT),
]


@pytest.mark.parametrize("message", EXAMPLES, ids=lambda m: type(m).__name__)
def test_round_trip(message):
    data = encode(message)
    assert data[0] == WIRE_VERSION
    assert decode(data) == message


def test_encoding_is_compact():
    assert len(encode(Offer(1, 1, 1, 0, (0.0, 1.0)))) == 23
    assert len(encode(OkToNegotiate(1, 2))) == 12
    assert len(encode(Start(1, 1, tuple(range(1, 33)), b"\0" * 8, 10))) == 12 + 13 + 64


@given(
    negotiation_id=st.integers(0, 2**32 - 1),
    sender=st.integers(0, 2**16 - 1),
    step=st.integers(0, 2**32 - 1),
    turn=st.integers(0, 2**16 - 1),
    params=st.lists(st.floats(-1e6, 1e6, allow_nan=False, width=32), min_size=0, max_size=12),
)
def test_offers_survive_the_wire_bit_exactly(negotiation_id, sender, step, turn, params):
    offer = Offer(negotiation_id, sender, step, turn, tuple(params))
    assert decode(encode(offer)) == offer


def test_parameters_are_float32_on_construction_so_both_sides_agree():
    offer = Offer(1, 1, 1, 0, (0.1,))
    assert offer.params[0] != 0.1  # rounded to float32 once, here
    assert decode(encode(offer)).params == offer.params


def test_unsupported_version_is_a_clear_error():
    data = bytearray(encode(OkToNegotiate(1, 2)))
    data[0] = 2
    with pytest.raises(MessageDecodeError, match="version 2 is not supported"):
        decode(bytes(data))


@pytest.mark.parametrize("cut", [3, 12, 20])
def test_truncated_bytes_are_a_clear_error(cut):
    data = encode(Offer(1, 1, 1, 0, (0.0, 0.5, 1.0)))
    with pytest.raises(MessageDecodeError):
        decode(data[:cut])


def test_unknown_kind_and_padding_are_rejected():
    data = bytearray(encode(OkToNegotiate(1, 2)))
    data[1] = 99
    with pytest.raises(MessageDecodeError, match="unknown negotiation message kind 99"):
        decode(bytes(data))
    with pytest.raises(MessageDecodeError):
        decode(encode(Offer(1, 1, 1, 0, (0.5,))) + b"\0")


def test_bad_values_are_refused_at_construction():
    with pytest.raises(NegotiationInputError, match="not all finite"):
        Offer(1, 1, 1, 0, (float("nan"),))
    with pytest.raises(NegotiationInputError, match="participants"):
        Start(1, 1, (1,), b"\0" * 8, 10)
    with pytest.raises(NegotiationInputError, match="repeat"):
        Start(1, 1, (1, 1), b"\0" * 8, 10)
    with pytest.raises(NegotiationInputError, match="0..65535"):
        encode(OkToNegotiate(1, 70000))
    assert issubclass(MessageDecodeError, ValueError)
