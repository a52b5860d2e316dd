"""The benchmark scripts run and print the JSON the issue specifies (small settings)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

TOOLS = Path(__file__).resolve().parents[2] / "tools"


def run_json(script: str, *args: str) -> dict:
    completed = subprocess.run(
        [sys.executable, str(TOOLS / script), "--json", *args],
        capture_output=True, text=True, timeout=100, check=False,
    )
    # Exit 1 means a benchmark floor was missed (timing depends on the machine's load);
    # the JSON is printed all the same, and this test is about its shape, not the clock.
    assert completed.returncode in (0, 1), completed.stderr + completed.stdout
    return json.loads(completed.stdout)


@pytest.mark.slow
def test_paper_table_json():
    rows = run_json("paper_table.py", "--seeds", "1")["rows"]
    names = [row["experiment"] for row in rows]
    assert names == ["No fly zone", "Area Survey-3", "Area Survey-4", "Comm relay"]
    for row in rows:
        for key in ("agents", "paper_steps", "paper_time_s", "paper_dim_T", "paper_G"):
            assert key in row
        for key in ("steps", "time_s", "dim_T", "G", "G_repaired"):
            assert isinstance(row[key], float)
    area = [row for row in rows if row["experiment"] != "Comm relay"]
    assert all(row["G"] >= 0.99 * row["dim_T"] for row in area)


@pytest.mark.slow
def test_fig6_and_bench_json():
    fig6 = run_json("paper_fig6.py", "--seeds", "2")
    assert abs(fig6["final_share_starter"] - fig6["predicted_share_starter"]) <= 0.02
    assert fig6["min_G_over_dim_T"] >= 0.98
    bench = run_json("bench_negotiation.py", "--agents", "2", "4")
    assert [row["agents"] for row in bench["rows"]] == [2, 4]
    assert all({"steps", "time_s", "G_over_dim_T"} <= set(row) for row in bench["rows"])
