"""``format_review``: the human summary that ``fleet review RUN.rrd`` prints."""

from __future__ import annotations

from fleet.recording.review import RunReview

_MAX_EVENTS = 12


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{100.0 * value:.1f} %"


def _num(value: float | None, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _time(value: float | None) -> str:
    return "      -" if value is None else f"{value:7.1f}"


def format_review(review: RunReview) -> str:
    """A few dozen lines: the run, negotiation, missions, uploads, flights and faults.

    >>> import tempfile, pathlib
    >>> from fleet.recording import Recorder, read_run
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "r.rrd"
    >>> with Recorder(path) as recorder:
    ...     recorder.log_run_info("plan", "demo", [{"name": "a"}], 3, "ground")
    >>> print(format_review(read_run(path)).splitlines()[0])
    plan run of fleet 'demo' (negotiation ground, seed 3)
    """
    lines = [f"{review.kind} run of fleet {review.fleet_name!r} "
             f"(negotiation {review.mode}, seed {review.seed})"]
    if not review.complete:
        lines.append("  warning: the recording was not closed (the run stopped early or was "
                     "killed); what follows is what it wrote up to then")
    names = review.vehicle_names
    lines.append(f"vehicles: {len(names)}: {', '.join(names) if names else '-'}")
    if review.no_fly_zones:
        zones = ", ".join(f"{name} {count}" for name, count in review.no_fly_zones.items())
        lines.append(f"  private no-fly zones: {zones}")

    negotiation = review.negotiation
    agreement = negotiation.final_agreement
    lines.append(f"negotiation: {negotiation.messages_count} messages"
                 + (f", {len(negotiation.agreements)} round(s), last: {agreement.outcome} "
                    f"after {agreement.steps} steps" if agreement else ", no agreement")
                 + f"; G/dim(T) {_num(negotiation.final_G_over_dim_T)}, overlap "
                 f"{_pct(negotiation.final_overlap_fraction)}, uncovered "
                 f"{_pct(negotiation.final_uncovered_fraction)}")
    # Each round apart: a renegotiation divides what was left, so its shares are of that.
    for round_ in negotiation.rounds:
        agreed = round_.agreement
        state = f"{agreed.outcome} after {agreed.steps} steps" if agreed else "unfinished"
        when = "" if round_.first_t_s is None else \
            f", {round_.first_t_s:.2f}-{round_.last_t_s:.2f} s"
        lines.append(f"  round {round_.round_index}: {state} (steps {round_.first_step}-"
                     f"{round_.last_step}{when}); last claims sum to {round_.claimed_sum:.3f}")
        shares = agreed.shares if agreed else {}
        names = sorted(set(shares) | set(round_.final_claimed_shares))
        if not names:
            continue
        # "agreed" is after the repair that makes the pieces tile the area (what is
        # flown); "last claim" is the agent's last offer, which the repair adjusts.
        lines.append(f"    {'vehicle':<14} {'agreed':>7} {'last claim':>10} {'predicted':>9} "
                     f"{'capability':>10}")
        for name in names:
            lines.append(
                f"    {name:<14} {_num(shares.get(name)):>7} "
                f"{_num(round_.final_claimed_shares.get(name)):>10} "
                f"{_num(round_.final_predicted_shares.get(name)):>9} "
                f"{_num(agreed.capability_shares.get(name) if agreed else None):>10}")
    if negotiation.rounds and any(r.agreement for r in negotiation.rounds):
        lines.append("    (agreed: after the repair that makes the pieces tile the area, what "
                     "each vehicle flies; last claim: its last offer)")

    if review.missions:
        lines.append("missions:")
        lines.append(f"  {'vehicle':<16} {'items':>6} {'length_m':>10} {'time_s':>8}")
        for name, mission in review.missions.items():
            again = f"  (version {mission.versions})" if mission.versions > 1 else ""
            lines.append(f"  {name:<16} {mission.items_count:>6} {mission.path_length_m:>10.0f} "
                         f"{mission.flight_time_s:>8.0f}{again}")

    if review.uploads:
        lines.append("uploads:")
        for name, upload in review.uploads.items():
            if upload.verified is None:
                state = f"no result logged (progress {_pct(upload.final_progress_fraction)})"
            elif upload.verified:
                state = f"verified ({upload.attempts} attempt(s), at {upload.t_s:.1f} s)"
            else:
                state = f"NOT verified after {upload.attempts} attempt(s): {upload.error}"
            lines.append(f"  {name:<16} {state}")

    if review.flights or review.covered_fraction is not None:
        lines.append(f"flown: coverage {_pct(review.covered_fraction)}")
        for name, flight in review.flights.items():
            battery = "-" if flight.min_battery_percent is None \
                else f"{flight.min_battery_percent:.0f} %"
            lines.append(f"  {name:<16} {flight.samples} samples to {_num(flight.last_t_s, 1)} "
                         f"s, {flight.flown_distance_m / 1000.0:.2f} km flown, battery "
                         f"down to {battery}, last item {flight.last_current_item}")

    result = review.plan_vs_flown
    if result is not None and result.vehicles:
        lines.append("planned against flown:")
        lines.append(f"  {'vehicle':<16} {'cross-track median/p95 m':>24} {'predicted s':>11} "
                     f"{'flown s':>8} {'own piece covered':>17}")
        for name, v in result.vehicles.items():
            track = "-" if v.cross_track_median_m is None else \
                f"{v.cross_track_median_m:.1f} / {v.cross_track_p95_m:.1f}"
            note = ""
            if v.vehicle_clock_ratio is not None and \
                    v.flown_flight_time_vehicle_s != v.flown_flight_time_s:
                note = (f"  (vehicle clock {v.vehicle_clock_ratio:.0f}x the recording's: "
                        f"{_num(v.flown_flight_time_s, 1)} s recorded)")
            lines.append(f"  {name:<16} {track:>24} {_num(v.predicted_flight_time_s, 0):>11} "
                         f"{_num(v.flown_flight_time_vehicle_s, 0):>8} "
                         f"{_pct(v.covered_fraction_of_piece):>17}{note}")
        lines.append(f"  gaps: {len(result.gaps)}, {result.gaps_area_m2:.0f} m² in all"
                     + (" (largest first):" if result.gaps else ""))
        for gap in result.gaps[:5]:
            lat, lon = gap.centroid_latlon
            lines.append(f"    {gap.area_m2:8.0f} m² around {lat:.6f}, {lon:.6f}")
        if len(result.gaps) > 5:
            lines.append(f"    ... {len(result.gaps) - 5} more")

    faults = review.faults
    lines.append(f"events: {len(review.events)}, faults (WARN and above): {len(faults)}")
    shown = faults if faults else review.events
    for event in shown[:_MAX_EVENTS]:
        lines.append(f"  [{_time(event.t_s)} s] {event.level:<5} {event.text}")
    if len(shown) > _MAX_EVENTS:
        lines.append(f"  ... {len(shown) - _MAX_EVENTS} more")

    if review.summary:
        lines.append("summary:")
        for key, value in sorted(review.summary.items()):
            lines.append(f"  {key}: {value}")

    overhead = review.recording_overhead_fraction
    if overhead is not None:
        lines.append(f"recording: {_pct(overhead)} of the run's {review.recording_wall_s:.2f} s "
                     f"spent recording; blueprint {'saved' if review.has_blueprint else 'MISSING'}")
    return "\n".join(lines)
