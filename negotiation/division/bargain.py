"""One cut, bargained between two coalitions: the paper's bilateral protocol on a line.

The two parties are the coalitions on the *low* and the *high* side of a
:class:`~negotiation.division.pieces.CutFamily`. A claim is the parameter vector
``(u, seconds, seconds_rejected)``: the cut position ``u`` (the claimant takes its side of
the line), the seconds the claimant's coalition says it needs for that side — its bid —
and the seconds it would have needed for its side of the cut it is rejecting (NaN on a
first claim). Its members' positions, speeds, sensors, no-fly zones and endurances never
leave it; the bids are the numbers a party must show for the other to see whether finish
times are balanced.

The protocol is SPEC §2 (the paper's Fig. 3) with time as the value:

* ``Start`` → ``OkToNegotiate`` → the starter's first offer. Both parties first claim
  everything (the low side ``u = 1``, the high side ``u = 0``).
* On an offer, the responder values what it leaves it (its own side of the same line,
  by its private balanced finish time): the offer's makespan is the later of that and
  the offerer's bid. It **accepts** when that makespan is within ``tolerance_t`` of the
  best one it expects from its own search, else it **counteroffers** that best cut.
* Time pressure: ``tolerance_t = tolerance / δ^t`` after ``t`` of its own turns, with its
  private discount factor ``δ``: an impatient party settles sooner for a less even cut.
* The protocol level estimates the opponent from its offers: each bid is a point of the
  opponent's time as a function of the area it claims (interpolated through all its
  bids, kept non-decreasing, proportional below the smallest and extrapolated beyond the
  largest) — the paper's learning of private constraints without them being revealed.
* The proposal level is the (μ, λ)-ES of :mod:`negotiation.search` over ``u``,
  maximising ``−max(own time(u), estimated opponent time(u))`` (the two sides' makespan;
  equal finish times where both are continuous), warm-started from the previous search and seeded
  with a few regula-falsi steps on the same difference (the task's suggestion hook).

Every message is encoded and decoded (:mod:`negotiation.messages`) on its way, so the
in-process run is what an on-board run sends.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from enum import Enum

import numpy as np
import shapely

from negotiation.division.pieces import CutFamily
from negotiation.events import Outcome
from negotiation.messages import Accept, Message, Offer, OkToNegotiate, Start, decode, encode
from negotiation.search import EvolutionSearch, SearchMemory


class Side(Enum):
    LOW = "low"
    HIGH = "high"


@dataclass(frozen=True)
class CutSettings:
    """Public knobs of every cut bargain.

    ``tolerance``: relative difference of the two finish times a party accepts at its
    first turn (it widens by ``1/δ`` per turn). ``max_steps``: offers + accepts after
    which the bargain ends as ``STEP_LIMIT``. ``generations``/``offspring``: the ES budget
    per counteroffer. ``suggestion_steps``: regula-falsi steps seeding the ES.
    """

    tolerance: float = 0.004
    max_steps: int = 60
    generations: int = 2
    offspring: int = 6
    suggestion_steps: int = 8
    seed: int = 0


def family_digest(family: CutFamily) -> bytes:
    """8 bytes naming the public task (region and direction) both parties must share."""
    h = hashlib.sha256(shapely.to_wkb(family.region, output_dimension=2))
    h.update(np.float64(family.direction_rad).tobytes())
    return h.digest()[:8]


GRID_POINTS = 9
"""Cuts of a coarse grid in every counteroffer search's first generation."""

NO_BID = -1.0
"""``seconds_rejected`` of a first claim (nothing rejected yet)."""

_WIRE_INFINITY = 3.0e38
"""Seconds at or above this mean "cannot fly it" (float32 carries no infinity here)."""


def _to_wire(seconds: float) -> float:
    return min(seconds, _WIRE_INFINITY)


def _from_wire(seconds: float) -> float:
    return math.inf if seconds >= _WIRE_INFINITY * 0.999 else float(seconds)


def _finite_gap(a: float, b: float) -> float:
    """``a − b`` with infinities ordered (inf − inf counts as 0: both impossible)."""
    if math.isinf(a) and math.isinf(b):
        return 0.0
    return a - b


def illinois_steps(gap: Callable[[float], float], g_lo: float, g_hi: float, *,
                   margin: float) -> Iterator[tuple[float, float]]:
    """Illinois regula falsi for the root of ``gap`` (increasing in ``u``) over [0, 1],
    given its values at both ends: yields every ``(u, gap(u))`` it tries, each kept
    ``margin`` of the bracket off its ends; bisects while an end is infinite, and stops
    after a NaN gap. The bargainers' suggestion and the oracle's cut both use it.

    >>> [round(u, 4) for u, _ in itertools.islice(
    ...     illinois_steps(lambda u: u * u - 0.25, -0.25, 0.75, margin=1e-4), 4)]
    [0.25, 0.4, 0.5161, 0.4982]
    """
    lo, hi = 0.0, 1.0
    side = 0
    while True:
        if math.isfinite(g_lo) and math.isfinite(g_hi) and g_hi != g_lo:
            u = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
            u = min(max(u, lo + margin * (hi - lo)), hi - margin * (hi - lo))
        else:
            u = 0.5 * (lo + hi)
        g = gap(u)
        yield u, g
        if math.isnan(g):
            return
        if g > 0:
            hi, g_hi = u, g
            if side == -1 and math.isfinite(g_lo):
                g_lo /= 2.0  # the Illinois step: the end kept twice counts half
            side = -1
        else:
            lo, g_lo = u, g
            if side == 1 and math.isfinite(g_hi):
                g_hi /= 2.0
            side = 1


class CutBargainer:
    """One coalition's party in a cut bargain (a message-driven state machine).

    ``seconds_at(u)`` is the coalition's private balanced finish time for its own side
    at cut ``u`` (``inf`` when it cannot fly it or the cut is invalid).
    """

    def __init__(self, agent_id: int, family: CutFamily, side: Side,
                 seconds_at: Callable[[float], float], discount_factor: float,
                 settings: CutSettings, negotiation_id: int) -> None:
        self.agent_id = agent_id
        self.family = family
        self.side = side
        self._seconds_at = seconds_at
        self.discount_factor = discount_factor
        self.settings = settings
        self.negotiation_id = negotiation_id
        self.rng = np.random.default_rng([settings.seed, negotiation_id, agent_id])
        self._search = EvolutionSearch(np.zeros(1), np.ones(1), self.rng,
                                       offspring=settings.offspring,
                                       generations=settings.generations)
        self._memory: SearchMemory | None = None
        self._cache: dict[float, float] = {}
        self._area = family.region.area
        self.bids: list[tuple[float, float]] = []  # opponent's (area fraction, seconds)
        self._learnt: tuple[int, np.ndarray, np.ndarray] | None = None  # from the bids
        self.opponent: int | None = None
        self.turn = 0
        self.last_step = 0
        self.claim_u = 1.0 if side is Side.LOW else 0.0
        self._their_u: float | None = None
        self._last_exact: float | None = None  # the makespan of its own last offer
        self.outcome: Outcome | None = None
        self.agreed_u: float | None = None
        self.evaluations = 0

    # --- private valuation ------------------------------------------------------------
    def own_seconds(self, u: float) -> float:
        """Its coalition's time for its side at ``u`` (``seconds_at`` rules out the cuts
        that leave a side in parts)."""
        u = float(np.float32(min(max(u, 0.0), 1.0)))
        if u not in self._cache:
            self.evaluations += 1
            self._cache[u] = self._seconds_at(u)
        return self._cache[u]

    def _opponent_fraction(self, u: float) -> float:
        low_fraction = self.family.low_fraction(u)
        return 1.0 - low_fraction if self.side is Side.LOW else low_fraction

    def estimated_opponent_seconds(self, u: float) -> float:
        """The opponent's time for its side at ``u``, from its bids (see module doc)."""
        a = self._opponent_fraction(u)
        if self._learnt is None or self._learnt[0] != len(self.bids):
            bids = sorted((f, t) for f, t in self.bids if math.isfinite(t) and f > 0)
            fractions = np.array([f for f, _ in bids])
            # More area, more time.
            seconds = np.maximum.accumulate(np.array([t for _, t in bids])) if bids else fractions
            self._learnt = (len(self.bids), fractions, seconds)
        _, fractions, seconds = self._learnt
        if not len(fractions):
            return self._prior_seconds(a)
        if a <= fractions[0]:
            return float(seconds[0] * a / fractions[0]) if fractions[0] > 0 else 0.0
        if a >= fractions[-1]:
            if len(fractions) > 1 and fractions[-1] - fractions[-2] > 1e-6:
                slope = (seconds[-1] - seconds[-2]) / (fractions[-1] - fractions[-2])
                return float(seconds[-1] + slope * (a - fractions[-1]))
            return float(seconds[-1] * a / fractions[-1]) if fractions[-1] > 0 else 0.0
        return float(np.interp(a, fractions, seconds))

    def _prior_seconds(self, fraction: float) -> float:
        """Before any finite bid: the opponent taken to be as fast per area as this
        party is on its own side at the middle cut (it knows no better)."""
        u = 0.5
        for _ in range(8):
            own = self.own_seconds(u)
            mine = 1.0 - self._opponent_fraction(u)
            if math.isfinite(own) and mine > 0:
                return own * fraction / mine
            u = u / 2.0 if self.side is Side.LOW else 1.0 - (1.0 - u) / 2.0
        return math.inf

    # --- protocol ---------------------------------------------------------------------
    def start(self, opponent: int) -> list[Message]:
        self.opponent = opponent
        return [Start(self.negotiation_id, self.agent_id, (self.agent_id, opponent),
                      family_digest(self.family), self.settings.max_steps)]

    def handle(self, message: Message) -> list[Message]:
        if self.outcome is not None or message.sender == self.agent_id:
            return []
        if isinstance(message, Start):
            self.opponent = message.sender
            if message.task_digest != family_digest(self.family):
                self.outcome = Outcome.FAILED
                return []
            return [OkToNegotiate(self.negotiation_id, self.agent_id)]
        if isinstance(message, OkToNegotiate):
            return [self._offer(self.claim_u)]
        if isinstance(message, Accept):
            self.last_step = message.step
            self.outcome, self.agreed_u = Outcome.AGREED, float(message.params[0])
            return []
        if isinstance(message, Offer):
            self.last_step = message.step
            self._last_exact = None
            if len(message.params) >= 3 and message.params[2] != NO_BID and self.turn > 0:
                # Its time for the cut it rejected (the one this party offered last): that
                # cut's makespan is now known exactly.
                rejected = _from_wire(message.params[2])
                self.bids.append((self._opponent_fraction(self.claim_u), rejected))
                if self.turn > 1:  # a real proposal, not the first claim on everything
                    self._last_exact = max(self.own_seconds(self.claim_u), rejected)
            self._their_u = float(message.params[0])
            return self._answer(float(message.params[0]), _from_wire(message.params[1]))
        return []

    def _offer(self, u: float) -> Offer:
        self.claim_u = float(np.float32(u))
        step = self.last_step + 1
        self.last_step = step
        rejected = (_to_wire(self.own_seconds(self._their_u)) if self._their_u is not None
                    else NO_BID)
        move = Offer(self.negotiation_id, self.agent_id, step, self.turn,
                     (self.claim_u, _to_wire(self.own_seconds(self.claim_u)), rejected))
        self.turn += 1
        if step >= self.settings.max_steps:
            self.outcome = Outcome.STEP_LIMIT
        return move

    def _answer(self, u: float, their_s: float) -> list[Message]:
        self.bids.append((self._opponent_fraction(u), their_s))
        if self.turn == 0:
            # Both parties first claim everything (SPEC §2).
            return [self._offer(self.claim_u)]
        mine = self.own_seconds(u)
        offered = max(mine, their_s)
        counter = self._counter()
        expected = self._estimated_makespan(counter)
        tolerance = self.settings.tolerance / self.discount_factor ** self.turn
        # Its own expectation counts once the opponent's time is known at two cuts
        # between the extremes (one point and the first claim say little of its shape).
        informed = sum(1 for f, t in self.bids if 0.0 < f < 1.0 and math.isfinite(t)) >= 2
        known = self._last_exact if self._last_exact is not None else math.inf
        good = ((informed and offered <= (1.0 + tolerance) * min(expected, known))
                or (self._last_exact is not None and offered <= self._last_exact))
        if (math.isfinite(offered) and self._opponent_fraction(u) < 1.0 and good
                and (self.family.convex or self.family.split(u)[2])):
            # (Its valuation may interpolate between cuts: the cut it accepts is checked
            # on the polygons themselves.)
            step = self.last_step + 1
            self.last_step = step
            self.outcome, self.agreed_u = Outcome.AGREED, float(np.float32(u))
            return [Accept(self.negotiation_id, self.agent_id, step, self.turn, step - 1,
                           (self.agreed_u, _to_wire(mine)))]
        if self.last_step >= self.settings.max_steps:
            self.outcome = Outcome.STEP_LIMIT
            return []
        return [self._offer(counter)]

    def _estimated_makespan(self, u: float) -> float:
        """When both sides would be done at cut ``u``, as this party sees it."""
        return max(self.own_seconds(u), self.estimated_opponent_seconds(u))

    def _gap(self, u: float) -> float:
        """Own minus estimated opponent time at ``u`` (signed so it grows with ``u``)."""
        gap = _finite_gap(self.own_seconds(u), self.estimated_opponent_seconds(u))
        return gap if self.side is Side.LOW else -gap

    def _suggestion(self) -> float:
        """Regula falsi (Illinois) on the estimated time gap over [0, 1]."""
        g_lo, g_hi = self._gap(0.0), self._gap(1.0)
        if not (g_lo < 0 < g_hi):
            return self.claim_u
        tried = itertools.islice(illinois_steps(self._gap, g_lo, g_hi, margin=1e-4),
                                 self.settings.suggestion_steps)
        return deque(tried, maxlen=1)[0][0]  # the last point tried

    def _counter(self) -> float:
        """The counteroffer: the ES's best ``u`` for the earliest common finish."""
        def objective(claims: np.ndarray) -> np.ndarray:
            values = [-self._estimated_makespan(float(u)) for u in claims[:, 0]]
            return np.nan_to_num(np.array(values), neginf=-1e30)

        # The first generation: the regula-falsi point, the opponent's cut and a coarse
        # grid (cuts through a concave field jump where a side loses a whole arm).
        hint = np.vstack([[[self._suggestion()]], [[self._their_u or 0.0]],
                          np.linspace(0.0, 1.0, GRID_POINTS)[:, None]])
        result = self._search.maximise(objective, np.array([self.claim_u]),
                                       memory=self._memory, extra=hint)
        if result.value <= -1e30:
            # Nowhere finite near the last claims (a private zone or the endurance rules
            # most cuts out): scan the whole range for the first generation instead.
            grid = np.linspace(0.0, 1.0, 33)[:, None]
            result = self._search.maximise(objective, np.array([self.claim_u]),
                                           extra=grid)
        self._memory = result.memory
        return float(result.best[0])


@dataclass(frozen=True)
class CutResult:
    """How one bargain ended: the agreed ``u`` (None if none), steps and traffic."""

    outcome: Outcome
    u: float | None
    steps: int
    messages: int
    wire_bytes: int
    evaluations: int
    wall_time_s: float


def run_cut_bargain(starter: CutBargainer, responder: CutBargainer,
                    on_move: Callable[[Offer | Accept], None] | None = None) -> CutResult:
    """Drive the two parties (the first starts) over an in-process byte bus to the end;
    ``on_move`` sees every offer and accept as delivered."""
    began = time.perf_counter()
    queue: deque[tuple[int, bytes]] = deque(
        (starter.agent_id, encode(m)) for m in starter.start(responder.agent_id))
    parties = {starter.agent_id: starter, responder.agent_id: responder}
    messages = wire_bytes = 0
    while queue and (starter.outcome is None or responder.outcome is None):
        sender, data = queue.popleft()
        messages += 1
        wire_bytes += len(data)
        if on_move is not None:
            move = decode(data)
            if isinstance(move, Offer | Accept):
                on_move(move)
        for agent_id, party in parties.items():
            if agent_id == sender:
                continue
            for reply in party.handle(decode(data)):
                queue.append((agent_id, encode(reply)))
        if any(p.outcome in (Outcome.STEP_LIMIT, Outcome.FAILED) for p in parties.values()):
            break
    outcomes = {starter.outcome, responder.outcome}
    agreed = outcomes == {Outcome.AGREED} and starter.agreed_u == responder.agreed_u
    outcome = Outcome.AGREED if agreed else (
        Outcome.STEP_LIMIT if Outcome.STEP_LIMIT in outcomes else Outcome.FAILED)
    return CutResult(outcome, starter.agreed_u if agreed else None,
                     max(starter.last_step, responder.last_step), messages, wire_bytes,
                     starter.evaluations + responder.evaluations,
                     time.perf_counter() - began)
