"""Box pushing: tight cooperation by periodic renegotiation (the paper's Fig. 8-9).

A wheeled rover and a legged robot push one long side of a box to turn it toward a
target heading. Every ``Δt = 3 s`` the planner of :mod:`negotiation.tasks.box_dynamics`
(public: both robots see the box) says which torque ``τ*`` the box needs over the next
period; that torque is the task ``T`` (``dim(T) = |τ*|``, N·m) and the two robots divide
it by negotiating.

Claim. ``x = (p_m, F_n)``: where along the pushed side the robot pushes (signed offset
from the side's centre, ``|p| ≤`` half the side) and how hard (``0 ≤ F ≤`` a public cap);
pushing square to the face gives the torque ``p · F`` about the centre. ``dim(T(x))`` is
the part of ``τ*`` it covers, ``clip(s · p · F, 0, |τ*|)`` with ``s = sign(τ*)``; torque
beyond ``|τ*|`` or the wrong way is the part *outside* ``T``. Torque is an amount, not a
place, so ``T_i ∩ T_j`` is the *over-push*: ``max(0, dim_i + dim_j − |τ*|)``; then
``G = dim_1 + dim_2 − overlap = min(dim_1 + dim_2, |τ*|)`` is the torque that serves the
task, ``|τ*|`` at best.

Private knowledge (:class:`PushValuation`): each robot's maximum force (a hard
:class:`MaxPushForce` constraint) and its effort cost ``w_e (F / F_max)²`` (pushing near
its limit tires a legged robot; the rover barely notices). The two robots also cannot
push at the same spot (``robot_width_m`` apart at least, public); crowding costs both.
No message carries a force limit: offers are ``(p, F)`` pairs only.

Emergent behaviour. The legged robot's limit is low, so a central push point would need
a force near (or beyond) it; it keeps claiming the far end of the side, where the lever
arm is longest. The rover loses little by pushing nearer the centre with more force, so
when the two claims crowd each other its best answer is to move in. Neither says why:
the rover only sees the legged robot's offers (the paper: "the rover does not have any
knowledge of that, it simply agrees to comply with such preferences").

    >>> result = simulate_box_pushing(seed=0, duration_s=30.0)
    >>> len(result.periods), result.periods[0].outcome
    (10, 'agreed')
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from negotiation.agent import NegotiationAgent, check_discount_factor
from negotiation.errors import NegotiationInputError
from negotiation.runner import run_negotiation
from negotiation.settings import NegotiationSettings
from negotiation.task import Task, Valuation, ValuationWeights, as_claims
from negotiation.tasks.box_dynamics import BoxModel, wrap_angle_rad


def _positive(value: float, what: str, example: str) -> float:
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
        self.half_side_m = _positive(half_side_m, "half_side_m", "1.0")
        self.max_force_n = _positive(max_force_n, "max_force_n", "80")
        self.robot_width_m = _positive(robot_width_m, "robot_width_m", "0.4")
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
        _positive(self.limit_n, "maximum push force", "30")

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


# --- the experiment ----------------------------------------------------------------------
ROVER_ID = 1
LEGGED_ID = 2


@dataclass(frozen=True)
class Pusher:
    """One robot: its private force limit and effort weight, its discount factor, where
    it starts pushing (offset along the side, m)."""

    name: str
    max_force_n: float
    discount_factor: float
    start_point_m: float
    effort_weight: float = 1.0

    def __post_init__(self) -> None:
        _positive(self.max_force_n, f"{self.name}'s maximum force", "30")
        check_discount_factor(self.discount_factor, self.name)


ROVER = Pusher("wheeled rover", max_force_n=60.0, discount_factor=0.9, start_point_m=0.9)
#: Pushing costs a legged robot more than a rover (it braces on its legs): effort weight 4.
LEGGED = Pusher(
    "legged robot", max_force_n=15.0, discount_factor=0.9, start_point_m=0.3, effort_weight=4.0
)


@dataclass(frozen=True)
class PushPeriod:
    """One period: the demand, what was agreed (per robot: push point m, force N), the
    torque applied, and how the negotiation went (``outcome`` "idle" when nothing was
    needed)."""

    start_s: float
    target_rad: float
    heading_rad: float
    demand_nm: float
    rover_point_m: float
    rover_force_n: float
    legged_point_m: float
    legged_force_n: float
    applied_nm: float
    steps: int
    outcome: str


@dataclass(frozen=True)
class BoxPushingResult:
    """Heading series (sampled every integration step) and the periods' agreements."""

    times_s: np.ndarray
    heading_rad: np.ndarray
    target_rad: np.ndarray
    periods: tuple[PushPeriod, ...]
    target_change_s: float
    wire_messages: int = 0
    extra: dict[str, float] = field(default_factory=dict)

    def error_rad(self) -> np.ndarray:
        """Signed heading error (target − heading), wrapped to (−π, π]."""
        return np.asarray(wrap_angle_rad(self.target_rad - self.heading_rad))

    def settled_after_s(self, since_s: float, tolerance_rad: float = 0.1) -> float:
        """Time from ``since_s`` until the heading stays within ``tolerance_rad`` of the
        target up to the next target change (or the end); ``inf`` if it never does."""
        end = self.target_change_s if since_s < self.target_change_s else np.inf
        window = (self.times_s >= since_s) & (self.times_s < end)
        outside = window & (np.abs(self.error_rad()) > tolerance_rad)
        if not outside.any():
            return 0.0
        last = self.times_s[outside].max()
        after = self.times_s[window & (self.times_s > last)]
        return float(after.min() - since_s) if len(after) else float("inf")


def push_agents(
    task: PushTask,
    rover: Pusher,
    legged: Pusher,
    rover_point_m: float,
    legged_point_m: float,
    settings: NegotiationSettings,
    legged_starts: bool = False,
) -> list[NegotiationAgent]:
    """The two negotiators of one period, the starter first (the rover by default)."""
    agents = [
        NegotiationAgent(
            ROVER_ID, task,
            PushValuation(task, rover_point_m, rover.max_force_n, rover.effort_weight),
            rover.discount_factor, settings,
        ),
        NegotiationAgent(
            LEGGED_ID, task,
            PushValuation(task, legged_point_m, legged.max_force_n, legged.effort_weight),
            legged.discount_factor, settings,
        ),
    ]
    return agents[::-1] if legged_starts else agents


def simulate_box_pushing(
    seed: int,
    duration_s: float = 280.0,
    period_s: float = 3.0,
    target_change_s: float = 140.0,
    targets_rad: tuple[float, float] = (1.5, 3.5),
    box: BoxModel | None = None,
    rover: Pusher = ROVER,
    legged: Pusher = LEGGED,
    half_side_m: float = 1.0,
    generations: int = 8,
    legged_starts: bool = False,
) -> BoxPushingResult:
    """Push the box for ``duration_s``, renegotiating every ``period_s`` (module doc).

    Deterministic from ``seed`` (each period's negotiation gets its own seed derived
    from it). The box starts at heading 0, at rest; the target is ``targets_rad[0]``
    until ``target_change_s``, then ``targets_rad[1]``. The rover opens every
    negotiation unless ``legged_starts``. ``generations`` is the offer search's budget
    per search (the core's default).
    """
    if int(seed) < 0:
        raise NegotiationInputError(f"seed={seed} must be non-negative")
    period_s = _positive(period_s, "period_s", "3.0")
    duration_s = _positive(duration_s, "duration_s", "280")
    if duration_s < period_s:
        raise NegotiationInputError(f"duration {duration_s} s is shorter than one period")
    box = box or BoxModel()
    theta, omega = 0.0, 0.0
    points = {ROVER_ID: rover.start_point_m, LEGGED_ID: legged.start_point_m}
    for who, point in ((rover, rover.start_point_m), (legged, legged.start_point_m)):
        if abs(point) > half_side_m:
            raise NegotiationInputError(
                f"{who.name} starts at {point} m, off the {2 * half_side_m} m side"
            )
    times, headings, targets, periods = [], [], [], []
    messages = 0
    count = int(np.floor(duration_s / period_s + 1e-9))
    for index in range(count):
        start = index * period_s
        target = targets_rad[0] if start < target_change_s else targets_rad[1]
        demand = box.torque_demand(theta, omega, target, period_s)
        forces = {ROVER_ID: 0.0, LEGGED_ID: 0.0}
        steps, outcome = 0, "idle"
        if demand != 0.0:
            task = PushTask(demand, half_side_m)
            settings = NegotiationSettings(
                seed=int(np.random.default_rng([int(seed), index]).integers(2**31)),
                negotiation_id=index + 1,
                generations=generations,
            )
            agents = push_agents(task, rover, legged, points[ROVER_ID], points[LEGGED_ID],
                                 settings, legged_starts)
            result = run_negotiation(agents, record_steps=False)
            steps, outcome, messages = result.steps, result.outcome.value, messages + result.messages
            for agent_id, claim in result.claims.items():
                points[agent_id] = float(claim[0])
                forces[agent_id] = float(claim[1])
        # Each robot pushes what it agreed, never beyond what it physically can.
        applied = (points[ROVER_ID] * min(forces[ROVER_ID], rover.max_force_n)
                   + points[LEGGED_ID] * min(forces[LEGGED_ID], legged.max_force_n))
        heading, rate = box.advance(theta, omega, applied, period_s)
        steps_t = start + period_s * np.arange(1, len(heading) + 1) / len(heading)
        times.append(steps_t)
        headings.append(heading)
        targets.append(np.full(len(heading), target))
        periods.append(PushPeriod(
            start, target, theta, demand, points[ROVER_ID], forces[ROVER_ID],
            points[LEGGED_ID], forces[LEGGED_ID], applied, steps, outcome,
        ))
        theta, omega = float(heading[-1]), float(rate[-1])
    return BoxPushingResult(
        np.concatenate(times), np.concatenate(headings), np.concatenate(targets),
        tuple(periods), float(target_change_s), messages,
    )
