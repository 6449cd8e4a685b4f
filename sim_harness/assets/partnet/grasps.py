"""Grasps, keypoints and task fit from the parts' vertices and the joint (root frame,
z up, scaled): pure geometry on numpy arrays, no files."""

from __future__ import annotations

import numpy as np
import trimesh

from biadapt.hand import FINGER_HALF, FINGER_STROKE, PAD_PAST_TCP, Approach
from biadapt.tasks import get_task

from ..asset import Grasp

MAX_WIDTH = 0.08  # Panda hand opening
# An open Panda hand, from its fingertip centre: each finger's middle is FINGER_REACH along
# the finger axis, its pad ends PAD_PAST_TCP past the centre (sim_harness.gripper), and
# OPEN_REACH clears a whole open finger by 10 mm.
FINGER_REACH = FINGER_STROKE + FINGER_HALF[1]
OPEN_REACH = FINGER_STROKE + 2 * FINGER_HALF[1] + 0.01


# ------------------------------------------------------------------------------ grasps from parts
def _centre(vertices: np.ndarray) -> np.ndarray:
    """Bounding-box centre (vertex means lean towards densely meshed details like hinges)."""
    return 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    return v / n if n > 1e-9 else v


def _horizontal(v) -> np.ndarray:
    return unit([v[0], v[1], 0.0])


def _width(vertices: np.ndarray, center: np.ndarray, finger: np.ndarray, radius: float) -> float:
    """Extent along the finger axis of the part's vertices near ``center``."""
    near = vertices[np.linalg.norm(vertices - center, axis=1) < radius]
    return float(min(np.ptp(near @ finger), MAX_WIDTH)) if len(near) > 1 else MAX_WIDTH / 2


def _near_centre(vertices: np.ndarray, score: np.ndarray, along: np.ndarray, frac: float = 0.9) -> np.ndarray:
    """Among the vertices scoring within ``frac`` of the best, the one nearest the part's
    middle along ``along`` (an edge's middle, not a corner)."""
    top = vertices[score >= score.min() + frac * (score.max() - score.min())]
    middle = vertices @ along
    mid = 0.5 * (middle.min() + middle.max())
    return top[int(np.argmin(np.abs(top @ along - mid)))]


def inside_any(hulls: list[trimesh.Trimesh], points: np.ndarray) -> np.ndarray:
    """(n,) whether each point lies inside one of the convex ``hulls`` (on a face counts)."""
    points = np.atleast_2d(points)
    inside = np.zeros(len(points), dtype=bool)
    for hull in hulls:
        offsets = np.einsum("fk,nfk->nf", hull.face_normals, points[:, None, :] - hull.triangles[None, :, 0])
        inside |= np.all(offsets <= 1e-9, axis=1)
    return inside


def _finger_boxes(point: np.ndarray, finger: np.ndarray, along: np.ndarray) -> np.ndarray:
    """A grid of points over both open fingers of a top-down hand whose fingertip centre is at
    ``point`` (fingers along ``finger``, their width along ``along``), from the pads up 2 cm."""
    offsets = [
        side * FINGER_REACH + dy for side in (-1.0, 1.0) for dy in np.linspace(-FINGER_HALF[1], FINGER_HALF[1], 3)
    ]
    grid = [
        point + a * finger + b * along + np.array([0.0, 0.0, c])
        for a in offsets
        for b in np.linspace(-FINGER_HALF[2], FINGER_HALF[2], 3)
        for c in np.linspace(-PAD_PAST_TCP, 0.02, 4)
    ]
    return np.array(grid)


def _base_grasp_from_above(base: np.ndarray, base_hulls: list[trimesh.Trimesh], edge: np.ndarray, out: np.ndarray):
    """The base held from above at its edge ``edge`` farthest from a horizontal hinge, fingers
    along ``out`` (away from the hinge, so its pull is radial). A pinch of the rim where both
    open fingers come down into free space (a box's wall: they straddle it); where a finger
    would come down on the part itself (a laptop's base, a slab with nothing to pinch), a
    press instead: the fingertip centre on the highest point of the top surface under the
    open fingers, ``OPEN_REACH`` in from the edge, so both land on it (width 0: nothing
    between them). The pads end 5 mm past the fingertip centre, so the drive presses them
    onto it with its stiffness times those 5 mm (15 N at 3000 N/m), and the pull holds the
    base by friction, as a hand pressing a laptop's palm rest does."""
    down = np.array([0.0, 0.0, -1.0])
    finger = _horizontal(out)
    along = np.cross(down, finger)
    near = base[np.linalg.norm((base - edge)[:, :2], axis=1) < 0.03]
    point = np.array([*edge[:2], near[:, 2].max() - 0.012]) - 0.01 * finger
    if not base_hulls or not inside_any(base_hulls, _finger_boxes(point, finger, along)).any():
        return Grasp(point, down, finger, _width(base, point, finger, 0.03))
    spot = edge - OPEN_REACH * finger
    surface = np.vstack([base] + [h.sample(3000, seed=0) for h in base_hulls])
    rel = surface - spot
    under = surface[(np.abs(rel @ finger) <= OPEN_REACH) & (np.abs(rel @ along) <= FINGER_HALF[2] + 0.005)]
    top = (under if len(under) else near)[:, 2].max()
    return Grasp(np.array([*spot[:2], top]), down, finger, 0.0)


def _hull_span(
    point: np.ndarray, approach: np.ndarray, finger: np.ndarray, hulls: list[trimesh.Trimesh]
) -> tuple[float, float] | None:
    """Where along ``finger`` (from ``point``) the fingers of a hand approaching along
    ``approach`` would meet the collision ``hulls``: their extent from the approach's start to
    where the pads end, within the fingers' breadth (None: nothing there)."""
    up = np.cross(approach, finger)
    surface = np.vstack([h.vertices for h in hulls] + [h.sample(3000, seed=0) for h in hulls])
    rel = surface - point
    depth = rel @ approach
    swept = (
        (depth >= -Approach.standoff)
        & (depth <= Approach.insertion + PAD_PAST_TCP)
        & (np.abs(rel @ up) <= FINGER_HALF[2] + 0.005)
    )
    if not swept.any():
        return None
    across = rel[swept] @ finger
    return float(across.min()), float(across.max())


def _centred_on_hulls(
    point: np.ndarray, approach: np.ndarray, finger: np.ndarray, hulls: list[trimesh.Trimesh], width: float
) -> tuple[np.ndarray, float]:
    """The fingertip centre moved along ``finger`` to the middle of what the fingers close
    on (``_hull_span``), and that width: the collision hulls are what the physics touches, and a
    real lid's (one convex piece per collision mesh) can be far thicker than its visual mesh
    (Laptop 10306: 6 cm against 2.7), so fingers centred on the mesh sink into the hull.
    Where the hulls are wider than the open hand, the point stays and the width says how wide
    they are (more than MAX_WIDTH: the import warns)."""
    span = _hull_span(point, approach, finger, hulls)
    if span is None:
        return point, width
    lo, hi = span
    if hi - lo > MAX_WIDTH:
        return point, hi - lo
    return point + 0.5 * (lo + hi) * finger, hi - lo


def part_grasps(
    kind: str,
    axis: np.ndarray,
    origin: np.ndarray,
    base: np.ndarray,
    moving: np.ndarray,
    base_hulls: list[trimesh.Trimesh] | None = None,
    moving_hulls: list[trimesh.Trimesh] | None = None,
):
    """Keypoints and grasps (root frame, z up, scaled) from both parts' vertices, the joint
    axis and origin. Rules, by joint:

    * revolute, hinge roughly horizontal (lids, screens, staplers): the moving part is held
      at its free edge, approached along the part towards the hinge, fingers closing across
      its thickness (the motion that raises q), centred on its collision ``moving_hulls``
      where given (``_centred_on_hulls``); the base is held from above at its edge
      farthest from the hinge, fingers along the direction away from the hinge: pinched
      where it is a wall, pressed where it is a slab (``_base_grasp_from_above``, which needs
      the base's collision ``base_hulls``; without them it always pinches).
    * revolute, hinge roughly vertical (scissors lying flat): both parts from above, midway
      between their tip and centre, fingers along the direction that opens them.
    * prismatic along a horizontal axis (a pen lying down): both parts from above, midway
      between their far end and centre, fingers across the axis.
    * prismatic along a vertical axis (pot and kettle lids): the lid's top (its knob) and the
      body's point farthest from the axis (a handle), approached horizontally towards the
      axis from two perpendicular sides.
    Signs follow the asset contract: revolute, moving along +finger_axis raises q;
    prismatic, along approach x finger_axis raises q (for the base: lowers the moving part's).
    """
    down = np.array([0.0, 0.0, -1.0])
    rel_b, rel_m = base - origin, moving - origin
    if kind == "revolute":

        def radial(rel: np.ndarray) -> np.ndarray:
            return rel - np.outer(rel @ axis, axis)

        r_b, r_m = np.linalg.norm(radial(rel_b), axis=1), np.linalg.norm(radial(rel_m), axis=1)
        base_tip = _near_centre(base, r_b, axis)
        moving_tip = _near_centre(moving, r_m, axis)
        out_m = unit(radial((moving_tip - origin)[None])[0])
        out_b = unit(radial((base_tip - origin)[None])[0])
        if abs(axis[2]) < 0.7:  # a horizontal hinge
            finger_m = unit(np.cross(axis, out_m))
            point_m = moving_tip - 0.008 * out_m
            width_m = _width(moving, point_m, finger_m, 0.03)
            if moving_hulls:
                point_m, width_m = _centred_on_hulls(point_m, -out_m, finger_m, moving_hulls, width_m)
            moving_grasp = Grasp(point_m, -out_m, finger_m, width_m)
            base_grasp = _base_grasp_from_above(base, base_hulls or [], base_tip, out_b)
        else:
            grasps = []
            for verts, tip, out, sign in ((moving, moving_tip, out_m, 1.0), (base, base_tip, out_b, -1.0)):
                point = (tip + _centre(verts)) / 2
                near = verts[np.linalg.norm((verts - point)[:, :2], axis=1) < 0.03]
                point[2] = 0.5 * (near[:, 2].min() + near[:, 2].max()) if len(near) else point[2]
                finger = _horizontal(sign * np.cross(axis, out))
                grasps.append(Grasp(point, down, finger, _width(verts, point, finger, 0.03)))
            moving_grasp, base_grasp = grasps
        names = ("pivot", "base_tip", "moving_tip", "base_grip", "moving_grip")
    else:
        s_b, s_m = rel_b @ axis, rel_m @ axis
        base_tip = _near_centre(base, -s_b, down)
        moving_tip = _near_centre(moving, s_m, down)
        if abs(axis[2]) < 0.7:  # lying down: both from above
            finger_m = unit(np.cross(axis, down))
            grasps = []
            for verts, tip, finger in ((moving, moving_tip, finger_m), (base, base_tip, -finger_m)):
                point = (tip + _centre(verts)) / 2
                near = verts[np.linalg.norm((verts - point)[:, :2], axis=1) < 0.03]
                point[2] = 0.5 * (near[:, 2].min() + near[:, 2].max()) if len(near) else point[2]
                grasps.append(Grasp(point, down, finger, _width(verts, point, finger, 0.03)))
            moving_grasp, base_grasp = grasps
        else:  # standing: from the sides
            up = axis if axis[2] > 0 else -axis
            top = moving[s_m >= s_m.max() - 0.03 * max(np.ptp(s_m), 1e-6) - 0.01]
            point_m = top.mean(axis=0)
            off_axis = rel_b - np.outer(rel_b @ up, up)
            far = int(np.argmax(np.linalg.norm(off_axis[:, :2], axis=1)))
            out_b = _horizontal(off_axis[far])
            out_m = _horizontal(np.cross(up, out_b))
            approach_m, approach_b = -out_m, -out_b
            finger_m = unit(np.cross(axis, approach_m))
            point_b = base[far] - 0.01 * out_b
            moving_grasp = Grasp(point_m, approach_m, finger_m, _width(moving, point_m, finger_m, 0.02))
            finger_b = -unit(np.cross(axis, approach_b))
            base_grasp = Grasp(point_b, approach_b, finger_b, _width(base, point_b, finger_b, 0.03))
        names = ("joint", "body_end", "cap_end", "body_grip", "cap_grip")
    points = (origin, base_tip, moving_tip, np.asarray(base_grasp.point), np.asarray(moving_grasp.point))
    roles = ("base", "base", "moving", "base", "moving")
    return dict(zip(names, zip(roles, points, strict=True), strict=True)), {"base": base_grasp, "moving": moving_grasp}


def spins_in_place(moving: np.ndarray, axis: np.ndarray, origin: np.ndarray) -> bool:
    """Whether the part is round about the revolute axis and centred on it (a twist cap),
    unlike a hinged lid (off the axis) or a scissors leg (on it, but long and thin)."""
    rel = moving - origin
    flat = rel - np.outer(rel @ axis, axis)  # the part seen along the axis
    centre = _centre(flat)
    spread = np.linalg.eigvalsh(np.cov((flat - flat.mean(axis=0)).T))[1:]  # the two in-plane variances
    round_ = spread[0] > 0 and np.sqrt(spread[1] / spread[0]) < 1.5
    return bool(round_ and np.linalg.norm(centre) < 0.1 * float(np.ptp(moving, axis=0).max()))


def opens_downwards(
    moving: np.ndarray, base: np.ndarray, axis: np.ndarray, origin: np.ndarray, lower: float, upper: float
) -> bool:
    """Whether the part is closed at the upper limit: its centre sits nearer the base's centre
    there than at the lower one (a closed lid lies on its box or base; an open one stands up
    or hangs behind it). Heights alone cannot tell a box lid that turns 180 degrees: it lies
    level with its hinge at both ends."""
    centre, base_centre = _centre(moving) - origin, _centre(base) - origin

    def gap(q: float) -> float:
        return float(np.linalg.norm(trimesh.transformations.rotation_matrix(q, axis)[:3, :3] @ centre - base_centre))

    return bool(gap(upper) < gap(lower))


# ------------------------------------------------------------------------------ scale and tasks
def reachable_travel(task: str, lower: float, upper: float) -> float:
    """How far the joint can move in the task's direction from the task's start."""
    from sim_harness.tasks import get_sim_task

    sim_task = get_sim_task(task)
    lo, hi = sim_task.start_fraction
    span = upper - lower
    return span * (1.0 - hi) if get_task(task).direction > 0 else span * lo


def fitting_tasks(kind: str, lower: float, upper: float, tasks: list[str]) -> tuple[list[str], dict[str, str]]:
    """Tasks the joint can succeed at, and a reason for each refused one (prismatic travel)."""
    from sim_harness.tasks import get_sim_task

    fit, refused = [], {}
    for task in tasks:
        need = get_sim_task(task).criteria.prismatic_distance
        travel = reachable_travel(task, lower, upper)
        if kind == "prismatic" and travel <= need:
            refused[task] = (
                f"its scaled prismatic range ({upper - lower:.3f} m) lets {task} move the part only "
                f"{travel:.3f} m from the task's start, and success needs more than {need} m; "
                f"import it with a larger --scale (at least x{need / max(travel, 1e-9):.2f} of this one) "
                "or for another task"
            )
        else:
            fit.append(task)
    return fit, refused
