"""Box pushing: tight cooperation by periodic renegotiation (the paper's Fig. 8-9).

A wheeled rover and a legged robot push one long side of a box to turn it toward a
target heading. Every ``Δt = 3 s`` the planner of :mod:`negotiation.paper.box_pushing.dynamics`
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

Emergent behaviour. Both robots first claim all of the torque from the far end of the
side (the longest lever arm needs the least force). Their claims crowd, and whoever
answers must weigh crowding against pushing from nearer the centre, which needs more
force. For the legged robot, with its low limit and costlier effort, that force is
dear: it holds the far end. The rover loses little by moving in, so it moves, whichever
of the two opened the negotiation; with a legged robot as strong and frugal as the
rover, turn order alone decides (both checked by the tests). Neither says why: the rover
only sees the legged robot's offers (the paper: "the rover does not have any knowledge
of that, it simply agrees to comply with such preferences").

    >>> result = simulate_box_pushing(seed=0, duration_s=30.0)
    >>> len(result.periods), result.periods[0].outcome
    (10, 'agreed')
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from negotiation.agent import NegotiationAgent, check_discount_factor
from negotiation.errors import NegotiationInputError
from negotiation.events import Observer
from negotiation.paper.box_pushing.dynamics import BoxModel, wrap_angle_rad
from negotiation.paper.box_pushing.task import MaxPushForce, PushTask, PushValuation, positive
from negotiation.runner import run_negotiation
from negotiation.settings import NegotiationSettings

__all__ = [
    "LEGGED",
    "LEGGED_ID",
    "ROVER",
    "ROVER_ID",
    "BoxModel",
    "BoxPushingResult",
    "MaxPushForce",
    "PushPeriod",
    "PushTask",
    "PushValuation",
    "Pusher",
    "push_agents",
    "simulate_box_pushing",
]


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
        positive(self.max_force_n, f"{self.name}'s maximum force", "30")
        check_discount_factor(self.discount_factor, self.name)
        if not np.isfinite(self.start_point_m):
            raise NegotiationInputError(f"{self.name}'s start point must be finite")
        if not (np.isfinite(self.effort_weight) and self.effort_weight >= 0):
            raise NegotiationInputError(f"{self.name}'s effort weight must be non-negative")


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
    """Heading series (sampled every integration step), the periods' agreements and how
    many negotiation messages crossed (all periods together)."""

    times_s: np.ndarray
    heading_rad: np.ndarray
    target_rad: np.ndarray
    periods: tuple[PushPeriod, ...]
    target_change_s: float
    messages: int = 0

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
    observer: Observer | None = None,
) -> BoxPushingResult:
    """Push the box for ``duration_s``, renegotiating every ``period_s`` (module doc).

    Deterministic from ``seed`` (each period's negotiation gets its own seed derived
    from it). The box starts at heading 0, at rest; the target is ``targets_rad[0]``
    until ``target_change_s``, then ``targets_rad[1]``. The rover opens every
    negotiation unless ``legged_starts``. ``generations`` is the offer search's budget
    per search (the core's default). ``observer`` receives every negotiation's events
    (their ``negotiation_id`` is the period's index + 1).
    """
    if int(seed) < 0:
        raise NegotiationInputError(f"seed={seed} must be non-negative")
    period_s = positive(period_s, "period_s", "3.0")
    duration_s = positive(duration_s, "duration_s", "280")
    if duration_s < period_s:
        raise NegotiationInputError(f"duration {duration_s} s is shorter than one period")
    if not (np.all(np.isfinite(targets_rad)) and np.isfinite(target_change_s)):
        raise NegotiationInputError("target headings and the change time must be finite")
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
            result = run_negotiation(agents, observer=observer, record_steps=observer is not None)
            steps, outcome = result.steps, result.outcome.value
            messages += result.messages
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
