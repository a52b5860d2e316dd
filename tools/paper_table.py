"""Reproduce Table I of the paper (SPEC §4): four experiments, 10 seeds each.

Prints our mean steps, wall time, dim(T), G and G/dim(T) (before and after the exact
repair) beside the paper's figures, and the wall-time ratio. Checks the floors of
issue 2 §5 (G/dim(T) ≥ 0.99 before repair on the area rows, exactly 1 after; every row
≥ 10× faster than the paper) and exits 1 if one fails. The experiments are in
:mod:`negotiation.paper`.

    python tools/paper_table.py            # the table
    python tools/paper_table.py --json     # one JSON object: {"rows": [...], ...}
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from functools import partial

import numpy as np

from negotiation.paper.experiments import (
    PAPER_TABLE,
    area_survey_experiment,
    no_fly_zone_experiment,
)
from negotiation.paper.relay.negotiate import paper_experiment as relay_experiment

SPEEDUP_FLOOR = 10.0
COVERAGE_FLOOR = 0.99
AREA_ROWS = ("No fly zone", "Area Survey-3", "Area Survey-4")


def experiments() -> dict[str, Callable[[int], dict]]:
    """Row name → ``seed -> dict``."""
    return {
        "No fly zone": no_fly_zone_experiment,
        "Area Survey-3": partial(area_survey_experiment, 3),
        "Area Survey-4": partial(area_survey_experiment, 4),
        "Comm relay": relay_experiment,
    }


def run_row(name: str, run: Callable[[int], dict], seeds: int) -> dict:
    paper = PAPER_TABLE[name]
    row: dict = {
        "experiment": name,
        "agents": int(paper["agents"]),
        "paper_steps": paper["steps"],
        "paper_time_s": paper["time_s"],
        "paper_dim_T": paper["dim_T"],
        "paper_G": paper["G"],
    }
    results = [run(seed) for seed in range(seeds)]
    for key in ("steps", "time_s", "dim_T", "G", "G_repaired"):
        row[key] = float(np.mean([r[key] for r in results]))
    row["seeds"] = seeds
    row["agreed_runs"] = sum(1 for r in results if r.get("outcome", "agreed") == "agreed")
    row["max_time_s"] = float(max(r["time_s"] for r in results))
    row["G_over_dim_T"] = row["G"] / row["dim_T"]
    row["G_repaired_over_dim_T"] = row["G_repaired"] / row["dim_T"]
    row["min_G_over_dim_T"] = float(min(r["G"] / r["dim_T"] for r in results))
    row["speedup"] = row["paper_time_s"] / row["time_s"]
    if "zone_kept_out" in results[0]:
        row["zone_kept_out_runs"] = sum(1 for r in results if r["zone_kept_out"])
    return row


def floor_failures(rows: list[dict]) -> list[str]:
    failures = []
    for row in rows:
        name = row["experiment"]
        if row["speedup"] < SPEEDUP_FLOOR:
            failures.append(f"{name}: only {row['speedup']:.1f}x faster than the paper")
        if name in AREA_ROWS:
            if row["min_G_over_dim_T"] < COVERAGE_FLOOR:
                failures.append(f"{name}: G/dim(T) {row['min_G_over_dim_T']:.4f} < 0.99")
            if abs(row["G_repaired_over_dim_T"] - 1.0) > 1e-6:
                failures.append(f"{name}: repaired G/dim(T) {row['G_repaired_over_dim_T']}")
    return failures


def print_table(rows: list[dict]) -> None:
    header = (f"{'experiment':<14} {'R':>2} | {'steps':>6} {'paper':>5} | {'time s':>7} "
              f"{'paper':>5} {'faster':>7} | {'dim(T)':>6} {'paper':>5} | {'G':>6} {'paper':>5}"
              f" | {'G/dim':>6} {'paper':>5} {'repaired':>8}")
    print(header)
    print("-" * len(header))
    for row in rows:
        paper_ratio = row["paper_G"] / row["paper_dim_T"]
        print(
            f"{row['experiment']:<14} {row['agents']:>2} | {row['steps']:>6.1f} "
            f"{row['paper_steps']:>5.0f} | {row['time_s']:>7.4f} {row['paper_time_s']:>5.2f} "
            f"{row['speedup']:>6.0f}x | {row['dim_T']:>6.3f} {row['paper_dim_T']:>5.2f} | "
            f"{row['G']:>6.4f} {row['paper_G']:>5.2f} | {row['G_over_dim_T']:>6.4f} "
            f"{paper_ratio:>5.3f} {row['G_repaired_over_dim_T']:>8.6f}"
        )
    print("(means of the seeds; area rows in km², G before repair; 'faster' = paper time / ours)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="runs per row (default 10)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds must be at least 1")
    rows = [run_row(name, run, args.seeds) for name, run in experiments().items()]
    failures = floor_failures(rows)
    if args.json:
        print(json.dumps({"rows": rows, "floor_failures": failures}, indent=2))
    else:
        print_table(rows)
        print("floors:", "all met" if not failures else "; ".join(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
