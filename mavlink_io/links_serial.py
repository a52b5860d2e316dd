"""Serial links (telemetry radios, USB) through pyserial, which also gives ``loop://``.

Example:
    >>> from mavlink_io.links import open_link
    >>> with open_link("serial:loop://:57600") as link:
    ...     link.address.baud_rate
    57600
"""

from __future__ import annotations

import contextlib
import time

from mavlink_io.connection_strings import LinkAddress, LinkError
from mavlink_io.link_base import Link
from mavlink_io.wire import MavCodec


class SerialLink(Link):
    """A serial port (telemetry radio, USB) through pyserial; also its ``loop://`` URL."""

    _POLL_S = 0.02

    def __init__(self, address: LinkAddress, codec: MavCodec) -> None:
        super().__init__(address, codec)
        import serial  # local: only serial links need pyserial

        try:
            self._port = serial.serial_for_url(address.device, baudrate=address.baud_rate,
                                               timeout=self._POLL_S, write_timeout=5.0)
        except (serial.SerialException, ValueError, OSError) as exc:
            raise LinkError(f"cannot open serial port {address.device} at "
                            f"{address.baud_rate} baud: {exc}; check the device name and that "
                            "you may use it (dialout group)") from None
        self._serial_exception = serial.SerialException
        self._start()

    def _run(self) -> None:
        while not self._closed.is_set():
            try:
                data = self._port.read(max(1, self._port.in_waiting))
            except (self._serial_exception, OSError, TypeError):
                if self._closed.is_set():
                    return
                time.sleep(0.5)  # unplugged radio: keep trying until closed
                continue
            if data:
                self._deliver(self.codec.decode(data))

    def _write(self, frame: bytes, target_system: int) -> bool:
        return self._port.write(frame) == len(frame)

    def _wake(self) -> None:
        pass  # the read loop polls every _POLL_S

    def _release(self) -> None:
        with contextlib.suppress(Exception):
            self._port.close()
