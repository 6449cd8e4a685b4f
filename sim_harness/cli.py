"""``biadapt`` commands of the simulation harness: assets, collect, eval, replay, demo, observe, bench collect."""

from __future__ import annotations

import json
import time
from enum import Enum
from pathlib import Path

import typer

from biadapt.configuration import CollectSettings
from biadapt.tasks import TASK_NAMES
from sim_harness.methods import FEASIBLE_CANDIDATES
from sim_harness.pool import BACKENDS, Backend
from sim_harness.progress import progress_bar, stderr

SPLITS = ("train", "train-test", "novel-seen", "novel-unseen")
# Choices built from the one vocabulary each; mypy cannot list members it does not see written out,
# so the members are looked up by name below (Split["train"]), not as attributes.
Split = Enum("Split", {s.replace("-", "_"): s for s in SPLITS}, type=str)  # type: ignore[misc]
TaskName = Enum("TaskName", {t: t for t in TASK_NAMES}, type=str)  # type: ignore[misc]
BackendName = Enum("BackendName", {b: b for b in BACKENDS}, type=str)  # type: ignore[misc]
ALL_TASKS = ", ".join(TASK_NAMES)  # for help texts


def backend_option() -> BackendName:
    return typer.Option(
        BackendName["process"],
        help="Where the workers run: process (local worker processes) or ray "
        "(one Ray actor per worker, each with its own scene and renderer).",
    )


def ray_address_option() -> str:
    return typer.Option(
        None,
        envvar="RAY_ADDRESS",
        help="Ray cluster to join with --backend ray (e.g. auto, or ray://HEAD:10001); none: start a local Ray.",
    )


def dual_check_option() -> bool:
    return typer.Option(
        True,
        help="Relabel successes that one hand alone achieves (on every task but closing, where one hand may close a lid).",
    )


def depth_noise_option() -> bool:
    return typer.Option(
        False,
        "--depth-noise",
        help="Observe with a structured-light sensor's depth (noise growing with "
        "distance squared, no reading at depth edges; sim_harness/depth_noise.py).",
    )


# Measured on this project's 2-core CPU machine, lavapipe rendering (docs/recording.md).
RECORD_COST = (
    "A recorded episode costs about 0.08 s a frame (two 256 px views): 13-17 s for a dual-checked success "
    "(3 trials, 167 frames), about 5 s for a valid failure, about 1 s for a trial stopped early (8 heuristic "
    "episodes), plus once per worker the renderer's start-up (up to 25 s on a loaded machine); unrecorded, a "
    "scripted episode takes 1-3 s."
)


def record_option() -> Path:
    return typer.Option(
        None,
        "--record",
        help="Write one MP4 per episode here (<task>_<object>_s<seed>_<method>.mp4): "
        "the episode's camera and a side view, contacts marked. " + RECORD_COST,
    )


def record_every_option() -> int:
    return typer.Option(
        1, "--record-every", min=1, help="With --record, film only every K-th episode (index 0, K, 2K, ...)."
    )


def record_config(record: Path | None, every: int):
    from sim_harness.recording import RecordConfig

    return RecordConfig(str(record), every) if record else None


def make_backend(name: BackendName, ray_address: str | None) -> Backend:
    return Backend(name.value, ray_address if name.value == "ray" else None)


def register(app: typer.Typer, bench: typer.Typer) -> None:
    from sim_harness.assets.cli import register_assets

    register_assets(app)
    app.command("collect")(collect_command)
    app.command("eval")(eval_command)
    app.command("replay")(replay_command)
    app.command("demo")(demo_command)
    app.command("render-views")(render_views_command)
    bench.command("collect")(bench_collect_command)
    check = typer.Typer(help="Checks of the simulation itself.", no_args_is_help=True)
    app.add_typer(check, name="check")
    check.command("physics")(check_physics_command)
    check.command("solvable")(check_solvable_command)


def collect_command(
    task: TaskName = typer.Option(..., help="Task to collect interactions for."),
    out: Path = typer.Option(..., help="Dataset directory (created, or resumed/appended)."),
    split: Split = typer.Option(Split["train"], help="Which instances to use."),
    n: int = typer.Option(CollectSettings.n_interactions, min=1, help="Total interactions wanted in the dataset."),
    workers: int = typer.Option(
        CollectSettings.workers, min=1, help="Workers (processes or Ray actors; each keeps its own scene)."
    ),
    backend: BackendName = backend_option(),
    ray_address: str = ray_address_option(),
    per_state: int = typer.Option(
        CollectSettings.interactions_per_state, min=1, help="Interactions per rendered object state."
    ),
    seed: int = typer.Option(0, help="Seed of the whole collection."),
    dual_check: bool = dual_check_option(),
    depth_noise: bool = depth_noise_option(),
    instances: str = typer.Option(
        None, help="Comma-separated instance ids (laptop-3, partnet:Box/100141) instead of the split's."
    ),
    splits: Path = typer.Option(
        None, help="Splits file (default: $BIADAPT_SPLITS, else sim_harness/assets/splits.json)."
    ),
    record: Path = record_option(),
    record_every: int = record_every_option(),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
) -> None:
    """Offline two-gripper interactions (DualAfford-style random samples mixed with perturbed ground-truth grasps) written as a resumable dataset."""
    from sim_harness.collect import CollectConfig, collect
    from sim_harness.dataset import DatasetMismatch
    from sim_harness.env import robot_env_config

    ids = _use_instances_and_splits(instances, splits)
    config = CollectConfig(
        task=task.value,
        split=split.value,
        n_interactions=n,
        interactions_per_state=per_state,
        workers=workers,
        seed=seed,
        env=robot_env_config(depth_noise, dual_check),
        instances=tuple(ids or ()),
    )
    engine = make_backend(backend, ray_address)
    started = time.perf_counter()
    with progress_bar(f"collect {task.value}", total=-(-n // per_state)) as update:

        def report(done, total, n_done, n_valid):
            rate = n_valid / max(time.perf_counter() - started, 1e-9)
            update(done, f"{n_done} interactions, {n_valid} valid, {rate:.1f} valid/s")

        try:
            counts = collect(config, out, progress=report, backend=engine, record=record_config(record, record_every))
        except DatasetMismatch as err:  # appending to another task's dataset: refuse, lose nothing
            raise typer.BadParameter(str(err), param_hint="--out") from None
    summary = {"out": str(out), **counts}
    stderr.print(
        f"wrote {counts['interactions']} interactions ({counts['valid']} valid, {counts['successes']} successes) to {out}"
    )
    if json_out:
        print(json.dumps(summary))


def eval_command(
    policy: str = typer.Option(
        "heuristic",
        help="heuristic (rules on ground-truth part poses) | oracle (each object's annotated grasps) | random-pair (two random points of the observed cloud, random orientations: the chance level) | ours | dualafford | m-where2act (learned ones need --server or --checkpoint).",
    ),
    task: str = typer.Option(..., help=f"One of {ALL_TASKS}, or 'all'."),
    split: Split = typer.Option(Split["train_test"], help="train-test is the paper's Table II 'Train' column."),
    episodes: int = typer.Option(100, min=1, help="Episodes per task (a fixed, seeded list)."),
    workers: int = typer.Option(1, min=1, help="Simulation workers (processes or Ray actors)."),
    backend: BackendName = backend_option(),
    ray_address: str = ray_address_option(),
    seed: int = typer.Option(0, help="Seed of the episode list."),
    server: str = typer.Option(None, help="URL of a running Bi-Adapt server for learned policies."),
    checkpoint: list[Path] = typer.Option(
        None, help="Checkpoint folder(s) to serve locally when no --server is given."
    ),
    supporting_set: Path = typer.Option(
        None, help="Supporting-set folder (<dir>/<task>/) for --policy ours on a local server."
    ),
    feasible_only: bool = typer.Option(
        False,
        help=f"A learned policy executes the best-ranked of /propose's top {FEASIBLE_CANDIDATES} pairs that passes the client's "
        "feasibility check on the observed cloud (no observed point in a hand's early approach, the hands apart; "
        "client.feasibility), instead of the best-ranked one.",
    ),
    dual_check: bool = dual_check_option(),
    depth_noise: bool = depth_noise_option(),
    instances: str = typer.Option(
        None, help="Comma-separated instance ids (laptop-3, partnet:Box/100141) instead of the split's."
    ),
    splits: Path = typer.Option(
        None, help="Splits file (default: $BIADAPT_SPLITS, else sim_harness/assets/splits.json)."
    ),
    out: Path = typer.Option(
        None, help="Write the raw per-episode results here (JSON; `biadapt replay` re-runs them)."
    ),
    record: Path = record_option(),
    record_every: int = record_every_option(),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
) -> None:
    """Success rate of a policy, with the number of trials and a 95% interval."""
    ids = _use_instances_and_splits(instances, splits)
    from contextlib import nullcontext

    from contract.bundle import BUNDLE_FILES
    from sim_harness.env import robot_env_config
    from sim_harness.evaluate import PolicySpec, evaluate
    from sim_harness.methods import LEARNED_POLICIES, SCRIPTED_POLICIES
    from sim_harness.pool import engine_session
    from sim_harness.serving import local_server

    if policy not in (*SCRIPTED_POLICIES, *LEARNED_POLICIES):
        raise typer.BadParameter(
            f"unknown policy {policy!r}; expected {', '.join((*SCRIPTED_POLICIES, *LEARNED_POLICIES))}",
            param_hint="--policy",
        )
    if task != "all" and task not in TASK_NAMES:
        raise typer.BadParameter(
            f"unknown task {task!r}; expected all or one of {', '.join(TASK_NAMES)}", param_hint="--task"
        )
    tasks = list(TASK_NAMES) if task == "all" else [task]
    engine = make_backend(backend, ray_address)
    scripted = policy in SCRIPTED_POLICIES
    if scripted and feasible_only:
        raise typer.BadParameter(
            f"--feasible-only is for learned policies, not {policy!r}", param_hint="--feasible-only"
        )
    if not scripted and not server and not checkpoint:
        raise typer.BadParameter(f"policy {policy!r} needs --server URL or --checkpoint DIR", param_hint="--policy")
    for folder in checkpoint or []:
        missing = [name for name in BUNDLE_FILES if not (folder / name).is_file()]
        if missing:
            raise typer.BadParameter(
                f"{folder} is not a checkpoint folder (missing {', '.join(missing)})", param_hint="--checkpoint"
            )
    serving = local_server(checkpoint, supporting_set) if not scripted and not server else nullcontext((server, None))
    summaries = {}
    with serving as (url, _), engine_session(engine):
        spec = PolicySpec(name=policy, server_url=url, feasible_only=feasible_only)
        for name in tasks:
            with progress_bar(f"eval {policy} {name}/{split.value}", total=episodes) as update:
                result = evaluate(
                    spec,
                    name,
                    split.value,
                    episodes,
                    workers=workers,
                    seed=seed,
                    progress=lambda d, t: update(d),
                    env=robot_env_config(depth_noise, dual_check),
                    backend=engine,
                    instances=ids,
                    record=record_config(record, record_every),
                )
            lo, hi = result["ci95"]
            stderr.print(
                f"{policy} {name} {split.value}: {100 * result['success_rate']:.1f}% of {result['episodes']} "
                f"(95% CI {100 * lo:.1f}-{100 * hi:.1f}), {result['valid']} valid"
            )
            summaries[name] = result
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(summaries, indent=1))
    if json_out:
        brief = {name: {k: v for k, v in r.items() if k != "results"} for name, r in summaries.items()}
        print(json.dumps(brief[tasks[0]] if len(tasks) == 1 else {"tasks": brief}))


def replay_command(
    log: Path = typer.Argument(
        ...,
        help="An episode log: an experiment's episodes/<cell>.jsonl, an adaptation loop's or a "
        "collection's interactions.jsonl, or a `biadapt eval --out` JSON file.",
    ),
    episode: int = typer.Option(..., "--episode", min=0, help="The episode's index (a collection's: its row, from 0)."),
    out: Path = typer.Option(Path("."), help="The MP4 to write, or a folder for <task>_<object>_s<seed>_replay.mp4."),
    task: str = typer.Option(
        None,
        help="The task, for logs whose rows do not name it (adaptation logs; a filter for "
        "`biadapt eval --out` files of several tasks).",
    ),
    splits: Path = typer.Option(
        None,
        help="Splits file the log's objects come from (default: $BIADAPT_SPLITS, else sim_harness/assets/splits.json).",
    ),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
) -> None:
    """Re-run one logged episode from its seed and actions, write its video, and check that it ends as logged (exit
    status 1 and the differences when it does not: the harness changed, or the log did).  It costs what a recorded
    episode does: about 0.08 s a frame, 13-17 s for a dual-checked success."""
    from sim_harness import HARNESS_VERSION
    from sim_harness.replay import ReplayError, interactions_before, read_episode_rows, replay_row, select_row

    _use_instances_and_splits(None, splits)
    if task is not None and task not in TASK_NAMES:
        raise typer.BadParameter(f"unknown task {task!r}; expected one of {', '.join(TASK_NAMES)}", param_hint="--task")
    try:
        rows = read_episode_rows(log)
        row = select_row(rows, episode, task)
        result = replay_row(row, task, out, before=interactions_before(rows, row))
    except ReplayError as err:
        raise typer.BadParameter(str(err), param_hint="LOG") from None
    stderr.print(f"wrote {result['video']}")
    if json_out:
        print(json.dumps(result))
    if result["mismatches"]:
        stderr.print(f"[red]episode {episode} of {log} did not replay as logged[/]:")
        for key, logged, replayed in result["mismatches"]:
            stderr.print(f"  {key}: logged {logged!r}, replayed {replayed!r}")
        stderr.print(
            f"(this harness is {HARNESS_VERSION}: a log from another harness, or an altered one, replays differently)"
        )
        raise typer.Exit(1)
    stderr.print(
        f"episode {episode} replayed as logged: success {result['replayed']['success']}, "
        f"valid {result['replayed']['valid']}"
    )


def _use_instances_and_splits(instances: str | None, splits: Path | None) -> list[str] | None:
    """Check --instances and --splits; the splits file becomes $BIADAPT_SPLITS (workers read it)."""
    import os

    from sim_harness.assets import load_instance
    from sim_harness.assets.splits import load_splits

    if splits is not None:
        try:
            load_splits(splits)
        except (ValueError, KeyError) as err:
            raise typer.BadParameter(str(err), param_hint="--splits") from None
        os.environ["BIADAPT_SPLITS"] = str(splits.resolve())
    if not instances:
        return None
    ids = [i.strip() for i in instances.split(",") if i.strip()]
    for instance_id in ids:
        try:
            load_instance(instance_id)
        except ValueError as err:
            raise typer.BadParameter(str(err), param_hint="--instances") from None
    return ids


def demo_command(
    out: Path = typer.Option(Path("out/demo"), help="Where the table, raw results and pictures go."),
    episodes: int = typer.Option(20, min=1, help="Episodes per task."),
    workers: int = typer.Option(2, min=1),
    policy: str = typer.Option(
        "heuristic", help="Scripted policy: heuristic (rules on part poses) | oracle (annotated grasps)."
    ),
) -> None:
    """A scripted policy on every task's held-out training instances: a table, a chart, and a picture of both hands at their contact points (the second half of make demo)."""
    from sim_harness.demo import run_demo
    from sim_harness.methods import SCRIPTED_POLICIES

    if policy not in SCRIPTED_POLICIES:
        raise typer.BadParameter(
            f"unknown policy {policy!r}; expected {', '.join(SCRIPTED_POLICIES)}", param_hint="--policy"
        )
    run_demo(out, episodes=episodes, workers=workers, policy=policy)


def check_physics_command(
    episodes: int = typer.Option(
        None,
        min=1,
        help="Seeded episodes per task, cycling the splits of --splits (default 40); with --replay, at most this many records per task (default all).",
    ),
    tasks: list[str] = typer.Option(
        None, "--tasks", help=f"Tasks to check (repeat the option); default all: {ALL_TASKS}."
    ),
    splits: str = typer.Option(
        "train-test,novel-seen,novel-unseen",
        help="Comma-separated splits the episodes cycle through; to choose a setting, leave novel-unseen out (with --replay the records decide).",
    ),
    factor: int = typer.Option(
        4,
        min=2,
        help="The reference runs this many times the chosen solver iterations (or a time step this many times shorter).",
    ),
    refine: str = typer.Option(
        "iterations",
        help="What the reference refines: iterations (x FACTOR) | timestep (/ FACTOR, the same motion in time).",
    ),
    policy: str = typer.Option(
        "heuristic", help="Scripted policy that acts: heuristic | oracle (not used with --replay)."
    ),
    replay: list[Path] = typer.Option(
        None,
        "--replay",
        help="Recorded episodes to rerun instead of a scripted policy (biadapt eval --out files, .jsonl or .jsonl.gz; repeat the option): their start states and actions, whichever method chose them.",
    ),
    position_iterations: int = typer.Option(
        None, min=1, help="Solver position iterations to check (default: the harness's)."
    ),
    velocity_iterations: int = typer.Option(
        None, min=1, help="Solver velocity iterations to check (default: the harness's)."
    ),
    rate: int = typer.Option(
        None, min=240, help="Simulation rate to check, in Hz, a multiple of 240 (default: the harness's, 240)."
    ),
    workers: int = typer.Option(1, min=1, help="Simulation worker processes."),
    seed: int = typer.Option(0, help="Seed of the episode lists (not used with --replay)."),
    out: Path = typer.Option(
        None, help="Write the full report, every episode's outcome at both settings, here (JSON)."
    ),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
) -> None:
    """Rerun seeded episodes (both hands, and each hand alone) at the chosen solver settings and at FACTOR x the iterations (or the time step / FACTOR); report the share whose outcome (success, validity, dual-check relabel) is the same. The actions are a scripted policy's, or with --replay those of recorded episodes."""
    from sim_harness.physics_check import CHECK_POLICIES, REFINEMENTS, check_physics, validate_splits
    from sim_harness.scene import PhysicsConfig

    split_list = tuple(s.strip() for s in splits.split(",") if s.strip())
    try:
        validate_splits(split_list)
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="--splits") from None

    tasks = list(tasks or TASK_NAMES)
    unknown = [t for t in tasks if t not in TASK_NAMES]
    if unknown:
        raise typer.BadParameter(
            f"unknown task(s) {', '.join(unknown)}; expected some of {', '.join(TASK_NAMES)}", param_hint="--tasks"
        )
    if policy not in CHECK_POLICIES:
        raise typer.BadParameter(
            f"unknown policy {policy!r}; expected {', '.join(CHECK_POLICIES)}", param_hint="--policy"
        )
    if refine not in REFINEMENTS:
        raise typer.BadParameter(
            f"unknown refinement {refine!r}; expected {', '.join(REFINEMENTS)}", param_hint="--refine"
        )
    if rate is not None and rate % 240:
        raise typer.BadParameter(
            f"the rate must be a multiple of 240 Hz (the primitive's budgets are set at 240 Hz), got {rate}",
            param_hint="--rate",
        )
    default = PhysicsConfig()
    physics = PhysicsConfig(
        timestep=1.0 / rate if rate else default.timestep,
        solver_position_iterations=position_iterations or default.solver_position_iterations,
        solver_velocity_iterations=velocity_iterations or default.solver_velocity_iterations,
    )
    missing = [str(p) for p in replay or [] if not p.exists()]
    if missing:
        raise typer.BadParameter(f"no such file: {', '.join(missing)}", param_hint="--replay")
    if not replay:
        episodes = episodes or 40
    with progress_bar(
        f"check physics {round(1 / physics.timestep)} Hz {physics.solver_position_iterations}/{physics.solver_velocity_iterations} vs {refine} x{factor}",
        total=None,  # known once the episodes are planned (or read)
    ) as update:
        try:
            report = check_physics(
                tasks,
                episodes,
                physics,
                factor,
                policy,
                workers,
                seed,
                progress=lambda d, t: update(d, total=t),
                refine=refine,
                splits=split_list,
                replay=list(replay) if replay else None,
            )
        except ValueError as err:
            if not replay:
                raise
            raise typer.BadParameter(str(err), param_hint="--replay") from err
    for task, row in report["tasks"].items():
        stderr.print(
            f"{task}: agreement {row['agreement']:.3f} over {row['episodes']} episodes of {row['objects']} objects"
            f" (disagreeing: {', '.join(row['disagreeing_objects']) or 'none'}), successes {row['successes']}"
        )
    stderr.print(f"min agreement {report['min_agreement']:.3f}")
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(report, indent=1))
    if json_out:
        print(
            json.dumps(
                {
                    k: report[k]
                    for k in ("tasks", "min_agreement", "policy", "factor", "refine", "splits", "physics")
                    + (("replayed",) if replay else ())
                }
            )
        )


def check_solvable_command(
    task: str = typer.Option(..., help=f"One of {', '.join(TASK_NAMES)}, or 'all'."),
    split: str = typer.Option(
        ..., help=f"One of {', '.join(SPLITS)}, or 'all' (train-test, novel-seen, novel-unseen)."
    ),
    episodes: int = typer.Option(
        100,
        min=1,
        help="Seeded start states per task and split: the first N episodes of `biadapt eval` with the same --seed.",
    ),
    seed: int = typer.Option(0, help="Seed of the episode lists (as for biadapt eval)."),
    workers: int = typer.Option(1, min=1, help="Worker processes."),
    instances: str = typer.Option(
        None, help="Comma-separated instance ids (laptop-3, partnet:Box/100141) instead of the split's."
    ),
    splits: Path = typer.Option(
        None, help="Splits file (default: $BIADAPT_SPLITS, else sim_harness/assets/splits.json)."
    ),
    out: Path = typer.Option(
        None, help="Write one JSON line per episode here: its verdict and what blocks which hand in which phase."
    ),
    json_out: bool = typer.Option(
        False,
        "--json",
        help="Print one JSON object last: {tasks: {task: {split: {clear, episodes, at_rest}}}, min_clear_fraction, "
        "min_rest_fraction}.",
    ),
) -> None:
    """Whether the oracle's grasps can be carried out from each seeded start state, by geometry alone: the hands'
    collision boxes swept through the approach (the part the early-contact check watches, and the rest), the close and
    the pull (the joint carried by the task's required change) against the object's collision shapes (FCL). Beside
    each verdict: whether the start is at rest (left alone for a trial's length, the object moves less than a tenth
    of each success limit). Runs no policy and reads no outcome; see sim_harness/solvable.py."""
    from sim_harness.jsonl import append_json_lines
    from sim_harness.solvable import CHECK_SPLITS, check_solvable

    if task != "all" and task not in TASK_NAMES:
        raise typer.BadParameter(
            f"unknown task {task!r}; expected all or one of {', '.join(TASK_NAMES)}", param_hint="--task"
        )
    if split != "all" and split not in SPLITS:
        raise typer.BadParameter(
            f"unknown split {split!r}; expected all or one of {', '.join(SPLITS)}", param_hint="--split"
        )
    ids = _use_instances_and_splits(instances, splits)
    tasks = list(TASK_NAMES) if task == "all" else [task]
    split_list = list(CHECK_SPLITS) if split == "all" else [split]
    with progress_bar(f"check solvable {task}/{split}", total=episodes * len(tasks) * len(split_list)) as update:
        report = check_solvable(tasks, split_list, episodes, seed, workers, ids, progress=lambda d, t: update(d))
    for name, cells in report["tasks"].items():
        for split_name, cell in cells.items():
            causes = ", ".join(f"{cause} {n}" for cause, n in sorted(cell["blocked_by"].items())) or "none"
            stderr.print(
                f"{name} {split_name}: {cell['clear']} of {cell['episodes']} clear; blocked by {causes}; "
                f"at rest {cell['at_rest']} of {cell['episodes']}"
            )
    stderr.print(
        f"min clear fraction {report['min_clear_fraction']:.3f}, min rest fraction {report['min_rest_fraction']:.3f}"
    )
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text("")
        append_json_lines(out, report["episodes"])
    if json_out:
        print(
            json.dumps(
                {
                    "tasks": {
                        name: {s: {k: c[k] for k in ("clear", "episodes", "at_rest")} for s, c in cells.items()}
                        for name, cells in report["tasks"].items()
                    },
                    "min_clear_fraction": report["min_clear_fraction"],
                    "min_rest_fraction": report["min_rest_fraction"],
                }
            )
        )


def render_views_command(
    out: Path = typer.Option(
        ..., help="Folder for the observations (<category>-<index>-v<view>.npz, with ground truth)."
    ),
    split: list[Split] = typer.Option(
        ..., help="Instances of these splits, over every task's categories (repeatable)."
    ),
    views: int = typer.Option(2, min=1, max=10, help="Camera placements per instance."),
    seed: int = typer.Option(1000, help="View v of instance i is rendered with seed SEED + 10 i + v."),
) -> None:
    """Render keypoint-labelled views for the correspondence evaluation (`biadapt eval-correspondence --obs`)."""
    from sim_harness.assets.splits import load_splits
    from sim_harness.env import BimanualEnv
    from sim_harness.observe import observe_instance

    splits = load_splits()
    todo = sorted({(c, i) for s in split for c, i in _instances_of_split(splits, s.value)})
    out.mkdir(parents=True, exist_ok=True)
    env = BimanualEnv()
    with progress_bar("render-views", total=len(todo) * views) as update:
        for n, (category, index) in enumerate((c, i) for c, i in todo for _ in range(views)):
            view = n % views
            path = out / f"{category}-{index}-v{view}.npz"
            if not path.exists():
                observe_instance(f"{category}-{index}", seed=seed + 10 * index + view, env=env).save(path)
            update(n + 1, path.name)
    stderr.print(f"{len(todo) * views} observations in {out}")


def _instances_of_split(splits, split: str) -> list[tuple[str, int]]:
    return [pair for task in TASK_NAMES for pair in splits.instances_for(task, split)]


def bench_collect_command(
    interactions: int = typer.Option(
        1000, min=10, help="Interactions for the batched protocol (one process, start-up included)."
    ),
    baseline_trials: int = typer.Option(4, min=1, help="Trials under the DualAfford-like protocol."),
    workers: int = typer.Option(1, min=1, help="Workers of the collection (rates are divided by it: per core)."),
    backend: BackendName = typer.Option(
        BackendName["process"],
        help="ray: also run the same collection on Ray actors and report both engines' rates from this one run.",
    ),
    ray_address: str = ray_address_option(),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
) -> None:
    """Valid interactions per second per core, against a DualAfford-like one-process-per-trial protocol (and, with
    --backend ray, on Ray beside the process pool)."""
    from sim_harness.bench import bench_collect

    result = bench_collect(interactions, baseline_trials, workers, make_backend(backend, ray_address))
    for key, value in result.items():
        stderr.print(f"{key}: {value}")
    if json_out:
        print(json.dumps(result))
