"""The box-pushing task kind: one period's torque demand, divided as push point and force.

See :mod:`negotiation.paper.box_pushing.simulate` for the experiment (periodic renegotiation,
the box's dynamics, the emergent behaviour); this module is what plugs into
:mod:`negotiation.task`: :class:`PushTask` (public), :class:`PushValuation` and
:class:`MaxPushForce` (private).

    >>> task = PushTask(10.0)
    >>> task.dims(np.array([[1.0, 6.0], [0.5, 12.0]])).tolist()
    [6.0, 6.0]
    >>> round(task.global_coverage(np.array([[1.0, 6.0], [0.5, 12.0]])), 9)  # min(12, 10)
    10.0
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from negotiation.errors import NegotiationInputError
from negotiation.task import Task, as_claims
from negotiation.valuation import Valuation, ValuationWeights


def positive(value: float, what: str, example: str) -> float:
    """``value`` as a float if finite and positive, else a one-line error naming ``what``."""
    value = float(value)
    if not (np.isfinite(value) and value > 0.0):
        raise NegotiationInputError(f"{what}={value} must be a positive number, e.g. {example}")
    return value


class PushTask(Task):
    """One period's public task: divide the torque ``demand_nm`` between the pushers."""

    kind = "box_push"
    param_count = 2

    def __init__(
        self,
        demand_nm: float,
        half_side_m: float = 1.0,
        max_force_n: float = 80.0,
        robot_width_m: float = 0.4,
    ) -> None:
        demand_nm = float(demand_nm)
        if not np.isfinite(demand_nm) or demand_nm == 0.0:
            raise NegotiationInputError(
                f"torque demand {demand_nm} N·m must be finite and non-zero; with nothing to "
                "turn there is nothing to negotiate"
            )
        self.demand_nm = demand_nm
        self.half_side_m = positive(half_side_m, "half_side_m", "1.0")
        self.max_force_n = positive(max_force_n, "max_force_n", "80")
        self.robot_width_m = positive(robot_width_m, "robot_width_m", "0.4")
        if self.robot_width_m >= 2 * self.half_side_m:
            raise NegotiationInputError(
                f"robots {self.robot_width_m} m wide cannot both push a side "
                f"{2 * self.half_side_m} m long; use a wider box or narrower robots"
            )
        self.sign = 1.0 if demand_nm > 0 else -1.0
        self._size = abs(demand_nm)
        self._lower = np.array([-self.half_side_m, 0.0])
        self._upper = np.array([self.half_side_m, self.max_force_n])

    # --- parameter space ----------------------------------------------------------------
    def param_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self._lower, self._upper

    def canonical(self, claims: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(as_claims(claims, 2), self._lower), self._upper)

    def whole_claim(self) -> np.ndarray:
        """All of the torque, from the far end of the side (the longest lever arm)."""
        return np.array([self.sign * self.half_side_m,
                         min(self.max_force_n, self._size / self.half_side_m)])

    @property
    def dim_total(self) -> float:
        """``|τ*|`` in N·m."""
        return self._size

    @property
    def distance_scale_m(self) -> float:
        """The side's length: walking along all of it costs ``w_distance``."""
        return 2.0 * self.half_side_m

    def torques_nm(self, claims: np.ndarray) -> np.ndarray:
        """Signed torque ``p · F`` of each claim about the box's centre."""
        c = as_claims(claims, 2)
        return c[:, 0] * c[:, 1]

    # --- measures -----------------------------------------------------------------------
    def dims(self, claims: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(self.sign * self.torques_nm(claims), 0.0), self._size)

    def outside(self, claims: np.ndarray) -> np.ndarray:
        """Torque beyond the demand, or against it."""
        signed = self.sign * self.torques_nm(claims)
        return np.maximum(signed - self._size, 0.0) + np.maximum(-signed, 0.0)

    def overlaps(self, claims: np.ndarray, others: np.ndarray) -> np.ndarray:
        """Over-push of every pair: ``max(0, dim_a + dim_b − |τ*|)``."""
        if len(others) == 0:
            return np.zeros((len(as_claims(claims, 2)), 0))
        a, b = self.dims(claims), self.dims(others)
        return np.maximum(a[:, None] + b[None, :] - self._size, 0.0)

    def covered_by(self, claims: np.ndarray, others: np.ndarray) -> np.ndarray:
        """``min(dim, max(0, dim + Σ dim_others − |τ*|))``: the torques stack."""
        a = self.dims(claims)
        if len(others) == 0:
            return np.zeros(a.shape)
        rest = float(self.dims(others).sum())
        return np.minimum(a, np.maximum(a + rest - self._size, 0.0))

    def start_distances_m(self, claims: np.ndarray, position_m: Sequence[float]) -> np.ndarray:
        """How far along the side the robot walks from its current push point."""
        return np.abs(as_claims(claims, 2)[:, 0] - float(position_m[0]))

    def uncovered(self, claims: np.ndarray) -> float:
        return float(max(0.0, self._size - self.dims(claims).sum()))

    # --- search hooks -------------------------------------------------------------------
    def limit_dim(self, claims: np.ndarray, max_dim: float) -> np.ndarray:
        """Lower the force until the claim covers at most ``max_dim`` (same push point)."""
        c = self.canonical(claims)
        arm = np.abs(c[:, 0])
        too_much = self.sign * c[:, 0] * c[:, 1] > max_dim
        out = c.copy()
        out[too_much, 1] = max(max_dim, 0.0) / np.maximum(arm[too_much], 1e-9)
        return out

    def suggestions(
        self,
        others: np.ndarray,
        max_dim: float | None,
        position_m: Sequence[float] | None,
    ) -> np.ndarray:
        """Push points along the working half of the side (and one's own), each with the
        force that gives the wanted torque: ``max_dim``, or what the others leave."""
        if max_dim is None:
            wanted = self._size - (float(self.dims(others).sum()) if len(others) else 0.0)
            wanted = wanted if wanted > 0 else self._size
        else:
            wanted = max_dim
        points = self.sign * self.half_side_m * np.linspace(0.3, 1.0, 8)
        if position_m is not None:
            points = np.append(points, float(position_m[0]))
        arm = np.maximum(np.abs(points), 1e-3)
        forces = np.minimum(wanted / arm, self.max_force_n)
        return self.canonical(np.column_stack([points, forces]))

    # --- identity -----------------------------------------------------------------------
    def public_description(self) -> bytes:
        return struct.pack(
            "<4d", self.demand_nm, self.half_side_m, self.max_force_n, self.robot_width_m
        )


@dataclass(frozen=True)
class MaxPushForce:
    """A robot's private maximum push force (hard): violation is the excess over it."""

    limit_n: float
    weight: float = 20.0
    hard: bool = True

    def __post_init__(self) -> None:
        positive(self.limit_n, "maximum push force", "30")

    def violations(self, claims: np.ndarray) -> np.ndarray:
        return np.maximum(as_claims(claims, 2)[:, 1] - self.limit_n, 0.0) / self.limit_n


class PushValuation(Valuation):
    """A pusher's private ``g_i``: SPEC's terms plus effort ``w_e (F/F_max)²`` and crowding.

    ``push_point_m`` is where the robot pushes now (the distance term charges walking
    from there); ``max_force_n`` never leaves this object.
    """

    def __init__(
        self,
        task: PushTask,
        push_point_m: float,
        max_force_n: float,
        effort_weight: float = 1.0,
        crowding_weight: float = 0.3,
        weights: ValuationWeights | None = None,
    ) -> None:
        if not isinstance(task, PushTask):
            raise NegotiationInputError("a PushValuation needs a PushTask")
        point = float(push_point_m)
        if not (np.isfinite(point) and abs(point) <= task.half_side_m):
            raise NegotiationInputError(
                f"push point {point} m is off the side (|p| <= {task.half_side_m} m)"
            )
        self.limit = MaxPushForce(max_force_n)
        super().__init__(task, (point,), [self.limit], weights)
        self.push_task = task
        for name, value in (("effort_weight", effort_weight), ("crowding_weight", crowding_weight)):
            if not (np.isfinite(value) and value >= 0):
                raise NegotiationInputError(f"{name}={value} must be non-negative")
        self.effort_weight = float(effort_weight)
        self.crowding_weight = float(crowding_weight)

    def _private_terms(self, claims: np.ndarray, others: np.ndarray) -> np.ndarray:
        effort = self.effort_weight * (claims[:, 1] / self.limit.limit_n) ** 2
        if len(others) == 0 or not self.crowding_weight:
            return effort
        width = self.push_task.robot_width_m
        apart = np.abs(claims[:, 0:1] - np.asarray(others, dtype=float)[None, :, 0])
        crowding = np.maximum(width - apart, 0.0).sum(axis=1) / width
        return effort + self.crowding_weight * crowding

    def values(self, claims: np.ndarray, others: np.ndarray) -> np.ndarray:
        c = self.push_task.canonical(claims)
        return super().values(c, others) - self._private_terms(c, others)

    def counteroffer_values(
        self, claims: np.ndarray, others: np.ndarray, target_share: float
    ) -> np.ndarray:
        c = self.push_task.canonical(claims)
        base = super().counteroffer_values(c, others, target_share)
        return base - self._private_terms(c, others)
