"""The negotiation engine: simultaneous task subdivision and allocation.

Rubinstein alternating offers with an evolution-strategy offer search, N-party
rounds, and a task abstraction that concrete tasks (area, relay, box pushing) plug
into. Knows nothing of MAVLink, Rerun or geodesy (see ``../shared/SPEC.md``).

Where to start:

* :func:`negotiation.area_negotiation.negotiate_area` — split a survey area among vehicles
  (:class:`~negotiation.area_negotiation.AreaAgentSpec` in,
  :class:`~negotiation.area_negotiation.AreaAgreement` out: claims, exact sub-areas, shares);
* :class:`negotiation.agent.NegotiationAgent` — one participant as a message-driven
  state machine (``handle(message, now_s) -> [messages]``, ``poll(now_s)``), with
  :mod:`negotiation.messages` (value types, ``encode``/``decode``) for on-board use;
* :mod:`negotiation.task` — how a new task kind plugs in;
* :mod:`negotiation.equilibrium` — the predicted (Rubinstein / N-party) shares;
* :mod:`negotiation.events` — the event stream every run reports through.
"""
