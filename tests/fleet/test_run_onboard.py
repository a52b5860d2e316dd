"""`fleet run` with the negotiation on board: one agent per vehicle, offers over TUNNEL
through the simulated vehicles, the same agreement as at the ground station."""

from __future__ import annotations

import threading

import pytest
from fleet_files import write_fleet

from fleet.config import load_fleet
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.onboard.agent_process import run_agent
from fleet.planning import negotiate_ground
from fleet.recording import Recorder, read_run
from fleet.run import FleetRun, RunOptions
from fleet.run_recorder import RunRecorder
from fleet.simulation import SimOptions, simulated_fleet

pytestmark = pytest.mark.slow


def test_onboard_run_agrees_like_ground_mode_and_uploads(tmp_path):
    config = load_fleet(write_fleet(tmp_path, mode="onboard"))
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    homes = {n: (p.latitude_deg, p.longitude_deg) for n, p in starts.items()}
    ground = negotiate_ground(config, survey, starts)
    outcomes: dict[str, object] = {}
    with simulated_fleet(config, homes, SimOptions(time_scale=10)):
        agents = [
            threading.Thread(target=lambda v=v: outcomes.__setitem__(
                v.name, run_agent(config, v.name, v.connection, timeout_s=30)), daemon=True)
            for v in config.vehicles
        ]
        for t in agents:
            t.start()
        with Recorder(tmp_path / "run.rrd") as recorder:
            result = FleetRun(config, RunRecorder(recorder),
                              options=RunOptions(start=False, connect_timeout_s=10)).run()
        for t in agents:
            t.join(timeout=30)
    assert result.all_verified
    onboard = result.plan.agreement
    assert sorted(onboard.claims) == sorted(ground.claims)
    for name, claim in ground.claims.items():
        assert onboard.claims[name] == pytest.approx(claim, abs=1e-6)
    assert sorted(outcomes) == sorted(v.name for v in config.vehicles)
    # The ground station's recording holds no private zone in on-board mode.
    assert read_run(tmp_path / "run.rrd").no_fly_zones == {}


def test_fleet_agent_processes_and_fleet_run_in_onboard_mode(tmp_path):
    import json
    import subprocess
    import sys

    config = load_fleet(write_fleet(tmp_path, mode="onboard", vehicles=2))
    survey = load_survey(config)
    homes = {n: (p.latitude_deg, p.longitude_deg)
             for n, p in starts_from_config(config, survey).items()}
    with simulated_fleet(config, homes, SimOptions(time_scale=10)):
        agents = {
            v.name: subprocess.Popen(
                [sys.executable, "-m", "fleet.cli", "agent", "--connect", v.connection,
                 "--vehicle", v.name, "--timeout", "40", "--json", str(config.path)],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for v in config.vehicles
        }
        try:
            run = subprocess.run([sys.executable, "-m", "fleet.cli", "run", str(config.path),
                                  "--json", "--out", str(tmp_path / "gcs")],
                                 capture_output=True, text=True, timeout=90)
        finally:
            outputs = {n: p.communicate(timeout=60) for n, p in agents.items()}
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["all_verified"]
    for name, (out, err) in outputs.items():
        assert agents[name].returncode == 0, err
        assert json.loads(out)["status"] == "agreed"
    # Each agent recorded its own side, with its own private zone only.
    owner = config.vehicles[-1].name
    own = read_run(config.output_folder / f"agent-{owner}.rrd")
    other = read_run(config.output_folder / f"agent-{config.vehicles[0].name}.rrd")
    assert own.no_fly_zones == {owner: 1} and other.no_fly_zones == {}
