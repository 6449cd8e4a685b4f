"""``biadapt experiment`` (the paper's experiments in one resumable command),
``biadapt adapt`` (the few-shot loop on one novel category) and ``biadapt adaptation-study``
(fine-tuning recipes judged offline on a run's loops)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import typer

from biadapt.configuration import EvaluationSettings, FinetuneRecipe
from experiments.adaptation_study import StudyConfig
from sim_harness.cli import BackendName, backend_option, make_backend, ray_address_option
from sim_harness.progress import progress_bar, stderr


def register(app: typer.Typer, bench: typer.Typer) -> None:
    app.command("experiment")(experiment_command)
    app.command("adapt")(adapt_command)
    app.command("compare")(compare_command)
    app.command("adaptation-study")(adaptation_study_command)


def experiment_command(
    config: Path = typer.Option(..., help="Experiment config (JSON), e.g. configs/smoke.json or configs/paper.json."),
    run_dir: Path = typer.Option(
        None, help="Run folder (default runs/<config name>); rerun the same command to resume."
    ),
    backend: BackendName = backend_option(),
    ray_address: str = ray_address_option(),
    stop_after: str = typer.Option(
        None,
        help="Run the stages up to this one and stop, without a report: assets | collect | "
        "train | supporting-set | adapt | evaluate (rerun without it to go on).",
    ),
    report_only: bool = typer.Option(
        False,
        "--report-only",
        help="Only rewrite <run>/results/ from the episodes on disk "
        "(runs no stage, so it also serves folders from an earlier harness).",
    ),
    reuse_observations: bool = typer.Option(
        EvaluationSettings.reuse_observations,
        "--reuse-observations/--render-every-episode",
        help="Evaluation renders each (task, instance, seed) start state once and gives its observation "
        "to every method, budget and variant; the physics still runs per episode, so no record changes.",
    ),
    seeds: str = typer.Option(
        None,
        help="Comma-separated subset of the config's seeds to run and pool (default: all of them), e.g. one "
        "seed per working session, then --report-only --seeds 0,1,2,3,4 pools them.",
    ),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object (Table I, n, goals, paths) last."),
) -> None:
    """Assets, collection, training, supporting sets, adaptation and evaluation; tables with
    n and 95% intervals, figures and raw JSON in <run>/results/.  With "seeds" in the config,
    each seed runs it all in <run>/seed-<s>/ and <run>/results/ pools them (per-seed rates
    beside each cell, paired tests pooled and per seed).  Resumes after an interruption."""
    from experiments.config import load_config
    from experiments.pipeline import STAGES
    from experiments.replicates import open_experiment

    try:
        cfg = load_config(config)
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="--config") from None
    if stop_after is not None and stop_after not in STAGES:
        raise typer.BadParameter(f"one of {', '.join(STAGES)}", param_hint="--stop-after")
    if stop_after is not None and report_only:
        raise typer.BadParameter(
            "--report-only runs no stage, so there is none to stop after", param_hint="--stop-after"
        )
    run_dir = run_dir or Path("runs") / cfg.name
    started = time.perf_counter()
    try:
        chosen = _csv(seeds, int, "--seeds") if seeds is not None else None
        experiment = open_experiment(cfg, run_dir, make_backend(backend, ray_address), reuse_observations, chosen)
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="--seeds") from None
    if report_only:
        try:
            summary = experiment.report()
        except (ValueError, RuntimeError) as err:  # another config in the folder; an unfinished cell
            raise typer.BadParameter(str(err), param_hint="--run-dir") from None
    else:
        summary = experiment.run(stop_after)
    if summary is None:
        stderr.print(
            f"stopped after {stop_after} in {run_dir} ({time.perf_counter() - started:.0f} s); rerun without --stop-after to go on"
        )
        return
    summary["wall_seconds"] = time.perf_counter() - started
    stderr.print((Path(summary["results"]) / "tables.md").read_text(), markup=False)  # markdown, not rich markup
    stderr.print(f"results in {summary['results']} ({summary['wall_seconds']:.0f} s this invocation)")
    if json_out:
        print(json.dumps(summary))


def compare_command(
    before: Path = typer.Argument(..., help="Run folder of the earlier run (e.g. runs/paper-cpu)."),
    after: Path = typer.Argument(..., help="Run folder of the later run of the same config and seeds."),
    out: Path = typer.Option(None, help="Folder for compare.md, compare.json and compare.png (default AFTER/compare)."),
    seeds: str = typer.Option(None, help="Comma-separated seeds to pool (default: every seed both runs have)."),
    json_out: bool = typer.Option(False, "--json", help="Print compare.json's object last."),
) -> None:
    """Two runs of the same episodes (e.g. before and after a harness change), cell by cell:
    each run's rate with its Wilson interval and per-seed rates, and the exact McNemar test on
    the episodes where exactly one of the two runs succeeded."""
    from experiments.compare import compare_runs, markdown, write_comparison

    try:
        chosen = [int(s) for s in seeds.split(",")] if seeds else None
        comparison = compare_runs(before, after, chosen)
    except (ValueError, RuntimeError) as err:
        raise typer.BadParameter(str(err), param_hint="BEFORE / AFTER / --seeds") from None
    out = out or after / "compare"
    write_comparison(comparison, out)
    stderr.print(markdown(comparison), markup=False)
    stderr.print(f"written to {out}")
    if json_out:
        print(json.dumps(comparison))


def _listed(values: tuple) -> str:
    """A grid's default as its option spells it (1e-4, not 0.0001)."""
    return ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in values)


def _csv(text: str, kind: type, option: str) -> tuple:
    try:
        return tuple(kind(v.strip()) for v in text.split(",") if v.strip())
    except ValueError:
        raise typer.BadParameter(
            f"expected comma-separated {kind.__name__} values, got {text!r}", param_hint=option
        ) from None


def adaptation_study_command(
    run: Path = typer.Option(
        ...,
        help="A run's seed folder (e.g. runs/paper-cpu/seed-0, or a single-seed run): loops under "
        "adapt/<contacts>/<task>/, base checkpoints under models/, offline data under data/<task>/. Only read.",
    ),
    out: Path = typer.Option(..., help="Folder for config.json, results.json (raw, per-trial scores) and table.md."),
    tasks: str = typer.Option(None, help="Comma-separated tasks (default: every task with a complete loop)."),
    contacts: str = typer.Option(_listed(StudyConfig.contacts), help="Comma-separated loops' contact sources."),
    steps: str = typer.Option(_listed(StudyConfig.steps), help="Grid: comma-separated fine-tuning steps."),
    lr: str = typer.Option(_listed(StudyConfig.lrs), help="Grid: comma-separated learning rates."),
    regularisers: str = typer.Option(
        _listed(StudyConfig.regularisers),
        help="Grid: comma-separated anchor | l2 | none | rehearsal (offline training trials of the task "
        "mixed into every step, weighted by the reg weight, no other regulariser).",
    ),
    reg_weights: str = typer.Option(
        _listed(StudyConfig.reg_weights), help="Grid: comma-separated regulariser weights."
    ),
    rehearsal_batch: int = typer.Option(
        StudyConfig.rehearsal_batch, min=1, help="Offline trials per step with rehearsal."
    ),
    bootstrap: int = typer.Option(
        StudyConfig.bootstrap, min=100, help="Bootstrap resamples (over the loop's trials) per interval."
    ),
    seed: int = typer.Option(StudyConfig.seed, help="Seed of the fine-tuning, the scoring and the bootstrap."),
    threads: int = typer.Option(1, min=1, help="torch CPU threads."),
    json_out: bool = typer.Option(False, "--json", help="Print the pooled per-recipe summary as JSON last."),
) -> None:
    """Fine-tuning recipes judged offline on a run's adaptation loops (no server, no
    simulation): per complete loop and recipe of the grid, the critics' AUC against the
    loop's outcomes, in-sample and leave-one-seen-instance-out, beside the base model's,
    with bootstrap intervals and the loop's outcome counts (experiments/adaptation_study.py)."""
    import torch

    from experiments.adaptation_study import run_study

    torch.set_num_threads(threads)
    try:
        config = StudyConfig(
            steps=_csv(steps, int, "--steps"),
            lrs=_csv(lr, float, "--lr"),
            regularisers=_csv(regularisers, str, "--regularisers"),
            reg_weights=_csv(reg_weights, float, "--reg-weights"),
            contacts=_csv(contacts, str, "--contacts"),
            tasks=_csv(tasks, str, "--tasks") if tasks else None,
            rehearsal_batch=rehearsal_batch,
            bootstrap=bootstrap,
            seed=seed,
        )
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="--steps / --lr / --regularisers / --reg-weights") from None
    if not run.is_dir():
        raise typer.BadParameter(f"{run} is not a folder", param_hint="--run")
    with progress_bar(f"fits on {run}", total=0) as update:
        try:
            summary = run_study(run, out, config, lambda d, t, what: update(d, info=what, total=t))
        except (ValueError, FileNotFoundError) as err:
            raise typer.BadParameter(str(err), param_hint="--run") from None
    stderr.print((out / "table.md").read_text(), markup=False)
    stderr.print(f"written to {out}")
    if json_out:
        print(json.dumps(summary["pooled"]))


def adapt_command(
    task: str = typer.Option(..., help="Task to adapt."),
    category: str = typer.Option(
        None, help="Only this novel category of the task (default: all of them share the budget)."
    ),
    out: Path = typer.Option(..., help="Folder for the interaction log and the adapted bundle (resumable)."),
    server: str = typer.Option(None, help="URL of a running server (its active version for TASK is the base)."),
    token: str = typer.Option(None, envvar="BIADAPT_TOKEN", help="Bearer token of --server (needed by /adapt)."),
    checkpoint: Path = typer.Option(None, help="Base checkpoint to serve locally when no --server is given."),
    supporting_set: Path = typer.Option(None, help="Supporting-set folder (<dir>/<task>/) for a local server."),
    contacts: str = typer.Option(
        "mapped", help="mapped (/map candidates: Ours) | affordance (affordance heads: DualAfford)."
    ),
    budget: int = typer.Option(
        50, min=1, help="Interactions before /adapt, in all (over the task's novel categories)."
    ),
    exploration: str = typer.Option(
        "softmax",
        help="softmax (P proportional to score ** (1/temperature)) | epsilon (a random one of the top-k with chance epsilon).",
    ),
    temperature: float = typer.Option(
        1.0, min=1e-6, help="softmax: 1 matches the critics' probabilities, towards 0 greedy."
    ),
    epsilon: float = typer.Option(
        0.2, min=0.0, max=1.0, help="epsilon: chance of executing a random one of the top-k instead of the best."
    ),
    top_k: int = typer.Option(16, min=1, help="Ranked actions the exploration rule chooses among."),
    greedy_after: int = typer.Option(
        None,
        min=0,
        help="Interactions from this index on execute the best-ranked action (the rule explores before; "
        "default: it explores throughout).",
    ),
    feasible_only: bool = typer.Option(
        False,
        help="The rule chooses among the top-k actions that pass the client's feasibility check on the "
        "observed cloud (client.feasibility; all of them when none does).",
    ),
    perturbations: int = typer.Option(1, min=0, help="Local variants of each mapped pair asked of /map."),
    orientations: int = typer.Option(2, min=1, help="Orientations per contact asked of /propose."),
    steps: int = typer.Option(FinetuneRecipe.steps, min=1, help="Fine-tuning steps."),
    lr: float = typer.Option(FinetuneRecipe.lr),
    regulariser: str = typer.Option(
        FinetuneRecipe.regulariser, help="What holds the fine-tuned weights near the base: anchor | l2 | none."
    ),
    reg_weight: float = typer.Option(FinetuneRecipe.reg_weight, min=0.0, help="Weight of the regulariser."),
    invalid_negatives: bool = typer.Option(
        FinetuneRecipe.invalid_negatives,
        help="Invalid trials teach the critics as failures (--no-invalid-negatives: left out).",
    ),
    push_weight: float = typer.Option(
        FinetuneRecipe.push_weight, min=0.0, help="How hard the proposals are pushed away from failed orientations."
    ),
    rehearsal_weight: float = typer.Option(
        FinetuneRecipe.rehearsal_weight,
        min=0.0,
        help="> 0: each step also learns the base checkpoint's stored offline trials, with this weight "
        "(the base needs a rehearsal sample: `biadapt rehearsal-sample`); 0: off.",
    ),
    add_sources: bool = typer.Option(
        True,
        help="With mapped contacts, the successes' observed contacts join the supporting set in the "
        "adapted version (--no-add-sources: only the networks adapt).",
    ),
    seed: int = typer.Option(0),
    episodes: int = typer.Option(
        0, min=0, help="Then evaluate base and adapted versions on this many novel-unseen episodes."
    ),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
) -> None:
    """The few-shot loop (observe, /map, /propose, act by the exploration rule, record), then
    /adapt; the adapted checkpoint is kept as a bundle in OUT/bundles/."""
    from contextlib import nullcontext

    from experiments.adaptation import AdaptConfig
    from sim_harness.serving import local_server

    if not server and not checkpoint:
        raise typer.BadParameter("give --server URL (with --token) or --checkpoint DIR", param_hint="--server")
    try:
        config = AdaptConfig(
            budget=budget,
            exploration=exploration,
            temperature=temperature,
            epsilon=epsilon,
            top_k=top_k,
            greedy_after=greedy_after,
            feasible_only=feasible_only,
            perturbations=perturbations,
            orientations=orientations,
            steps=steps,
            lr=lr,
            regulariser=regulariser,
            reg_weight=reg_weight,
            invalid_negatives=invalid_negatives,
            push_weight=push_weight,
            rehearsal_weight=rehearsal_weight,
            add_sources=add_sources,
            seed=seed,
        )
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="--exploration / --regulariser") from None
    serving = nullcontext((server, token)) if server else local_server([checkpoint], supporting_set)
    with serving as (url, tok):
        summary = run_adapt(url, tok, task, category, contacts, config, out, episodes)
    stderr.print(f"{summary['base']} -> {summary['adapted']}: {summary['successes']}/{budget} successful interactions")
    for name in ("base_eval", "adapted_eval"):
        if name in summary:
            stderr.print(f"{name}: {100 * summary[name]['success_rate']:.1f}% of {summary[name]['episodes']}")
    if json_out:
        print(json.dumps(summary))


def run_adapt(
    url: str, token: str | None, task: str, category: str, contacts: str, config, out: Path, episodes: int = 0
) -> dict:
    """One (task, category) through the loop and /adapt; optionally evaluated before and after."""
    from client import BiAdaptClient
    from experiments.adaptation import (
        InteractionLog,
        adapt_version,
        adapted_name,
        adapted_on,
        category_episodes,
        evaluate_version,
        exploration_summary,
        explore,
    )
    from sim_harness.env import BimanualEnv
    from sim_harness.evaluate import summarise
    from sim_harness.methods import method_for_contacts

    env = BimanualEnv()
    log = InteractionLog(out)
    with BiAdaptClient(url, token=token, timeout=300.0) as client:
        base = client.checkpoints().active.get(task)
        if base is None:
            raise typer.BadParameter(f"the server has no active version for {task!r}")
        with progress_bar(f"adapt {contacts} {task}/{category or 'all'}", total=config.budget) as update:
            rows = explore(
                client, env, task, contacts, config, log, category, progress=lambda d, t: update(d), version=base
            )
        name = adapted_name(contacts, task, config.budget, category)
        with stderr.status(f"/adapt {name}"):
            adapt_version(client, base, task, adapted_on(task, category), log, config.budget, name, config, contacts)
        summary = {
            "task": task,
            "category": category,
            "contacts": contacts,
            "base": base,
            "adapted": name,
            "interactions": len(rows),
            "successes": sum(r["success"] for r in rows),
            "valid": sum(r["valid"] for r in rows),
            "exploration": exploration_summary(rows),
            "bundle": str(log.dir / "bundles" / f"{name}.tar"),
        }
        if episodes:
            policy = method_for_contacts(contacts).name
            plan = category_episodes(task, "novel-unseen", category, episodes, config.seed)
            for key, version in (("base_eval", base), ("adapted_eval", name)):
                summary[key] = summarise(evaluate_version(url, env, version, policy, plan))
        client.activate(name)  # what `biadapt adapt` is for: the adapted version serves from now on
        summary["active"] = client.checkpoints().active[task]
    return summary
