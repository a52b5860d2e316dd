"""The deployment shape: each agent a separate process (``python -m
fleet.onboard``) on its vehicle's companion link, the vehicles simulated
(they route the TUNNEL frames like autopilots) and losing 10 % of the frames both ways,
the ground station routing between the vehicles' links."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from onboard_support import assert_same_agreement, ground_agreement, write_fleet

from fleet.exit_codes import ExitCode
from fleet.onboard import negotiate_onboard
from fleet.onboard.agent_process import EXIT_CODES, AgentStatus
from mavlink_io.gcs import GroundStation
from mavlink_io.sim import SimVehicle, SimVehicleConfig


@pytest.mark.slow
def test_agent_processes_behind_lossy_simulated_vehicles_agree_as_ground_mode(tmp_path):
    config = write_fleet(tmp_path, agent_timeout_s=10.0)
    sims = [SimVehicle(SimVehicleConfig(system_id=i + 1, home=(*v.start_deg, 600.0), seed=i))
            for i, v in enumerate(config.vehicles)]
    processes: list[subprocess.Popen[str]] = []
    try:
        for sim in sims:
            sim.start()
            sim.faults.loss_rate = 0.10
        processes = [
            subprocess.Popen(
                [sys.executable, "-m", "fleet.onboard", str(config.path),
                 "--vehicle", v.name, "--connect", sim.connection_string, "--timeout", "60",
                 "--json"],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for v, sim in zip(config.vehicles, sims, strict=True)
        ]
        with GroundStation([s.connection_string for s in sims], route_between_links=True,
                           lost_after_s=10.0) as gcs:
            gcs.wait_for_vehicles(3, timeout_s=10.0)
            result = negotiate_onboard(config, gcs, join_timeout_s=30.0)
        outputs = [p.communicate(timeout=60) for p in processes]
    finally:
        for p in processes:
            if p.poll() is None:
                p.kill()
                p.wait()
        for sim in sims:
            sim.close()
    assert [p.returncode for p in processes] == [EXIT_CODES[AgentStatus.AGREED]] * 3, outputs
    reports = [json.loads(out.strip().splitlines()[-1]) for out, _ in outputs]
    assert [r["vehicle_name"] for r in reports] == ["hexa", "quad", "wing"]
    assert {r["status"] for r in reports} == {"agreed"}
    assert {r["session_id"] for r in reports} == {result.session_id}
    assert sum(r["tunnel"]["retransmissions"] for r in reports) > 0  # the loss was real
    ground = ground_agreement(config)
    assert_same_agreement(result.agreement, ground)
    # The agents' claims are the session's; the cut bargains run at the station
    # (docs/division.md, "On board"), which the agreement above compares with ground mode.
    assert result.joined == ("hexa", "quad", "wing") and result.consistent


def test_the_agent_command_reports_bad_input_with_its_exit_codes(tmp_path):
    config = write_fleet(tmp_path)
    run = [sys.executable, "-m", "fleet.onboard", str(config.path)]
    unknown = subprocess.run(run + ["--vehicle", "blimp", "--connect", "udpout:127.0.0.1:9"],
                             capture_output=True, text=True, timeout=60)
    bad_link = subprocess.run(run + ["--vehicle", "quad", "--connect", "udp:nowhere"],
                              capture_output=True, text=True, timeout=60)
    alone = subprocess.run(run + ["--vehicle", "quad", "--connect", "udpout:127.0.0.1:9",
                                  "--timeout", "0.3"], capture_output=True, text=True,
                           timeout=60)
    assert unknown.returncode == ExitCode.CONFIG and "no vehicle named 'blimp'" in unknown.stderr
    assert unknown.stderr.count("\n") == 1  # one line, no traceback
    assert bad_link.returncode == ExitCode.CONFIG and "bad connection string" in bad_link.stderr
    assert alone.returncode == EXIT_CODES[AgentStatus.NO_SESSION]
    assert "no_session" in alone.stdout
