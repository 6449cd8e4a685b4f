"""Per-category physical numbers, in one place so they can be tuned together.

The joint must be stiff enough that one gripper pulling only the moving part drags the
whole object over the ground (ground friction is about 0.5-1.0 x its weight, i.e. well
under 3 N here), yet loose enough that two grippers pulling apart (drives of ~10-20 N)
move it. Friction and damping are written into the URDF ``<dynamics>`` tag and into
meta.json, because the harness re-applies them after loading.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CategoryPhysics:
    joint_friction: float  # PhysX articulation joint friction coefficient
    joint_damping: float  # N*s/m (prismatic) or N*m*s/rad (revolute)
    mass_range: tuple[float, float]  # kg, whole object
    static_friction: float = 0.9  # surface, against the ground and the fingers
    dynamic_friction: float = 0.7


PHYSICS: dict[str, CategoryPhysics] = {
    "scissors": CategoryPhysics(joint_friction=0.6, joint_damping=0.6, mass_range=(0.06, 0.15)),
    "pliers": CategoryPhysics(joint_friction=0.6, joint_damping=0.8, mass_range=(0.12, 0.30)),
    "laptop": CategoryPhysics(joint_friction=0.6, joint_damping=8.0, mass_range=(0.20, 0.40)),
    "box": CategoryPhysics(joint_friction=0.6, joint_damping=6.0, mass_range=(0.10, 0.35)),
    "pen": CategoryPhysics(joint_friction=0.6, joint_damping=60.0, mass_range=(0.04, 0.08)),
    "usb": CategoryPhysics(joint_friction=0.6, joint_damping=60.0, mass_range=(0.04, 0.08)),
    "marker": CategoryPhysics(joint_friction=0.6, joint_damping=60.0, mass_range=(0.05, 0.12)),
}


def physics_for(category: str) -> CategoryPhysics:
    try:
        return PHYSICS[category]
    except KeyError:
        raise ValueError(f"no physics for category {category!r}; known: {', '.join(PHYSICS)}") from None
