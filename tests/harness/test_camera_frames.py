"""A rendered frame written to image files comes back through ``biadapt observe`` (Open3D)
close to the simulator's own cloud, and ``biadapt propose --show`` draws two grippers on it
from a real server."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

pytest.importorskip("open3d")
from PIL import Image

from biadapt.cli import build_app
from biadapt.observation import Observation


def write_frame(observation, folder):
    """The files a real RGB-D camera driver would give: PNGs (depth in millimetres), K, pose."""
    folder.mkdir(parents=True, exist_ok=True)
    Image.fromarray(observation.rgb).save(folder / "rgb.png")
    Image.fromarray(np.round(observation.depth * 1000).astype(np.uint16)).save(folder / "depth.png")
    Image.fromarray(observation.mask.astype(np.uint8) * 255).save(folder / "mask.png")
    (folder / "K.json").write_text(json.dumps(observation.intrinsics.tolist()))
    np.savetxt(folder / "cam_to_world.txt", observation.cam_to_world)
    return {name: str(folder / name) for name in ("rgb.png", "depth.png", "mask.png", "K.json", "cam_to_world.txt")}


def test_a_rendered_frame_round_trips_through_observe_and_propose(env, tiny_server, tmp_path):
    rendered, _ = env.reset(seed=11, options={"object": "pen-2", "task": "uncapping"})
    files = write_frame(rendered, tmp_path / "frame")
    runner = CliRunner()
    result = runner.invoke(
        build_app(),
        [
            "observe",
            "--rgb",
            files["rgb.png"],
            "--depth",
            files["depth.png"],
            "--intrinsics",
            files["K.json"],
            "--extrinsics",
            files["cam_to_world.txt"],
            "--mask",
            files["mask.png"],
            "--out",
            str(tmp_path / "obs.npz"),
        ],
    )
    assert result.exit_code == 0, result.output
    observed = Observation.load(tmp_path / "obs.npz")
    assert not observed.has_ground_truth and observed.points.shape == (8192, 3)
    assert np.array_equal(observed.mask, rendered.mask)
    # Every observed point lies on the simulator's surface (mm depth rounding, voxel centroids)...
    gap = np.sqrt(((observed.points[::16, None] - rendered.points[None]) ** 2).sum(-1)).min(axis=1)
    assert np.median(gap) < 0.003 and np.percentile(gap, 99) < 0.01
    # ... and its normals agree with the simulator's where they meet.
    nearest = np.sqrt(((observed.points[::16, None] - rendered.points[None]) ** 2).sum(-1)).argmin(axis=1)
    agreement = np.sum(observed.point_normals[::16] * rendered.point_normals[nearest], axis=1)
    assert np.median(agreement) > 0.9

    bad = runner.invoke(
        build_app(),
        [
            "observe",
            "--rgb",
            files["rgb.png"],
            "--depth",
            files["depth.png"],
            "--intrinsics",
            files["cam_to_world.txt"],
            "--extrinsics",
            files["cam_to_world.txt"],
            "--mask",
            files["mask.png"],
            "--out",
            str(tmp_path / "bad.npz"),
        ],
    )
    assert bad.exit_code == 2 and "--intrinsics" in bad.output

    with tiny_server(tmp_path / "served") as (url, token):
        shown = runner.invoke(
            build_app(),
            [
                "propose",
                "--observation",
                str(tmp_path / "obs.npz"),
                "--server",
                url,
                "--token",
                token,
                "--task",
                "uncapping",
                "--show",
                str(tmp_path / "propose.png"),
                "--json",
            ],
        )
    assert shown.exit_code == 0, shown.output
    best = json.loads(shown.stdout.strip().splitlines()[-1])
    for key in ("p1", "p2"):  # contacts lie on the observed cloud
        assert np.sqrt(((observed.points - np.array(best[key])) ** 2).sum(-1)).min() < 0.01
    picture = np.asarray(Image.open(tmp_path / "propose.png").convert("RGB"))
    red = (picture[..., 0] > 180) & (picture[..., 1] < 80) & (picture[..., 2] < 80)
    blue = (picture[..., 2] > 150) & (picture[..., 0] < 80)
    assert red.sum() > 50 and blue.sum() > 50  # both hands are drawn
