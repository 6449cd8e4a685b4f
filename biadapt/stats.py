"""Success rates come with their trial counts and a 95% confidence interval."""

from __future__ import annotations

import math


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (well-behaved at 0% and 100%)."""
    if trials <= 0:
        return (0.0, 1.0)
    p = successes / trials
    denom = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def rate_summary(successes: int, trials: int) -> dict:
    lo, hi = wilson_interval(successes, trials)
    return {
        "success_rate": successes / trials if trials else 0.0,
        "successes": successes,
        "episodes": trials,
        "ci95": [lo, hi],
    }
