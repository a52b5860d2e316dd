"""Box pushing (Fig. 8-9): the box and its torque planner
(:mod:`~negotiation.paper.box_pushing.dynamics`), the torque task and each robot's
valuation (:mod:`~negotiation.paper.box_pushing.task`), and the periodic renegotiation
(:mod:`~negotiation.paper.box_pushing.simulate`).
"""
