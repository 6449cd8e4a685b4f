"""``biadapt check solvable``: can the oracle's grasps be carried out at all, by geometry alone?

For each seeded start state (the episodes of ``biadapt eval``: same seeds, same indices, so a
verdict joins an episode record by ``index``/``seed``), the object is reset and settled as
for an evaluation, and the oracle's two grasps (``sim_harness.oracle``) are planned as the
primitive plans them (``sim_harness.primitive.flange_waypoints``). The hands' collision
boxes, read from the hands the harness builds (palm and two fingers, ``sim_harness.gripper``),
are then swept through the primitive's phases against the object's collision shapes at that
state, and a hand is *blocked* where the primitive's own contact guard would end the trial
or where the grasp cannot do its job:

    approach-early  the first ``early_contact_steps`` of the approach (54 of 80): any hand
                    shape within TOUCH_DISTANCE of the object (the guard's early_contact)
    approach-late   the rest of the approach: the palm touching the object (palm_collision),
                    a finger inside it by more than ``penetration_tolerance`` (penetration)
    close           each finger closing from open: the first link it meets must be the hand's
                    own part (hand 1 the moving part, hand 2 the base); meeting the other part,
                    or neither finger meeting its part, blocks
    pull            the moving part carried along its joint by the task's required change
                    (the success threshold), hand 1 held to it, hand 2 to the base: a palm
                    touching the other part, a finger inside it by more than the tolerance,
                    or the joint limit before the required change, blocks
    hands           (every phase) the two hands touching each other (hands_collide)

Before the sweeps, the object is left alone from its settled start, hands parked, for a whole
trial's steps (``rest_motion``): a start state is *at rest* when it moves less than a tenth of
what the success criteria allow (0.05 m shift, 30 deg tilt) and its joint less than a tenth of
the change a success needs. That is physics, not geometry, so it is reported beside the
verdict (``at_rest``) and does not make a state unclear: a lid that creeps under gravity, or a
suitcase standing on its narrow side that tips over once its lid is open, is a start the
trial's own outcome partly measures.

The pull is swept in the joint's motion, not along the straight line the drive targets: a
hand that holds its part moves with it, so what it can hit is the other part, and the motion
a success needs is the joint's. Geometry is exact where it matters: collision and signed
distance by FCL (python-fcl; GJK/EPA on the boxes and convex pieces), since PhysX's scene
queries are not exposed by SAPIEN 3 (only ray casts). Every sampled motion is a translation
along one of the moving box's own axes (approach: x, closing: y) in steps shorter than the
box's extent along it, so the union of the sampled boxes *is* the swept volume; the joint
sweep moves no hand point more than ``SWEEP_STEP`` (1 mm, against a 12 mm finger) per sample.
No policy is run and no outcome is read: a verdict depends on the seed and the geometry only.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sim_harness.evaluate import Episode, plan_episodes
from sim_harness.pool import Backend, worker_pool

CHECK_SPLITS = ("train-test", "novel-seen", "novel-unseen")
PHASES = ("approach-early", "approach-late", "close", "pull")
SWEEP_STEP = 0.001  # metres: the most any hand point moves between two samples of a close or pull sweep
HANDS = (1, 2)  # hand 1 grasps the moving part, hand 2 the base (sim_harness.oracle)
REST_FRACTION = 0.1  # at rest: moving by itself less than this share of each success limit


@dataclass(frozen=True)
class Blocker:
    hand: str  # "1", "2", or "1+2" for the hands touching each other
    phase: str  # one of PHASES
    hand_link: str  # palm | finger_left | finger_right | fingers (closing on nothing) | joint (its limit comes first)
    link: str | None  # the object link (or "hand1"/"hand2") in the way; None: the fingers close on nothing
    step: int  # sample index within the phase where it starts (approach: 240 Hz steps from its start)
    depth: float  # metres of overlap (0 for a touch within TOUCH_DISTANCE, or no shape)


# -- shapes ----------------------------------------------------------------------------------
@dataclass
class _Shape:
    name: str  # the link it belongs to
    geometry: object  # fcl geometry
    local: np.ndarray  # (4, 4) shape pose in its frame (world for the object at the start state)
    corners: np.ndarray  # (k, 3) points whose hull is the shape, in ``local``'s frame, for AABBs


def _fcl():
    import fcl

    return fcl


def _convex(vertices: np.ndarray, triangles: np.ndarray):
    faces = np.hstack([np.full((len(triangles), 1), 3), triangles]).ravel().astype(np.int64)
    return _fcl().Convex(vertices.astype(np.float64), len(triangles), faces)


def _box_corners(half: np.ndarray) -> np.ndarray:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    return signs * half


def _shape_geometry(shape):
    """An FCL geometry and its hull points for a SAPIEN collision shape (in the shape's frame)."""
    import sapien

    fcl = _fcl()
    if isinstance(shape, sapien.physx.PhysxCollisionShapeBox):
        half = np.asarray(shape.half_size, dtype=float)
        return fcl.Box(*(2 * half)), _box_corners(half)
    if isinstance(shape, sapien.physx.PhysxCollisionShapeConvexMesh):
        vertices = np.asarray(shape.get_vertices(), dtype=float) * np.asarray(shape.get_scale(), dtype=float)
        return _convex(vertices, np.asarray(shape.get_triangles())), vertices
    if isinstance(shape, sapien.physx.PhysxCollisionShapeSphere):
        r = float(shape.radius)
        return fcl.Sphere(r), _box_corners(np.full(3, r))
    raise ValueError(f"check solvable does not handle {type(shape).__name__} collision shapes")


def object_shapes(sim) -> list[_Shape]:
    """The object's collision shapes at their current world poses."""
    return _link_shapes(sim.object_links, lambda link: link.name)


def _link_shapes(links, name_of: Callable) -> list[_Shape]:
    out = []
    for link in links:
        pose = link.entity_pose.to_transformation_matrix()
        for shape in link.get_collision_shapes():
            geometry, corners = _shape_geometry(shape)
            out.append(
                _Shape(name_of(link), geometry, pose @ shape.get_local_pose().to_transformation_matrix(), corners)
            )
    return out


def hand_shapes(hand, openings: tuple[float, float]) -> list[_Shape]:
    """The hand's collision boxes in its palm (flange) frame with the fingers at ``openings``
    (left, right), read from the hand as built; moves the hand (park it afterwards)."""
    import sapien

    hand.articulation.set_root_pose(sapien.Pose())
    hand.articulation.set_qpos(np.asarray(openings, dtype=np.float32))
    return _link_shapes(hand.links, lambda link: link.name.removeprefix(f"{hand.name}_"))


def _world_aabb(shape: _Shape, pose: np.ndarray) -> np.ndarray:
    points = shape.corners @ (pose[:3, :3] @ shape.local[:3, :3]).T + pose[:3, :3] @ shape.local[:3, 3] + pose[:3, 3]
    return np.stack([points.min(0), points.max(0)])


class _Sweeper:
    """Collision and signed distance between hand boxes at given palm poses and fixed shapes."""

    def __init__(self, touch: float):
        self.touch = touch
        self.fcl = _fcl()

    def _object(self, shape: _Shape, pose: np.ndarray):
        world = pose @ shape.local
        return self.fcl.CollisionObject(shape.geometry, self.fcl.Transform(world[:3, :3], world[:3, 3]))

    def first_hits(
        self,
        hand: list[_Shape],
        poses: list[np.ndarray],
        others: list[_Shape],
        other_poses: list[np.ndarray] | None = None,
        depth: bool = False,
    ) -> dict[tuple[str, str], tuple[int, float]]:
        """For each (hand link, other link) that comes within ``touch``: the first sample index
        and, with ``depth``, the deepest overlap (metres) over the sweep. ``others`` stay put
        unless ``other_poses`` gives their carrier's pose per sample."""
        hits: dict[tuple[str, str], tuple[int, float]] = {}
        fixed_boxes = [_world_aabb(o, np.eye(4)) for o in others] if other_poses is None else None
        fixed_objects = [self._object(o, np.eye(4)) for o in others] if other_poses is None else None
        for k, pose in enumerate(poses):
            if fixed_boxes is not None and fixed_objects is not None:
                boxes, objects = fixed_boxes, fixed_objects
            else:
                assert other_poses is not None
                boxes = [_world_aabb(o, other_poses[k]) for o in others]
                objects = [self._object(o, other_poses[k]) for o in others]
            for shape in hand:
                aabb = _world_aabb(shape, pose)
                mine = None
                for other, box, obj in zip(others, boxes, objects, strict=True):
                    if np.any(aabb[0] > box[1] + self.touch) or np.any(box[0] > aabb[1] + self.touch):
                        continue
                    if mine is None:
                        mine = self._object(shape, pose)
                    distance = self.fcl.distance(
                        mine, obj, self.fcl.DistanceRequest(enable_signed_distance=True), self.fcl.DistanceResult()
                    )
                    if distance >= self.touch:
                        continue
                    key = (shape.name, other.name)
                    first, deepest = hits.get(key, (k, 0.0))
                    hits[key] = (first, max(deepest, -distance) if depth else 0.0)
        return hits


# -- the check --------------------------------------------------------------------------------
def _deep_or_palm(tolerance: float) -> Callable[[str, float], bool]:
    """Where contact is allowed (late approach, pull), what still blocks: a palm touching, or a
    finger deeper than ``tolerance`` (the primitive's palm_collision and penetration)."""
    return lambda hand_link, depth: hand_link == "palm" or depth > tolerance


def _palm_pose(rotation: np.ndarray, flange: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation, flange
    return pose


def rest_motion(env) -> dict:
    """How far the object moves by itself from ``env``'s settled start over a trial's steps,
    hands parked (``BimanualEnv.left_alone``, which restores the start after): its centre (m),
    its tilt (deg), its joint (rad), and whether each stays under REST_FRACTION of its limit
    (``at_rest``)."""
    from sim_harness.tasks import get_sim_task

    sim_task = get_sim_task(env.task)
    moved = env.left_alone()
    criteria = sim_task.criteria
    at_rest = (
        moved.object_shift < REST_FRACTION * criteria.max_object_shift
        and moved.tilt_deg < REST_FRACTION * criteria.max_tilt_deg
        and abs(moved.joint_delta) < REST_FRACTION * sim_task.required_change(env.asset.joint)
    )
    return {
        "shift": round(moved.object_shift, 4),
        "tilt_deg": round(moved.tilt_deg, 2),
        "joint": round(moved.joint_delta, 4),
        "at_rest": bool(at_rest),
    }


def check_state(env) -> dict:
    """Blockers of the oracle's grasps from ``env``'s current reset, and whether that start is
    at rest (moves the hands and the joint for the sweeps; reset again before stepping)."""
    from biadapt.hand import FINGER_STROKE
    from sim_harness.oracle import oracle_actions
    from sim_harness.primitive import TOUCH_DISTANCE, flange_waypoints
    from sim_harness.tasks import get_sim_task

    rest = rest_motion(env)  # first: from the freshly settled start, as a trial sees it
    sim, config = env.sim, env.config.primitive
    sweeper = _Sweeper(TOUCH_DISTANCE)
    actions = oracle_actions(env)
    own = {1: sim.asset.moving_link, 2: sim.asset.base_link}
    rotations = {h: np.asarray(a.rotation, dtype=float) for h, a in zip(HANDS, actions, strict=True)}
    waypoints = {h: flange_waypoints(a, env.task, config) for h, a in zip(HANDS, actions, strict=True)}
    world = object_shapes(sim)
    open_shapes = {h: hand_shapes(sim.hands[h - 1], (FINGER_STROKE, FINGER_STROKE)) for h in HANDS}
    blockers: list[Blocker] = []

    def add(hand, phase, hits, deep_enough=lambda hand_link, depth: True):
        for (hand_link, link), (step, depth) in sorted(hits.items()):
            if deep_enough(hand_link, depth):
                blockers.append(Blocker(str(hand), phase, hand_link, link, step, round(depth, 4)))

    # Approach: both hands move in the same steps, target k / approach_steps of the way.
    early = config.early_contact_steps
    approach = {
        h: [
            _palm_pose(rotations[h], waypoints[h][0] + (waypoints[h][1] - waypoints[h][0]) * k / config.approach_steps)
            for k in range(config.approach_steps + 1)
        ]
        for h in HANDS
    }
    for h in HANDS:
        add(h, "approach-early", sweeper.first_hits(open_shapes[h], approach[h][: early + 1], world))
        late = sweeper.first_hits(open_shapes[h], approach[h][early + 1 :], world, depth=True)
        add(
            h,
            "approach-late",
            {key: (early + 1 + step, depth) for key, (step, depth) in late.items()},
            _deep_or_palm(config.penetration_tolerance),
        )
    hand_hits = sweeper.first_hits(open_shapes[1], approach[1], open_shapes[2], other_poses=approach[2])
    for (hand_link, other), (step, _) in sorted(hand_hits.items()):
        phase = "approach-early" if step <= early else "approach-late"
        blockers.append(Blocker("1+2", phase, hand_link, f"hand2 {other}", step, 0.0))

    # Close: each finger from open towards the middle until it meets something.
    closed: dict[int, tuple[float, float]] = {}
    n_close = int(np.ceil(FINGER_STROKE / SWEEP_STEP))
    openings = [FINGER_STROKE * (1 - k / n_close) for k in range(n_close + 1)]
    for h in HANDS:
        grasp = _palm_pose(rotations[h], waypoints[h][1])
        met, stops = {}, []
        sweep = [hand_shapes(sim.hands[h - 1], (q, q)) for q in openings]
        for finger in ("finger_left", "finger_right"):
            first = None
            for k, shapes in enumerate(sweep):
                hits = sweeper.first_hits([s for s in shapes if s.name == finger], [grasp], world)
                if hits:
                    first = (k, sorted(link for _, link in hits))
                    break
            met[finger] = first
            stops.append(openings[first[0]] if first else 0.0)
        closed[h] = (stops[0], stops[1])
        for finger, first in met.items():
            if first and own[h] not in first[1]:
                blockers.append(Blocker(str(h), "close", finger, first[1][0], first[0], 0.0))
        if not any(first and own[h] in first[1] for first in met.values()):
            blockers.append(Blocker(str(h), "close", "fingers", None, n_close, 0.0))

    # Pull: the joint carried by the task's required change, each hand held to its part.
    blockers += _pull_blockers(
        env,
        sweeper,
        {h: hand_shapes(sim.hands[h - 1], closed[h]) for h in HANDS},
        {h: _palm_pose(rotations[h], waypoints[h][1]) for h in HANDS},
        own,
        get_sim_task(env.task),
    )
    sim.park_hands()
    return {
        "joint_value": sim.joint_value(),
        "finger_stops": {str(h): list(closed[h]) for h in HANDS},
        "clear": not blockers,
        "blocked": [dataclasses.asdict(b) for b in blockers],
        "at_rest": rest.pop("at_rest"),
        "moves_by_itself": rest,
    }


def _pull_blockers(env, sweeper: _Sweeper, closed_shapes: dict, grasps: dict, own: dict, sim_task) -> list[Blocker]:
    sim, config = env.sim, env.config.primitive
    joint = sim.asset.joint
    q0 = sim.joint_value()
    target = q0 + sim_task.spec.direction * sim_task.required_change(joint)
    blockers = []
    if not joint.lower - 1e-9 <= target <= joint.upper + 1e-9:
        blockers.append(Blocker("1", "pull", "joint", sim.asset.moving_link, 0, 0.0))  # the joint stops first
        target = float(np.clip(target, joint.lower, joint.upper))
    base0 = sim.base_link.entity_pose.to_transformation_matrix()
    moving0 = sim.moving_link.entity_pose.to_transformation_matrix()

    def moving_at(q: float) -> np.ndarray:
        """The moving link's motion from q0 to q, with the base held where it is."""
        sim.set_joint_value(q)
        base, moving = (link.entity_pose.to_transformation_matrix() for link in (sim.base_link, sim.moving_link))
        return base0 @ np.linalg.inv(base) @ moving @ np.linalg.inv(moving0)

    # A URDF child link's frame sits on its joint: no hand point is farther from the turning axis than this.
    hand_radius = max(
        float(np.linalg.norm(s.corners @ s.local[:3, :3].T + s.local[:3, 3], axis=1).max()) for s in closed_shapes[1]
    )
    reach = float(np.linalg.norm(grasps[1][:3, 3] - moving0[:3, 3])) + hand_radius
    probe = moving_at(target)
    travel = np.linalg.norm(probe[:3, 3]) + reach * np.arccos(np.clip((np.trace(probe[:3, :3]) - 1) / 2, -1, 1))
    n = max(1, int(np.ceil(travel / SWEEP_STEP)))
    motions = [moving_at(q0 + (target - q0) * k / n) for k in range(1, n + 1)]
    sim.set_joint_value(q0)
    world = object_shapes(sim)
    moving_parts = [s for s in world if s.name == own[1]]
    base_parts = [s for s in world if s.name != own[1]]
    blocks = _deep_or_palm(config.penetration_tolerance)
    hand1 = [m @ grasps[1] for m in motions]
    for hand, poses, others, other_poses in ((1, hand1, base_parts, None), (2, [grasps[2]] * n, moving_parts, motions)):
        hits = sweeper.first_hits(closed_shapes[hand], poses, others, other_poses=other_poses, depth=True)
        blockers += [
            Blocker(str(hand), "pull", hl, link, step, round(d, 4))
            for (hl, link), (step, d) in sorted(hits.items())
            if blocks(hl, d)
        ]
    hits = sweeper.first_hits(closed_shapes[1], hand1, closed_shapes[2], other_poses=[grasps[2]] * n)
    blockers += [
        Blocker("1+2", "pull", hl, f"hand2 {other}", step, 0.0) for (hl, other), (step, _) in sorted(hits.items())
    ]
    return blockers


# -- episodes and the report -------------------------------------------------------------------
@dataclass(frozen=True)
class _Job:
    split: str
    episode: Episode


class _SolvableWorker:
    def __init__(self):
        from sim_harness.env import BimanualEnv, EnvConfig

        self.env = BimanualEnv(EnvConfig(render=False))  # the evaluation's reset, without a picture


def _run_job(worker: _SolvableWorker, job: _Job) -> dict:
    episode = job.episode
    worker.env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": episode.task})
    return {
        "task": episode.task,
        "split": job.split,
        "index": episode.index,
        "instance_id": episode.instance_id,
        "seed": episode.seed,
        **check_state(worker.env),
    }


def check_solvable(
    tasks: list[str],
    splits: list[str],
    episodes: int,
    seed: int = 0,
    workers: int = 1,
    instances: list[str] | None = None,
    progress: Callable[[int, int], None] | None = None,
    backend: Backend = Backend(),
) -> dict:
    """Verdicts for ``episodes`` seeded start states per task and split (``biadapt eval``'s list)."""
    jobs = [
        _Job(split, e)
        for task in tasks
        for split in splits
        for e in plan_episodes(task, split, episodes, seed, instances)
    ]
    rows = []
    with worker_pool(_SolvableWorker, _run_job, workers, backend) as pool:
        for row in pool.imap_unordered(jobs):
            rows.append(row)
            if progress:
                progress(len(rows), len(jobs))
    rows.sort(key=lambda r: (tasks.index(r["task"]), splits.index(r["split"]), r["index"]))
    return summarise(rows, tasks, splits) | {"seed": seed, "episodes": rows}


def summarise(rows: list[dict], tasks: list[str], splits: list[str]) -> dict:
    """``tasks``: {task: {split: {clear, episodes, at_rest, blocked_by: {"hand phase": n}}}} and
    the smallest clear and at-rest fractions over the cells."""
    table: dict = {
        task: {split: {"clear": 0, "episodes": 0, "at_rest": 0, "blocked_by": {}} for split in splits} for task in tasks
    }
    for row in rows:
        cell = table[row["task"]][row["split"]]
        cell["episodes"] += 1
        cell["clear"] += bool(row["clear"])
        cell["at_rest"] += bool(row["at_rest"])
        for cause in sorted({f"hand {b['hand']} {b['phase']}" for b in row["blocked"]}):
            cell["blocked_by"][cause] = cell["blocked_by"].get(cause, 0) + 1
    cells = [c for t in table.values() for c in t.values() if c["episodes"]]

    def smallest(key: str) -> float | None:
        return min(c[key] / c["episodes"] for c in cells) if cells else None

    return {"tasks": table, "min_clear_fraction": smallest("clear"), "min_rest_fraction": smallest("at_rest")}
