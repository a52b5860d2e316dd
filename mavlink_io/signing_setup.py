"""Provisioning a vehicle's MAVLink 2 signing key over the link (SETUP_SIGNING), and
telling a vehicle that does not sign apart from one that is not there.

SETUP_SIGNING (MAVLink spec, "Message signing"; ArduPilot
libraries/GCS_MAVLink/GCS_Signing.cpp: handle_setup_signing) carries the 32-byte key and
an initial timestamp. ArduPilot stores it and signs every link with it at once; an
all-zero key with timestamp 0 turns signing off (load_signing_key). There is no
acknowledgement, and it is refused while armed ("ERROR: Won't setup signing when
armed"), so the vehicle's next heartbeat tells: after a provision our link accepts only
frames signed with the new key; after a clear, the vehicle sends unsigned frames.

On an already-signed link SETUP_SIGNING goes out signed with the current key (the
vehicle drops it otherwise). The link's signing is one setting for every vehicle heard
on it: provision each vehicle of a shared link with the same (fleet) key.

Example (``vehicle`` from a GroundStation)::

    vehicle.signing.provision(load_signing_key("fleet.key"))
    vehicle.signing.clear()
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from mavlink_io.signing import DEFAULT_ALLOW_UNSIGNED, SigningKeyError, signing_for_link
from mavlink_io.types import MavlinkIoError
from mavlink_io.wire import SigningConfig, message_signed, signing_timestamp_now

if TYPE_CHECKING:
    from mavlink_io.vehicle import Vehicle

SIGNING_KEY_LEN = 32


class SigningSetupError(MavlinkIoError):
    """A vehicle that did not take (or drop) a signing key; the message says why."""


@dataclass(frozen=True)
class SigningProblem:
    """A vehicle whose frames a signed link refuses: it sends unsigned frames, or signs
    with another key. ``text`` is the one-line report."""

    system_id: int
    link_name: str
    unsigned_frames: int
    badly_signed_frames: int

    @property
    def text(self) -> str:
        if self.unsigned_frames >= self.badly_signed_frames:
            return (f"vehicle {self.system_id} sends unsigned frames on {self.link_name}, "
                    "which requires signing: provision a key with `fleet keys`")
        return (f"vehicle {self.system_id} signs with a different key on {self.link_name}: "
                "provision the fleet's key with `fleet keys`")


class VehicleSigning:
    """``vehicle.signing``: provision or clear the vehicle's key over its link."""

    def __init__(self, vehicle: Vehicle, heartbeat_timeout_s: float = 2.5) -> None:
        self._vehicle = vehicle
        self.heartbeat_timeout_s = heartbeat_timeout_s

    def provision(self, key: bytes, attempts: int = 3) -> None:
        """Give the vehicle ``key`` (32 bytes) and sign our link with it; confirmed by a
        heartbeat signed with it. Raises SigningSetupError (the link's signing is then
        as it was)."""
        if len(key) != SIGNING_KEY_LEN:
            raise SigningKeyError(f"a signing key is 32 bytes, got {len(key)}; make one with "
                                  "`fleet keys` or: head -c 32 /dev/urandom > fleet.key")
        if not any(key):
            raise SigningKeyError("an all-zero key turns signing off; use clear() for that")
        link = self._vehicle.link
        old = link.codec.signing
        link_id = old.link_id if old else 0
        new = signing_for_link(key, link_id=link_id)
        # While waiting, an unsigned STATUSTEXT still gets through: a vehicle refusing the
        # key says so unsigned ("ERROR: Won't setup signing when armed").
        waiting = signing_for_link(key, link_id=link_id,
                                   allow_unsigned=(*DEFAULT_ALLOW_UNSIGNED, "STATUSTEXT"))
        self._setup(key, signing_timestamp_now(), old, new, attempts,
                    confirmed=lambda _msg: True, what="start signing with the new key",
                    waiting=waiting)

    def clear(self, attempts: int = 3) -> None:
        """Turn the vehicle's signing off (all-zero key) and our link's with it; confirmed
        by an unsigned heartbeat."""
        old = self._vehicle.link.codec.signing
        self._setup(bytes(SIGNING_KEY_LEN), 0, old, None, attempts,
                    confirmed=lambda msg: not message_signed(msg), what="stop signing")

    def _setup(self, key: bytes, timestamp: int, old: SigningConfig | None,
               new: SigningConfig | None, attempts: int,
               confirmed: Callable[..., bool], what: str,
               waiting: SigningConfig | None = None) -> None:
        v = self._vehicle
        link = v.link
        sent_s = time.monotonic()
        for _ in range(max(1, attempts)):
            link.set_signing(old)  # the vehicle still holds the old key (or none)
            v.send("SETUP_SIGNING", target_system=v.system_id, target_component=v.component_id,
                   secret_key=list(key), initial_timestamp=timestamp)
            link.set_signing(waiting or new)
            with v.subscribe("HEARTBEAT", accept=lambda m: m.get_srcComponent()
                             == v.component_id) as beats:
                deadline = time.monotonic() + self.heartbeat_timeout_s
                while (msg := beats.get_until(deadline)) is not None:
                    if confirmed(msg):
                        link.set_signing(new)
                        return
        link.set_signing(old)
        texts = [t.text for t in v.telemetry.recent_status_texts(time.monotonic() - sent_s + 1)]
        said = f"; it said: {' | '.join(texts)}" if texts else \
            " (ArduPilot refuses SETUP_SIGNING while armed; disarm and retry)"
        raise SigningSetupError(f"vehicle {v.system_id} did not {what} after {attempts} "
                                f"SETUP_SIGNING attempts{said}")


__all__ = ["SigningProblem", "SigningSetupError", "VehicleSigning"]
