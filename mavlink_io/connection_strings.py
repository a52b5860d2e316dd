"""Connection strings as pymavlink, MAVProxy and MAVSDK users write them.

Example:
    >>> parse_connection_string("udpin:0.0.0.0:14550")
    LinkAddress(kind='udpin', host='0.0.0.0', port=14550, device='', baud_rate=0)
    >>> str(parse_connection_string("udpout://127.0.0.1:14555"))
    'udpout:127.0.0.1:14555'
    >>> parse_connection_string("/dev/ttyUSB0,57600").baud_rate
    57600
    >>> parse_connection_string("udp:14550")
    Traceback (most recent call last):
    ...
    mavlink_io.connection_strings.ConnectionStringError: bad connection string 'udp:14550' (HOST:PORT needed): expected udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT, DEVICE,BAUD or serial:DEVICE:BAUD
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from mavlink_io.types import MavlinkIoError

LinkKind = Literal["udpin", "udpout", "tcp", "tcpin", "serial"]

DEFAULT_SERIAL_BAUD = 115200  # what pymavlink and MAVProxy assume without ",BAUD"

_FORMS = ("udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT, DEVICE,BAUD "
          "or serial:DEVICE:BAUD")

# Scheme spellings in use, to our kinds. pymavlink's "udp:" listens (like udpin);
# MAVSDK 1.x's "udp://" also listens; "tcp:" is always a client.
_SCHEMES: dict[str, LinkKind] = {
    "udpin": "udpin", "udp": "udpin", "udpout": "udpout", "tcp": "tcp", "tcpout": "tcp",
    "tcpin": "tcpin", "serial": "serial",
}


class LinkError(MavlinkIoError):
    """A link that cannot be opened or used (the message says which and why)."""


class ConnectionStringError(LinkError, ValueError):
    """A connection string we cannot read."""


@dataclass(frozen=True)
class LinkAddress:
    """A parsed connection string. Listening kinds accept port 0 (any free port)."""

    kind: LinkKind
    host: str = ""
    port: int = 0
    device: str = ""
    baud_rate: int = 0

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"serial:{self.device}:{self.baud_rate}"
        return f"{self.kind}:{self.host}:{self.port}"

    @property
    def listens(self) -> bool:
        """Whether the link waits for peers (udpin, tcpin) instead of reaching out."""
        return self.kind in ("udpin", "tcpin")


def _bad(text: str, why: str = "") -> ConnectionStringError:
    detail = f" ({why})" if why else ""
    return ConnectionStringError(f"bad connection string {text!r}{detail}: expected {_FORMS}")


def _port(text: str, value: str, kind: LinkKind) -> int:
    try:
        port = int(value)
    except ValueError:
        raise _bad(text, f"port {value!r} is not a number") from None
    low = 0 if kind in ("udpin", "tcpin") else 1
    if not low <= port <= 65535:
        raise _bad(text, f"port {port} is outside {low}..65535")
    return port


def _baud(text: str, value: str) -> int:
    try:
        baud = int(value)
    except ValueError:
        raise _bad(text, f"baud rate {value!r} is not a number") from None
    if baud <= 0:
        raise _bad(text, f"baud rate {baud} must be positive")
    return baud


def parse_connection_string(text: str) -> LinkAddress:
    """A :class:`LinkAddress` from a connection string, or a one-line ConnectionStringError."""
    if not isinstance(text, str) or not text.strip():
        raise _bad(str(text), "empty")
    s = text.strip()
    scheme, sep, rest = s.partition(":")
    kind = _SCHEMES.get(scheme.lower()) if sep else None
    if kind is None:
        # No known scheme: a serial device, "DEVICE,BAUD" (MAVProxy) or just "DEVICE".
        if "://" in s and not s.startswith(("loop://", "rfc2217://", "socket://")):
            raise _bad(text, f"unknown scheme {scheme!r}")
        device, comma, baud = s.rpartition(",")
        if not comma:
            device, baud = s, str(DEFAULT_SERIAL_BAUD)
        if not device.startswith(("/", "COM", "com", "loop://", "rfc2217://", "socket://")):
            raise _bad(text)
        return LinkAddress("serial", device=device, baud_rate=_baud(text, baud))
    rest = rest.removeprefix("//")
    if kind == "serial":
        device, colon, baud = rest.rpartition(":")
        if not colon or not device or device.endswith(":/"):
            # "serial:/dev/ttyUSB0" without a rate, or "serial:loop://" alone.
            device, baud = rest, str(DEFAULT_SERIAL_BAUD)
        if not device:
            raise _bad(text, "no device")
        return LinkAddress("serial", device=device, baud_rate=_baud(text, baud))
    host, colon, port = rest.rpartition(":")
    if not colon or not host or not port:
        raise _bad(text, "HOST:PORT needed")
    if any(c.isspace() for c in host) or "/" in host:
        raise _bad(text, f"host {host!r} is not a host name or address")
    return LinkAddress(kind, host=host, port=_port(text, port, kind))
