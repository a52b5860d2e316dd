"""The paper's experiments (Rossi, Aldama and Barrientos 2009; SPEC §4), apart from the
product: nothing in the fleet uses them, the tests and ``tools/paper_table.py`` /
``tools/paper_fig6.py`` do.

* :mod:`negotiation.paper.experiments` — Table I's area rows (no-fly zone, area survey
  with 3 and 4 agents) and Fig. 6, over the product's area negotiation;
* :mod:`negotiation.paper.relay` — Table I's "Comm relay" row: a communication relay
  chain between two stations, its own task kind;
* :mod:`negotiation.paper.box_pushing` — Fig. 8-9: two robots push a box, a torque
  renegotiated every period, its own task kind.
"""
