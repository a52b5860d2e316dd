"""The vehicle state machine, a vehicle's assignment, the stall watch and the run's
outcome: plain values, no vehicle needed."""

from __future__ import annotations

import itertools

import pytest
from fleet_files import write_fleet
from shapely.geometry import box

from fleet.config import load_fleet
from fleet.progress_watch import ProgressWatch, StallRule
from fleet.run_state import RunResult, VehicleRun
from fleet.vehicle_state import (
    TRANSITIONS,
    Assignment,
    IllegalTransition,
    StateMachine,
    VehicleState,
)
from missions.items import MavCmd, MissionItem, deg_to_e7

S = VehicleState


def test_every_state_has_a_row_and_every_move_outside_the_table_raises():
    assert set(TRANSITIONS) == set(VehicleState)
    for old, new in itertools.product(VehicleState, VehicleState):
        sm = StateMachine("quad", old)
        if new in TRANSITIONS[old]:
            sm.advance(new, "because")
            assert sm.state is new and sm.reason == "because"
            assert sm.history[-1] == (new, "because")
        else:
            with pytest.raises(IllegalTransition, match=f"{old.value} -> {new.value}"):
                sm.advance(new)
            assert sm.state is old  # unchanged


def test_a_whole_flight_and_the_terminal_states():
    sm = StateMachine("wing")
    for s in (S.READY, S.PLANNED, S.UPLOADING, S.VERIFIED, S.STARTING, S.FLYING, S.STALLED,
              S.RECALLED, S.DONE):
        sm.advance(s)
    assert [s for s, _ in sm.history][0] is S.CONNECTING and sm.state is S.DONE
    for terminal in (S.LEFT_OUT, S.IDLE, S.NOT_VERIFIED, S.LOST, S.FAILED):
        assert TRANSITIONS[terminal] == frozenset()
    # A vehicle lost cannot be "done"; one never verified is never started.
    assert S.DONE not in TRANSITIONS[S.LOST]
    assert S.STARTING not in TRANSITIONS[S.NOT_VERIFIED]


def _item(seq: int, command: MavCmd, lat: float = 0.0, lon: float = 0.0) -> MissionItem:
    return MissionItem(seq=seq, command=command, latitude_e7=deg_to_e7(lat),
                       longitude_e7=deg_to_e7(lon))


def test_an_assignment_knows_its_ending_and_its_targets():
    items = (_item(0, MavCmd.NAV_TAKEOFF), _item(1, MavCmd.DO_CHANGE_SPEED),
             _item(2, MavCmd.NAV_WAYPOINT, 40.45, -3.75), _item(3, MavCmd.NAV_RETURN_TO_LAUNCH))
    a = Assignment(box(0, 0, 10, 10), items)
    assert a.ending is MavCmd.NAV_RETURN_TO_LAUNCH and a.final_index == 3 and a.return_index == 3
    assert a.target_of(2) == pytest.approx((40.45, -3.75))
    assert a.target_of(0) is None and a.target_of(1) is None and a.target_of(9) is None
    loiter = Assignment(box(0, 0, 1, 1), (*items[:3], _item(3, MavCmd.NAV_LOITER_UNLIM, 40.4, -3.7)))
    assert loiter.ending is MavCmd.NAV_LOITER_UNLIM and loiter.target_of(3) is not None
    open_ended = Assignment(box(0, 0, 1, 1), items[:3])
    assert open_ended.ending is None and open_ended.return_index == 3


def test_a_vehicle_flying_toward_its_item_never_stalls_however_slowly():
    watch = ProgressWatch(StallRule(stall_after_s=5, away_m=50, outside_m=300))
    for t in range(200):
        assert watch.observe(float(t), 7, distance_to_item_m=1000.0 - t, outside_piece_m=0) is None


def test_moving_away_from_a_stuck_item_is_a_stall_once_it_lasted():
    watch = ProgressWatch(StallRule(stall_after_s=10, away_m=50, outside_m=300))
    assert watch.observe(0.0, 3, 40.0, 0.0) is None
    assert watch.observe(2.0, 3, 2.3, 0.0) is None  # passed 2.3 m from it...
    assert watch.observe(6.0, 3, 90.0, 0.0) is None  # ...flew on, but not for long yet
    assert watch.observe(15.0, 3, 300.0, 0.0) is None
    stall = watch.observe(16.0, 3, 340.0, 0.0)
    assert stall is not None and "item 3" in stall and "for 10 s" in stall


def test_a_late_report_of_the_next_item_is_no_stall():
    # Item 3 was current for a long leg; the vehicle reached it and turned to item 4
    # before MISSION_CURRENT said so: briefly "away", then the index moves on.
    watch = ProgressWatch(StallRule(stall_after_s=2, away_m=50, outside_m=300))
    for t in range(60):
        watch.observe(float(t), 3, 600.0 - 10 * t, 0.0)
    assert watch.observe(60.5, 3, 100.0, 0.0) is None
    assert watch.observe(61.0, 3, 150.0, 0.0) is None
    assert watch.observe(61.2, 4, 300.0, 0.0) is None
    assert watch.observe(70.0, 4, 210.0, 0.0) is None


def test_the_next_item_resets_the_watch():
    watch = ProgressWatch(StallRule(stall_after_s=10, away_m=50, outside_m=300))
    watch.observe(0.0, 3, 5.0, 0.0)
    assert watch.observe(20.0, 4, 400.0, 0.0) is None  # a new item: a new closest distance
    assert watch.observe(40.0, 4, 390.0, 0.0) is None


def test_far_outside_its_piece_and_flying_away_is_a_stall_soon():
    watch = ProgressWatch(StallRule(stall_after_s=600, away_m=50, outside_m=300,
                                    outside_confirm_s=2))
    watch.observe(0.0, 5, 10.0, 0.0)
    assert watch.observe(1.0, 5, 100.0, 299.0) is None
    assert watch.observe(2.0, 5, 400.0, 350.0) is None  # far out, but only just
    stall = watch.observe(3.0, 5, 500.0, 450.0)
    assert stall is not None and "450 m outside its piece" in stall


def test_an_item_without_a_position_is_never_judged():
    watch = ProgressWatch(StallRule(stall_after_s=1, away_m=1, outside_m=1))
    watch.observe(0.0, 0, None, 0.0)
    assert watch.observe(100.0, 0, None, 5000.0) is None


def test_stall_rule_rejects_nonsense():
    with pytest.raises(ValueError, match="stall_after_s must be > 0"):
        StallRule(stall_after_s=0)


def _runs(tmp_path, n):
    config = load_fleet(write_fleet(tmp_path, vehicles=n))
    return {v.name: VehicleRun(v) for v in config.vehicles}


def _fly(r: VehicleRun, end: VehicleState = S.DONE) -> None:
    r.assignment = Assignment(box(0, 0, 1, 1), (_item(0, MavCmd.NAV_TAKEOFF),))
    for s in (S.READY, S.PLANNED, S.UPLOADING, S.VERIFIED, S.STARTING, S.FLYING, end):
        r.advance(s, "link silent" if s is S.LOST else "")
    r.verified = True


def test_a_single_vehicle_that_flew_its_mission_is_ok(tmp_path):
    runs = _runs(tmp_path, 1)
    _fly(runs["hexa"])
    result = RunResult(None, runs, 0.999, [], 0, 1.0, True, started=True)
    assert result.outcome == "ok"
    assert result.summary()["vehicles"][0]["state"] == "done"
    assert RunResult(None, runs, 0.95, [], 0, 1.0, True, started=True).outcome == "incomplete"
    assert RunResult(None, runs, 0.999, [], 0, 1.0, True, started=True,
                     timed_out=True).outcome == "timeout"


def test_per_vehicle_errors_always_say_what_went_wrong(tmp_path):
    runs = _runs(tmp_path, 3)
    hexa, quad, wing = runs.values()
    for s in (S.READY, S.PLANNED, S.UPLOADING):
        hexa.advance(s)
    hexa.advance(S.NOT_VERIFIED)  # no upload report at all
    _fly(quad, S.LOST)
    wing.advance(S.LEFT_OUT, "never answered")
    errors = {v["name"]: v["error"] for v in RunResult(None, runs, None, [], 0, 1.0,
                                                        False).summary()["vehicles"]}
    assert errors["hexa"] == "mission not verified: no upload report"
    assert errors["quad"] == "lost: link silent"
    assert errors["wing"] == "left_out: never answered"
    assert all("None" not in e for e in errors.values())


def test_a_grown_piece_has_no_dust_holes_left_by_the_union():
    from shapely.geometry import Polygon

    from fleet.takeover import merged_piece
    from missions.geodesy import GeoPoint, LocalFrame

    # A zero-area hole with two distinct vertices, as a union of two pieces along a
    # shared edge can leave: it broke writing the files mid-flight.
    dusty = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)], [[(5, 5), (6, 6), (5, 5), (5, 5)]])
    merged = merged_piece(dusty, box(10, 0, 20, 10))
    assert merged.geom_type == "Polygon" and len(merged.interiors) == 0
    assert merged.area == pytest.approx(200.0)
    frame = LocalFrame(origin=GeoPoint(40.45, -3.75))
    assert len(frame.geometry_to_geodetic(merged)) == 1
    # Real holes stay.
    holed = merged_piece(box(0, 0, 10, 10).difference(box(4, 4, 6, 6)), box(10, 0, 20, 10))
    assert len(holed.interiors) == 1 and holed.area == pytest.approx(196.0)
