"""Real autopilots as test peers: ArduPilot SITL and PX4 SITL (SIH) processes on loopback.

Nothing here builds an autopilot. The binaries are named by environment variables, and a
test that needs one is skipped when its variable is unset:

====================================  =====================================================
``FLEET_SITL_ARDUCOPTER``             an ``arducopter`` SITL binary (``build/sitl/bin``)
``FLEET_SITL_ARDUPLANE``              an ``arduplane`` SITL binary
``FLEET_SITL_ARDUPILOT_DEFAULTS_DIR``  ArduPilot's ``Tools/autotest`` folder (its
                                      ``default_params/copter.parm`` and ``models/plane.parm``
                                      are the stock defaults ``sim_vehicle.py`` loads); when
                                      unset it is looked for beside the binary's source tree
``FLEET_SITL_PX4``                    a PX4 SITL build folder (``build/px4_sitl_*``, holding
                                      ``bin/px4`` and ``etc/``), run with the SIH simulator
====================================  =====================================================

Each process gets its own working folder, instance number (ports) and system id, and is
stopped with its whole process group when the test ends. Stock parameters only: the
ArduPilot processes load the same default files ``sim_vehicle.py`` loads
(``Tools/autotest/pysim/vehicleinfo.py``) and nothing else; PX4 runs its own airframe
start-up script (``ROMFS/px4fmu_common/init.d-posix/airframes/10040_sihsim_quadx``).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import pytest


@dataclass(frozen=True)
class Home:
    """Where the simulated vehicle boots: degrees, metres above mean sea level, degrees."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float = 600.0
    heading_deg: float = 0.0

    def ardupilot_arg(self) -> str:
        return (f"{self.latitude_deg:.7f},{self.longitude_deg:.7f},"
                f"{self.altitude_amsl_m:.1f},{self.heading_deg:.0f}")


def binary_from_env(variable: str) -> Path:
    """The path an environment variable names, or skip the test saying how to run it."""
    value = os.environ.get(variable)
    if not value:
        pytest.skip(f"set {variable} to a SITL binary to run the real-autopilot tests")
    path = Path(value)
    if not path.exists():
        pytest.fail(f"{variable}={value}: no such file")
    return path


def ardupilot_defaults(binary: Path, relative: str) -> Path:
    """A stock defaults file: from FLEET_SITL_ARDUPILOT_DEFAULTS_DIR, or the source tree the
    binary was built in (``<tree>/build/sitl/bin/<binary>``)."""
    root = os.environ.get("FLEET_SITL_ARDUPILOT_DEFAULTS_DIR")
    folder = Path(root) if root else binary.resolve().parents[3] / "Tools" / "autotest"
    path = folder / relative
    if not path.exists():
        pytest.fail(f"stock defaults {path} not found: set FLEET_SITL_ARDUPILOT_DEFAULTS_DIR "
                    "to ArduPilot's Tools/autotest folder")
    return path


def _wait_for_tcp(port: int, process: subprocess.Popen[bytes], log: Path,
                  timeout_s: float) -> None:
    """Wait until the process listens on ``port``, without connecting to it (SITL's SERIAL0
    waits for its first client, and that client should be the code under test)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"SITL exited with {process.returncode}: see {log}")
        text = log.read_text(errors="replace") if log.exists() else ""
        if f"bind port {port}" in text or "Waiting for connection" in text:
            return
        time.sleep(0.1)
    raise RuntimeError(f"SITL did not open TCP port {port} within {timeout_s} s: see {log}")


class SitlProcess:
    """One SITL process; a context manager that stops it (and its children) on exit."""

    def __init__(self, argv: list[str], *, cwd: Path, env: dict[str, str] | None = None,
                 name: str) -> None:
        self.argv = argv
        self.cwd = cwd
        self.name = name
        self.log = cwd / f"{name}.log"
        self._env = {**os.environ, **(env or {})}
        self.process: subprocess.Popen[bytes] | None = None

    def __enter__(self) -> SitlProcess:
        self.cwd.mkdir(parents=True, exist_ok=True)
        with self.log.open("wb") as out:
            # A process group of its own, so stopping it stops what it started too.
            self.process = subprocess.Popen(self.argv, cwd=self.cwd, env=self._env,
                                            stdout=out, stderr=subprocess.STDOUT,
                                            stdin=subprocess.DEVNULL, start_new_session=True)
        return self

    def stop(self) -> None:
        if self.process is None or self.process.poll() is not None:
            return
        os.killpg(self.process.pid, signal.SIGTERM)
        try:
            self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(timeout=5)

    def kill(self) -> None:
        """Kill it at once, as a vehicle lost mid-survey."""
        if self.process is not None and self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(timeout=5)

    def __exit__(self, *exc: object) -> None:
        self.stop()


def ardupilot_sitl(binary: Path, *, model: str, defaults: Path, instance: int, system_id: int,
                   home: Home, folder: Path, speedup: float = 1.0) -> tuple[SitlProcess, str]:
    """An ArduPilot SITL process as ``sim_vehicle.py`` starts it, and the connection string
    of its SERIAL0 (TCP 5760 + 10 × instance)."""
    argv = [str(binary), "--wipe", "--model", model, "--speedup", f"{speedup:g}",
            "--defaults", str(defaults), "--instance", str(instance),
            "--sysid", str(system_id), "--home", home.ardupilot_arg()]
    process = SitlProcess(argv, cwd=folder / f"{model}-{instance}", name="sitl")
    return process, f"tcp:127.0.0.1:{5760 + 10 * instance}"


def wait_listening(process: SitlProcess, connection: str, timeout_s: float = 30.0) -> None:
    """Wait until an ArduPilot SITL process listens on the TCP port of ``connection``."""
    assert process.process is not None
    port = int(connection.rsplit(":", 1)[1])
    _wait_for_tcp(port, process.process, process.log, timeout_s)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def px4_sih(build: Path, *, instance: int, home: Home, folder: Path,
            airframe: int = 10040) -> tuple[SitlProcess, str]:
    """A PX4 SITL process with the SIH simulator (no Gazebo), and the connection string a
    ground station uses for it.

    PX4's GCS link sends from UDP 18570 + instance to 14550 and locks onto the first
    sender's address (``src/modules/mavlink/mavlink_receiver.cpp``), so the ground station
    listens (``udpin:127.0.0.1:14550``) rather than sending to 18570.
    """
    rootfs = folder / f"px4-{instance}"
    rootfs.mkdir(parents=True, exist_ok=True)
    env = {
        "PX4_SYS_AUTOSTART": str(airframe),
        "PX4_SIMULATOR": "sihsim",
        "PX4_HOME_LAT": f"{home.latitude_deg:.7f}",
        "PX4_HOME_LON": f"{home.longitude_deg:.7f}",
        "PX4_HOME_ALT": f"{home.altitude_amsl_m:.1f}",
        "HEADLESS": "1",
    }
    argv = [str(build / "bin" / "px4"), "-i", str(instance), "-d", str(build / "etc")]
    return SitlProcess(argv, cwd=rootfs, env=env, name="px4"), "udpin:127.0.0.1:14550"
