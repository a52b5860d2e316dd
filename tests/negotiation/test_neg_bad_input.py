"""Bad input: one clear ValueError-style line, never a traceback from deep inside."""

from __future__ import annotations

import math

import pytest
from neg_helpers import vehicle
from shapely.geometry import LineString, MultiPolygon, Polygon, box

from negotiation.agent import NegotiationAgent
from negotiation.area_negotiation import AreaAgentSpec, negotiate_area
from negotiation.equilibrium import discount_factors_for_shares, equilibrium_shares
from negotiation.errors import NegotiationInputError
from negotiation.runner import run_negotiation
from negotiation.settings import NegotiationSettings
from negotiation.tasks.segment import SegmentTask
from negotiation.valuation import Valuation


def one_line(error: pytest.ExceptionInfo) -> str:
    text = str(error.value)
    assert "\n" not in text and text
    assert isinstance(error.value, ValueError)
    return text


@pytest.mark.parametrize("delta", [0.0, -0.1, 1.2, math.nan, math.inf])
def test_discount_factors_outside_the_unit_interval(delta):
    with pytest.raises(NegotiationInputError) as error:
        AreaAgentSpec("a", (0, 0), 10, 600, 20, discount_factor=delta)
    assert "outside (0, 1]" in one_line(error)
    task = SegmentTask()
    with pytest.raises(NegotiationInputError, match=r"outside \(0, 1\]"):
        NegotiationAgent(1, task, Valuation(task), delta)
    with pytest.raises(NegotiationInputError, match=r"outside \(0, 1\]"):
        equilibrium_shares([0.9, delta])


def test_a_discount_factor_of_one_is_allowed():
    AreaAgentSpec("a", (0, 0), 10, 600, 20, discount_factor=1.0)


def test_fewer_than_two_agents(holed_area):
    with pytest.raises(NegotiationInputError) as error:
        negotiate_area(holed_area, [vehicle("solo", 0, 0)])
    assert "at least two agents" in one_line(error)
    task = SegmentTask()
    with pytest.raises(NegotiationInputError, match="at least two"):
        run_negotiation([NegotiationAgent(1, task, Valuation(task), 0.9)])
    with pytest.raises(NegotiationInputError, match="at least two"):
        equilibrium_shares([0.9])


@pytest.mark.parametrize(
    ("area", "message"),
    [
        (Polygon(), "is empty"),
        (Polygon([(0, 0), (10, 10), (10, 0), (0, 10)]), "not a valid polygon"),
        (Polygon([(0, 0), (5, 0), (10, 0)]), "not a valid polygon|zero area"),
        (LineString([(0, 0), (1, 1)]), "must be a shapely Polygon"),
        ("a square", "must be a shapely Polygon"),
    ],
)
def test_unusable_areas(area, message):
    team = [vehicle("a", 0, 0), vehicle("b", 1, 1)]
    with pytest.raises(NegotiationInputError, match=message) as error:
        negotiate_area(area, team)
    one_line(error)


def test_several_parts_are_fine():
    area = MultiPolygon([box(0, 0, 300, 200), box(500, 0, 800, 200)])
    result = negotiate_area(area, [vehicle("a", 0, 0, 0.9), vehicle("b", 800, 0, 0.9)])
    assert sum(g.area for g in result.sub_areas.values()) == pytest.approx(area.area)


def test_forbidden_zone_covering_the_whole_task(holed_area):
    team = [vehicle("a", 0, 0, zones=(box(-10, -10, 2000, 2000),)), vehicle("b", 1, 1)]
    with pytest.raises(NegotiationInputError) as error:
        negotiate_area(holed_area, team)
    assert "covers the whole survey area" in one_line(error)


def test_other_bad_specs(holed_area):
    with pytest.raises(NegotiationInputError, match="speed_m_s"):
        AreaAgentSpec("a", (0, 0), 0.0, 600, 20)
    with pytest.raises(NegotiationInputError, match="position_m"):
        AreaAgentSpec("a", (0, math.nan), 10, 600, 20)
    with pytest.raises(NegotiationInputError, match="repeat"):
        negotiate_area(holed_area, [vehicle("a", 0, 0), vehicle("a", 1, 1)])
    with pytest.raises(NegotiationInputError, match="unknown agents"):
        negotiate_area(holed_area, [vehicle("a", 0, 0), vehicle("b", 1, 1)],
                       silent_after_step={"zed": 1})
    with pytest.raises(NegotiationInputError, match="lambda"):
        NegotiationSettings(offspring=0)
    with pytest.raises(NegotiationInputError, match="timeout_s"):
        NegotiationSettings(timeout_s=-1)
    with pytest.raises(NegotiationInputError, match="sum to"):
        discount_factors_for_shares([0.5, 0.6])
