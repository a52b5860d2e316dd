"""A vehicle's flight model from its fleet-file entry (the one place that maps the keys).

The estimates of ``fleet plan`` (``flight_time_s``, the makespan), the negotiation's
valuation and the endurance check all take the model from :func:`flight_model_for`:
the stock values of the vehicle's autopilot (:mod:`missions.flight_model`) at its
``cruise_speed_m_s``, overridden by the optional keys ``acceleration_m_s2``,
``waypoint_radius_m``, ``climb_rate_m_s`` and ``descent_rate_m_s``; a vehicle with
``min_turn_radius_m`` > 0 is a fixed wing turning at that radius.
"""

from __future__ import annotations

from dataclasses import replace

from fleet.config import VehicleConfig
from missions.flight_model import (
    ARDUPILOT_LINE_ERROR_M,
    FixedWingModel,
    MultirotorModel,
    model_for,
)


def flight_model_for(vehicle: VehicleConfig) -> MultirotorModel | FixedWingModel:
    """The flight model of ``vehicle`` (see the module docstring).

    An ArduCopter's passes allow for its reported position's error
    (``ARDUPILOT_LINE_ERROR_M``: coverage is judged on what it reports).
    """
    model = model_for(
        speed_m_s=vehicle.cruise_speed_m_s,
        min_turn_radius_m=vehicle.min_turn_radius_m,
        autopilot=vehicle.autopilot,
        acceleration_m_s2=vehicle.acceleration_m_s2,
        waypoint_radius_m=vehicle.waypoint_radius_m,
        climb_m_s=vehicle.climb_rate_m_s,
        descent_m_s=vehicle.descent_rate_m_s,
    )
    if isinstance(model, MultirotorModel) and model.corner_rule == "ardupilot":
        model = replace(model, line_error_m=ARDUPILOT_LINE_ERROR_M)
    return model
