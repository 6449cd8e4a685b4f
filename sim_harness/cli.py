"""``biadapt`` commands of the simulation harness: assets, collect, eval, demo, bench collect."""

from __future__ import annotations

import json
import time
from enum import Enum
from pathlib import Path

import typer

from biadapt.tasks import TASK_NAMES
from sim_harness.progress import progress_bar, stderr

SPLITS = ("train", "train-test", "novel-seen", "novel-unseen")
Split = Enum("Split", {s.replace("-", "_"): s for s in SPLITS}, type=str)
TaskName = Enum("TaskName", {t: t for t in TASK_NAMES}, type=str)


def register(app: typer.Typer, bench: typer.Typer) -> None:
    from sim_harness.assets.cli import register_assets

    register_assets(app)
    app.command("collect")(collect_command)
    app.command("eval")(eval_command)
    app.command("demo")(demo_command)
    bench.command("collect")(bench_collect_command)
    check = typer.Typer(help="Checks of the simulation itself.", no_args_is_help=True)
    app.add_typer(check, name="check")
    check.command("physics")(check_physics_command)


def collect_command(
    task: TaskName = typer.Option(..., help="Task to collect interactions for."),
    out: Path = typer.Option(..., help="Dataset directory (created, or resumed/appended)."),
    split: Split = typer.Option(Split.train, help="Which instances to use."),
    n: int = typer.Option(1000, min=1, help="Total interactions wanted in the dataset."),
    workers: int = typer.Option(1, min=1, help="Worker processes (each keeps its own scene)."),
    per_state: int = typer.Option(20, min=1, help="Interactions per rendered object state."),
    seed: int = typer.Option(0, help="Seed of the whole collection."),
    dual_check: bool = typer.Option(True, help="Relabel successes that one hand alone achieves."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
) -> None:
    """Offline two-gripper interactions (DualAfford-style random samples mixed with perturbed ground-truth grasps) written as a resumable dataset."""
    from sim_harness.collect import CollectConfig, collect
    from sim_harness.dataset import DatasetMismatch

    config = CollectConfig(task=task.value, split=split.value, n_interactions=n, interactions_per_state=per_state,
                           workers=workers, seed=seed, dual_check=dual_check)
    started = time.perf_counter()
    with progress_bar(f"collect {task.value}", total=-(-n // per_state)) as update:
        def report(done, total, n_done, n_valid):
            rate = n_valid / max(time.perf_counter() - started, 1e-9)
            update(done, f"{n_done} interactions, {n_valid} valid, {rate:.1f} valid/s")

        try:
            counts = collect(config, out, progress=report)
        except DatasetMismatch as err:  # appending to another task's dataset: refuse, lose nothing
            raise typer.BadParameter(str(err), param_hint="--out") from None
    summary = {"out": str(out), **counts}
    stderr.print(f"wrote {counts['interactions']} interactions ({counts['valid']} valid, {counts['successes']} successes) to {out}")
    if json_out:
        print(json.dumps(summary))


def eval_command(
    policy: str = typer.Option("heuristic", help="heuristic (rules on ground-truth part poses) | oracle (each object's annotated grasps) | ours | dualafford | m-where2act (learned ones need --server or --checkpoint)."),
    task: str = typer.Option(..., help=f"One of {', '.join(TASK_NAMES)}, or 'all'."),
    split: Split = typer.Option(Split.train_test, help="train-test is the paper's Table II 'Train' column."),
    episodes: int = typer.Option(100, min=1, help="Episodes per task (a fixed, seeded list)."),
    workers: int = typer.Option(1, min=1, help="Simulation worker processes."),
    seed: int = typer.Option(0, help="Seed of the episode list."),
    server: str = typer.Option(None, help="URL of a running Bi-Adapt server for learned policies."),
    checkpoint: list[Path] = typer.Option(None, help="Checkpoint folder(s) to serve locally when no --server is given."),
    supporting_set: Path = typer.Option(None, help="Supporting-set folder (<dir>/<task>/) for --policy ours on a local server."),
    dual_check: bool = typer.Option(True, help="Relabel successes that one hand alone achieves."),
    out: Path = typer.Option(None, help="Write the raw per-episode results here (JSON)."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
) -> None:
    """Success rate of a policy, with the number of trials and a 95% interval."""
    from contextlib import nullcontext

    from sim_harness.evaluate import SCRIPTED_POLICIES, PolicySpec, evaluate
    from sim_harness.serving import local_server

    from client.bundle import BUNDLE_FILES
    from sim_harness.remote_policy import LEARNED_POLICIES

    if policy not in (*SCRIPTED_POLICIES, *LEARNED_POLICIES):
        raise typer.BadParameter(f"unknown policy {policy!r}; expected {', '.join((*SCRIPTED_POLICIES, *LEARNED_POLICIES))}",
                                 param_hint="--policy")
    if task != "all" and task not in TASK_NAMES:
        raise typer.BadParameter(f"unknown task {task!r}; expected all or one of {', '.join(TASK_NAMES)}", param_hint="--task")
    tasks = list(TASK_NAMES) if task == "all" else [task]
    scripted = policy in SCRIPTED_POLICIES
    if not scripted and not server and not checkpoint:
        raise typer.BadParameter(f"policy {policy!r} needs --server URL or --checkpoint DIR", param_hint="--policy")
    for folder in checkpoint or []:
        missing = [name for name in BUNDLE_FILES if not (folder / name).is_file()]
        if missing:
            raise typer.BadParameter(f"{folder} is not a checkpoint folder (missing {', '.join(missing)})", param_hint="--checkpoint")
    serving = local_server(checkpoint, supporting_set) if not scripted and not server else nullcontext((server, None))
    summaries = {}
    with serving as (url, _):
        spec = PolicySpec(name=policy, server_url=url)
        for name in tasks:
            with progress_bar(f"eval {policy} {name}/{split.value}", total=episodes) as update:
                result = evaluate(spec, name, split.value, episodes, workers=workers, seed=seed, progress=lambda d, t: update(d),
                                  dual_check=dual_check)
            lo, hi = result["ci95"]
            stderr.print(f"{policy} {name} {split.value}: {100 * result['success_rate']:.1f}% of {result['episodes']} "
                         f"(95% CI {100 * lo:.1f}-{100 * hi:.1f}), {result['valid']} valid")
            summaries[name] = result
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(summaries, indent=1))
    if json_out:
        brief = {name: {k: v for k, v in r.items() if k != "results"} for name, r in summaries.items()}
        print(json.dumps(brief[tasks[0]] if len(tasks) == 1 else {"tasks": brief}))


def demo_command(
    out: Path = typer.Option(Path("out/demo"), help="Where the table, raw results and pictures go."),
    episodes: int = typer.Option(20, min=1, help="Episodes per task."),
    workers: int = typer.Option(2, min=1),
    policy: str = typer.Option("heuristic", help="Scripted policy: heuristic (rules on part poses) | oracle (annotated grasps)."),
) -> None:
    """A scripted policy on every task's held-out training instances: a table, a chart, and a picture of both hands at their contact points (the second half of make demo)."""
    from sim_harness.demo import run_demo
    from sim_harness.evaluate import SCRIPTED_POLICIES

    if policy not in SCRIPTED_POLICIES:
        raise typer.BadParameter(f"unknown policy {policy!r}; expected {', '.join(SCRIPTED_POLICIES)}", param_hint="--policy")
    run_demo(out, episodes=episodes, workers=workers, policy=policy)


def check_physics_command(
    episodes: int = typer.Option(40, min=1, help="Seeded episodes per task (cycling train-test, novel-seen, novel-unseen)."),
    tasks: list[str] = typer.Option(None, "--tasks", help=f"Tasks to check (repeat the option); default all: {', '.join(TASK_NAMES)}."),
    factor: int = typer.Option(4, min=2, help="The reference runs this many times the chosen solver iterations."),
    policy: str = typer.Option("heuristic", help="Scripted policy that acts: heuristic | oracle."),
    position_iterations: int = typer.Option(None, min=1, help="Solver position iterations to check (default: the harness's)."),
    velocity_iterations: int = typer.Option(None, min=1, help="Solver velocity iterations to check (default: the harness's)."),
    workers: int = typer.Option(1, min=1, help="Simulation worker processes."),
    seed: int = typer.Option(0, help="Seed of the episode lists."),
    out: Path = typer.Option(None, help="Write the full report, every episode's outcome at both settings, here (JSON)."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
) -> None:
    """Rerun seeded episodes (both hands, and each hand alone) at the chosen solver iterations and at FACTOR x them; report the share whose outcome (success, validity, dual-check relabel) is the same."""
    from sim_harness.physics_check import CHECK_POLICIES, check_physics
    from sim_harness.scene import PhysicsConfig

    tasks = list(tasks or TASK_NAMES)
    unknown = [t for t in tasks if t not in TASK_NAMES]
    if unknown:
        raise typer.BadParameter(f"unknown task(s) {', '.join(unknown)}; expected some of {', '.join(TASK_NAMES)}", param_hint="--tasks")
    if policy not in CHECK_POLICIES:
        raise typer.BadParameter(f"unknown policy {policy!r}; expected {', '.join(CHECK_POLICIES)}", param_hint="--policy")
    default = PhysicsConfig()
    physics = PhysicsConfig(solver_position_iterations=position_iterations or default.solver_position_iterations,
                            solver_velocity_iterations=velocity_iterations or default.solver_velocity_iterations)
    with progress_bar(f"check physics {physics.solver_position_iterations}/{physics.solver_velocity_iterations} vs x{factor}",
                      total=2 * episodes * len(tasks)) as update:
        report = check_physics(tasks, episodes, physics, factor, policy, workers, seed, progress=lambda d, t: update(d))
    for task, row in report["tasks"].items():
        stderr.print(f"{task}: agreement {row['agreement']:.3f} over {row['episodes']} episodes, successes {row['successes']}")
    stderr.print(f"min agreement {report['min_agreement']:.3f}")
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(report, indent=1))
    if json_out:
        print(json.dumps({k: report[k] for k in ("tasks", "min_agreement", "policy", "factor", "physics")}))


def bench_collect_command(
    interactions: int = typer.Option(1000, min=10, help="Interactions for the batched protocol (one process, start-up included)."),
    baseline_trials: int = typer.Option(4, min=1, help="Trials under the DualAfford-like protocol."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
) -> None:
    """Valid interactions per second per core, against a DualAfford-like one-process-per-trial protocol."""
    from sim_harness.bench import bench_collect

    result = bench_collect(interactions, baseline_trials)
    for key, value in result.items():
        stderr.print(f"{key}: {value}")
    if json_out:
        print(json.dumps(result))
