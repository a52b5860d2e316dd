"""A real run against the project's simulated vehicles on loopback, one lost mid-survey,
recorded and read back: rounds kept apart, events stamped when they happened, every
entity in a view of the saved layout, planned against flown for each vehicle."""

from __future__ import annotations

import pytest
from fleet_files import write_fleet

from fleet.config import load_fleet
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.recording import Recorder, format_review, read_run
from fleet.recording.blueprint import shown_by, view_contents
from fleet.run import FleetRun, RunOptions
from fleet.run_recorder import RunRecorder
from fleet.simulation import SimOptions, simulated_fleet

pytestmark = pytest.mark.slow

FAST = SimOptions(time_scale=40.0, position_rate_hz=40.0)


@pytest.fixture(scope="module")
def lost_run(tmp_path_factory: pytest.TempPathFactory):
    folder = tmp_path_factory.mktemp("lost")
    config = load_fleet(write_fleet(folder))
    survey = load_survey(config)
    homes = {n: (p.latitude_deg, p.longitude_deg)
             for n, p in starts_from_config(config, survey).items()}
    rrd = folder / "run.rrd"
    with simulated_fleet(config, homes, FAST) as sims, Recorder(rrd) as recorder:
        sims.vehicles[2].faults.kill("silent", on_mission_seq=5)
        rec = RunRecorder(recorder)
        run = FleetRun(config, rec, options=RunOptions(start=True, connect_timeout_s=10,
                                                       lost_after_s=1.0, survey_timeout_s=90))
        result = run.run()
        rec.summary({"covered_fraction": result.covered_fraction})
    assert result.renegotiations == 1
    return config, result, read_run(rrd)


def test_rounds_are_kept_apart(lost_run):
    config, result, review = lost_run
    lost = config.vehicles[2].name
    first, second = review.negotiation.rounds
    assert set(first.final_claimed_shares) == {v.name for v in config.vehicles}
    assert set(second.final_claimed_shares) == {v.name for v in config.vehicles} - {lost}
    assert second.first_step > first.last_step
    # Each round's claims are fractions of what that round divides.
    for round_ in (first, second):
        assert round_.claimed_sum == pytest.approx(1.0, abs=0.1), round_
        assert round_.agreement is not None
        assert sum(round_.agreement.shares.values()) == pytest.approx(1.0, abs=0.1)
    assert review.negotiation.final_claimed_shares == second.final_claimed_shares
    # The renegotiation happened during the flight, after the first round.
    assert second.first_t_s > first.last_t_s > 0.0
    text = format_review(review)
    assert "round 0: agreed" in text and "round 1: " in text


def test_events_are_stamped_when_they_happened(lost_run):
    config, _, review = lost_run
    lost = config.vehicles[2].name
    lost_events = [e for e in review.events if lost in e.text and "lost" in e.text]
    assert lost_events and all(e.t_s is not None and e.t_s > 1.0 for e in lost_events)
    times = [e.t_s for e in review.events]
    assert times == sorted(times)


def test_every_entity_is_in_a_view(lost_run):
    _, _, review = lost_run
    views = view_contents()
    assert [p for p in review.entity_paths
            if not p.startswith("/__") and shown_by(p, views) is None] == []


def test_planned_against_flown_for_each_vehicle(lost_run):
    config, _, review = lost_run
    result = review.plan_vs_flown
    assert set(result.vehicles) == {v.name for v in config.vehicles}
    for name, vehicle in result.vehicles.items():
        assert vehicle.survey_samples > 0, name
        # The simulator flies the plan: metres at most off it.
        assert vehicle.cross_track_median_m < 2.0, (name, vehicle)
        assert vehicle.predicted_flight_time_s > 0
        # 40x simulation: the speeds say the vehicles' clock ran about 40x faster.
        assert vehicle.vehicle_clock_ratio == pytest.approx(40.0, rel=0.25), (name, vehicle)
    survivors = [v.name for v in config.vehicles[:2]]
    for name in survivors:
        assert result.vehicles[name].covered_fraction_of_piece > 0.9
