"""The paper's Heuristic baseline: hand-written rules on ground-truth part poses.

What it reads from the simulator (and nothing else: no annotated grasps, no category):
the world pose and collision geometry (convex hull vertices and triangles) of every link
of the object, the joint's world frame (origin, axis = its x) and type, and the task's
direction.  The rules, one per gripper (hand 1 on the moving part, hand 2 on the base):

- Candidate contacts are points on the part's surface (a fixed, seeded sample of its
  hulls' triangles), each with its outward normal.
- The motion wanted at a contact: prismatic, along the axis (moving part +axis for a
  joint that must grow, the base the opposite way); revolute, tangential to the arc,
  ``axis x (p - origin)``, with the same signs; the base, which rests on the ground, along
  the horizontal part of its arc, or against the moving part's pull where that vanishes.  The gripper pulls along that direction:
  along its finger axis for revolute tasks, along its up axis for prismatic ones
  (``biadapt.tasks``), so the finger axis is the tangent, or axis x approach.
- The approach runs against the surface normal, tilted down towards the ground in steps
  (the hands come from above), made perpendicular to the pull.
- A candidate is clear when, at the final grasp pose, the open fingers and the palm touch
  nothing (no object point inside their boxes), the part fills the gap between the
  fingers (something to squeeze) and the other part does not (a grip on both parts locks
  the joint), and no finger or palm corner is below the ground.
- Clear candidates come first; among them it prefers approaches from above, then a long
  lever about a hinge; the pair is the best-scored one whose hands do not overlap.
"""

from __future__ import annotations

import numpy as np

from biadapt.hand import FINGER_BASE, FINGER_HALF, FINGER_STROKE, PALM_HALF, TCP_OFFSET
from biadapt.tasks import get_task
from sim_harness.primitive import GripperAction

SAMPLES_PER_PART = 300  # surface points per part: candidates and obstacles
CANDIDATES_PER_PART = 60  # of those, tried as contacts
TILTS_DEG = (0.0, 30.0, 60.0, 90.0)  # approach tilted from -normal towards straight down
CLEARANCE = 0.004  # metres kept free between open fingers/palm and the object
GROUND_CLEARANCE = 0.003
PAIR_CHOICES = 40  # best actions per part considered when pairing the hands


def part_surface(link, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) points and outward unit normals sampled on a link's collision hulls, world frame."""
    pose = link.entity_pose.to_transformation_matrix()
    triangles, hull_of = [], []
    for k, shape in enumerate(link.get_collision_shapes()):
        local = shape.get_local_pose().to_transformation_matrix()
        vertices = np.asarray(shape.get_vertices()) * np.asarray(shape.get_scale())
        world = (pose @ local)[:3, :3] @ vertices.T + (pose @ local)[:3, 3:4]
        triangles.append(world.T[np.asarray(shape.get_triangles())])
        hull_of += [k] * len(shape.get_triangles())
    tri = np.concatenate(triangles)  # (T, 3, 3)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(cross, axis=1)
    normals = cross / np.maximum(area[:, None], 1e-12)
    # Orient normals away from their hull's centre (convex hulls: always correct).
    hull_index = np.asarray(hull_of)
    centres = np.array([tri[hull_index == k].reshape(-1, 3).mean(axis=0) for k in range(hull_index.max() + 1)])[
        hull_index
    ]
    flip = np.einsum("ij,ij->i", normals, tri.mean(axis=1) - centres) < 0
    normals[flip] *= -1
    pick = rng.choice(len(tri), size=n, p=area / area.sum())
    u, v = rng.random((2, n))
    swap = u + v > 1
    u[swap], v[swap] = 1 - u[swap], 1 - v[swap]
    t = tri[pick]
    points = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
    return points, normals[pick]


def wanted_motion(point: np.ndarray, kind: str, axis: np.ndarray, origin: np.ndarray, sign: float) -> np.ndarray:
    """Unit direction the contact must move for the joint to change by ``sign``."""
    if kind == "prismatic":
        return sign * axis
    tangent = np.cross(axis, point - origin)
    norm = np.linalg.norm(tangent)
    return sign * tangent / norm if norm > 1e-6 else np.zeros(3)


def hand_frame(approach: np.ndarray, pull: np.ndarray, kind: str) -> np.ndarray | None:
    """Gripper rotation (columns forward, finger axis, up) whose pull runs along ``pull``."""
    x = approach - np.dot(approach, pull) * pull
    if np.linalg.norm(x) < 0.3:
        return None
    x /= np.linalg.norm(x)
    if kind == "revolute":  # pull along the finger axis
        y = pull
        z = np.cross(x, y)
    else:  # pull along up
        z = pull
        y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


def grasp_is_clear(
    rotation: np.ndarray, point: np.ndarray, insertion: float, standoff: float, own: np.ndarray, other: np.ndarray
) -> bool:
    """Whether the open hand, on its way in (``standoff`` back) and at its final pose, squeezes
    ``own`` points only and hits nothing."""
    tcp = point + rotation[:, 0] * insertion

    def to_hand(q: np.ndarray) -> np.ndarray:  # gripper-frame coordinates, TCP origin
        return (q - tcp) @ rotation

    finger_x = (FINGER_BASE - TCP_OFFSET, 0.005)
    gap = FINGER_STROKE - CLEARANCE
    reach_y = FINGER_STROKE + 2 * FINGER_HALF[1] + CLEARANCE
    reach_z = FINGER_HALF[2] + CLEARANCE

    def between_fingers(u: np.ndarray, back: float = 0.0) -> np.ndarray:
        return (u[:, 0] > finger_x[0] - back) & (u[:, 0] < finger_x[1]) & (np.abs(u[:, 2]) < reach_z)

    u_own, u_other = to_hand(own), to_hand(other)
    for u in (u_own, u_other):
        swept = between_fingers(u, back=standoff)
        if np.any(swept & (np.abs(u[:, 1]) > gap) & (np.abs(u[:, 1]) < reach_y)):
            return False  # an open finger would land on the object
        palm = (
            (u[:, 0] < finger_x[0] + CLEARANCE)
            & (u[:, 0] > -TCP_OFFSET - standoff - CLEARANCE)
            & (np.abs(u[:, 1]) < PALM_HALF[1] + CLEARANCE)
            & (np.abs(u[:, 2]) < PALM_HALF[2] + CLEARANCE)
        )
        if np.any(palm):
            return False
    if np.any(between_fingers(u_other) & (np.abs(u_other[:, 1]) <= gap)):
        return False  # the grip would hold both parts
    held = between_fingers(u_own) & (np.abs(u_own[:, 1]) <= gap)
    if held.sum() < 3:
        return False
    # Corners of the finger and palm boxes stay above the ground.
    corners = []
    for x in (finger_x[0], finger_x[1]):
        for y in (-reach_y, reach_y):
            for z in (-FINGER_HALF[2], FINGER_HALF[2]):
                corners.append((x, y, z))
    for x in (-TCP_OFFSET, -TCP_OFFSET + 2 * PALM_HALF[0]):
        for y in (-PALM_HALF[1], PALM_HALF[1]):
            for z in (-PALM_HALF[2], PALM_HALF[2]):
                corners.append((x, y, z))
    world_z = tcp[2] + np.asarray(corners) @ rotation[2]
    return bool(world_z.min() > GROUND_CLEARANCE)


HAND_BOX = np.array([[-TCP_OFFSET, -PALM_HALF[1], -PALM_HALF[2]], [0.005, PALM_HALF[1], PALM_HALF[2]]])  # TCP frame
HAND_GRID = np.stack(np.meshgrid(*[np.linspace(a, b, 5) for a, b in HAND_BOX.T], indexing="ij"), axis=-1).reshape(-1, 3)


def hands_overlap(a: GripperAction, b: GripperAction, insertion: float, standoff: float) -> bool:
    """Whether the two hands' boxes (palm and fingers) intersect as they come in together."""
    for back in (standoff, standoff / 2, 0.0):
        tcp = {id(h): h.point + h.rotation[:, 0] * (insertion - back) for h in (a, b)}
        for first, second in ((a, b), (b, a)):
            points = tcp[id(second)] + HAND_GRID @ second.rotation.T
            u = (points - tcp[id(first)]) @ first.rotation
            if np.any(np.all((u > HAND_BOX[0] - CLEARANCE) & (u < HAND_BOX[1] + CLEARANCE), axis=1)):
                return True
    return False


def part_actions(env, rng: np.random.Generator) -> list[list[tuple[float, np.ndarray, GripperAction]]]:
    """Scored, feasible actions for the moving part and the base, best first."""
    spec = get_task(env.task)
    sim = env.sim
    frame = sim.joint.get_global_pose().to_transformation_matrix()
    axis, origin = frame[:3, 0], frame[:3, 3]
    insertion, standoff = env.config.primitive.insertion, env.config.primitive.standoff
    surfaces = {
        role: part_surface(link, SAMPLES_PER_PART, rng)
        for role, link in (("moving", sim.moving_link), ("base", sim.base_link))
    }
    lever_scale = max(np.linalg.norm(np.cross(axis, p - origin), axis=1).max() for p, _ in surfaces.values())
    out = []
    reference = None  # the moving part's best pull, flattened: the base's fallback
    for role, sign in (("moving", 1.0), ("base", -1.0)):
        own = surfaces[role][0]
        other = surfaces["base" if role == "moving" else "moving"][0]
        points, normals = surfaces[role]
        scored = []
        for i in rng.choice(len(points), size=CANDIDATES_PER_PART, replace=False):
            point, normal = points[i], normals[i]
            pull = wanted_motion(point, spec.joint_type, axis, origin, sign * spec.direction)
            if role == "base" and spec.joint_type == "revolute":
                pull = base_pull(pull, reference)
            if not np.any(pull):
                continue
            for tilt in np.radians(TILTS_DEG):
                approach = -normal * np.cos(tilt) + np.array([0.0, 0.0, -1.0]) * np.sin(tilt)
                rotation = hand_frame(approach, pull, spec.joint_type)
                if rotation is None:
                    continue
                lever = (
                    np.linalg.norm(np.cross(axis, point - origin)) / lever_scale
                    if spec.joint_type == "revolute"
                    else 0.0
                )
                # Clear grasps first; without any, the best unclear one (the trial will show why it fails).
                score = (
                    10.0 * grasp_is_clear(rotation, point, insertion, standoff, own, other)
                    - rotation[2, 0]
                    + 0.5 * lever
                )
                # The contact is the action's point: the primitive puts the fingertip centre ``insertion`` past it.
                scored.append((score, point, GripperAction(point=point, rotation=rotation)))
        scored.sort(key=lambda item: -item[0])
        out.append(scored)
        if scored:
            reference = -flat(pull_of(scored[0][2], spec.joint_type))
    return out


def flat(v: np.ndarray) -> np.ndarray:
    return np.array([v[0], v[1], 0.0])


def pull_of(action: GripperAction, kind: str) -> np.ndarray:
    return action.rotation[:, 1] if kind == "revolute" else action.rotation[:, 2]


def base_pull(tangent: np.ndarray, reference: np.ndarray | None) -> np.ndarray:
    """A base resting on the ground cannot turn about a horizontal hinge (the ground holds
    it), so its hand pulls along the horizontal part of its arc; where that part vanishes
    (a point level with the hinge), it pulls against the moving part's pull, flattened."""
    horizontal = flat(tangent)
    if np.linalg.norm(horizontal) > 0.3:
        return horizontal / np.linalg.norm(horizontal)
    if reference is None or np.linalg.norm(reference) < 1e-6:
        return np.zeros(3)
    return reference / np.linalg.norm(reference)


def heuristic_actions(env, seed: int = 0) -> tuple[GripperAction, GripperAction]:
    """The two actions for ``env``'s current reset (deterministic for a state and seed)."""
    moving, base = part_actions(env, np.random.default_rng(seed))
    insertion, standoff = env.config.primitive.insertion, env.config.primitive.standoff
    if not moving or not base:
        raise ValueError(f"{env.asset.instance_id}: no rule fits the {'moving part' if not moving else 'base'}")
    pairs = [(s1 + s2, a1, a2) for s1, _, a1 in moving[:PAIR_CHOICES] for s2, _, a2 in base[:PAIR_CHOICES]]
    pairs.sort(key=lambda item: -item[0])
    for _, first, second in pairs:
        if not hands_overlap(first, second, insertion, standoff):
            return first, second
    return pairs[0][1], pairs[0][2]


class HeuristicPolicy:
    """The policy interface of ``sim_harness.evaluate``: it reads the simulator's ground truth
    (part poses and geometry, the joint), never the assets' annotated grasps."""

    def act(self, env, observation, episode) -> tuple[GripperAction, GripperAction]:
        return heuristic_actions(env)
