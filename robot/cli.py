"""``biadapt observe`` (a real RGB-D frame from image files to an observation) and
``biadapt propose`` (an observation to a server's two gripper actions, drawn with --show).

These are the robot side of the service: they import the client, numpy, Pillow and, for
``observe``, Open3D (the ``camera`` extra); never torch or SAPIEN.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer

OPTION_OF_ERROR = {
    "rgb": "--rgb",
    "mask": "--mask",
    "intrinsics": "--intrinsics",
    "extrinsics": "--extrinsics",
    "depth unit": "--depth-unit",
}


def register(app: typer.Typer, bench: typer.Typer) -> None:
    app.command("observe")(observe_command)
    app.command("propose")(propose_command)
    bench.command("cloud")(bench_cloud_command)


def observe_command(
    rgb: Path = typer.Option(..., exists=True, dir_okay=False, help="Colour image (PNG/JPEG, H x W x 3)."),
    depth: Path = typer.Option(
        ...,
        exists=True,
        dir_okay=False,
        help="Depth: 16-bit PNG or .npy (integers: millimetres, floats: metres; see --depth-unit).",
    ),
    intrinsics: Path = typer.Option(
        ..., exists=True, dir_okay=False, help="3x3 K as JSON ([[...]] or {fx, fy, cx, cy}), .txt or .npy."
    ),
    extrinsics: Path = typer.Option(
        ..., exists=True, dir_okay=False, help="4x4 camera-to-world (OpenCV axes) as JSON, .txt or .npy."
    ),
    mask: Path = typer.Option(..., exists=True, dir_okay=False, help="Object mask image or .npy (nonzero = object)."),
    out: Path = typer.Option(..., help="Observation file to write (.npz)."),
    depth_unit: str = typer.Option("auto", help="m | mm | auto (integer images are millimetres)."),
    voxel_size: float = typer.Option(0.004, min=0.0, help="Voxel down-sampling size in metres (0: off)."),
    n_points: int = typer.Option(8192, min=1, help="Points in the observation's cloud."),
    seed: int = typer.Option(0, help="Seed of the cloud's resampling."),
) -> None:
    """Build an observation from one real RGB-D frame with Open3D (cloud, voxel grid, outlier removal, normals)."""
    from robot.camera import CloudSettings, observation_from_rgbd

    try:
        observation = observation_from_rgbd(
            _image(rgb, "--rgb"),
            _image(depth, "--depth"),
            _matrix(intrinsics, (3, 3), "--intrinsics"),
            _matrix(extrinsics, (4, 4), "--extrinsics"),
            _image(mask, "--mask") != 0,
            depth_unit,
            CloudSettings(n_points=n_points, voxel_size=voxel_size),
            seed,
        )
    except ValueError as err:  # messages start with what they are about
        hint = next((option for prefix, option in OPTION_OF_ERROR.items() if str(err).startswith(prefix)), "--depth")
        raise typer.BadParameter(str(err), param_hint=hint) from None
    out.parent.mkdir(parents=True, exist_ok=True)
    observation.save(out)
    typer.echo(f"wrote {out}: {len(observation.points)} points, {int(observation.mask.sum())} object pixels", err=True)


def propose_command(
    observation: Path = typer.Option(
        ..., exists=True, dir_okay=False, help="Observation file (.npz, from biadapt observe)."
    ),
    server: str = typer.Option(..., help="URL of a running Bi-Adapt server."),
    task: str = typer.Option("uncapping", help="Task whose active version answers."),
    version: str = typer.Option(None, help="Checkpoint version that answers instead of the task's active one."),
    token: str = typer.Option(None, envvar="BIADAPT_TOKEN", help="Bearer token, if the server wants one."),
    contacts: str = typer.Option(
        "mapped", help="mapped: contacts from /map (the supporting set); affordance: the networks' own."
    ),
    show: Path = typer.Option(None, help="Draw the cloud with both proposed grippers into this PNG."),
    seed: int = typer.Option(0),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object (the best action) last."),
) -> None:
    """Two gripper actions for an observation from a server: /map then /propose, the best pair printed (and drawn)."""
    from biadapt.observation import Observation
    from client import BiAdaptClient, map_then_propose

    if contacts not in ("mapped", "affordance"):
        raise typer.BadParameter(f"expected mapped or affordance, got {contacts!r}", param_hint="--contacts")
    obs = Observation.load(observation).robot_view()
    with BiAdaptClient(server, token=token) as client:
        best = map_then_propose(client, obs, task, contacts == "mapped", seed=seed, version=version).ranked.actions[0]
    summary = {
        "task": task,
        "p1": best.p1.tolist(),
        "R1": best.R1.tolist(),
        "p2": best.p2.tolist(),
        "R2": best.R2.tolist(),
        "score": float(best.score),
    }
    if show is not None:
        from robot.figures import draw_grippers

        draw_grippers(obs, [(best.p1, best.R1), (best.p2, best.R2)], show, title=f"{task}: score {best.score:.2f}")
        typer.echo(f"figure written to {show}", err=True)
    typer.echo(
        f"p1 {np.round(best.p1, 3).tolist()}  p2 {np.round(best.p2, 3).tolist()}  score {best.score:.3f}", err=True
    )
    if json_out:
        print(json.dumps(summary))


def bench_cloud_command(
    observation: Path = typer.Option(
        None, exists=True, dir_okay=False, help="A frame to time on (.npz); default a synthetic 448x448 sphere."
    ),
    repeats: int = typer.Option(20, min=1, help="Timed repeats per step (medians are printed)."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
) -> None:
    """Back-projection, normals and nearest-point snapping: numpy against Open3D (medians, same run), and the whole real-frame conversion."""
    from biadapt.observation import Observation
    from robot.bench import bench_cloud

    result = bench_cloud(Observation.load(observation) if observation else None, repeats)
    for key, value in result.items():
        typer.echo(f"{key}: {value}", err=True)
    if json_out:
        print(json.dumps(result))


def _image(path: Path, option: str) -> np.ndarray:
    if path.suffix == ".npy":
        return np.load(path, allow_pickle=False)
    from PIL import Image

    try:
        with Image.open(path) as image:
            return np.asarray(image)
    except OSError as err:
        raise typer.BadParameter(f"{path} is not a readable image: {err}", param_hint=option) from None


def _matrix(path: Path, shape: tuple[int, int], option: str) -> np.ndarray:
    try:
        if path.suffix == ".npy":
            value = np.load(path, allow_pickle=False)
        elif path.suffix == ".json":
            data = json.loads(path.read_text())
            value = (
                np.array([[data["fx"], 0, data["cx"]], [0, data["fy"], data["cy"]], [0, 0, 1]])
                if isinstance(data, dict)
                else np.array(data)
            )
        else:
            value = np.loadtxt(path)
        value = np.asarray(value, dtype=np.float64)
    except (ValueError, KeyError, json.JSONDecodeError) as err:
        raise typer.BadParameter(
            f"{path}: cannot read a {shape[0]}x{shape[1]} matrix ({err})", param_hint=option
        ) from None
    if value.shape != shape:
        raise typer.BadParameter(
            f"{path}: expected a {shape[0]}x{shape[1]} matrix, got shape {value.shape}", param_hint=option
        )
    return value
