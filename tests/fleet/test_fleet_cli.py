"""The ``fleet`` command line as a user runs it: real processes, exit codes, --json."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from fleet_files import write_fleet

from fleet.config import load_fleet
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.simulation import SimOptions, simulated_fleet
from missions.files import read_qgc_plan_mission, read_waypoints


def fleet(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fleet.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


def test_help_lists_every_command_and_each_has_an_example():
    out = fleet("--help")
    assert out.returncode == 0
    for name in ("sim", "plan", "run", "agent", "keys", "review", "demo"):
        assert name in out.stdout
        sub = fleet(name, "--help")
        assert sub.returncode == 0 and "example:" in sub.stdout, name
    assert "exit codes" in out.stdout


def test_plan_writes_missions_partition_and_recording(tmp_path):
    path = write_fleet(tmp_path)
    out = fleet("plan", str(path), "--out", str(tmp_path / "plans"), "--json")
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary["outcome"] == "agreed"
    assert summary["G_repaired_over_dim_T"] == pytest.approx(1.0, abs=1e-6)
    assert {v["name"] for v in summary["vehicles"]} == {"hexa", "quad", "wing"}
    for v in summary["vehicles"]:
        plan = read_qgc_plan_mission(tmp_path / "plans" / f"{v['name']}.plan")
        wps = read_waypoints(tmp_path / "plans" / f"{v['name']}.waypoints")
        assert len(plan.items) == len(wps.items) == v["items"]
    assert (tmp_path / "plans" / "partition.geojson").is_file()
    review = fleet("review", str(tmp_path / "plans" / "plan.rrd"), "--json")
    assert review.returncode == 0, review.stderr
    data = json.loads(review.stdout)
    assert data["kind"] == "plan" and data["negotiation"]["messages_count"] == summary["steps"]


def test_same_seed_same_plan(tmp_path):
    path = write_fleet(tmp_path)
    a = json.loads(fleet("plan", str(path), "--out", str(tmp_path / "a"), "--json").stdout)
    b = json.loads(fleet("plan", str(path), "--out", str(tmp_path / "b"), "--json").stdout)
    strip = ("negotiation_wall_time_s", "files")
    assert {k: v for k, v in a.items() if k not in strip} == \
        {k: v for k, v in b.items() if k not in strip}


@pytest.mark.parametrize(
    ("mutate", "code", "needle"),
    [
        (lambda t: t.replace("cruise_speed_m_s", "crusie_speed_m_s", 1), 3, "did you mean"),
        (lambda t: t.replace('area = "field.geojson"', 'area = "nope.geojson"'), 3,
         "file not found"),
        (lambda t: t.replace("udpout:127.0.0.1", "udpx:127.0.0.1", 1), 3, "connection"),
    ],
)
def test_bad_input_is_one_line_with_its_exit_code(tmp_path, mutate, code, needle):
    path = write_fleet(tmp_path)
    path.write_text(mutate(path.read_text()))
    out = fleet("run", str(path), "--connect-timeout", "1", "--json")
    assert out.returncode == code, (out.returncode, out.stderr)
    lines = [line for line in out.stderr.splitlines() if "error" in line]
    assert len(lines) == 1 and needle in lines[0].lower(), out.stderr
    assert "Traceback" not in out.stderr


def test_no_vehicle_reachable_is_a_link_failure(tmp_path):
    out = fleet("run", str(write_fleet(tmp_path)), "--connect-timeout", "1")
    assert out.returncode == 4, out.stderr
    assert "no vehicle answered" in out.stderr and "Traceback" not in out.stderr


def test_review_of_a_broken_file(tmp_path):
    bad = tmp_path / "x.rrd"
    bad.write_bytes(b"not a recording")
    out = fleet("review", str(bad))
    assert out.returncode == 3 and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_run_json_against_simulated_vehicles(tmp_path):
    path = write_fleet(tmp_path, vehicles=3)
    config = load_fleet(path)
    survey = load_survey(config)
    homes = {n: (p.latitude_deg, p.longitude_deg)
             for n, p in starts_from_config(config, survey).items()}
    with simulated_fleet(config, homes, SimOptions(time_scale=100, position_rate_hz=40)):
        out = fleet("run", str(path), "--start", "--json", "--out", str(tmp_path / "run"))
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary["all_verified"] and summary["covered_fraction"] >= 0.99
    assert all(v["verified"] and v["finished"] for v in summary["vehicles"])
    assert (tmp_path / "run" / "run.rrd").is_file()


@pytest.mark.slow
def test_sim_command_serves_the_fleet_until_its_duration(tmp_path):
    from mavlink_io.gcs import GroundStation

    path = write_fleet(tmp_path, vehicles=2)
    proc = subprocess.Popen([sys.executable, "-m", "fleet.cli", "sim", str(path),
                             "--duration", "6"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        # The duration runs from when both vehicles say they serve, however slow the start.
        lines = [proc.stdout.readline() for _ in range(2)]
        config = load_fleet(path)
        with GroundStation([v.connection for v in config.vehicles]) as gcs:
            found = gcs.wait_for_vehicles(2, timeout_s=5)
        assert sorted(v.system_id for v in found) == [1, 2]
        lines += proc.stdout.readlines()
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == 0
    assert any("hexa" in line and "udpout:127.0.0.1" in line for line in lines)


@pytest.mark.slow
def test_demo_runs_end_to_end_and_writes_its_recording(tmp_path):
    # At 60x rather than the default 25x: the same demo in 24 s instead of 42 s, the
    # suite's longest test (flown coverage 0.9969 at both speeds).
    out = fleet("demo", "--out", str(tmp_path), "--json", "--time-scale", "60", timeout=120)
    assert out.returncode == 0, out.stderr
    review = json.loads(out.stdout)
    assert review["kind"] == "demo"
    assert sorted(review["no_fly_zones"]) == ["wing"]
    assert all(u["verified"] for u in review["uploads"].values())
    assert len(review["uploads"]) == 3
    assert review["covered_fraction"] >= 0.995
    assert (tmp_path / "demo.rrd").is_file()
