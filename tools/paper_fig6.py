"""Reproduce Fig. 6 of the paper: two agents split an area, δ_s = 0.945, δ_r = 0.955.

Prints, for the first seed, the share series of both agents beside Rubinstein's
prediction (starter 0.4614, responder 0.5386) and G beside dim(T) per step; then, over
all seeds, the mean final starter share against the prediction and the lowest G/dim(T)
seen at any step. Floors (issue 2 §5): mean final share within ±0.02 of the prediction,
G never below 0.98 dim(T); exits 1 if one fails.

    python tools/paper_fig6.py            # series and summary
    python tools/paper_fig6.py --json     # {"final_share_starter": ..., ...}
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from negotiation.paper.experiments import fig6_experiment

SHARE_TOLERANCE = 0.02
COVERAGE_FLOOR = 0.98


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="runs (default 10)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds must be at least 1")
    runs = [fig6_experiment(seed) for seed in range(args.seeds)]
    predicted = runs[0]["predicted_share_starter"]
    final = float(np.mean([r["final_share_starter"] for r in runs]))
    min_coverage = float(min(r["min_G_over_dim_T"] for r in runs))
    failures = []
    if abs(final - predicted) > SHARE_TOLERANCE:
        failures.append(f"mean final share {final:.4f} is not within 0.02 of {predicted:.4f}")
    if min_coverage < COVERAGE_FLOOR:
        failures.append(f"G fell to {min_coverage:.4f} of dim(T)")
    summary = {
        "final_share_starter": final,
        "final_share_responder": float(np.mean([r["final_share_responder"] for r in runs])),
        "predicted_share_starter": predicted,
        "predicted_share_responder": 1.0 - predicted,
        "min_G_over_dim_T": min_coverage,
        "mean_steps": float(np.mean([r["steps"] for r in runs])),
        "mean_time_s": float(np.mean([r["time_s"] for r in runs])),
        "final_shares_starter_per_seed": [r["final_share_starter"] for r in runs],
        "series_seed_0": runs[0]["series"],
        "floor_failures": failures,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
        return 1 if failures else 0
    print(f"{'step':>4} {'starter':>8} {'responder':>9} | {'Rubinstein s/r':>15} | "
          f"{'G/dim(T)':>8}")
    for point in runs[0]["series"]:
        print(f"{point['step']:>4} {point['share_starter']:>8.4f} "
              f"{point['share_responder']:>9.4f} | {predicted:>7.4f}/{1 - predicted:<7.4f} | "
              f"{point['G_over_dim_T']:>8.4f}")
    print(f"mean of {args.seeds} seeds: final starter share {final:.4f} (Rubinstein "
          f"{predicted:.4f}), lowest G/dim(T) {min_coverage:.4f}, "
          f"{summary['mean_steps']:.1f} steps, {summary['mean_time_s']:.4f} s")
    print("floors:", "all met" if not failures else "; ".join(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
