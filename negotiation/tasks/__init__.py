"""The product's task kinds: the area survey (with private no-fly zones, flight
capacity) and the one-dimensional segment, the textbook game and the reference for a
new kind. Each plugs into :mod:`negotiation.task` without touching the protocol; the
paper's relay and box pushing kinds are in :mod:`negotiation.paper`.
"""
