"""``fleet keys``: make a MAVLink 2 signing key, give it to every vehicle, take it away.

* :func:`generate_key_file` writes 32 random bytes as 64 hex digits, mode 0600, and
  never overwrites a key unless asked (a lost key locks the vehicles out);
* :func:`provision` sends the fleet file's key to each vehicle over SETUP_SIGNING, on
  an unsigned link or one signed with the key the vehicles hold now, then reconnects
  with signing required and confirms that each vehicle's frames are signed with it;
* :func:`clear` sends the all-zero key that turns a vehicle's signing off (ArduPilot's
  GCS_Signing.cpp, load_signing_key) and confirms it speaks unsigned again.

ArduPilot refuses SETUP_SIGNING while armed ("Won't setup signing when armed").
"""

from __future__ import annotations

import os
import secrets
from dataclasses import dataclass
from pathlib import Path

from fleet.config import FleetConfig
from fleet.errors import KeyFileError, LinkFailure
from fleet.vehicle_calls import send_signing_key
from mavlink_io.gcs import GroundStation
from mavlink_io.signing import SigningConfig, load_signing_key
from mavlink_io.types import MavlinkIoError
from mavlink_io.vehicle import Vehicle

KEY_BYTES = 32


def generate_key_file(path: Path, force: bool = False) -> Path:
    """Write a new random key to ``path`` (64 hex digits and a newline, mode 0600).

    >>> import tempfile; folder = Path(tempfile.mkdtemp())
    >>> p = generate_key_file(folder / "fleet.key")
    >>> len(p.read_text().strip()), oct(p.stat().st_mode & 0o777)
    (64, '0o600')
    >>> generate_key_file(p)
    Traceback (most recent call last):
    ...
    fleet.errors.KeyFileError: ... already exists; pass --force to replace it (vehicles holding the old key will then refuse this station until provisioned again)
    """
    if path.exists() and not force:
        raise KeyFileError(f"{path} already exists; pass --force to replace it (vehicles "
                           "holding the old key will then refuse this station until "
                           "provisioned again)")
    text = secrets.token_bytes(KEY_BYTES).hex() + "\n"
    temporary = path.with_name(f".{path.name}.tmp")
    try:
        fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(temporary, 0o600)
        os.replace(temporary, path)
    except OSError as exc:
        raise KeyFileError(f"cannot write the key file {path}: {exc.strerror or exc}") from None
    return path


@dataclass(frozen=True)
class KeyResult:
    """One vehicle's answer to a provision or a clear."""

    name: str
    system_id: int | None
    confirmed: bool
    detail: str

    def to_dict(self) -> dict[str, object]:
        return {"name": self.name, "system_id": self.system_id, "confirmed": self.confirmed,
                "detail": self.detail}


def provision(config: FleetConfig, over_key: Path | None = None,
              timeout_s: float = 10.0) -> list[KeyResult]:
    """Give every vehicle the fleet file's signing key; each result says if it now signs."""
    key = config.signing_key()
    if key is None:
        raise KeyFileError(f"{config.path}: no [signing] key_file to provision; add "
                           "[signing] key_file = \"fleet.key\" (make one: fleet keys generate "
                           "fleet.key)")
    return _send_and_confirm(config, key, over_key, timeout_s)


def clear(config: FleetConfig, over_key: Path | None = None,
          timeout_s: float = 10.0) -> list[KeyResult]:
    """Turn signing off on every vehicle; sent signed with ``over_key`` (default: the
    fleet file's key), since a signing vehicle takes nothing unsigned."""
    current = over_key if over_key is not None else config.signing_key_file
    return _send_and_confirm(config, bytes(KEY_BYTES), current, timeout_s)


def _signing(key: bytes | None) -> SigningConfig | None:
    return None if key is None else SigningConfig(key)


def _send_and_confirm(config: FleetConfig, key: bytes, over_key: Path | None,
                      timeout_s: float) -> list[KeyResult]:
    old = load_signing_key(over_key) if over_key is not None else None
    connections = list(dict.fromkeys(v.connection for v in config.vehicles))
    sent: dict[str, int] = {}
    results: dict[str, KeyResult] = {}
    try:
        with GroundStation(connections, signing=_signing(old)) as gcs:
            for v in config.vehicles:
                vehicle = _find(gcs, v.system_id, timeout_s)
                if vehicle is None:
                    how = "signed with the --over-key key" if old else "unsigned"
                    results[v.name] = KeyResult(v.name, v.system_id, False,
                                                f"no heartbeat on {v.connection} ({how}); if "
                                                "it signs already, pass its key with --over-key")
                    continue
                if vehicle.telemetry.armed:
                    results[v.name] = KeyResult(v.name, vehicle.system_id, False,
                                                "armed: autopilots refuse a new key in flight")
                    continue
                send_signing_key(vehicle, key)
                sent[v.name] = vehicle.system_id
        if not sent:
            return [results[v.name] for v in config.vehicles]
        clearing = key == bytes(KEY_BYTES)
        # Confirm on a fresh link: with signing required only signed frames get through;
        # after a clear, an unsigned link hears it again.
        with GroundStation(connections, signing=None if clearing else _signing(key)) as gcs:
            for v in config.vehicles:
                if v.name not in sent:
                    continue
                vehicle = _find(gcs, sent[v.name], timeout_s)
                if vehicle is None:
                    detail = ("no unsigned heartbeat after the clear" if clearing
                              else "no heartbeat signed with the new key: it did not take it")
                    results[v.name] = KeyResult(v.name, sent[v.name], False, detail)
                elif clearing:
                    results[v.name] = KeyResult(v.name, sent[v.name], True, "signing cleared")
                else:
                    results[v.name] = KeyResult(v.name, sent[v.name], True,
                                                "signs with the new key")
    except (ValueError, MavlinkIoError, OSError) as exc:
        raise LinkFailure(f"cannot open the vehicles' links: {exc}") from None
    return [results[v.name] for v in config.vehicles]


def _find(gcs: GroundStation, system_id: int | None, timeout_s: float) -> Vehicle | None:
    try:
        return gcs.wait_for_vehicle(system_id, timeout_s=timeout_s)
    except MavlinkIoError:
        return None
