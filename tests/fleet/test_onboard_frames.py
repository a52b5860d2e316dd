"""The on-board wire format: tunnel frames, fragments, session messages, the split repair."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fleet.onboard.agreement import merge_final_claims, parts_to_check
from fleet.onboard.control import (
    Close,
    Go,
    Join,
    Open,
    Part,
    Refuse,
    RefuseReason,
    Report,
    Verdict,
    decode_control,
    encode_control,
)
from mavlink_io.tunnel import TunnelFormatError
from mavlink_io.tunnel.frames import (
    HEADER_BYTES,
    MAX_FRAGMENT_DATA,
    MAX_MESSAGE_BYTES,
    TUNNEL_PAYLOAD_BYTES,
    TUNNEL_PAYLOAD_TYPE,
    FrameFlags,
    Reassembly,
    TunnelFrame,
    fragment,
)
from negotiation.errors import PartitionError
from negotiation.events import Outcome
from negotiation.partition import repair_intervals


def test_payload_type_is_in_the_private_range_and_the_header_fits():
    assert 32768 <= TUNNEL_PAYLOAD_TYPE <= 65535
    assert HEADER_BYTES == 16 and HEADER_BYTES + MAX_FRAGMENT_DATA == TUNNEL_PAYLOAD_BYTES == 128


def test_header_bytes_are_the_documented_little_endian_layout():
    frame = TunnelFrame(FrameFlags.DATA | FrameFlags.CONTROL, session_id=0x01020304,
                        sequence=5, fragment_index=2, fragment_count=3, base_sequence=2,
                        data=b"xyz")
    assert frame.encode() == bytes([1, 0x05, 4, 3, 2, 1, 5, 0, 0, 0, 2, 0, 0, 0, 2, 3]) + b"xyz"
    ack = TunnelFrame.decode(frame.ack().encode())
    assert ack.is_ack and (ack.session_id, ack.sequence, ack.fragment_index) == (0x01020304, 5, 2)


@pytest.mark.parametrize("size", [1, MAX_FRAGMENT_DATA, MAX_FRAGMENT_DATA + 1, 1000,
                                  MAX_MESSAGE_BYTES])
def test_fragments_reassemble_in_any_order_with_duplicates(size):
    data = np.random.default_rng(size).integers(0, 256, size, dtype=np.uint8).tobytes()
    frames = fragment(9, 4, 2, data, control=True)
    assert len(frames) == -(-size // MAX_FRAGMENT_DATA)
    assert all(len(f.encode()) <= TUNNEL_PAYLOAD_BYTES for f in frames)
    shuffled = [TunnelFrame.decode(f.encode()) for f in reversed(frames)]
    whole = Reassembly(shuffled[0])
    for frame in shuffled[1:] + shuffled[:2]:
        whole.add(frame)
    assert whole.complete and whole.control and whole.message() == data


def test_messages_too_long_or_empty_are_refused():
    with pytest.raises(TunnelFormatError, match="exceeds"):
        fragment(1, 1, 1, bytes(MAX_MESSAGE_BYTES + 1))
    with pytest.raises(TunnelFormatError, match="empty"):
        fragment(1, 1, 1, b"")


def test_reused_sequence_with_another_shape_is_an_error():
    first = fragment(1, 7, 1, bytes(300))[0]
    other = fragment(1, 7, 1, bytes(100))[0]
    with pytest.raises(TunnelFormatError, match="reused"):
        Reassembly(first).add(other)


@pytest.mark.parametrize("payload, message", [
    (b"\x01\x01", "shorter than the 16-byte header"),
    (bytes([1, 3]) + bytes(14), "exactly one of DATA, ACK"),
    (bytes([1, 0]) + bytes(14), "exactly one of DATA, ACK"),
    (bytes([1, 6, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1]), "ACK frames cannot carry"),
    (bytes([1, 2, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1]) + b"x", "must carry none"),
    (bytes([1, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1]) + b"x", "session id 0"),
    (bytes([1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1]) + b"x", "sequence 0"),
    (bytes([1, 1, 1, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 0, 1]) + b"x", "base sequence 2"),
    (bytes([1, 1, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 2, 2]) + b"x", "index 2 is outside"),
    (bytes([1, 1, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 2]) + b"x", "every fragment but"),
    (bytes([1, 1, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1]), "carries 0 bytes"),
    (bytes([1, 0x81]) + bytes(14), "unknown flag bits"),
    (bytes(129), "exceeds 128"),
])
def test_malformed_frames_name_the_problem(payload, message):
    with pytest.raises(TunnelFormatError, match=message):
        TunnelFrame.decode(payload)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=140))
def test_random_bytes_never_escape_as_anything_but_a_format_error(data):
    for parse in (TunnelFrame.decode, decode_control):
        with contextlib.suppress(TunnelFormatError):
            parse(data)


MESSAGES = [
    Open((1, 2, 3), b"digest!!", seed=2**40 + 3, max_steps=400, agent_timeout_s=2.5),
    Join(7, b"12345678"),
    Refuse(2, RefuseReason.TASK_MISMATCH),
    Go((3, 1)),
    Report(1, Outcome.AGREED, 45, (1, 2), (3,), ((1, (0.0, 0.25)), (2, (0.25, 1.0))),
           (0.0, 0.2512345678901234)),
    Report(2, Outcome.FAILED, 0, (), (1, 2), ()),
    Part(0.25, 0.75),
    Verdict(False),
    Close(),
]


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: type(m).__name__)
def test_session_messages_round_trip_and_reject_padding_and_truncation(message):
    data = encode_control(message)
    assert decode_control(data) == message
    with pytest.raises(TunnelFormatError, match="too many"):
        decode_control(data + b"\x00")
    if len(data) > 1:
        with pytest.raises(TunnelFormatError):
            decode_control(data[:-1])


def test_report_claims_travel_as_float32_and_the_final_part_as_float64():
    report = Report(1, Outcome.AGREED, 3, (1, 2), (), ((1, (0.1, 0.2)),), (0.1, 0.2))
    assert report.claims[0][1] == (float(np.float32(0.1)), float(np.float32(0.2)))
    assert decode_control(encode_control(report)).final_claim == (0.1, 0.2)


def test_bad_session_message_values_are_refused():
    with pytest.raises(TunnelFormatError, match="repeat"):
        Go((1, 1))
    with pytest.raises(TunnelFormatError, match="8 bytes"):
        Join(1, b"short")
    with pytest.raises(TunnelFormatError, match="positive"):
        Open((1, 2), bytes(8), 0, 10, 0.0)
    with pytest.raises(TunnelFormatError, match="unknown session message kind 99"):
        decode_control(b"\x63")


# --- the split repair: the ground merges what each agent checked on its own -------------

def _random_case(seed: int) -> tuple[np.ndarray, list[np.ndarray | None]]:
    """Claims near a tiling (gaps and overlaps of a few %), and for some agents a zone
    just outside one end of their claim, where the midway cut may hand it to them."""
    rng = np.random.default_rng(seed)
    count = int(rng.integers(2, 6))
    cuts = np.sort(rng.uniform(0.0, 1.0, count - 1))
    edges = np.concatenate([[0.0], cuts, [1.0]])
    claims = np.column_stack([edges[:-1], edges[1:]]) + rng.uniform(-0.03, 0.03, (count, 2))
    claims = np.sort(np.clip(claims, 0.0, 1.0), axis=1)
    spans: list[np.ndarray | None] = []
    for i in range(count):
        if rng.random() < 0.4:
            spans.append(None)
            continue
        gap, width = rng.uniform(0.0, 0.03), rng.uniform(0.002, 0.05)
        if rng.random() < 0.5:
            spans.append(np.array([[claims[i, 1] + gap, claims[i, 1] + gap + width]]))
        else:
            spans.append(np.array([[claims[i, 0] - gap - width, claims[i, 0] - gap]]))
    return claims, spans


def _own_view(claims: np.ndarray, spans: list[np.ndarray | None], agent: int
              ) -> tuple[float, ...]:
    """What one agent reports: the repair with its own spans only (() if infeasible)."""
    own = [spans[agent] if k == agent else None for k in range(len(claims))]
    try:
        return tuple(repair_intervals(claims, own)[agent])
    except PartitionError:
        return ()


@pytest.mark.parametrize("seed", range(200))
def test_split_repair_equals_the_ground_repair_or_fails_where_it_fails(seed):
    claims, spans = _random_case(seed)
    try:
        expected = repair_intervals(claims, spans)
    except PartitionError:
        expected = None
    finals = [_own_view(claims, spans, i) for i in range(len(claims))]
    try:
        merged = merge_final_claims(claims, finals)
    except PartitionError:
        assert expected is None, "the split repair failed where the ground repair did not"
        return
    # Agents whose part grew check it once more; any that finds its zone there fails it.
    for i in parts_to_check(merged, finals):
        if spans[i] is not None and any(
                min(merged[i, 1], hi) - max(merged[i, 0], lo) > 1e-12 for lo, hi in spans[i]):
            assert expected is None, "a checked part was refused though the ground agreed"
            return
    assert expected is not None, "the split repair passed where the ground repair failed"
    np.testing.assert_array_equal(merged, expected)


def test_a_final_part_outside_the_repaired_one_is_refused():
    claims = np.array([[0.0, 0.5], [0.5, 1.0]])
    with pytest.raises(PartitionError, match="may only shrink"):
        merge_final_claims(claims, [(0.0, 0.6), None])
    with pytest.raises(PartitionError, match="infeasible"):
        merge_final_claims(claims, [(), None])


def test_neighbours_forbidding_both_sides_of_a_cut_fail_as_on_the_ground():
    claims = np.array([[0.0, 0.48], [0.5, 1.0]])
    spans = [np.array([[0.485, 0.52]]), np.array([[0.47, 0.495]])]
    with pytest.raises(PartitionError):
        repair_intervals(claims, spans)
    finals = [_own_view(claims, spans, i) for i in range(2)]
    with pytest.raises(PartitionError, match="both forbid"):
        merge_final_claims(claims, finals)


def test_a_part_that_grew_onto_the_neighbours_zone_is_sent_for_checking():
    claims = np.array([[0.0, 0.48], [0.5, 1.0]])
    spans = [np.array([[0.486, 0.4899]]), np.array([[0.4862, 0.4865]])]
    with pytest.raises(PartitionError):
        repair_intervals(claims, spans)
    finals = [_own_view(claims, spans, i) for i in range(2)]
    merged = merge_final_claims(claims, finals)  # agent 0 moved the cut down to 0.486
    assert merged[1, 0] == 0.486 and parts_to_check(merged, finals) == [1]
