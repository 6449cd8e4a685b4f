"""The two-gripper action primitive: approach, close, pull (paper Sec. III, Fig. 2b).

Each hand starts ``standoff`` metres behind its contact point along its forward axis, moves
straight in until its fingertip centre is ``insertion`` past the point, closes, then pulls
``pull_distance`` along the task's pull direction without changing its orientation.  Both
hands move in the same steps.  Step budgets are fixed (at 240 Hz):

    approach 80 steps (0.33 s) | close 40 (0.17 s) | pull 120 (0.5 s) | settle 30 (0.125 s)

A trial is *invalid*, not failed, when the hands touch the object before the last
``contact_margin`` of the approach (``early_contact``), when a palm touches the object
(``palm_collision``), when a hand sinks more than ``penetration_tolerance`` into the object
(``penetration``), or when the two hands touch each other (``hands_collide``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from biadapt.hand import TCP_OFFSET, Approach
from biadapt.rotations import matrix_to_quat
from biadapt.tasks import pull_direction_world
from sim_harness.gripper import FlyingGripper
from sim_harness.scene import SimScene

TOUCH_DISTANCE = 0.0005  # metres: closer than this counts as touching


@dataclass(frozen=True)
class PrimitiveConfig:
    standoff: float = Approach.standoff
    contact_margin: float = Approach.contact_margin
    insertion: float = Approach.insertion
    approach_steps: int = 80
    close_steps: int = 40
    pull_steps: int = 120
    settle_steps: int = 30
    penetration_tolerance: float = 0.006
    contact_check_every: int = 2  # steps between contact checks (4 ms of motion at 240 Hz)

    @property
    def early_contact_steps(self) -> int:
        """The approach's first steps, in which any touch of the object is an early contact:
        those before the hand is within ``contact_margin`` of its contact point."""
        return int(
            round(self.approach_steps * (self.standoff - self.contact_margin) / (self.standoff + self.insertion))
        )

    @property
    def total_steps(self) -> int:
        return self.approach_steps + self.close_steps + self.pull_steps + self.settle_steps

    def for_timestep(self, timestep: float) -> PrimitiveConfig:
        """The same motion in time at ``timestep`` (a 240 Hz divisor, e.g. 1/480): every step
        budget times 240 Hz / the rate, so a finer time step changes the solver, not the act."""
        k = steps_per_240hz_step(timestep)
        return dataclasses.replace(
            self,
            approach_steps=self.approach_steps * k,
            close_steps=self.close_steps * k,
            pull_steps=self.pull_steps * k,
            settle_steps=self.settle_steps * k,
            contact_check_every=self.contact_check_every * k,
        )


def steps_per_240hz_step(timestep: float) -> int:
    """How many steps of ``timestep`` make one 1/240 s step (ValueError unless a whole number)."""
    k = round(1.0 / (240.0 * timestep))
    if k < 1 or abs(k * timestep * 240.0 - 1.0) > 1e-6:
        raise ValueError(f"the time step must be 1/240 s divided by a whole number, got {timestep}")
    return k


def approach_gap(step: int, config: PrimitiveConfig) -> float:
    """Metres the fingertip centre's target is short of the contact point after approach step
    ``step`` (0-based): ``standoff`` less one step's travel at first, ``-insertion`` at the end."""
    return config.standoff - (config.standoff + config.insertion) * (step + 1) / config.approach_steps


def contact_is_early(gap: float, config: PrimitiveConfig) -> bool:
    """A touch ``gap`` metres short of the contact point is early (the trial is invalid) unless
    the fingertips are within the last ``contact_margin`` of the approach."""
    return gap > config.contact_margin


@dataclass(frozen=True)
class GripperAction:
    point: np.ndarray  # (3,) contact point, world
    rotation: np.ndarray  # (3, 3) columns forward, left, up


def action_fields(pair: tuple[GripperAction, GripperAction]) -> dict:
    """A pair of actions as episode logs hold them (``p1``, ``R1``, ``p2``, ``R2``)."""
    first, second = pair
    return {
        "p1": np.asarray(first.point).tolist(),
        "R1": np.asarray(first.rotation).tolist(),
        "p2": np.asarray(second.point).tolist(),
        "R2": np.asarray(second.rotation).tolist(),
    }


def actions_from_fields(row: dict) -> tuple[GripperAction, GripperAction]:
    """The pair of actions a log row holds (``action_fields``); KeyError when it holds none."""
    first, second = (
        GripperAction(np.asarray(row[f"p{k}"], dtype=np.float64), np.asarray(row[f"R{k}"], dtype=np.float64))
        for k in (1, 2)
    )
    return first, second


@dataclass
class TrialOutcome:
    valid: bool
    invalid_reason: str | None
    joint_delta: float
    object_shift: float  # metres the object's centre of mass moved
    tilt_deg: float  # how far the base part tipped (StateProbe: up axis, or a lying stick's length)
    n_contacts: int
    grasped: tuple[bool, ...] = field(default_factory=tuple)


def run_primitive(
    sim: SimScene,
    task: str,
    actions: list[GripperAction | None],
    config: PrimitiveConfig = PrimitiveConfig(),
    stop_after_grasp: bool = False,
    on_step: Callable[[str], None] | None = None,
) -> TrialOutcome:
    """Execute one trial from the scene's current state. ``None`` parks that hand.
    ``stop_after_grasp`` ends it once the fingers have closed (for pictures); ``on_step(phase)``
    (approach, close, pull, settle) is called after every physics step (a recording's frames,
    ``sim_harness.recording``)."""
    on_step = on_step or (lambda phase: None)
    sim.park_hands()
    plans = [
        _HandPlan.make(hand, action, task, config)
        for hand, action in zip(sim.hands, actions, strict=True)
        if action is not None
    ]
    for plan in plans:
        plan.hand.place_flange(plan.start, plan.quat)

    probe = StateProbe(sim)
    guard = _ContactGuard(sim, config)  # contacts exist only after a step: checked from step 1

    for i in range(config.approach_steps):
        for plan in plans:
            plan.move(
                plan.start, plan.grasp, (i + 1) / config.approach_steps, config.approach_steps * sim.physics.timestep
            )
        sim.step()
        on_step("approach")
        if i % config.contact_check_every == 0 and not guard.check(
            early=contact_is_early(approach_gap(i, config), config)
        ):
            return guard.outcome(probe)

    for plan in plans:
        plan.hand.set_fingers(0.0)
    if not _run_checked(sim, guard, config.close_steps, config.contact_check_every, lambda: on_step("close")):
        return guard.outcome(probe)
    grasped = tuple(plan.hand.finger_opening() > 0.002 for plan in plans)
    if stop_after_grasp:
        return guard.outcome(probe)

    for i in range(config.pull_steps):
        for plan in plans:
            plan.move(plan.grasp, plan.pull, (i + 1) / config.pull_steps, config.pull_steps * sim.physics.timestep)
        sim.step()
        on_step("pull")
        if i % config.contact_check_every == 0 and not guard.check(early=False):
            return guard.outcome(probe)
    if not _run_checked(sim, guard, config.settle_steps, config.contact_check_every, lambda: on_step("settle")):
        return guard.outcome(probe)
    outcome = guard.outcome(probe)
    outcome.grasped = grasped
    return outcome


@dataclass
class _HandPlan:
    """One hand's straight-line waypoints, as palm (flange) positions with a fixed orientation."""

    hand: FlyingGripper
    quat: np.ndarray
    start: np.ndarray
    grasp: np.ndarray
    pull: np.ndarray

    @classmethod
    def make(cls, hand, action: GripperAction, task: str, config: PrimitiveConfig) -> _HandPlan:
        start, grasp, pull = flange_waypoints(action, task, config)
        return cls(hand, matrix_to_quat(np.asarray(action.rotation, dtype=np.float64)), start, grasp, pull)

    def move(self, frm: np.ndarray, to: np.ndarray, fraction: float, duration: float) -> None:
        """Target the waypoint ``fraction`` of the way, moving at the segment's speed until its end."""
        velocity = (to - frm) / duration if fraction < 1.0 else np.zeros(3)
        self.hand.set_flange_target(frm + (to - frm) * fraction, self.quat, velocity)


def flange_waypoints(
    action: GripperAction, task: str, config: PrimitiveConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the palm (flange) starts, grasps and ends its pull, in world coordinates: the hand
    moves in straight lines between them with its orientation ``action.rotation`` throughout."""
    rotation = np.asarray(action.rotation, dtype=np.float64)
    forward = rotation[:, 0]
    flange_point = np.asarray(action.point, dtype=np.float64) - forward * TCP_OFFSET
    grasp = flange_point + forward * config.insertion
    pull = grasp + pull_direction_world(task, rotation) * _pull_distance(task)
    return flange_point - forward * config.standoff, grasp, pull


def _pull_distance(task: str) -> float:
    from biadapt.tasks import get_task

    return get_task(task).pull_distance


def _run_checked(sim: SimScene, guard: _ContactGuard, steps: int, every: int, after_step: Callable[[], None]) -> bool:
    for i in range(steps):
        sim.step()
        after_step()
        if i % every == 0 and not guard.check(early=False):
            return False
    return True


def touching_points(sim: SimScene) -> list[tuple[int, np.ndarray]]:
    """(hand index, world point) of every point where a hand touches the object now."""
    hand_of = {id(link): index for index, hand in enumerate(sim.hands) for link in hand.links}
    object_ids = {id(link) for link in sim.object_links}
    out = []
    for contact in sim.contacts():
        a, b = (id(body) for body in contact.bodies)
        hand, other = (hand_of[a], b) if a in hand_of else (hand_of.get(b), a)
        if hand is None or other not in object_ids:
            continue
        out += [(hand, np.asarray(p.position, dtype=float)) for p in contact.points if p.separation <= TOUCH_DISTANCE]
    return out


LYING_AXIS_MAX_ELEVATION_DEG = 30.0  # a prismatic axis this close to horizontal: the object lies along it


class StateProbe:
    """Remembers the object's state at the start of a trial and measures what changed.

    The tilt is what "falls or flips" means. Usually that is how far the base part's up axis
    turned. An object lying along a horizontal prismatic joint (a pen, a marker) may roll
    about its length, as a round stick does when pushed: its tilt is how far that axis tipped
    out of the horizontal, and a roll alone is no tilt (harness 3)."""

    def __init__(self, sim: SimScene):
        self.sim = sim
        self.q0 = sim.joint_value()
        self.centre0 = self._centre()
        self.lying_axis = self._lying_axis()
        self.up0 = self._up()
        self.elevation0 = self._elevation() if self.lying_axis is not None else None

    def _centre(self) -> np.ndarray:
        """The object's centre of mass: parts moving apart leave it in place, dragging moves it."""
        links = self.sim.loaded_object().get_links()
        centres = np.array([(link.entity_pose * link.cmass_local_pose).p for link in links])
        masses = np.array([link.mass for link in links])
        return masses @ centres / masses.sum()

    def _base_rotation(self) -> np.ndarray:
        return self.sim.base_link.entity_pose.to_transformation_matrix()[:3, :3]

    def _up(self) -> np.ndarray:
        return self._base_rotation()[:, 2]

    def _lying_axis(self) -> np.ndarray | None:
        """The joint axis in the base's frame when the object lies along it, else None."""
        assert self.sim.asset is not None  # measured after load_object
        joint = self.sim.asset.joint
        if joint.type != "prismatic":
            return None
        axis = np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis)
        elevation = np.degrees(np.arcsin(min(1.0, abs(float((self._base_rotation() @ axis)[2])))))
        return axis if elevation < LYING_AXIS_MAX_ELEVATION_DEG else None

    def _elevation(self) -> float:
        return float(np.arcsin(np.clip((self._base_rotation() @ self.lying_axis)[2], -1.0, 1.0)))

    def tilt_deg(self) -> float:
        if self.elevation0 is not None:  # set exactly when the object lies along its axis
            return float(np.degrees(abs(self._elevation() - self.elevation0)))
        return float(np.degrees(np.arccos(np.clip(np.dot(self._up(), self.up0), -1.0, 1.0))))

    def measure(self, invalid_reason: str | None = None, n_contacts: int = 0) -> TrialOutcome:
        return TrialOutcome(
            valid=invalid_reason is None,
            invalid_reason=invalid_reason,
            joint_delta=self.sim.joint_value() - self.q0,
            object_shift=float(np.linalg.norm(self._centre() - self.centre0)),
            tilt_deg=self.tilt_deg(),
            n_contacts=n_contacts,
        )


class _ContactGuard:
    """Watches hand contacts and remembers the first reason a trial became invalid."""

    def __init__(self, sim: SimScene, config: PrimitiveConfig):
        self.sim = sim
        self.config = config
        self.reason: str | None = None
        self.max_contacts = 0
        # Bodies are matched by the identity of their Python wrappers: pybind11 hands back the
        # same wrapper for a component while a reference to it lives, and the scene and the
        # hands keep references to all their links.  (Cheaper than entity ids in this loop.)
        self.hand_of = {id(link): index for index, hand in enumerate(sim.hands) for link in hand.links}
        self.palm_ids = {id(hand.palm) for hand in sim.hands}
        self.object_ids = {id(link) for link in sim.object_links}

    def check(self, early: bool) -> bool:
        n = 0
        hand_of = self.hand_of
        for contact in self.sim.contacts():
            a, b = (id(body) for body in contact.bodies)
            hand_a, hand_b = hand_of.get(a), hand_of.get(b)
            if hand_a is None and hand_b is None:
                continue  # object-ground and the like
            # PhysX reports pairs within its contact offset too; only touching ones count.
            points = contact.points
            if not points:
                continue
            separation = min(p.separation for p in points)
            if separation > TOUCH_DISTANCE:
                continue
            if hand_a is not None and hand_b is not None:
                if hand_a != hand_b:
                    self.reason = self.reason or "hands_collide"
                continue
            other, mine = (b, a) if hand_a is not None else (a, b)
            if other not in self.object_ids:
                continue  # the ground
            n += 1
            if early:
                self.reason = self.reason or "early_contact"
            elif mine in self.palm_ids:
                self.reason = self.reason or "palm_collision"
            elif separation < -self.config.penetration_tolerance:
                self.reason = self.reason or "penetration"
        self.max_contacts = max(self.max_contacts, n)
        return self.reason is None

    def outcome(self, probe: StateProbe) -> TrialOutcome:
        return probe.measure(self.reason, self.max_contacts)
