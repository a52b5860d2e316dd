"""Planning on every core: forked workers where the process may fork, the same missions
as in process, and no fork beside other threads."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

from fleet.fork_pool import ForkPool

TESTS = Path(__file__).parent


def _run(script: str, tmp_path: Path) -> dict:
    """``script`` in a fresh interpreter (one thread: pytest-xdist's workers run more),
    its last stdout line as JSON."""
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(script)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=240, check=False,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(
                              [str(TESTS), *sys.path])})
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_a_single_threaded_process_maps_on_forked_workers_in_order(tmp_path):
    out = _run("""
        import json, os
        from fleet.fork_pool import ForkPool
        with ForkPool(lambda x: (x * x, os.getpid()), processes=2) as pool:
            results = pool.map(list(range(20)))
            forked = pool.forked
        print(json.dumps({"forked": forked, "squares": [r[0] for r in results],
                          "others": all(r[1] != os.getpid() for r in results)}))
    """, tmp_path)
    assert out == {"forked": True, "squares": [x * x for x in range(20)], "others": True}


def test_beside_another_thread_the_calls_run_in_process():
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    try:
        with ForkPool(lambda x: (x + 1, os.getpid())) as pool:
            assert not pool.forked
            assert pool.map([1, 2, 3]) == [(2, os.getpid()), (3, os.getpid()), (4, os.getpid())]
    finally:
        stop.set()
        other.join()


def test_missions_planned_on_the_pool_are_the_ones_planned_in_process(tmp_path):
    """A division's planned times through the pool (two forked workers) and in process:
    the same seconds, to the bit, and the missions' items alike."""
    out = _run("""
        import json
        from pathlib import Path
        from fleet_files import write_fleet
        from fleet.config import load_fleet
        from fleet.fork_pool import ForkPool
        from fleet.negotiation_inputs import load_survey, starts_from_config
        import fleet.planning as fp
        from negotiation.division.bargain import CutSettings
        from negotiation.division.recursive import divide_area

        config = load_fleet(write_fleet(Path("."), vehicles=4))
        survey = load_survey(config)
        starts = starts_from_config(config, survey)
        names = [v.name for v in config.vehicles]
        division = divide_area(survey.area_m, fp.division_specs(config, survey, starts, names),
                               CutSettings(seed=1))
        import functools
        with ForkPool(functools.partial(fp._plan_task, config, survey, starts),
                      processes=2) as pool:
            pooled = fp._planned_times(config, survey, starts, division, pool)
            forked = pool.forked
        items = {n: repr(m.items) for n, m in fp._MISSIONS.items()}
        fp._MISSIONS.clear()
        alone = fp._planned_times(config, survey, starts, division)
        same_items = {n: repr(m.items) for n, m in fp._MISSIONS.items()} == items
        print(json.dumps({"forked": forked, "pooled": pooled, "alone": alone,
                          "same_items": same_items}))
    """, tmp_path)
    assert out["forked"] is True
    assert out["pooled"] == out["alone"] and len(out["alone"]) == 4
    assert out["same_items"]


def test_a_task_submitted_runs_at_once_on_a_nicer_worker_and_discarding_ends_it(tmp_path):
    """``submit`` starts the call at once in another process, which runs nicer than the
    caller (whose bargains the workers must not slow); ``close(discard=True)`` does not
    wait for a task still running (a division that failed: its pieces' missions)."""
    out = _run("""
        import json, os, time
        from fleet.fork_pool import ForkPool, WORKER_NICENESS

        def work(task):
            if task == "sleep":
                time.sleep(30)
            return (os.getpid(), os.nice(0))

        pool = ForkPool(work, processes=2)
        began = time.monotonic()
        result = pool.submit("who")
        pid, niceness = result()
        pool.submit("sleep")
        pool.close(discard=True)
        print(json.dumps({"other": pid != os.getpid(), "nicer": niceness - os.nice(0),
                          "expected": WORKER_NICENESS, "closed_s": time.monotonic() - began}))
    """, tmp_path)
    assert out["other"] and out["nicer"] == out["expected"] > 0
    assert out["closed_s"] < 10.0


def test_pieces_planned_while_the_division_goes_on_are_the_missions_planned_after(tmp_path):
    """A division hands each piece to the pool as soon as it is settled (``on_piece``):
    every piece once, the missions started before the last cut is agreed, and the
    planned times collected afterwards are those planned in process, to the bit."""
    out = _run("""
        import functools, json
        from pathlib import Path
        from fleet_files import write_fleet
        from fleet.config import load_fleet
        from fleet.fork_pool import ForkPool
        from fleet.negotiation_inputs import load_survey, starts_from_config
        import fleet.planning as fp
        from negotiation.division.bargain import CutSettings
        from negotiation.division.recursive import divide_area

        config = load_fleet(write_fleet(Path("."), vehicles=4))
        survey = load_survey(config)
        starts = starts_from_config(config, survey)
        names = [v.name for v in config.vehicles]
        specs = fp.division_specs(config, survey, starts, names)
        with ForkPool(functools.partial(fp._plan_task, config, survey, starts),
                      processes=2) as pool:
            ahead = fp.PlannedAhead(config, survey, starts, pool)
            told = []

            def on_piece(name, piece):
                told.append(name)
                ahead(name, piece)

            division = divide_area(survey.area_m, specs, CutSettings(seed=1),
                                   on_piece=on_piece)
            started = all(ahead.started(fp._mission_key(config, survey, n, starts[n], p))
                          for n, p in division.pieces.items())
            pooled = fp._planned_times(config, survey, starts, division, pool, ahead)
            waiting = ahead.waiting
        fp._MISSIONS.clear()
        alone = fp._planned_times(config, survey, starts, division)
        print(json.dumps({"told": sorted(told), "pieces": sorted(division.pieces),
                          "started": started, "waiting": waiting,
                          "pooled": pooled, "alone": alone}))
    """, tmp_path)
    assert out["told"] == out["pieces"] and len(out["pieces"]) == 4
    assert out["started"] and not out["waiting"]
    assert out["pooled"] == out["alone"]
