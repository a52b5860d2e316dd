"""Scaling benchmark: area surveys negotiated by 2, 4, 8, 16 and 32 agents.

A concave, holed area of 0.5 km² per agent; heterogeneous vehicles (speed 8-16 m/s,
swath 20-50 m, endurance 40-80 min, drawn from the seed; about 1.5 km² of flight
capacity each, so the team can always fly the area) spread around it; discount factors
derived from capabilities. Per team size: steps, wall time, G/dim(T) before repair, and the
largest gap between an agent's agreed share and its capability share. Floor (issue 2
§5): 16 agents under 10 s with G/dim(T) ≥ 0.99; exits 1 if it fails.

    python tools/bench_negotiation.py                 # table
    python tools/bench_negotiation.py --json          # {"rows": [...]}
    python tools/bench_negotiation.py --agents 2 16   # other team sizes
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from negotiation.area_negotiation import AreaAgentSpec, negotiate_area
from negotiation.paper.experiments import survey_polygon
from negotiation.settings import NegotiationSettings

AREA_KM2_PER_AGENT = 0.5


def team(count: int, seed: int, bounds: tuple[float, float, float, float]) -> list[AreaAgentSpec]:
    rng = np.random.default_rng([seed, count])
    minx, miny, maxx, maxy = bounds
    angles = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    centre = np.array([(minx + maxx) / 2, (miny + maxy) / 2])
    radius = 0.6 * max(maxx - minx, maxy - miny)
    return [
        AreaAgentSpec(
            f"uav-{k + 1}",
            tuple(centre + radius * np.array([np.cos(a), np.sin(a)])),
            speed_m_s=float(rng.uniform(8.0, 16.0)),
            endurance_s=float(rng.uniform(2400.0, 4800.0)),
            swath_m=float(rng.uniform(20.0, 50.0)),
        )
        for k, a in enumerate(angles)
    ]


def run(count: int, seed: int) -> dict:
    area = survey_polygon(AREA_KM2_PER_AGENT * count)
    result = negotiate_area(area, team(count, seed, area.bounds), NegotiationSettings(seed=seed))
    error = max(abs(result.shares.get(n, 0.0) - result.capability_shares[n]) for n in result.names)
    return {
        "agents": count,
        "seed": seed,
        "outcome": result.outcome.value,
        "steps": result.steps,
        "time_s": result.wall_time_s,
        "G_over_dim_T": result.coverage_ratio,
        "G_repaired_over_dim_T": result.global_coverage_repaired_m2 / result.dim_total_m2,
        "max_share_minus_capability_share": error,
        "wire_bytes": result.wire_bytes,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[2, 4, 8, 16, 32])
    parser.add_argument("--seeds", type=int, default=1, help="runs per team size (default 1)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.seeds < 1 or any(n < 2 for n in args.agents):
        parser.error("--seeds must be >= 1 and every team size >= 2")
    rows = []
    for count in args.agents:
        runs = [run(count, seed) for seed in range(args.seeds)]
        rows.append({
            "agents": count,
            "steps": float(np.mean([r["steps"] for r in runs])),
            "time_s": float(np.mean([r["time_s"] for r in runs])),
            "G_over_dim_T": float(min(r["G_over_dim_T"] for r in runs)),
            "G_repaired_over_dim_T": float(min(r["G_repaired_over_dim_T"] for r in runs)),
            "max_share_minus_capability_share": float(
                max(r["max_share_minus_capability_share"] for r in runs)),
            "agreed_runs": sum(1 for r in runs if r["outcome"] == "agreed"),
            "seeds": args.seeds,
        })
    failures = [
        f"{row['agents']} agents: {row['time_s']:.2f} s, G/dim(T) {row['G_over_dim_T']:.4f}"
        for row in rows
        if row["agents"] == 16 and (row["time_s"] >= 10.0 or row["G_over_dim_T"] < 0.99)
    ]
    if args.json:
        print(json.dumps({"rows": rows, "floor_failures": failures}, indent=2))
        return 1 if failures else 0
    print(f"{'agents':>6} {'steps':>7} {'time s':>8} {'G/dim(T)':>9} {'repaired':>9} "
          f"{'max |share-cap|':>16} {'agreed':>7}")
    for row in rows:
        print(f"{row['agents']:>6} {row['steps']:>7.0f} {row['time_s']:>8.3f} "
              f"{row['G_over_dim_T']:>9.5f} {row['G_repaired_over_dim_T']:>9.6f} "
              f"{row['max_share_minus_capability_share']:>16.4f} "
              f"{row['agreed_runs']:>3}/{row['seeds']}")
    print("(time = mean wall time; G/dim(T) = worst seed, before repair)")
    print("floors:", "all met" if not failures else "; ".join(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
