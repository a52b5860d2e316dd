"""`fleet run` end to end against real autopilots (opt-in, see sitl_process.py).

Three stock ArduCopter SITL quads on TCP survey a field; one of them is killed mid-survey
and its remainder is renegotiated; a run that times out leaves every vehicle in RTL; a
single PX4 SIH quad flies without a negotiation. No parameter is changed beyond what
`fleet` itself sends. The checks after a run read the vehicles with plain pymavlink
(third-party code), not with our client.
"""

from __future__ import annotations

import json
import math
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from sitl_process import (
    Home,
    SitlProcess,
    ardupilot_defaults,
    ardupilot_sitl,
    binary_from_env,
    px4_sih,
    wait_listening,
)

pytestmark = [pytest.mark.sitl, pytest.mark.slow, pytest.mark.timeout(1500)]

LAT0, LON0 = 40.4500, -3.7500
M_LAT = 111_132.0
M_LON = 111_320.0 * math.cos(math.radians(LAT0))
FIELD_M = [(0, 0), (240, 0), (240, 100), (160, 100), (160, 180), (0, 180)]  # an L, 0.035 km²
COPTER_CUSTOM_MODE = {"RTL": 6, "LAND": 9, "AUTO": 3, "LOITER": 5}
INSTANCE_BASE = 40  # SITL ports 6160+: clear of a developer's own SITL on 5760


def lonlat(x_m: float, y_m: float) -> list[float]:
    return [round(LON0 + x_m / M_LON, 8), round(LAT0 + y_m / M_LAT, 8)]


def write_field(folder: Path) -> None:
    ring = [lonlat(*p) for p in [*FIELD_M, FIELD_M[0]]]
    (folder / "field.geojson").write_text(json.dumps({"type": "Polygon",
                                                      "coordinates": [ring]}))


def home_for(index: int) -> Home:
    """Starts 15 m apart just south-west of the field, as a team unloaded at one spot."""
    lon, lat = lonlat(-20.0 + 15.0 * index, -20.0)
    return Home(lat, lon, 600.0, 0.0)


def write_fleet(folder: Path, vehicles: list[tuple[str, str, str]],
                mode: str = "ground") -> Path:
    """``vehicles``: (name, connection, autopilot). Starts come from the vehicles."""
    write_field(folder)
    lines = ["[survey]", 'area = "field.geojson"', "altitude_m = 25", "",
             "[negotiation]", f'mode = "{mode}"', "seed = 3", "agent_timeout_s = 20", "",
             "[output]", 'folder = "out"', ""]
    for i, (name, connection, autopilot) in enumerate(vehicles):
        home = home_for(i)
        lines += ["[[vehicles]]", f'name = "{name}"', f'connection = "{connection}"',
                  f"system_id = {i + 1}", f'autopilot = "{autopilot}"',
                  "cruise_speed_m_s = 6", "endurance_s = 1200", "swath_m = 30",
                  f"start = [{home.latitude_deg}, {home.longitude_deg}]", ""]
    path = folder / "fleet.toml"
    path.write_text("\n".join(lines))
    return path


def fleet_command(*args: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from fleet.cli import main; sys.exit(main())",
            *args]


class FleetRunProcess:
    """``fleet run`` in a child process; its stderr lines are kept as they come."""

    def __init__(self, args: list[str], cwd: Path) -> None:
        self.proc = subprocess.Popen(fleet_command(*args), cwd=cwd, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))

    def wait_for_line(self, pattern: str, timeout_s: float) -> re.Match[str]:
        deadline = time.monotonic() + timeout_s
        regex = re.compile(pattern)
        while time.monotonic() < deadline:
            for line in list(self.lines):
                m = regex.search(line)
                if m:
                    return m
            if self.proc.poll() is not None:
                break
            time.sleep(0.2)
        raise AssertionError(f"no line matching {pattern!r}; the run said:\n" +
                             "\n".join(self.lines[-40:]))

    def result(self, timeout_s: float) -> tuple[int, dict]:
        out, _ = self.proc.communicate(timeout=timeout_s)
        self._reader.join(timeout=5)
        try:
            summary = json.loads(out)
        except json.JSONDecodeError:
            raise AssertionError(f"--json printed no JSON object: {out!r}; stderr:\n" +
                                 "\n".join(self.lines[-40:])) from None
        # What the run measured, for the record (pytest -s shows it).
        print(json.dumps({"exit_code": self.proc.returncode, "outcome": summary.get("outcome"),
                          "covered_fraction": summary.get("covered_fraction"),
                          "renegotiations": summary.get("renegotiations"),
                          "wall_time_s": summary.get("wall_time_s"),
                          "vehicles": [{k: v.get(k) for k in ("name", "state", "attempts",
                                                              "verified", "flown_m")}
                                       for v in summary.get("vehicles", [])]}))
        return self.proc.returncode, summary


def flown_against_predicted(summary: dict, cwd: Path) -> dict[str, dict]:
    """Per vehicle, ``fleet review --json``'s planned against flown figures of the run's
    recording: predicted and flown (airborne) time, their ratio, own-piece coverage and
    cross-track p95. Printed for the record (pytest -s)."""
    done = subprocess.run(fleet_command("review", summary["recording"], "--json"), cwd=cwd,
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    vehicles = json.loads(done.stdout)["plan_vs_flown"]["vehicles"]
    figures = {}
    for name, v in vehicles.items():
        predicted, flown = v["predicted_flight_time_s"], v["flown_flight_time_s"]
        figures[name] = {
            "predicted_s": round(predicted, 1), "flown_s": round(flown, 1),
            "time_ratio": round(flown / predicted, 3),
            "covered_fraction_of_piece": v["covered_fraction_of_piece"],
            "cross_track_p95_m": v["cross_track_p95_m"]}
    print(json.dumps({"plan_vs_flown": figures}))
    return figures


def copter_mode_after(connection: str, timeout_s: float = 30.0) -> tuple[int, bool]:
    """(custom_mode, armed) of the vehicle behind an ArduPilot SITL SERIAL0, read with
    plain pymavlink after the run has closed its link."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(connection, source_system=250)
    try:
        hb = m.wait_heartbeat(timeout=timeout_s)
        assert hb is not None, f"no heartbeat from {connection} after the run"
        return int(hb.custom_mode), bool(hb.base_mode & 128)
    finally:
        m.close()


@pytest.fixture
def three_copters(tmp_path):
    binary = binary_from_env("FLEET_SITL_ARDUCOPTER")
    defaults = ardupilot_defaults(binary, "default_params/copter.parm")
    processes: list[tuple[SitlProcess, str]] = []
    try:
        for i in range(3):
            proc, conn = ardupilot_sitl(binary, model="quad", defaults=defaults,
                                        instance=INSTANCE_BASE + i, system_id=i + 1,
                                        home=home_for(i), folder=tmp_path)
            proc.__enter__()
            processes.append((proc, conn))
        for proc, conn in processes:
            wait_listening(proc, conn)
        fleet = write_fleet(tmp_path, [(f"quad{i + 1}", conn, "ardupilot")
                                       for i, (_, conn) in enumerate(processes)])
        yield fleet, processes
    finally:
        for proc, _ in processes:
            proc.stop()


def test_three_stock_arducopters_survey_the_field(three_copters, tmp_path):
    fleet, processes = three_copters
    run = FleetRunProcess(["run", str(fleet), "--start", "--json", "--position-rate", "10",
                           "--connect-timeout", "120", "--survey-timeout", "900"], tmp_path)
    code, summary = run.result(timeout_s=1300)
    assert code == 0, (summary.get("error"), run.lines[-30:])
    assert summary["outcome"] == "ok"
    for v in summary["vehicles"]:
        assert v["verified"] and v["attempts"] == 1, v  # verified on the first attempt
        assert v["state"] == "done", v
    assert summary["covered_fraction"] >= 0.999
    for name in ("quad1.plan", "quad2.plan", "quad3.plan", "partition.geojson"):
        assert (tmp_path / "out" / name).exists()
    # Issue 8's floor: each copter flies within 10 % of its predicted time.
    for name, figures in flown_against_predicted(summary, tmp_path).items():
        assert 0.9 <= figures["time_ratio"] <= 1.1, (name, figures)


def test_a_copter_killed_mid_survey_has_its_remainder_flown_by_the_others(three_copters,
                                                                        tmp_path):
    fleet, processes = three_copters
    run = FleetRunProcess(["run", str(fleet), "--start", "--json", "--position-rate", "10",
                           "--connect-timeout", "120", "--survey-timeout", "900"], tmp_path)
    # Kill quad2 once it is a few items into its survey, watched on its SERIAL1 (the run
    # holds SERIAL0) with plain pymavlink.
    serial1 = processes[1][1].rsplit(":", 1)[0] + f":{5762 + 10 * (INSTANCE_BASE + 1)}"
    watch = SecondLink(serial1, timeout_s=600)
    try:
        watch.wait_for_item(4, timeout_s=600)
    finally:
        watch.close()
    processes[1][0].kill()
    code, summary = run.result(timeout_s=1300)
    by_name = {v["name"]: v for v in summary["vehicles"]}
    assert by_name["quad2"]["state"] == "lost", by_name["quad2"]
    assert summary["renegotiations"] >= 1
    assert summary["covered_fraction"] >= 0.999, (summary["covered_fraction"],
                                                  run.lines[-30:])
    assert code == 0 and summary["outcome"] == "ok", (code, summary.get("error"))
    # The written files follow the renegotiation.
    assert list((tmp_path / "out").glob("quad*.r1.plan"))


def test_a_run_that_times_out_leaves_every_copter_in_rtl(three_copters, tmp_path):
    fleet, processes = three_copters
    run = FleetRunProcess(["run", str(fleet), "--start", "--json", "--position-rate", "10",
                           "--connect-timeout", "120", "--survey-timeout", "25"], tmp_path)
    code, summary = run.result(timeout_s=600)
    assert code == 7 and summary["outcome"] == "timeout", (code, summary.get("error"))
    for _, conn in processes:
        mode, _armed = copter_mode_after(conn)
        assert mode in (COPTER_CUSTOM_MODE["RTL"], COPTER_CUSTOM_MODE["LAND"]), mode


def wait_until_serial1_opens(connection: str, timeout_s: float) -> None:
    """Wait for an ArduPilot SITL's SERIAL1 (``tcp:HOST:PORT``) to accept connections: it
    opens only once SERIAL0 (the run's link) is connected."""
    host, port = connection.split(":")[1], int(connection.rsplit(":", 1)[1])
    deadline = time.monotonic() + timeout_s
    while True:
        with socket.socket() as probe:
            if probe.connect_ex((host, port)) == 0:
                return
        assert time.monotonic() < deadline, f"SITL never opened {connection}"
        time.sleep(1.0)


class SecondLink:
    """A second ground station on an ArduPilot SITL's SERIAL1 (the run holds SERIAL0),
    plain pymavlink: what a test does to the vehicle behind the run's back."""

    def __init__(self, connection: str, timeout_s: float) -> None:
        os.environ.setdefault("MAVLINK20", "1")
        from pymavlink import mavutil

        wait_until_serial1_opens(connection, timeout_s)
        self.m = mavutil.mavlink_connection(connection, source_system=252)
        assert self.m.wait_heartbeat(timeout=30) is not None, f"no heartbeat on {connection}"

    def wait_for_item(self, at_least: int, timeout_s: float) -> None:
        deadline, asked = time.monotonic() + timeout_s, 0.0
        while time.monotonic() < deadline:
            if time.monotonic() - asked > 5.0:
                self.m.mav.command_long_send(self.m.target_system, self.m.target_component,
                                             511, 0, 42, 500_000, 0, 0, 0, 0, 0)
                asked = time.monotonic()
            msg = self.m.recv_match(type="MISSION_CURRENT", blocking=True, timeout=1.0)
            if msg is not None and msg.seq >= at_least:
                return
        raise AssertionError(f"the vehicle never reached mission item {at_least}")

    def set_param(self, name: str, value: float) -> None:
        """PARAM_SET, confirmed by the PARAM_VALUE ArduPilot sends back."""
        from pymavlink import mavutil

        for _ in range(5):
            self.m.mav.param_set_send(self.m.target_system, self.m.target_component,
                                      name.encode(), value, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
            msg = self.m.recv_match(type="PARAM_VALUE", blocking=True, timeout=2.0)
            while msg is not None and msg.param_id != name:
                msg = self.m.recv_match(type="PARAM_VALUE", blocking=True, timeout=2.0)
            if msg is not None and abs(msg.param_value - value) < 1e-3:
                return
        raise AssertionError(f"SITL did not take {name} = {value}")

    def modes_until(self, last: int, timeout_s: float) -> list[int]:
        """The vehicle's modes (custom_mode) as its heartbeats change, until ``last``."""
        seen: list[int] = []
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            mode, _armed = self.mode()
            if not seen or seen[-1] != mode:
                seen.append(mode)
            if mode == last:
                return seen
        raise AssertionError(f"the vehicle never switched to mode {last}: modes {seen}")

    def mode(self) -> tuple[int, bool]:
        def from_vehicle(hb: object) -> bool:  # not the run's heartbeats, routed here
            return (hb.get_srcSystem() == self.m.target_system  # type: ignore[attr-defined]
                    and hb.get_srcComponent() == 1)  # type: ignore[attr-defined]

        hb = self.m.recv_match(type="HEARTBEAT", blocking=True, timeout=10.0)
        while hb is not None and not from_vehicle(hb):
            hb = self.m.recv_match(type="HEARTBEAT", blocking=True, timeout=10.0)
        assert hb is not None, "no heartbeat on the second link"
        return int(hb.custom_mode), bool(hb.base_mode & 128)

    def close(self) -> None:
        self.m.close()


@pytest.fixture
def one_copter(tmp_path):
    binary = binary_from_env("FLEET_SITL_ARDUCOPTER")
    defaults = ardupilot_defaults(binary, "default_params/copter.parm")
    instance = INSTANCE_BASE + 5
    proc, conn = ardupilot_sitl(binary, model="quad", defaults=defaults, instance=instance,
                                system_id=1, home=home_for(0), folder=tmp_path)
    with proc:
        wait_listening(proc, conn)
        fleet = write_fleet(tmp_path, [("quad1", conn, "ardupilot")])
        yield fleet, proc, conn, f"tcp:127.0.0.1:{5762 + 10 * instance}"


def test_onboard_agents_negotiate_through_arducopter_routing(three_copters, tmp_path):
    """negotiation.mode = "onboard": one ``fleet agent`` per vehicle on its ArduCopter's
    SERIAL1 (a companion computer's port), the run on SERIAL0. Offers travel in TUNNEL
    frames through each autopilot's own MAVLink routing and the ground station's router;
    the run collects the agreement, uploads and verifies (no flight), and the agreement
    is the one the ground station reaches with the same seed."""
    fleet, processes = three_copters
    ground = FleetRunProcess(["plan", str(fleet), "--out", "ground", "--json"], tmp_path)
    ground_code, ground_summary = ground.result(timeout_s=300)
    assert ground_code == 0, ground_summary.get("error")
    onboard = write_fleet(tmp_path, [(f"quad{i + 1}", conn, "ardupilot")
                                     for i, (_, conn) in enumerate(processes)], mode="onboard")
    run = FleetRunProcess(["run", str(onboard), "--json", "--connect-timeout", "120"],
                          tmp_path)
    agents: list[subprocess.Popen[str]] = []
    try:
        for i, (_, conn) in enumerate(processes):
            serial1 = conn.rsplit(":", 1)[0] + f":{5762 + 10 * (INSTANCE_BASE + i)}"
            wait_until_serial1_opens(serial1, 120)
            agents.append(subprocess.Popen(
                fleet_command("agent", "--connect", serial1, "--vehicle", f"quad{i + 1}",
                              "--timeout", "300", str(onboard)),
                cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
        code, summary = run.result(timeout_s=600)
        agent_codes = [a.wait(timeout=60) for a in agents]
    finally:
        for a in agents:
            if a.poll() is None:
                a.kill()
                a.wait(timeout=10)
    print(json.dumps({"onboard_exit": code, "agent_exits": agent_codes,
                      "shares": {v["name"]: v.get("share")
                                 for v in (summary.get("plan") or {}).get("vehicles", [])},
                      "ground_shares": {v["name"]: v.get("share")
                                        for v in ground_summary["vehicles"]}}))
    assert code == 0, (summary.get("error"), run.lines[-30:])
    assert agent_codes == [0, 0, 0], [a.stderr.read()[-800:] for a in agents if a.stderr]
    for v in summary["vehicles"]:
        assert v["verified"] and v["attempts"] == 1, v
    # The ground plan starts from the file's starts, the run from the vehicles' own
    # positions (the same points within centimetres).
    ground_shares = {v["name"]: v["share"] for v in ground_summary["vehicles"]}
    for v in summary["plan"]["vehicles"]:
        assert v["share"] == pytest.approx(ground_shares[v["name"]], abs=1e-3), v


def test_a_copter_that_stalls_is_named_held_sent_to_rtl_and_the_run_exits_7(one_copter,
                                                                          tmp_path):
    """A real stall: a wind stronger than the copter can fly against (the simulator's
    SIM_WIND_SPD, set on SERIAL1; no autopilot parameter is touched) carries it away
    from its current item in AUTO, MISSION_CURRENT stuck. The run names it, sends it to
    hold, then RTL, and with no one left to fly its remainder exits 7; the vehicle is
    read back in RTL with plain pymavlink."""
    fleet, _proc, _conn, serial1 = one_copter
    run = FleetRunProcess(["run", str(fleet), "--start", "--json", "--position-rate", "10",
                           "--connect-timeout", "120", "--survey-timeout", "600",
                           "--stall-after", "5"], tmp_path)
    side = SecondLink(serial1, timeout_s=180)
    try:
        side.wait_for_item(5, timeout_s=300)  # a few waypoints into its survey
        side.set_param("SIM_WIND_T", 1)       # the same wind at every height
        side.set_param("SIM_WIND_DIR", 200)   # from the south-south-west
        side.set_param("SIM_WIND_SPD", 30)    # m/s; the stock quad cannot make headway
        # The run's hold (ArduCopter LOITER), then its RTL, as the vehicle reports them.
        modes = side.modes_until(COPTER_CUSTOM_MODE["RTL"], timeout_s=180)
        side.set_param("SIM_WIND_SPD", 0)     # calm again, so RTL brings it home
        code, summary = run.result(timeout_s=600)
        mode, _armed = side.mode()
    finally:
        side.close()
    print(json.dumps({"modes_after_the_wind": modes, "final_mode": mode,
                      "stall_events": [e for e in summary.get("events", [])
                                       if "stalled" in str(e)]}))
    assert modes[-2:] == [COPTER_CUSTOM_MODE["LOITER"], COPTER_CUSTOM_MODE["RTL"]], modes
    assert code == 7, (code, summary.get("error"), run.lines[-20:])
    assert any("quad1: stalled (" in str(e) and "sent to hold, then RTL" in str(e)
               for e in summary["events"]), summary["events"]
    (v,) = summary["vehicles"]
    assert v["verified"] and v["attempts"] == 1, v
    assert "stalled" in str(v.get("error")), v
    assert mode == COPTER_CUSTOM_MODE["RTL"], mode


def test_a_single_px4_sih_quad_flies_the_whole_field(tmp_path):
    build = binary_from_env("FLEET_SITL_PX4")
    proc, conn = px4_sih(build, instance=0, home=home_for(0), folder=tmp_path)
    with proc:
        fleet = write_fleet(tmp_path, [("px4quad", conn, "px4")])
        run = FleetRunProcess(["run", str(fleet), "--start", "--json", "--position-rate",
                               "10", "--connect-timeout", "120", "--survey-timeout", "900"],
                              tmp_path)
        code, summary = run.result(timeout_s=1300)
    assert code == 0, (summary.get("error"), run.lines[-30:])
    assert summary["outcome"] == "ok"
    (v,) = summary["vehicles"]
    assert v["verified"] and v["attempts"] == 1 and v["state"] == "done", v
    assert summary["covered_fraction"] >= 0.999
    # Issue 8's floor: PX4 flies within 10 % of the predicted time.
    (figures,) = flown_against_predicted(summary, tmp_path).values()
    assert 0.9 <= figures["time_ratio"] <= 1.1, figures


def read_fence_items(connection: str, system_id: int, timeout_s: float = 30.0) -> list:
    """The fence list a vehicle stores, read over the mission protocol with plain
    pymavlink (mission_type FENCE), after the run has closed its link."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    fence = mavutil.mavlink.MAV_MISSION_TYPE_FENCE
    m = mavutil.mavlink_connection(connection, source_system=250)
    try:
        assert m.wait_heartbeat(timeout=timeout_s) is not None
        m.mav.mission_request_list_send(system_id, 1, fence)
        count = m.recv_match(type="MISSION_COUNT", blocking=True, timeout=10)
        assert count is not None and count.mission_type == fence, count
        items = []
        for seq in range(count.count):
            for _ in range(5):  # a request lost on a busy link is asked again
                m.mav.mission_request_int_send(system_id, 1, seq, fence)
                item = m.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=3)
                if item is not None and item.seq == seq and item.mission_type == fence:
                    items.append(item)
                    break
            else:
                raise AssertionError(f"fence item {seq} never came")
        m.mav.mission_ack_send(system_id, 1, 0, fence)
        return items
    finally:
        m.close()


def test_a_stock_arduplane_stores_the_outer_limit_fence_as_the_plan_has_it(tmp_path):
    """A fixed wing given turnaround room gets the survey's outer limit as its geofence:
    `fleet run` uploads it to a stock ArduPlane and verifies it against what the plane
    stores before the mission counts as verified. Read back afterwards with plain
    pymavlink, the plane's fence is the .plan's geoFence: the same polygons, vertex for
    vertex to 1e-7 degrees, an inclusion and the count of each polygon in param1."""
    binary = binary_from_env("FLEET_SITL_ARDUPLANE")
    defaults = ardupilot_defaults(binary, "models/plane.parm")
    proc, conn = ardupilot_sitl(binary, model="plane", defaults=defaults,
                                instance=INSTANCE_BASE, system_id=1, home=home_for(0),
                                folder=tmp_path)
    with proc:
        wait_listening(proc, conn)
        fleet = write_fleet(tmp_path, [("wing", conn, "ardupilot")])
        text = fleet.read_text().replace(
            "cruise_speed_m_s = 6", "cruise_speed_m_s = 18\nmin_turn_radius_m = 40\n"
            "turnaround_m = 60")
        fleet.write_text(text)
        run = FleetRunProcess(["run", str(fleet), "--json", "--connect-timeout", "120"],
                              tmp_path)
        code, summary = run.result(timeout_s=600)
        assert code == 0, (summary.get("error"), run.lines[-30:])
        (v,) = summary["vehicles"]
        assert v["verified"] and v["fence_items"] > 0, v
        items = read_fence_items(conn, 1)
    plan = json.loads((tmp_path / "out" / "wing.plan").read_text())
    polygons = plan["geoFence"]["polygons"]
    expected = [(5001 if p["inclusion"] else 5002, len(p["polygon"]), lat, lon)
                for p in polygons for lat, lon in p["polygon"]]
    stored = [(int(i.command), round(i.param1), i.x * 1e-7, i.y * 1e-7) for i in items]
    print(json.dumps({"fence_items": len(items), "polygons": len(polygons)}))
    assert len(stored) == len(expected) == v["fence_items"]
    assert stored[0][0] == 5001  # the outer limit: an inclusion
    for (cmd, n, lat, lon), (want_cmd, want_n, want_lat, want_lon) in zip(stored, expected,
                                                                          strict=True):
        assert (cmd, n) == (want_cmd, want_n)
        assert abs(lat - want_lat) <= 1.01e-7 and abs(lon - want_lon) <= 1.01e-7


def test_a_px4_sih_stores_the_fence_as_the_client_expects(tmp_path):
    """The fence list through PX4's mission protocol: our client uploads an inclusion and
    an exclusion polygon and verifies them against what PX4 stores (frame GLOBAL_INT,
    autocontinue 0: mavlink_mission.cpp, send_mission_item's FENCE case); read back with
    plain pymavlink, the vertices are the ones sent."""
    os.environ.setdefault("MAVLINK20", "1")
    from mavlink_io.gcs import GroundStation
    from mavlink_io.mission_items import fence_items
    from mavlink_io.types import MissionType

    build = binary_from_env("FLEET_SITL_PX4")
    proc, conn = px4_sih(build, instance=0, home=home_for(0), folder=tmp_path)
    ring = [tuple(reversed(lonlat(x, y))) for x, y in FIELD_M]
    zone = [tuple(reversed(lonlat(x, y))) for x, y in [(40, 40), (80, 40), (80, 80), (40, 80)]]
    items = fence_items(inclusion=[ring], exclusion=[zone])
    with proc:
        with GroundStation([conn]) as gcs:
            vehicle = gcs.wait_for_vehicle(timeout_s=120)
            report = vehicle.list_of(MissionType.FENCE).upload(items, verify=True, attempts=3)
            system_id = vehicle.system_id
        stored = read_fence_items("udpin:127.0.0.1:14550", system_id)
    print(json.dumps({"fence_items": len(stored), "attempts": report.attempts,
                      "frames": sorted({int(i.frame) for i in stored}),
                      "autocontinue": sorted({int(i.autocontinue) for i in stored})}))
    assert report.attempts == 1
    assert len(stored) == len(items) == len(ring) + len(zone)
    for sent, got in zip(items, stored, strict=True):
        assert int(got.command) == sent.command and round(got.param1) == sent.param1
        assert (got.x, got.y) == (sent.latitude_e7, sent.longitude_e7)
