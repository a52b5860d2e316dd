"""The division: recursive straight cuts, each a bilateral bargain between two coalitions.

Where to start: :func:`negotiation.division.recursive.divide_area` (the negotiated
division) and :func:`negotiation.division.recursive.oracle_divide` (the centralised
optimiser over the same partition family and time model); ``docs/division.md`` argues
the choice of the family.
"""
