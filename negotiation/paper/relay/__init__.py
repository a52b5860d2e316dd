"""The communication relay of Table I: the task (:mod:`~negotiation.paper.relay.task`),
the obstacles its links must clear (:mod:`~negotiation.paper.relay.obstacles`), and the
agents, the negotiation and the paper's row (:mod:`~negotiation.paper.relay.negotiate`).
"""
