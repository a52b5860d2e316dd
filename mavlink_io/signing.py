"""MAVLink 2 signing keys from configuration: a key file with 32 raw bytes or 64 hex digits.

Example:
    >>> key = parse_signing_key(b"00" * 32)
    >>> len(key), signing_for_link(key, link_id=1).allow_unsigned_ids == {109}
    (32, True)
"""

from __future__ import annotations

import hashlib
import string
from collections.abc import Iterable
from pathlib import Path

from mavlink_io.types import MavlinkIoError
from mavlink_io.wire import SigningConfig, message_id

# SiK radios inject RADIO_STATUS unsigned; ArduPilot and PX4 accept it unsigned too.
DEFAULT_ALLOW_UNSIGNED = ("RADIO_STATUS",)


class SigningKeyError(MavlinkIoError, ValueError):
    """A signing key (file) we cannot use."""


def parse_signing_key(data: bytes, source: str = "signing key") -> bytes:
    """The 32-byte key from 32 raw bytes or 64 hex digits (surrounding whitespace ignored)."""
    text = data.strip()
    if len(text) == 64 and all(chr(c) in string.hexdigits for c in text):
        return bytes.fromhex(text.decode("ascii"))
    if len(data) == 32:
        return bytes(data)
    raise SigningKeyError(f"{source} holds {len(data)} bytes: it must be 32 raw bytes or 64 hex "
                          "digits (make one with: head -c 32 /dev/urandom > key.bin)")


def load_signing_key(path: str | Path) -> bytes:
    """Read a key file (32 raw bytes or 64 hex digits)."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"cannot read signing key file {p}: {exc.strerror or exc}") from None
    return parse_signing_key(data, f"signing key file {p}")


def key_from_passphrase(passphrase: str) -> bytes:
    """MAVProxy's and Mission Planner's key from a passphrase: SHA-256 of its UTF-8 bytes."""
    if not passphrase:
        raise SigningKeyError("signing passphrase is empty; choose one or use a key file")
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def signing_for_link(
    key: bytes | str | Path,
    *,
    link_id: int = 0,
    allow_unsigned: Iterable[str] = DEFAULT_ALLOW_UNSIGNED,
    sign_outgoing: bool = True,
) -> SigningConfig:
    """A link's :class:`SigningConfig` from a key (bytes) or a key file path.

    Unsigned and wrongly signed frames are then rejected except the allow-listed
    message names; replays are rejected; rejections are counted in the link's stats.
    """
    raw = key if isinstance(key, bytes) else load_signing_key(key)
    if len(raw) != 32:
        raw = parse_signing_key(raw)
    ids = frozenset(message_id(name) for name in allow_unsigned)
    return SigningConfig(secret_key=raw, link_id=link_id, sign_outgoing=sign_outgoing,
                         allow_unsigned_ids=ids)


__all__ = ["SigningConfig", "SigningKeyError", "load_signing_key", "signing_for_link"]
