"""``fleet keys``: generate, provision and clear a signing key, as a user runs it."""

from __future__ import annotations

import json
import stat
import subprocess
import sys
from dataclasses import replace

import pytest
from fleet_files import write_fleet

from fleet.config import load_fleet
from fleet.exit_codes import ExitCode
from fleet.keys import provision
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.simulation import SimOptions, simulated_fleet


def fleet(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fleet.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


def homes(config):
    survey = load_survey(config)
    return {n: (p.latitude_deg, p.longitude_deg)
            for n, p in starts_from_config(config, survey).items()}


def test_generate_writes_a_private_hex_key_and_never_overwrites_without_force(tmp_path):
    key = tmp_path / "fleet.key"
    out = fleet("keys", "generate", str(key))
    assert out.returncode == 0, out.stderr
    text = key.read_text()
    assert len(text.strip()) == 64 and int(text, 16) >= 0 and text.endswith("\n")
    assert stat.S_IMODE(key.stat().st_mode) == 0o600
    again = fleet("keys", "generate", str(key))
    assert again.returncode == ExitCode.CONFIG and "--force" in again.stderr
    assert key.read_text() == text  # untouched
    forced = fleet("keys", "generate", str(key), "--force")
    assert forced.returncode == 0 and key.read_text() != text
    assert stat.S_IMODE(key.stat().st_mode) == 0o600


def test_provision_needs_a_signing_section(tmp_path):
    out = fleet("keys", "provision", str(write_fleet(tmp_path)), "--json")
    assert out.returncode == ExitCode.CONFIG
    assert "no [signing] key_file" in json.loads(out.stdout)["error"]
    assert len([x for x in out.stderr.splitlines() if "error" in x]) == 1


def test_provision_reports_each_vehicle_that_never_answers(tmp_path):
    out = fleet("keys", "provision", str(write_fleet(tmp_path, vehicles=2, signed=True)),
                "--timeout", "0.5", "--json")
    assert out.returncode == ExitCode.LINK, out.stderr
    payload = json.loads(out.stdout)
    assert payload["exit_code"] == 4 and payload["action"] == "provision"
    assert [v["confirmed"] for v in payload["vehicles"]] == [False, False]
    assert all("no heartbeat" in v["detail"] and "--over-key" in v["detail"]
               for v in payload["vehicles"])


@pytest.mark.slow
def test_a_vehicle_that_signs_with_another_key_is_reported_with_what_to_do(tmp_path):
    # It takes nothing unsigned (as ArduPilot on any channel but 0): not even the
    # heartbeats that would make it answer us, so no key can be sent without the old one.
    config = load_fleet(write_fleet(tmp_path, vehicles=1, signed=True))
    with simulated_fleet(config, homes(config), SimOptions()) as sims:
        sims.vehicles[0].faults.require_signing(bytes(range(32)))
        (result,) = provision(config, timeout_s=3.0)
    assert not result.confirmed
    assert "no heartbeat" in result.detail and "pass its key with --over-key" in result.detail


@pytest.mark.slow
def test_provision_then_clear_against_the_simulator(tmp_path):
    path = write_fleet(tmp_path, vehicles=2, signed=True)
    config = load_fleet(path)
    # The vehicles start with no key (as from the factory): the fleet file's key is not
    # theirs until it is provisioned.
    unkeyed = replace(config, signing_key_file=None)
    with simulated_fleet(unkeyed, homes(config), SimOptions()) as sims:
        out = fleet("keys", "provision", str(path), "--json")
        assert out.returncode == 0, out.stderr
        assert all(v["confirmed"] for v in json.loads(out.stdout)["vehicles"])
        # Provisioned: a signed link works, and the vehicles reject unsigned frames.
        again = fleet("keys", "provision", str(path), "--over-key",
                      str(tmp_path / "fleet.key"), "--json")
        assert again.returncode == 0, again.stderr
        cleared = fleet("keys", "clear", str(path), "--json")
        assert cleared.returncode == 0, cleared.stderr
        assert all(v["detail"] == "signing cleared" for v in json.loads(cleared.stdout)["vehicles"])
        assert all(s.link_stats().bad_signature_rejected == 0 for s in sims.vehicles)
