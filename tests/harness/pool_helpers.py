"""Worker functions for test_pool.py: module-level, so spawned workers can import them."""

import os
import time


def no_state():
    return None


def slow_pid(state, item):
    """Items 0-5 take 0.2 s, later ones a minute: a worker interrupted on one would outlive
    the test unless it is stopped."""
    time.sleep(0.2 if item < 6 else 60)
    return item, os.getpid()
