"""``format_review``: the human summary that ``fleet review RUN.rrd`` prints."""

from __future__ import annotations

from .review import RunReview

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
        lines.append("  warning: the recording was not closed (the run stopped early)")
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
    shares = agreement.shares if agreement else negotiation.final_claimed_shares
    predicted = agreement.predicted if agreement else negotiation.final_predicted_shares
    capability = agreement.capability_shares if agreement else {}
    if shares:
        lines.append(f"  {'vehicle':<16} {'share':>7} {'predicted':>9} {'capability':>10}")
        for name in sorted(shares):
            lines.append(f"  {name:<16} {_num(shares[name]):>7} "
                         f"{_num(predicted.get(name)):>9} {_num(capability.get(name)):>10}")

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
