"""Random interactions for offline data, sampled as DualAfford samples them.

A contact point is a random point of the observed cloud; the approach direction is the
negative surface normal tilted by |N(0, 25 deg)| in a random azimuth; the roll about the
approach axis is uniform.  With probability ``part_bias`` the first contact is drawn from
the moving part and the second from the base (by the cloud's ground-truth part labels),
which raises the share of successes without fixing where on the part the hands go.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biadapt.observation import BASE_PART, MOVING_PART, Observation
from biadapt.rotations import gripper_rotation
from sim_harness.primitive import GripperAction


@dataclass(frozen=True)
class SamplingConfig:
    tilt_std_deg: float = 25.0
    part_bias: float = 0.7


def sample_direction_around(normal: np.ndarray, rng: np.random.Generator, tilt_std_deg: float) -> np.ndarray:
    """A unit vector at |N(0, tilt_std)| from ``-normal``, uniform in azimuth."""
    forward = -np.asarray(normal, dtype=np.float64)
    forward /= np.linalg.norm(forward)
    helper = np.array([1.0, 0.0, 0.0]) if abs(forward[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(forward, helper)
    u /= np.linalg.norm(u)
    v = np.cross(forward, u)
    tilt = np.deg2rad(abs(rng.normal(0.0, tilt_std_deg)))
    azimuth = rng.uniform(0, 2 * np.pi)
    return np.cos(tilt) * forward + np.sin(tilt) * (np.cos(azimuth) * u + np.sin(azimuth) * v)


def sample_gripper_action(observation: Observation, index: int, rng: np.random.Generator, config: SamplingConfig) -> GripperAction:
    point = observation.points[index].astype(np.float64)
    forward = sample_direction_around(observation.point_normals[index], rng, config.tilt_std_deg)
    roll = rng.uniform(0, 2 * np.pi)
    helper = np.array([0.0, 0.0, 1.0]) if abs(forward[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    left = np.cross(helper, forward)
    left /= np.linalg.norm(left)
    up = np.cross(forward, left)
    left = np.cos(roll) * left + np.sin(roll) * up
    return GripperAction(point=point, rotation=gripper_rotation(forward, left))


def sample_contact_indices(observation: Observation, rng: np.random.Generator, config: SamplingConfig) -> tuple[int, int]:
    parts = observation.point_parts
    moving, base = np.flatnonzero(parts == MOVING_PART), np.flatnonzero(parts == BASE_PART)
    if rng.random() < config.part_bias and len(moving) and len(base):
        return int(rng.choice(moving)), int(rng.choice(base))
    first, second = rng.choice(len(parts), size=2, replace=False)
    return int(first), int(second)


def sample_action_pair(observation: Observation, rng: np.random.Generator, config: SamplingConfig = SamplingConfig()):
    """Returns ((action1, action2), (index1, index2))."""
    i1, i2 = sample_contact_indices(observation, rng, config)
    return (sample_gripper_action(observation, i1, rng, config), sample_gripper_action(observation, i2, rng, config)), (i1, i2)
