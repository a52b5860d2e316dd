"""The task abstraction (SPEC §1): what is divided, and how each agent values a part.

A *task* ``T`` is the public object the agents divide (an area, the gap between two relay
stations, a torque). A *claim* is one parameter vector ``x ∈ R^k`` describing one subtask
``T(x)``; the protocol only ever moves claims around (they are the sole content of offers),
so everything it needs is asked of the task through the vectorised methods below. All of
them take claims as a float array of shape ``(n, k)`` (``n`` candidate claims, ``k =
task.param_count``) and answer one value per claim, so the offer search can score its λ
candidates in one call.

How a concrete task kind plugs in (nothing in ``agent.py`` / ``runner.py`` changes):

1. Subclass :class:`Task`. Implement ``kind``, ``param_count``, ``param_bounds``,
   ``whole_claim``, ``dim_total``, ``dims``, ``overlaps``, ``public_description``; override
   ``rewards`` (``g``), ``overlap_rewards`` (``g(T_i ∩ T_j)``), ``outside`` (``dim(S \\ T)``),
   ``covered_by`` (``dim(S ∩ ∪ others)``), ``start_distances_m``, ``uncovered`` and
   ``subtask`` where the defaults (documented on each method) do not fit. Optional hooks
   that make the search converge in fewer generations: ``limit_dim`` (project a claim onto
   ``dim ≤ max``) and ``suggestions`` (good first-generation candidates given the others'
   claims). ``canonical`` must map any real vector into a valid claim (clip, sort...).
2. Private per-agent knowledge goes into a :class:`negotiation.valuation.Valuation`
   (agent ``i``'s ``g_i``): its position, its :class:`Constraint` objects (forbidden zones, a maximum force, a
   flight capacity), its weights. Subclass it when the kind needs another
   formula (the relay *rewards* overlap between neighbours instead of penalising it):
   override ``values`` and, if "my share" is not ``dim(S) − dim(S ∩ ∪ others)``,
   ``exclusive_shares``. Never put private data in the task or in a claim: claims cross
   the wire, the task is shared.
3. Build one :class:`negotiation.agent.NegotiationAgent` per participant with the shared
   task and its own valuation, and drive them with :func:`negotiation.runner.run_negotiation`
   (or feed them decoded messages one per process). The result carries every agent's
   agreed claim.

The protocol's notion of size is ``share = dim(T(x)) / dim_total``: targets, the Rubinstein
shares and the ``δ``-shrinking of counteroffers are all in these units. A task kind whose
"everything" is not ``dim_total`` (relay: the path may be longer than the station distance)
still reports shares in these units; values above 1 are allowed.

The paper's experiments. ``tools/paper_table.py`` reproduces Table I with one
``seed -> dict`` function per row (:mod:`negotiation.paper`: the area rows in
:mod:`negotiation.paper.experiments`, the "Comm relay" row
:func:`negotiation.paper.relay.negotiate.paper_experiment`), called once per seed (10
seeds) and averaged. The dict holds ``steps`` (int, messages until agreement),
``time_s`` (float, wall time of the negotiation), ``dim_T`` (float, ``dim(T)`` in the
paper's units), ``G`` (float, global coverage at agreement, before any repair) and
``G_repaired`` (float, after the exact repair, or equal to ``G`` when the kind has none).

A minimal task, claims being sub-intervals ``[lo, hi]`` of ``[0, 1]``:

    >>> import numpy as np
    >>> class Segment(Task):
    ...     kind = "segment"
    ...     param_count = 2
    ...     def param_bounds(self):
    ...         return np.zeros(2), np.ones(2)
    ...     def canonical(self, claims):
    ...         c = np.clip(np.asarray(claims, dtype=float).reshape(-1, 2), 0.0, 1.0)
    ...         return np.sort(c, axis=1)
    ...     def whole_claim(self):
    ...         return np.array([0.0, 1.0])
    ...     @property
    ...     def dim_total(self):
    ...         return 1.0
    ...     def dims(self, claims):
    ...         c = self.canonical(claims)
    ...         return c[:, 1] - c[:, 0]
    ...     def overlaps(self, claims, others):
    ...         c, o = self.canonical(claims), self.canonical(others)
    ...         lo = np.maximum(c[:, None, 0], o[None, :, 0])
    ...         hi = np.minimum(c[:, None, 1], o[None, :, 1])
    ...         return np.clip(hi - lo, 0.0, None)
    ...     def public_description(self):
    ...         return b"unit segment"
    >>> task = Segment()
    >>> round(task.global_coverage(np.array([[0.0, 0.6], [0.5, 1.0]])), 9)  # 0.6 + 0.5 - 0.1
    1.0
    >>> from negotiation.valuation import Valuation
    >>> Valuation(task).values(np.array([[0.0, 0.4]]), np.array([[0.5, 1.0]])).round(3)
    array([0.8])
"""

from __future__ import annotations

import hashlib
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Protocol, Self, runtime_checkable

import numpy as np

from negotiation.claims import FloatArray, as_claims


@runtime_checkable
class Subtask(Protocol):
    """One concrete subtask ``T(x)`` with the set operations of SPEC §1.

    ``∩``, ``∪`` and ``\\`` are defined per kind (an interval set, a geometry, a torque);
    ``dim`` is its size in the task's units. The protocol never needs these (it works on
    the vectorised numbers of :class:`Task`); they exist so that callers can inspect and
    combine agreed parts exactly.
    """

    @property
    def dim(self) -> float: ...

    # Self: a kind combines only with its own kind (an interval set with an interval set).
    def intersection(self, other: Self) -> Self: ...

    def union(self, other: Self) -> Self: ...

    def difference(self, other: Self) -> Self: ...


class Task(ABC):
    """The public, shared object being divided. Subclass per task kind (see module doc).

    Every array-valued method is vectorised over candidate claims: ``claims`` has shape
    ``(n, k)``, ``others`` shape ``(m, k)`` (the other agents' current claims, possibly
    ``m = 0``). The measure methods (``dims``, ``overlaps``, ``rewards``,
    ``overlap_rewards``, ``outside``, ``covered_by``, ``start_distances_m``, and
    constraints' ``violations``) may assume their claims are canonical: the protocol and
    :class:`Valuation` pass everything through :meth:`canonical` once, because these
    run on every candidate of every search generation. Implementations must keep no
    state that changes an answer (agents share one task object in-process; pure caches
    are fine).
    """

    #: Short identifier of the kind, e.g. ``"area"``; also enters :meth:`digest`.
    kind: str = "task"
    #: ``k``: number of real parameters in one claim.
    param_count: int = 0

    # --- parameter space -------------------------------------------------------------
    @abstractmethod
    def param_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bound of each claim parameter (shape ``(k,)`` each).

        The offer search samples inside these bounds and scales its mutation steps to
        them; claims outside are mapped back by :meth:`canonical`.
        """

    def initial_step(self) -> FloatArray:
        """Initial mutation step per parameter for the search; default 10 % of the range."""
        lower, upper = self.param_bounds()
        return 0.1 * (np.asarray(upper, dtype=float) - np.asarray(lower, dtype=float))

    def canonical(self, claims: FloatArray) -> FloatArray:
        """Map arbitrary real vectors to valid claims (default: clip to the bounds).

        Must be idempotent. The search applies it to every candidate before scoring.
        """
        lower, upper = self.param_bounds()
        return np.clip(as_claims(claims, self.param_count), lower, upper)

    @abstractmethod
    def whole_claim(self) -> FloatArray:
        """The claim on everything (shape ``(k,)``): where every agent's first search starts."""

    # --- sizes and set measures --------------------------------------------------------
    @property
    @abstractmethod
    def dim_total(self) -> float:
        """``dim(T)``, the size of the whole task (> 0); shares are ``dim / dim_total``."""

    @abstractmethod
    def dims(self, claims: FloatArray) -> FloatArray:
        """``dim(T(x))`` per claim, shape ``(n,)``."""

    @abstractmethod
    def overlaps(self, claims: FloatArray, others: FloatArray) -> FloatArray:
        """``dim(T(x_a) ∩ T(y_b))`` for every pair, shape ``(n, m)``."""

    def rewards(self, claims: FloatArray) -> FloatArray:
        """``g(T(x))`` = ``f(x)`` per claim; default: the size ``dims``."""
        return self.dims(claims)

    def overlap_rewards(self, claims: FloatArray, others: FloatArray) -> FloatArray:
        """``g(T(x_a) ∩ T(y_b))`` per pair, shape ``(n, m)``; default: ``overlaps``."""
        return self.overlaps(claims, others)

    def outside(self, claims: FloatArray) -> FloatArray:
        """``dim(T(x) \\ T)`` per claim; default 0 (claims lie inside ``T`` by construction)."""
        return np.zeros(as_claims(claims, self.param_count).shape[0])

    def covered_by(self, claims: FloatArray, others: FloatArray) -> FloatArray:
        """``dim(T(x) ∩ ∪_b T(y_b))`` per claim, shape ``(n,)``.

        Default: the sum of pairwise overlaps, exact when the others do not overlap each
        other and an over-estimate otherwise; override when the union is cheap to form.
        """
        claims = as_claims(claims, self.param_count)
        if len(others) == 0:
            return np.zeros(claims.shape[0])
        return np.minimum(self.overlaps(claims, others).sum(axis=1), self.dims(claims))

    def start_distances_m(self, claims: FloatArray, position_m: Sequence[float]) -> FloatArray:
        """``dist(pos_i, site(T(x)))`` in metres per claim; default 0 (no travel cost)."""
        return np.zeros(as_claims(claims, self.param_count).shape[0])

    @property
    def distance_scale_m(self) -> float:
        """Distance that costs as much as the whole task's size in ``g_i`` (default 1 m)."""
        return 1.0

    def uncovered(self, claims: FloatArray) -> float:
        """``dim(T \\ ∪ T(x_r))`` for a full set of claims; NaN when the kind cannot say."""
        return float("nan")

    # --- optional search hooks --------------------------------------------------------
    def limit_dim(self, claims: FloatArray, max_dim: float) -> FloatArray | None:
        """Project claims onto ``dim ≤ max_dim``, or ``None`` if the kind cannot.

        When ``None``, the search penalises the excess instead, which converges slower.
        Counteroffers are searched under this limit (``δ`` times the previous target).
        """
        return None

    def suggestions(
        self,
        others: FloatArray,
        max_dim: float | None,
        position_m: Sequence[float] | None,
    ) -> FloatArray:
        """Extra first-generation candidates, shape ``(h, k)``; default none (``h = 0``).

        Public information only (the others' claims, the limit, one's own position).
        """
        return np.empty((0, self.param_count))

    def place_within(
        self,
        region: FloatArray,
        max_dim: float,
        others: FloatArray,
        position_m: Sequence[float] | None,
    ) -> FloatArray | None:
        """A claim of ``dim ≤ max_dim`` inside the free ``region`` (one claim, ``(k,)``),
        placed so that what it leaves of the region stays usable by the neighbours;
        ``None`` (the default) lets the agent search a placement instead.

        Used by an agent that accepts before the end of a round: it keeps only its
        target's size, and the rest of the free region must not become a dead end.
        """
        return None

    # --- whole-subdivision measures ---------------------------------------------------
    def global_coverage(self, claims: FloatArray) -> float:
        """SPEC's ``G = Σ_r f(x_r) − ½ Σ_i Σ_{j≠i} g(T(x_i) ∩ T(x_j))`` for ``R`` claims."""
        claims = as_claims(claims, self.param_count)
        pair = self.overlap_rewards(claims, claims)
        off_diagonal = pair.sum() - np.trace(pair)
        return float(self.rewards(claims).sum() - 0.5 * off_diagonal)

    def total_overlap(self, claims: FloatArray) -> float:
        """``Σ_{i<j} dim(T(x_i) ∩ T(x_j))`` for ``R`` claims."""
        claims = as_claims(claims, self.param_count)
        pair = self.overlaps(claims, claims)
        return float(0.5 * (pair.sum() - np.trace(pair)))

    def subtask(self, claim: FloatArray) -> Subtask:
        """The concrete subtask ``T(x)`` of one claim (with ``∩ ∪ \\``); optional."""
        raise NotImplementedError(f"task kind {self.kind!r} has no concrete subtask type")

    # --- identity ---------------------------------------------------------------------
    @abstractmethod
    def public_description(self) -> bytes:
        """Canonical bytes describing the public task (what every participant must share)."""

    def digest(self) -> bytes:
        """8-byte fingerprint sent in ``Start`` so that agents check they divide the same T."""
        return hashlib.blake2b(
            self.kind.encode() + b"\0" + self.public_description(), digest_size=8
        ).digest()


__all__ = ["FloatArray", "Subtask", "Task", "as_claims"]
