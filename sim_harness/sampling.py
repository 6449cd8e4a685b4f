"""Interactions for offline data: DualAfford's random sampling, mixed with guided samples.

Random (DualAfford): a contact point is a random point of the observed cloud; the approach
direction is the negative surface normal tilted by |N(0, 25 deg)| in a random azimuth; the
roll about the approach axis is uniform.  With probability ``part_bias`` the first contact is
drawn from the moving part and the second from the base (ground-truth part labels).

Guided (with probability ``guided_fraction``): two random bimanual poses rarely succeed
together (about 1% here), and DualAfford needed millions of trials for its positives.  So
part of the data perturbs the heuristic's ground-truth grasps on the training objects: each
contact is a random observed point of the same part within ``guided_radius`` of the
heuristic's point, the approach is tilted by |N(0, ``guided_tilt_deg``)| and the roll
turned by N(0, ``guided_roll_deg``).  This yields successes and near-miss failures around
them, which is what the critics need; the policies never see ground truth.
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
    guided_fraction: float = 0.5
    guided_radius: float = 0.04
    guided_tilt_deg: float = 15.0
    guided_roll_deg: float = 25.0


def sample_direction_around(normal: np.ndarray, rng: np.random.Generator, tilt_std_deg: float) -> np.ndarray:
    """A unit vector at |N(0, tilt_std)| from ``-normal``, uniform in azimuth."""
    return tilt_direction(-np.asarray(normal, dtype=np.float64), rng, tilt_std_deg)


def tilt_direction(direction: np.ndarray, rng: np.random.Generator, tilt_std_deg: float) -> np.ndarray:
    """A unit vector at |N(0, tilt_std)| from ``direction``, uniform in azimuth."""
    forward = np.asarray(direction, dtype=np.float64)
    forward = forward / np.linalg.norm(forward)
    helper = np.array([1.0, 0.0, 0.0]) if abs(forward[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(forward, helper)
    u /= np.linalg.norm(u)
    v = np.cross(forward, u)
    tilt = np.deg2rad(abs(rng.normal(0.0, tilt_std_deg)))
    azimuth = rng.uniform(0, 2 * np.pi)
    return np.cos(tilt) * forward + np.sin(tilt) * (np.cos(azimuth) * u + np.sin(azimuth) * v)


def _point_parts(observation: Observation) -> np.ndarray:
    """The per-point part labels collection samples by (ground truth, absent from a robot view)."""
    if observation.point_parts is None:
        raise ValueError("sampling needs the observation's point_parts (ground truth), not a robot view")
    return observation.point_parts


def sample_gripper_action(
    observation: Observation, index: int, rng: np.random.Generator, config: SamplingConfig
) -> GripperAction:
    if observation.point_normals is None:
        raise ValueError("sampling needs the observation's point_normals")
    point = observation.points[index].astype(np.float64)
    forward = sample_direction_around(observation.point_normals[index], rng, config.tilt_std_deg)
    roll = rng.uniform(0, 2 * np.pi)
    helper = np.array([0.0, 0.0, 1.0]) if abs(forward[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    left = np.cross(helper, forward)
    left /= np.linalg.norm(left)
    up = np.cross(forward, left)
    left = np.cos(roll) * left + np.sin(roll) * up
    return GripperAction(point=point, rotation=gripper_rotation(forward, left))


def sample_contact_indices(
    observation: Observation, rng: np.random.Generator, config: SamplingConfig
) -> tuple[int, int]:
    parts = _point_parts(observation)
    moving, base = np.flatnonzero(parts == MOVING_PART), np.flatnonzero(parts == BASE_PART)
    if rng.random() < config.part_bias and len(moving) and len(base):
        return int(rng.choice(moving)), int(rng.choice(base))
    first, second = rng.choice(len(parts), size=2, replace=False)
    return int(first), int(second)


def sample_action_pair(observation: Observation, rng: np.random.Generator, config: SamplingConfig = SamplingConfig()):
    """A DualAfford-style random pair: ((action1, action2), (index1, index2))."""
    i1, i2 = sample_contact_indices(observation, rng, config)
    return (sample_gripper_action(observation, i1, rng, config), sample_gripper_action(observation, i2, rng, config)), (
        i1,
        i2,
    )


def perturb_action(
    observation: Observation, action: GripperAction, part: int, rng: np.random.Generator, config: SamplingConfig
):
    """A guided sample around ``action``: a nearby observed point of ``part``, a jittered pose."""
    candidates = np.flatnonzero(_point_parts(observation) == part)
    distance = np.linalg.norm(observation.points[candidates] - action.point, axis=1)
    near = candidates[distance <= max(config.guided_radius, float(distance.min()))]
    index = int(rng.choice(near))
    rotation = np.asarray(action.rotation, dtype=np.float64)
    forward = tilt_direction(rotation[:, 0], rng, config.guided_tilt_deg)
    roll = np.deg2rad(rng.normal(0.0, config.guided_roll_deg))
    left = np.cos(roll) * rotation[:, 1] + np.sin(roll) * rotation[:, 2]
    return GripperAction(
        point=observation.points[index].astype(np.float64), rotation=gripper_rotation(forward, left)
    ), index


def sample_interaction(
    env, observation: Observation, rng: np.random.Generator, config: SamplingConfig = SamplingConfig()
):
    """The collector's mixture: guided with probability ``guided_fraction`` (when the camera
    sees both parts), else random.  Returns ((action1, action2), (index1, index2), "guided" | "random")."""
    both_parts_seen = np.isin([MOVING_PART, BASE_PART], _point_parts(observation)).all()
    if rng.random() < config.guided_fraction and both_parts_seen:
        from sim_harness.oracle import oracle_actions

        first, second = oracle_actions(env)
        (a1, i1), (a2, i2) = (
            perturb_action(observation, first, MOVING_PART, rng, config),
            perturb_action(observation, second, BASE_PART, rng, config),
        )
        return (a1, a2), (i1, i2), "guided"
    pair, indices = sample_action_pair(observation, rng, config)
    return pair, indices, "random"
