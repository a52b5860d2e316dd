"""The negotiation engine: simultaneous task subdivision and allocation.

Rubinstein alternating offers with an evolution-strategy offer search, N-party
rounds, and a task abstraction that concrete tasks (area, relay, box pushing) plug
into. Knows nothing of MAVLink, Rerun or geodesy (see ``../shared/SPEC.md``).
"""
