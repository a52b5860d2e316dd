"""The planning process: the same agreement and missions as in process, its failures
raised in the run, and a run that plans in it against simulated vehicles."""

from __future__ import annotations

import os
import signal

import pytest
import shapely
from fleet_files import write_fleet

from fleet.config import load_fleet
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.planning import PlanningError, negotiate_ground, plan_missions
from fleet.planning_worker import PlanningWorker, PlanningWorkerError
from fleet.recording import Recorder, read_run
from fleet.run import FleetRun, RunOptions
from fleet.run_recorder import RunRecorder
from fleet.simulation import SimOptions, simulated_fleet
from negotiation.events import StepSummary


def _in_process(config, starts=None):
    survey = load_survey(config)
    starts = starts or starts_from_config(config, survey)
    events = []
    agreement = negotiate_ground(config, survey, starts, observer=events.append)
    return starts, agreement, plan_missions(config, survey, agreement, starts), events


def _same(items, others):
    """Item by item, a NaN param (yaw: the autopilot's choice) alike in both."""
    return repr(items) == repr(others)


def test_the_worker_agrees_and_plans_what_the_run_would_in_process(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    starts, agreement, plan, events = _in_process(config)
    with PlanningWorker() as worker:
        planned = worker.negotiate_and_plan(config, starts, [v.name for v in config.vehicles])
    assert set(planned.agreement.sub_areas) == set(agreement.sub_areas)
    for name, piece in agreement.sub_areas.items():
        assert shapely.equals_exact(planned.agreement.sub_areas[name], piece, tolerance=0.0)
        assert _same(planned.missions[name].items, plan.vehicles[name].mission.items)
    assert planned.agreement.outcome == agreement.outcome
    # The kept division's events, in the order they were observed.
    assert len(planned.events) == len(events) > 0
    assert [type(e) for e in planned.events] == [type(e) for e in events]
    assert [e for e in planned.events if isinstance(e, StepSummary)] == \
        [e for e in events if isinstance(e, StepSummary)]


def test_a_planning_failure_in_the_worker_is_raised_with_its_message(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    starts = starts_from_config(config, load_survey(config))
    with PlanningWorker() as worker:
        with pytest.raises(PlanningError, match="no vehicle is left to fly the survey"):
            worker.negotiate_and_plan(config, starts, ["nobody"])
        # The worker answers the next request after a failed one.
        planned = worker.negotiate_and_plan(config, starts, ["hexa", "quad"])
    assert set(planned.missions) <= {"hexa", "quad"} and planned.missions


def test_a_worker_that_dies_is_a_planning_error_that_says_so(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    starts = starts_from_config(config, load_survey(config))
    with PlanningWorker() as worker:
        os.kill(worker.pid, signal.SIGKILL)
        with pytest.raises(PlanningWorkerError, match="planning process ended before it "
                                                      r"answered \(exit -9\)"):
            worker.negotiate_and_plan(config, starts, ["hexa", "quad"])


@pytest.mark.slow
def test_a_run_that_plans_in_the_worker_uploads_and_records_the_same_plan(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    homes = {n: (p.latitude_deg, p.longitude_deg)
             for n, p in starts_from_config(config, load_survey(config)).items()}
    rrd = tmp_path / "run.rrd"
    with (simulated_fleet(config, homes, SimOptions(time_scale=40.0)) as sims,
          Recorder(rrd) as recorder):
        run = FleetRun(config, RunRecorder(recorder),
                       options=RunOptions(start=False, connect_timeout_s=10,
                                          planning_process=True))
        result = run.run()
        stored = {v.name: sim.mission() for v, sim in zip(config.vehicles, sims.vehicles,
                                                                 strict=True)}
    assert result.all_verified and result.outcome == "ok"
    assert run._worker is None  # closed with the run
    assert result.plan is not None
    # In process, from the starts the vehicles reported (their GPS, not the file's).
    _, agreement, plan, _ = _in_process(config, {n: r.start for n, r in result.vehicles.items()})
    for name, vp in result.plan.vehicles.items():
        assert shapely.equals_exact(vp.sub_area_m, agreement.sub_areas[name], tolerance=0.0)
        assert _same(vp.mission.items, plan.vehicles[name].mission.items)
        assert len(stored[name]) > len(vp.mission.items) // 2
    review = read_run(rrd)
    assert review.negotiation.messages_count > 0
    assert review.negotiation.final_agreement is not None
