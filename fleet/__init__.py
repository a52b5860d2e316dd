"""The composition root: configuration, run orchestration, the on-board agent,
the Rerun recording and the ``fleet`` command line."""
