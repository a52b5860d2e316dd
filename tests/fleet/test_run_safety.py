"""A run that gives up leaves every vehicle safe; a vehicle that stalls is brought home;
a vehicle lost after a takeover hands over all it still had. Against simulated vehicles
on loopback."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace

import pytest
from fleet_files import write_fleet

from fleet.config import load_fleet
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.progress_watch import StallRule
from fleet.run import FleetRun, RunOptions
from fleet.run_recorder import RunRecorder
from fleet.simulation import SimOptions, simulated_fleet
from fleet.vehicle_calls import OnExit
from fleet.vehicle_state import VehicleState
from mavlink_io.autopilots import FlightIntent
from missions.files import read_qgc_plan_mission

pytestmark = pytest.mark.slow

FAST = SimOptions(time_scale=40.0, position_rate_hz=40.0)
S = VehicleState


def one_vehicle(folder):
    """A fleet file with the hexa alone, without the no-fly zone its start would cross."""
    path = write_fleet(folder, vehicles=1)
    path.write_text(path.read_text().replace('no_fly_zones = ["nofly.geojson"]', ""))
    return path


def homes(config):
    survey = load_survey(config)
    return {n: (p.latitude_deg, p.longitude_deg)
            for n, p in starts_from_config(config, survey).items()}


_INTENT = {OnExit.RTL: FlightIntent.RETURN, OnExit.HOLD: FlightIntent.HOLD,
           OnExit.LAND: FlightIntent.LAND}


@pytest.mark.parametrize("on_exit", [OnExit.RTL, OnExit.HOLD, OnExit.LAND])
def test_a_survey_timeout_leaves_the_vehicle_in_rtl_or_as_on_exit_says(tmp_path, on_exit):
    config = load_fleet(one_vehicle(tmp_path))
    with simulated_fleet(config, homes(config), FAST) as sims:
        sim = sims.vehicles[0]
        result = FleetRun(config, RunRecorder(None),
                          options=RunOptions(start=True, connect_timeout_s=10,
                                             survey_timeout_s=4.0, on_exit=on_exit)).run()
        expected = sim.mode_name_for(_INTENT[on_exit])
        assert sim.wait_for(lambda s: s.mode == expected, 10), sim.state.mode
        auto = sim.mode_name_for(FlightIntent.MISSION)
        events = [(e.kind, e.detail) for e in sim.events()]
    r = result.vehicles["hexa"]
    assert result.timed_out and result.outcome == "timeout"
    assert r.state is S.RECALLED and r.ever_airborne
    assert r.sm.reason == f"survey timeout; sent to {expected}"
    # It was in the air, in AUTO, when the run gave up, and left AUTO for what it was told.
    switch = events.index(("mode", f"{auto} -> {expected}"))
    assert ("landed", "") not in events[:switch]
    assert any(f"sent to {expected}" in e for e in result.events)


def test_on_exit_none_leaves_the_vehicle_flying_and_says_so(tmp_path):
    config = load_fleet(one_vehicle(tmp_path))
    with simulated_fleet(config, homes(config), FAST) as sims:
        result = FleetRun(config, RunRecorder(None),
                          options=RunOptions(start=True, connect_timeout_s=10,
                                             survey_timeout_s=4.0, on_exit=OnExit.NONE)).run()
        state = sims.vehicles[0].state
        auto = sims.vehicles[0].mode_name_for(FlightIntent.MISSION)
    assert result.timed_out and result.vehicles["hexa"].state is S.FLYING
    assert state.mode == auto and state.armed
    assert any("left as it is (--on-exit none)" in e for e in result.events)


def fly_on_past_an_item(sim, user_index: int, north_m: float = 3000.0) -> None:
    """Make the simulated vehicle miss item ``user_index`` and fly on north, its current
    item stuck (PX4's missed acceptance radius).

    Until simreal's stall fault (mavlink_io/sim/faults.py) is merged this moves the
    item in the simulator's own model, under the simulator's lock, behind the run's
    back: the run still holds the planned item and must see the vehicle leave it.
    """
    vehicle_seq = sim.autopilot.vehicle_seq(user_index)
    assert sim.wait_for(lambda s: s.mission_seq >= vehicle_seq - 2, 60)
    with sim._lock:  # noqa: SLF001 - see the docstring
        model = sim.model
        current = model.mission_seq
        assert current < vehicle_seq, "the vehicle passed the item before the test moved it"
        items = model.mission
        target = items[vehicle_seq]
        items[vehicle_seq] = replace(target, latitude_e7=target.latitude_e7 + round(
            north_m / 111_132.0 * 1e7))
        model.load_mission(items)
        model.set_current(current)


@pytest.mark.slow
def test_a_vehicle_that_flies_away_from_its_current_item_is_stalled_held_then_sent_home(
        tmp_path):
    config = load_fleet(one_vehicle(tmp_path))
    survey = load_survey(config)
    with simulated_fleet(config, homes(config), FAST) as sims:
        sim = sims.vehicles[0]
        run = FleetRun(config, RunRecorder(None),
                       options=RunOptions(start=True, connect_timeout_s=10, survey_timeout_s=90,
                                          stall=StallRule(stall_after_s=1.0, away_m=60.0),
                                          stall_hold_s=0.5))
        done: dict[str, object] = {}
        thread = threading.Thread(target=lambda: done.setdefault("result", run.run()),
                                  daemon=True)
        thread.start()
        hexa = run.runs["hexa"]
        deadline = time.monotonic() + 60
        while hexa.state is not S.FLYING and time.monotonic() < deadline:
            time.sleep(0.05)
        waypoints = [i for i, item in enumerate(hexa.assignment.items) if item.command == 16]
        fly_on_past_an_item(sim, waypoints[len(waypoints) // 2])
        thread.join(timeout=120)
        modes = [e.detail for e in sim.events() if e.kind == "mode"]
    result = done["result"]
    r = result.vehicles["hexa"]
    stalls = [reason for state, reason in r.sm.history if state is S.STALLED]
    assert len(stalls) == 1, r.sm.history
    # Either rule may see it first: the item not reached, or far outside the piece.
    assert "not reached" in stalls[0] or "outside its piece" in stalls[0]
    assert any("hexa: stalled (" in e and "sent to hold, then RTL" in e for e in result.events)
    hold, rtl = sim.mode_name_for(FlightIntent.HOLD), sim.mode_name_for(FlightIntent.RETURN)
    assert modes.index(f"{sim.mode_name_for(FlightIntent.MISSION)} -> {hold}") < \
        modes.index(f"{hold} -> {rtl}"), modes
    assert r.state in (S.RECALLED, S.DONE) and "stalled" in (r.error or "")
    assert result.outcome != "ok"
    # It never got more than the stall's few hundred metres past its piece.
    assert survey.area_m.area > 0 and r.flown_m < 20_000


@pytest.mark.slow
def test_a_vehicle_that_took_over_a_piece_and_is_lost_hands_over_its_whole_remainder(
        tmp_path):
    path = write_fleet(tmp_path)
    # Without the wing's zone: the planner refuses a new part whose approach leg from the
    # wing's position crosses it (fleet/planning.py), which is not what this test is about.
    path.write_text(path.read_text().replace('no_fly_zones = ["nofly.geojson"]', ""))
    config = load_fleet(path)
    out = tmp_path / "files"
    with simulated_fleet(config, homes(config), FAST) as sims:
        sim_of = {v.name: sim for v, sim in zip(config.vehicles, sims.vehicles, strict=True)}
        sim_of["quad"].faults.kill("silent", on_mission_seq=4)
        run = FleetRun(config, RunRecorder(None),
                       options=RunOptions(start=True, connect_timeout_s=10, lost_after_s=1.0,
                                          survey_timeout_s=120, out_folder=out))
        done: dict[str, object] = {}
        thread = threading.Thread(target=lambda: done.setdefault("result", run.run()),
                                  daemon=True)
        thread.start()

        def takers() -> list[str]:
            # Whoever the time-valued division gave a part of quad's remainder, still
            # flying, the largest part first.
            if not run.takeover or not run.takeover.handovers:
                return []
            shares = run.takeover.handovers[0].pieces
            return sorted((n for n, r in run.runs.items() if n in shares and r.assignment
                           is not None and r.assignment.revision == 1 and r.state is S.FLYING),
                          key=lambda n: -shares[n].area)

        deadline = time.monotonic() + 90
        while not takers() and time.monotonic() < deadline and thread.is_alive():
            time.sleep(0.05)
        assert takers(), {n: r.state for n, r in run.runs.items()}
        taker = takers()[0]
        # No vehicle was sent on an errand for a sliver of the remainder.
        first_shares = run.takeover.handovers[0].pieces
        assert min(p.area for p in first_shares.values()) >= \
            0.02 * sum(p.area for p in first_shares.values())
        other = next(n for n in run.runs if n not in ("quad", taker))
        sim_of[taker].faults.kill("failsafe", reason="battery critical")  # lands where it is
        thread.join(timeout=150)
    result = done["result"]
    assert result.vehicles["quad"].state is S.LOST
    assert result.vehicles[taker].state is S.LOST
    assert "failsafe" in result.vehicles[taker].sm.reason  # from its mode, not a text
    first, second = run.takeover.handovers
    assert (first.from_vehicle, second.from_vehicle) == ("quad", taker)
    taken = first.pieces[taker]
    # What the taker handed over holds the piece it had taken from quad, not only its strip.
    assert second.remainder_m.intersection(taken).area >= 0.8 * taken.area
    assert result.covered_fraction is not None and result.covered_fraction >= 0.99
    # The written files follow: the last vehicle flies one revision per handover that gave
    # it a part (at least the second), and its files say so.
    assert other in second.pieces
    last = result.vehicles[other]
    revisions = sum(other in h.pieces for h in run.takeover.handovers)
    assert last.assignment.revision == revisions
    for rev in range(1, revisions + 1):
        assert (out / f"{other}.r{rev}.plan").is_file()
    current = read_qgc_plan_mission(out / f"{other}.plan")
    assert len(current.items) == len(last.assignment.items)
    assert read_qgc_plan_mission(out / f"{other}.r{revisions}.plan").items == current.items


def test_sigterm_mid_survey_sends_the_vehicle_home_and_prints_one_json_object(tmp_path):
    path = one_vehicle(tmp_path)
    config = load_fleet(path)
    out = tmp_path / "run"
    with simulated_fleet(config, homes(config), SimOptions(time_scale=10.0)) as sims:
        sim = sims.vehicles[0]
        proc = subprocess.Popen([sys.executable, "-m", "fleet.cli", "run", str(path), "--start",
                                 "--json", "--out", str(out)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        try:
            assert sim.wait_for(lambda s: s.armed and s.relative_altitude_m > 5, 60)
            # The mission files were written when planned, before any flying.
            assert (out / "hexa.plan").is_file() and (out / "partition.geojson").is_file()
            proc.send_signal(signal.SIGTERM)
            stdout, stderr = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        rtl = sim.mode_name_for(FlightIntent.RETURN)
        assert sim.wait_for(lambda s: s.mode == rtl, 10), sim.state.mode
    assert proc.returncode == 130, stderr
    payload = json.loads(stdout)
    assert payload["exit_code"] == 130 and payload["error"] == "interrupted"
    (hexa,) = payload["vehicles"]
    assert hexa["state"] == "recalled" and f"sent to {rtl}" in hexa["error"]
    assert str(out / "hexa.plan") in payload["files"]
