"""Grasp and closed-end rules of imported objects, on hand-built geometry (no files, no scene)."""

import numpy as np
import trimesh

from sim_harness.assets.partnet.convert import grasp_warnings
from sim_harness.assets.partnet.grasps import OPEN_REACH, inside_any, opens_downwards, part_grasps

Y = np.array([0.0, 1.0, 0.0])


def _box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo, transform=trimesh.transformations.translation_matrix((lo + hi) / 2))


def _vertices(meshes) -> np.ndarray:
    return np.vstack([m.sample(4000, seed=0) for m in meshes] + [m.vertices for m in meshes])


def test_a_lid_that_turns_half_a_turn_is_closed_where_it_lies_on_its_box():
    # A box 0.4 deep hinged at its top back edge; the lid lies on it at q = 0 and flips behind
    # it at q = pi, level with the hinge at both ends (a height rule cannot tell them apart).
    base = _vertices([_box((-0.2, -0.3, 0.0), (0.2, 0.3, 0.27))])
    lid = _vertices([_box((-0.2, -0.3, 0.27), (0.2, 0.3, 0.29))])
    origin = np.array([0.2, 0.0, 0.27])
    axis = -Y  # q > 0 lifts the lid's front edge
    assert not opens_downwards(lid, base, axis, origin, 0.0, np.pi)  # closed at the lower limit
    assert opens_downwards(lid, base, -axis, origin, -np.pi, 0.0)  # the same joint, negated


def test_a_slab_base_is_pressed_and_a_walled_base_is_pinched():
    origin, axis = np.array([0.2, 0.0, 0.02]), Y
    screen = _vertices([_box((0.19, -0.3, 0.02), (0.21, 0.3, 0.4))])  # standing at the back
    slab = _box((-0.25, -0.3, 0.0), (0.2, 0.3, 0.02))  # a laptop's base: 2 cm on the ground
    _, grasps = part_grasps("revolute", axis, origin, _vertices([slab]), screen, [slab])
    press = grasps["base"]
    assert press.width == 0.0  # nothing between the fingers
    assert np.isclose(press.point[2], 0.02, atol=1e-6)  # the fingertip centre on the top surface
    assert np.isclose(press.point[0], -0.25 + OPEN_REACH, atol=0.01)  # both open fingers on it
    assert np.allclose(press.finger_axis, [-1.0, 0.0, 0.0], atol=1e-6)  # pulls away from the hinge

    walls = [
        _box((-0.25, -0.3, 0.0), (0.2, 0.3, 0.01)),  # floor
        _box((-0.25, -0.3, 0.0), (-0.24, 0.3, 0.2)),  # front wall
        _box((0.19, -0.3, 0.0), (0.2, 0.3, 0.2)),  # back wall
    ]
    _, grasps = part_grasps("revolute", axis, origin, _vertices(walls), screen, walls)
    pinch = grasps["base"]
    assert pinch.width > 0.0
    assert pinch.point[2] < 0.2 and pinch.point[0] < -0.22  # on the front wall's rim
    assert not inside_any(walls, pinch.point + np.array([0.046, 0.0, -0.005]))[0]  # the inner finger is free


def test_a_lid_is_held_centred_on_its_collision_hull_not_its_thinner_mesh():
    # A screen 2 cm thick standing at the back whose one collision hull is 6 cm thick (a real
    # lid's coarse hull): fingers centred on the mesh would sink 2 cm into the hull.
    origin, axis = np.array([0.2, 0.0, 0.02]), Y
    slab = _box((-0.25, -0.3, 0.0), (0.2, 0.3, 0.02))
    screen = _box((0.19, -0.3, 0.02), (0.21, 0.3, 0.4))
    hull = _box((0.19, -0.3, 0.02), (0.25, 0.3, 0.4))
    base, lid = _vertices([slab]), _vertices([screen])

    _, on_mesh = part_grasps("revolute", axis, origin, base, lid, [slab])
    _, on_hull = part_grasps("revolute", axis, origin, base, lid, [slab], [hull])
    assert 0.19 <= on_mesh["moving"].point[0] <= 0.21  # on the mesh's edge
    assert np.isclose(on_hull["moving"].point[0], 0.22, atol=0.003)  # the hull's middle
    assert np.isclose(on_hull["moving"].width, 0.06, atol=0.002)
    moved = np.asarray(on_hull["moving"].point) - np.asarray(on_mesh["moving"].point)
    assert np.allclose(np.cross(moved, on_mesh["moving"].finger_axis), 0.0, atol=1e-6)  # across only
    assert np.allclose(on_hull["moving"].approach, on_mesh["moving"].approach)

    too_thick = _box((0.19, -0.3, 0.02), (0.30, 0.3, 0.4))  # 11 cm: wider than the open hand
    _, kept = part_grasps("revolute", axis, origin, base, lid, [slab], [too_thick])
    assert np.allclose(kept["moving"].point, on_mesh["moving"].point)
    assert kept["moving"].width > 0.105  # how wide the hull is there
    (warning,) = grasp_warnings(kept["moving"])
    assert 105 < float(warning.split(" mm thick")[0].split()[-1]) < 115 and "cannot pinch" in warning  # 11 cm
    assert grasp_warnings(on_hull["moving"]) == []
