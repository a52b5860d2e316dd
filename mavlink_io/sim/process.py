"""Simulated vehicles in a child process (``python -m mavlink_io.sim``).

A ground station and its simulators in one Python process share one interpreter lock:
eight simulated vehicles then slow the ground station they are meant to measure.
:class:`SimFleetProcess` starts the fleet in its own process, reads the connection
strings it prints, and stops it (closing its stdin) on exit.

Example:
    >>> with SimFleetProcess(count=2, autopilots=["px4"]) as fleet:
    ...     sorted(fleet.connection_strings)
    [1, 2]
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Sequence

from mavlink_io.sim.config import SimConfigError


class SimFleetProcess:
    """``count`` simulated vehicles served by child Python processes: one for the whole
    fleet, or one per vehicle (``process_per_vehicle``) so they use every core."""

    def __init__(self, count: int = 1, *, autopilots: Sequence[str] = ("ardupilot",),
                 time_scale: float = 1.0, seed: int = 0, shared_udp_port: int | None = None,
                 tcp: bool = False, quiet_telemetry: bool = False,
                 home: tuple[float, float, float] | None = None,
                 process_per_vehicle: bool = False, extra_args: Sequence[str] = ()) -> None:
        if process_per_vehicle and shared_udp_port is not None:
            raise SimConfigError("a shared UDP port needs the whole fleet in one process")
        common = ["--time-scale", str(time_scale), "--seed", str(seed), "--json"]
        if shared_udp_port is not None:
            common += ["--shared-port", str(shared_udp_port)]
        if tcp:
            common.append("--tcp")
        if quiet_telemetry:
            common.append("--quiet-telemetry")
        if home is not None:
            common += ["--home", ",".join(str(v) for v in home)]
        common += list(extra_args)
        if process_per_vehicle:
            # Vehicle k (from 1) gets the autopilot the whole fleet would have given it.
            self._commands = [
                ["--count", "1", "--first-system-id", str(k),
                 "--autopilot", autopilots[(k - 1) % len(autopilots)], *common]
                for k in range(1, count + 1)]
        else:
            self._commands = [["--count", str(count), "--autopilot", ",".join(autopilots),
                               *common]]
        self._procs: list[subprocess.Popen[str]] = []
        self.connection_strings: dict[int, str] = {}
        self.tcp_connection_strings: dict[int, str] = {}
        self.shared_connection_string: str | None = None

    def start(self) -> SimFleetProcess:
        try:
            for command in self._commands:
                self._procs.append(subprocess.Popen(
                    [sys.executable, "-m", "mavlink_io.sim", *command], stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
            for proc in self._procs:
                self._read_addresses(proc)
        except BaseException:
            self.close()
            raise
        return self

    def _read_addresses(self, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None and proc.stderr is not None
        line = proc.stdout.readline()  # the child prints one JSON line once it listens
        if not line:
            err = proc.stderr.read().strip()
            last = err.splitlines()[-1] if err else "no output"
            raise SimConfigError(f"the simulator process did not start: {last}")
        info = json.loads(line)
        self.connection_strings.update({int(k): v for k, v in info["vehicles"].items()})
        self.tcp_connection_strings.update({int(k): v for k, v in info.get("tcp", {}).items()})
        self.shared_connection_string = info.get("shared")

    def close(self) -> None:
        procs, self._procs = self._procs, []
        for proc in procs:
            if proc.stdin is not None:
                proc.stdin.close()  # a child exits when its stdin closes
        for proc in procs:
            try:
                proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5.0)
            for stream in (proc.stdout, proc.stderr):
                if stream is not None:
                    stream.close()

    def __enter__(self) -> SimFleetProcess:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()
