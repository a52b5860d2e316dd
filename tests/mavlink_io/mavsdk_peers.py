"""MAVSDK (PyPI ``mavsdk`` 4.x, the C++ library over ctypes) as a third-party autopilot
for our client's tests: its mission_raw_server, action_server and telemetry_server.

Not a test module (no ``test_`` prefix): imported by the client tests in this folder.
"""

from __future__ import annotations

import threading
import time

import mavsdk
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action_server.action_server import ActionServer
from mavsdk.plugins.mission_raw_server.mission_raw_server import MissionRawServer
from mavsdk.plugins.telemetry_server.telemetry_server import TelemetryServer


def _quiet(level, message, file, line) -> bool:
    return level < mavsdk.LogLevel.WARN  # keep warnings and errors on stderr


mavsdk.log_subscribe(_quiet)


class MavsdkAutopilot:
    """A MAVSDK autopilot (system ``system_id``, component 1) sending to ``udpout``.

    ``received`` collects ``(result, [mission items])`` for every incoming transfer.
    """

    def __init__(self, gcs_port: int, system_id: int = 1, *, servers: tuple[str, ...] = (
            "mission",)) -> None:
        cfg = Configuration.create_with_component_type(ComponentType.AUTOPILOT)
        cfg.system_id = system_id
        cfg.component_id = 1
        self.mavsdk = Mavsdk(cfg)
        self._cfg = cfg
        self.url = f"udpout://127.0.0.1:{gcs_port}"
        self._connection = self.mavsdk.add_any_connection_with_handle(self.url)
        component = self.mavsdk.server_component()
        self.received: list[tuple[object, list]] = []
        self._got = threading.Condition()
        self.mission = self.action = self.telemetry = None
        if "mission" in servers:
            self.mission = MissionRawServer(component)
            self.mission.subscribe_incoming_mission(self._on_mission)
        if "action" in servers:
            self.action = ActionServer(component)
        if "telemetry" in servers:
            self.telemetry = TelemetryServer(component)

    def _on_mission(self, result, plan, _user_data) -> None:
        with self._got:
            self.received.append((result, list(plan.mission_items)))
            self._got.notify_all()

    def wait_received(self, count: int, timeout_s: float = 5.0) -> list[tuple[object, list]]:
        deadline = time.monotonic() + timeout_s
        with self._got:
            while len(self.received) < count and time.monotonic() < deadline:
                self._got.wait(deadline - time.monotonic())
            return list(self.received)

    def disconnect(self) -> None:
        """Stop talking (heartbeats too): the vehicle goes silent."""
        if self._connection is not None:
            self.mavsdk.remove_connection(self._connection)
            self._connection = None

    def reconnect(self) -> None:
        if self._connection is None:
            self._connection = self.mavsdk.add_any_connection_with_handle(self.url)

    def close(self) -> None:
        self.mavsdk.destroy()
        self._cfg.destroy()

    def __enter__(self) -> MavsdkAutopilot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
