"""A scripted MAVLink vehicle for protocol edge cases our client must survive.

A real UDP endpoint (its own socket and codec, none of our client code) serving the
mission protocol the way the spec describes, with switches for the misbehaviour a test
wants: ignored counts, legacy requests, duplicated and repeated requests, error acks,
a lost final ack, a corrupted read-back, stray messages mid-transfer, silence.
Not a test module: imported by the client tests in this folder.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from mavlink_io.mission_items import item_from_message, item_to_fields
from mavlink_io.types import MissionItem
from mavlink_io.wire import MavCodec, SigningConfig


@dataclass
class Script:
    ignore_counts: int = 0  # MISSION_COUNTs to ignore before answering
    legacy_requests: bool = False  # MISSION_REQUEST instead of MISSION_REQUEST_INT
    duplicate_request_frames: frozenset[int] = frozenset()  # seqs whose request frame goes twice
    lose_first_arrival: frozenset[int] = frozenset()  # items whose first copy is "lost"
    lose_first_request: frozenset[int] = frozenset()  # requests whose first copy is "lost"
    count_ack: int | None = None  # answer MISSION_COUNT with this MISSION_ACK result
    error_at_item: tuple[int, int] | None = None  # (seq, result): ack error on that item
    drop_final_ack: bool = False
    corrupt_readback_seq: int | None = None
    stray_messages: bool = False  # other-type requests and stale acks mid-upload
    silent: bool = False
    rerequest_after_s: float = 0.05
    command_result: int = 0  # MAV_RESULT for COMMAND_LONG
    command_silent: bool = False
    storage: Callable[[MissionItem], MissionItem] | None = None  # what it keeps of an item
    refuse_signing_setup: bool = False  # as ArduPilot does while armed


@dataclass
class ScriptedVehicle:
    gcs_port: int
    system_id: int = 1
    autopilot: int = 12  # MAV_AUTOPILOT_PX4
    vehicle_type: int = 2
    heartbeat_period_s: float = 0.2
    script: Script = field(default_factory=Script)
    signing: SigningConfig | None = None

    def __post_init__(self) -> None:
        self.codec = MavCodec(self.system_id, 1, self.signing)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.02)
        self.lists: dict[int, list[MissionItem]] = {0: [], 1: [], 2: []}
        self.received: list = []
        self.counts_seen = 0
        self.cancelled = False
        self._lock = threading.Lock()
        self._upload: dict | None = None
        self._requests_lost: set[int] = set()
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._rx, daemon=True),
                         threading.Thread(target=self._tick, daemon=True)]
        for t in self._threads:
            t.start()

    # --- plumbing -------------------------------------------------------------------

    def send(self, name: str, **fields) -> bytes:
        with self._lock:
            frame = self.codec.encode(self.codec.build(name, **fields))
        self.sock.sendto(frame, ("127.0.0.1", self.gcs_port))
        return frame

    def send_raw(self, frame: bytes) -> None:
        self.sock.sendto(frame, ("127.0.0.1", self.gcs_port))

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2)
        self.sock.close()

    def __enter__(self) -> ScriptedVehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _tick(self) -> None:
        next_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self.send("HEARTBEAT", type=self.vehicle_type, autopilot=self.autopilot,
                          base_mode=0, custom_mode=0, system_status=3, mavlink_version=3)
                next_hb = now + self.heartbeat_period_s
            up = self._upload
            if up and not self.script.silent and now - up["asked_at"] > self.script.rerequest_after_s:
                self._request(up["type"], up["next"])
            self._stop.wait(0.01)

    def _rx(self) -> None:
        while not self._stop.is_set():
            try:
                data, _ = self.sock.recvfrom(65535)
            except (TimeoutError, OSError):
                continue
            for msg in self.codec.decode_datagram(data):
                self.received.append(msg)
                if not self.script.silent:
                    self._handle(msg)

    # --- the mission server -----------------------------------------------------------

    def _request(self, mission_type: int, seq: int) -> None:
        if self._upload is not None:
            self._upload["asked_at"] = time.monotonic()
        if seq in self.script.lose_first_request and seq not in self._requests_lost:
            self._requests_lost.add(seq)
            return  # as if lost on the way
        name = "MISSION_REQUEST" if self.script.legacy_requests else "MISSION_REQUEST_INT"
        frame = self.send(name, target_system=255, target_component=190, seq=seq,
                          mission_type=mission_type)
        if seq in self.script.duplicate_request_frames:
            self.send_raw(frame)  # the link duplicated it: same bytes, same header seq
        if self._upload is not None:
            self._upload["asked_at"] = time.monotonic()

    def _ack(self, mission_type: int, result: int) -> None:
        self.send("MISSION_ACK", target_system=255, target_component=190, type=result,
                  mission_type=mission_type)

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        s = self.script
        if kind == "MISSION_COUNT":
            self.counts_seen += 1
            if self.counts_seen <= s.ignore_counts:
                return
            if s.count_ack is not None:
                self._ack(msg.mission_type, s.count_ack)
                return
            self._upload = {"type": msg.mission_type, "count": msg.count, "next": 0,
                            "items": [], "asked_at": 0.0, "lost": set()}
            if msg.count == 0:
                self.lists[msg.mission_type] = []
                self._upload = None
                self._ack(msg.mission_type, 0)
                return
            self._request(msg.mission_type, 0)
        elif kind == "MISSION_ITEM_INT":
            up = self._upload
            if up is None or msg.seq != up["next"]:
                return  # a duplicate: ignore it, as the spec suggests
            if s.error_at_item and msg.seq == s.error_at_item[0]:
                self._upload = None
                self._ack(msg.mission_type, s.error_at_item[1])
                return
            if msg.seq in s.lose_first_arrival and msg.seq not in up["lost"]:
                up["lost"].add(msg.seq)
                return  # as if lost on the way: the re-request timer asks again
            got = item_from_message(msg)
            up["items"].append(s.storage(got) if s.storage else got)
            up["next"] += 1
            if s.stray_messages and up["next"] == 2:
                self.send("MISSION_REQUEST_INT", target_system=255, target_component=190,
                          seq=0, mission_type=(up["type"] + 1) % 3)
                self._ack((up["type"] + 1) % 3, 0)
            if up["next"] == up["count"]:
                self.lists[up["type"]] = up["items"]
                self._upload = None
                if not s.drop_final_ack:
                    self._ack(msg.mission_type, 0)
                return
            self._request(up["type"], up["next"])
        elif kind == "MISSION_ACK" and msg.type == 15:
            self.cancelled = True
            self._upload = None
        elif kind == "MISSION_REQUEST_LIST":
            self.send("MISSION_COUNT", target_system=255, target_component=190,
                      count=len(self.lists[msg.mission_type]), mission_type=msg.mission_type)
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            items = self.lists[msg.mission_type]
            if msg.seq >= len(items):
                self._ack(msg.mission_type, 13)
                return
            item = items[msg.seq]
            if s.corrupt_readback_seq == msg.seq:
                item = replace(item, latitude_e7=item.latitude_e7 + 5)
            self.send("MISSION_ITEM_INT", **item_to_fields(item, 255, 190))
        elif kind == "MISSION_CLEAR_ALL":
            self.lists[msg.mission_type] = []
            self._ack(msg.mission_type, 0)
        elif kind == "SETUP_SIGNING":
            # GCS_Signing.cpp: handle_setup_signing stores the key and signs at once; an
            # all-zero key with timestamp 0 turns signing off. No acknowledgement.
            if s.refuse_signing_setup:
                self.send("STATUSTEXT", severity=4, text=b"ERROR: Won't setup signing when armed",
                          id=0, chunk_seq=0)
                return
            key = bytes(msg.secret_key)
            off = not any(key) and msg.initial_timestamp == 0
            with self._lock:
                self.codec.set_signing(None if off else SigningConfig(key))
        elif kind == "COMMAND_LONG" and not s.command_silent:
            self.send("COMMAND_ACK", command=msg.command, result=s.command_result, progress=0,
                      result_param2=0, target_system=255, target_component=190)
