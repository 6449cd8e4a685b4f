"""Bi-Adapt core: the vocabulary every package shares (tasks, rotations, observations).

Depends on numpy only, so the thin client, the server, the models and the simulation
harness can all import it without pulling each other in.
"""

__version__ = "0.1.0"
