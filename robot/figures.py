"""The picture of ``biadapt propose --show``: the observed cloud in its own colours and both
proposed grippers as Panda-hand outlines (palm, two fingers, the approach stem), drawn from
the camera's side.  Matplotlib is imported only here."""

from __future__ import annotations

from pathlib import Path

import numpy as np

# Franka hand outline (m): finger length, half the opening between fingertips, stem length.
FINGER, HALF_OPENING, STEM = 0.054, 0.04, 0.06
HAND_COLOURS = ("tab:red", "tab:blue")


def hand_segments(point: np.ndarray, rotation: np.ndarray) -> list[np.ndarray]:
    """Line segments (2, 3) of a hand whose fingertip centre is ``point``; R's columns are
    forward (approach), left (closing axis) and up."""
    forward, left = rotation[:, 0], rotation[:, 1]
    palm = point - FINGER * forward
    tips = [point + s * HALF_OPENING * left for s in (-1, 1)]
    bases = [palm + s * HALF_OPENING * left for s in (-1, 1)]
    return [
        np.stack([bases[0], bases[1]]),
        np.stack([bases[0], tips[0]]),
        np.stack([bases[1], tips[1]]),
        np.stack([palm, palm - STEM * forward]),
    ]


def draw_grippers(observation, hands: list[tuple[np.ndarray, np.ndarray]], out: str | Path, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points = observation.points
    colours = (
        observation.rgb[observation.point_pixels[:, 1], observation.point_pixels[:, 0]] / 255.0
        if observation.point_pixels is not None
        else "0.5"
    )
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    ax.scatter(*points.T, c=colours, s=1.5, depthshade=False)
    for index, ((point, rotation), colour) in enumerate(zip(hands, HAND_COLOURS, strict=True), 1):
        for segment in hand_segments(np.asarray(point), np.asarray(rotation)):
            ax.plot(*segment.T, color=colour, linewidth=3)
        ax.scatter(*np.asarray(point), color=colour, s=40, label=f"gripper {index}")
    everything = np.concatenate(
        [points, *[np.concatenate(hand_segments(np.asarray(p), np.asarray(r))) for p, r in hands]]
    )
    centre, radius = everything.mean(axis=0), np.ptp(everything, axis=0).max() / 2
    ax.set(
        xlim=(centre[0] - radius, centre[0] + radius),
        ylim=(centre[1] - radius, centre[1] + radius),
        zlim=(centre[2] - radius, centre[2] + radius),
        xlabel="x (m)",
        ylabel="y (m)",
        zlabel="z (m)",
        title=title,
    )
    eye = observation.cam_to_world[:3, 3] - centre  # look from where the camera was
    ax.view_init(
        elev=float(np.degrees(np.arctan2(eye[2], np.hypot(eye[0], eye[1])))),
        azim=float(np.degrees(np.arctan2(eye[1], eye[0]))),
    )
    ax.legend(loc="upper right")
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
