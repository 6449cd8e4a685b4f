"""The paper's experiments end to end: assets, collection, training, supporting sets,
few-shot adaptation, evaluation, then tables and figures, all under one run folder.

Each stage leaves its outputs and a done-marker (``<run>/stages/<stage>.done``, timed over
all its attempts: ``experiments.stage_clock``), so a rerun skips finished stages;
evaluation episodes are appended to one JSONL per cell as each start state's episodes end, so a killed run loses only the states in flight (one per worker).
Training and supporting sets run as ``biadapt`` subprocesses: this process never imports
torch, and reaches the models through one local server and the client.
What the cells are: ``experiments.cells``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from biadapt.checkpoint_layout import MODEL_FILE, SUPPORTING_SET_FILE
from biadapt.child_progress import read_progress
from biadapt.configuration import EvaluationSettings
from experiments.adaptation import InteractionLog, adapt_version, adapted_name, adapted_on, explore
from experiments.cells import Cell, adaptations_needed, planned_cells, version_for
from experiments.config import ExperimentConfig, check_run_config, claim_run_dir
from experiments.provenance import record_run_start
from experiments.stage_clock import StageClock
from sim_harness.jsonl import append_json_lines, read_json_lines
from sim_harness.methods import METHODS, OURS
from sim_harness.pool import Backend, engine_session, worker_pool
from sim_harness.progress import progress_bar, stderr

REPO_ROOT = Path(__file__).resolve().parents[1]
PROGRESS_POLL_S = 2.0  # how often a child's progress file is read
STAGES = ("assets", "collect", "train", "supporting-set", "adapt", "evaluate")
NETWORK_VARIANTS = {
    m.network: m.variant for m in METHODS.values() if not m.scripted
}  # "base" -> dualafford, "m2a" -> m-where2act
"""In the order they run (the learned methods' stages are skipped by a rule-only config)."""


# ------------------------------------------------------------------------------ episodes on disk
class EpisodeLog:
    """A cell's finished episodes, one JSON line each, appended and fsynced as they end."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)

    def done(self) -> dict[int, dict]:
        return {int(row["index"]): row for row in read_json_lines(self.path)}

    def append(self, row: dict) -> None:
        append_json_lines(self.path, [row])


def _wait(child: subprocess.Popen, timeout: float | None) -> int | None:
    """The child's exit status, or None if it still runs after ``timeout`` seconds."""
    try:
        return child.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        return None


# ------------------------------------------------------------------------------ the run
def _repo_path(path: str) -> Path:
    """A config's path: absolute, or relative to the repository root."""
    return Path(path) if Path(path).is_absolute() else REPO_ROOT / path


class Experiment:
    """``backend`` says where collection and evaluation workers run, ``reuse_observations``
    whether evaluation renders each start state once (``EvaluationSettings``); neither is part
    of the config: they change no result, so a run may resume with other ones."""

    def __init__(
        self,
        config: ExperimentConfig,
        run_dir: str | Path,
        backend: Backend = Backend(),
        reuse_observations: bool = EvaluationSettings.reuse_observations,
    ):
        self.config = config
        self.backend = backend
        self.reuse_observations = reuse_observations
        if config.splits:  # every stage, worker and child process reads the same splits
            os.environ["BIADAPT_SPLITS"] = str(_repo_path(config.splits))
        self.dir = Path(run_dir)
        self.results_dir = self.dir / "results"
        self.timings: dict[str, float] = {}

    # -- stage bookkeeping
    def _marker(self, stage: str) -> Path:
        return self.dir / "stages" / f"{stage}.done"

    def _stage(self, stage: str, fn) -> None:
        if self._marker(stage).exists():
            stderr.print(f"[dim]{stage}: done before, skipped[/]")
            return
        with StageClock(self._marker(stage).parent, stage) as clock:
            fn()
        marker = clock.marker()
        self.timings[stage] = marker["seconds_all_attempts"]
        self._marker(stage).write_text(json.dumps(marker))

    def run(self, stop_after: str | None = None) -> dict | None:
        """All stages and the report; with ``stop_after`` (one of ``STAGES``), only the stages
        up to it, and no report (``None``): e.g. models trained on a big machine today,
        adaptation and evaluation tomorrow."""
        if stop_after is not None and stop_after not in STAGES:
            raise ValueError(f"stop_after must be one of {', '.join(STAGES)}, not {stop_after!r}")
        claim_run_dir(self.dir, self.config)
        record_run_start(self.dir)
        self._stage("assets", self.build_assets)
        if stop_after == "assets":
            return None
        with engine_session(self.backend):
            self._run_stages(stop_after)
        if stop_after is not None and stop_after != "evaluate":
            return None
        from experiments.report import write_results

        summary = write_results(self)
        self._save_timings()
        return summary

    def report(self) -> dict:
        """Only the report, rewritten from the episodes on disk (any harness: nothing runs)."""
        from experiments.report import write_results

        check_run_config(self.dir, self.config)
        return write_results(self)

    def _run_stages(self, stop_after: str | None) -> None:
        if not self.config.learned and stop_after in ("collect", "train", "supporting-set", "adapt"):
            return  # a rule-only run has none of these
        if self.config.learned:
            for stage, fn in (
                ("collect", self.collect),
                ("train", self.train),
                ("supporting-set", self.supporting_sets),
            ):
                self._stage(stage, fn)
                if stage == stop_after:
                    return
        with self._server() as (url, token):
            if self.config.learned:
                self._stage("adapt", lambda: self.adapt_all(url, token))
                if stop_after == "adapt":
                    return
            self._stage("evaluate", lambda: self.evaluate_all(url, token))

    def _save_timings(self) -> None:
        path = self.dir / "stages" / "timings.json"
        previous = json.loads(path.read_text()) if path.exists() else {}
        path.write_text(json.dumps(previous | self.timings, indent=1))

    # -- stages
    def categories(self) -> list[str]:
        from sim_harness.assets.splits import load_splits

        splits = load_splits()
        return sorted({c for t in self.config.tasks for c in splits.tasks[t].train + splits.tasks[t].novel})

    def build_assets(self) -> None:
        from sim_harness.assets import load_instance
        from sim_harness.assets.partnet import import_folders
        from sim_harness.assets.splits import load_splits

        for spec in self.config.imports:  # cached by content: a rerun converts nothing
            result = import_folders(
                [_repo_path(p) for p in spec["paths"]], spec["category"], spec.get("task"), spec.get("scale", "auto")
            )
            for error in result["errors"]:
                stderr.print(f"[yellow]not imported[/] {error['path']}: {error['error']}")
        instances = load_splits().all_instance_ids(self.categories())
        with progress_bar("assets", total=len(instances)) as update:
            for done, instance_id in enumerate(instances, 1):
                load_instance(instance_id)
                update(done)

    def collect(self) -> None:
        from sim_harness.collect import CollectConfig, collect

        c = self.config.collect
        for task in self.config.tasks:
            config = CollectConfig(
                task=task,
                n_interactions=c.n_interactions,
                interactions_per_state=c.interactions_per_state,
                workers=c.workers,
                seed=self.config.seed,
            )
            with progress_bar(f"collect {task}", total=-(-c.n_interactions // c.interactions_per_state)) as update:
                collect(
                    config,
                    self.dir / "data" / task,
                    progress=lambda done, total, n, valid: update(done, f"{valid} valid"),
                    backend=self.backend,
                )

    def _biadapt(self, *args: str, log: str, progress: Callable[[dict], None] | None = None) -> None:
        """A ``biadapt`` subcommand in a child process (the models live there, not here); its
        output goes to ``<run>/logs/<log>.log``. With ``progress``, the child gets
        ``--progress-file`` and ``progress(state)`` is called with what it last wrote."""
        log_path = self.dir / "logs" / f"{log}.log"
        log_path.parent.mkdir(parents=True, exist_ok=True)
        state_path = log_path.with_suffix(".progress.json")
        state_path.unlink(missing_ok=True)
        command = [sys.executable, "-m", "biadapt.cli", *args]
        if progress is not None:
            command += ["--progress-file", str(state_path)]
        with log_path.open("w") as out:
            child = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, text=True)
            try:
                while (returncode := _wait(child, PROGRESS_POLL_S if progress else None)) is None:
                    state = read_progress(state_path)
                    if state is not None and progress is not None:
                        progress(state)
            except BaseException:  # interrupted: the child stops with this process
                child.terminate()
                child.wait()
                raise
        state_path.unlink(missing_ok=True)
        if returncode != 0:
            tail = log_path.read_text()[-3000:]
            raise RuntimeError(f"{' '.join(args[:2])} failed ({returncode}; {log_path}):\n{tail}")

    def models_needed(self) -> list[str]:
        """The trained networks the config's rows use: ``base`` always, ``m2a`` for M-Where2Act."""
        models = {OURS.network}
        models |= {METHODS[m].network for m in self.config.table1 if m in METHODS and not METHODS[m].scripted}
        return sorted(models)

    def checkpoint_dir(self, model: str, task: str) -> Path:
        return self.dir / "models" / f"{model}-{task}"

    def train(self) -> None:
        jobs = [(m, task) for task in self.config.tasks for m in self.models_needed()]
        with tempfile.TemporaryDirectory() as tmp, progress_bar("train", total=len(jobs)) as update:
            settings = Path(tmp) / "train.json"  # the config's TrainSettings, whole: no field re-spelled as a flag
            settings.write_text(json.dumps(dataclasses.asdict(self.config.train)))
            for done, (model, task) in enumerate(jobs, 1):
                out = self.checkpoint_dir(model, task)
                update(done - 1, f"{model}-{task}")
                if not (out / MODEL_FILE).exists():
                    name = f"{model}-{task}"

                    def show(state: dict, name: str = name, done: int = done) -> None:
                        update(done - 1, f"{name}: {state['phase']} {state['step']}/{state['steps']}")

                    self._biadapt(*self.train_args(model, task, settings), log=f"train-{name}", progress=show)
                update(done, f"{model}-{task}")

    def train_args(self, model: str, task: str, settings: Path) -> list[str]:
        """``biadapt train``'s arguments for one network of one task, its settings in the file ``settings``."""
        options = {
            "--task": task,
            "--data": str(self.dir / "data" / task),
            "--out": str(self.checkpoint_dir(model, task)),
            "--variant": NETWORK_VARIANTS[model],
            "--seed": str(self.config.seed),
            "--settings": str(settings),
        }
        return ["train", *(word for option in options.items() for word in option)]

    def supporting_sets(self) -> None:
        for task in self.config.tasks:
            out = self.dir / "support" / task
            if (out / SUPPORTING_SET_FILE).exists():
                continue
            args = [
                "supporting-set",
                "build",
                "--task",
                task,
                "--data",
                str(self.dir / "data" / task),
                "--out",
                str(out),
                "--seed",
                str(self.config.seed),
            ]
            if self.config.max_sources:
                args += ["--max-sources", str(self.config.max_sources)]
            with stderr.status(f"supporting set {task}"):
                self._biadapt(*args, log=f"supporting-set-{task}")

    def _server(self):
        from contextlib import nullcontext

        from sim_harness.serving import local_server

        if not self.config.learned:
            return nullcontext((None, None))
        return local_server([], self.dir / "support", torch_threads=self.config.train.threads)

    def _import_bases(self, url: str, token: str | None) -> None:
        from client import BiAdaptClient
        from contract.bundle import pack_checkpoint_dir

        with BiAdaptClient(url, token=token, timeout=300.0) as client:
            have = {v.name for v in client.checkpoints().versions}
            for task in self.config.tasks:
                for model in self.models_needed():
                    name = f"{model}-{task}"
                    if name not in have:
                        client.import_checkpoint(pack_checkpoint_dir(self.checkpoint_dir(model, task)), name)

    def adapt_all(self, url: str, token: str) -> None:
        """The loop per (contact source, task) over all the task's novel categories (the
        budget is the task's total), then /adapt per budget (and per part, for the
        ablation rows)."""
        from client import BiAdaptClient

        self._import_bases(url, token)
        from sim_harness.env import BimanualEnv

        needed = adaptations_needed(self.config)
        env = BimanualEnv(self.config.robot_env)
        with BiAdaptClient(url, token=token, timeout=300.0) as client:
            for (contacts, task), versions in sorted(needed.items()):
                base = f"base-{task}"
                log = InteractionLog(self.dir / "adapt" / contacts / task)
                with progress_bar(f"adapt {contacts} {task}", total=self.config.adapt.budget) as update:
                    rows = explore(
                        client,
                        env,
                        task,
                        contacts,
                        self.config.adapt,
                        log,
                        progress=lambda d, t: update(d),
                        version=base,
                    )
                for budget, part in sorted((b, p) for b, p in versions if b > 0):
                    name = adapted_name(contacts, task, budget, part=part)
                    with stderr.status(
                        f"/adapt {name} ({sum(r['success'] for r in rows[:budget])}/{budget} successes)"
                    ):
                        adapt_version(
                            client, base, task, adapted_on(task), log, budget, name, self.config.adapt, contacts, part
                        )

    def evaluate_all(self, url: str | None, token: str | None) -> None:
        """Every planned cell's missing episodes; each request names the version that answers
        it (``version_for``), so the server's active versions are never switched.  The cells
        share their episodes (same task, split and seed: same instance, start state and
        camera), so the work goes out one start state at a time: a worker runs all of a
        state's cells back to back and, with ``reuse_observations``, renders it once."""
        from sim_harness.evaluate import EvalWorkerInit, PolicySpec, plan_episodes, run_items

        if url:
            self._import_bases(url, token)
            self._import_adapted(url, token)
        cells = planned_cells(self.config)
        from sim_harness.recording import RecordConfig

        every = self.config.eval.record_every
        record = RecordConfig(str(self.dir / "videos"), every) if every else None
        logs = {cell: EpisodeLog(self.episode_path(cell)) for cell in cells}
        by_state: dict[object, list] = {}  # Episode -> its cells' items, in the cells' order
        for cell, n in cells.items():
            finished = logs[cell].done()
            for episode in plan_episodes(cell.task, cell.split, n, self.config.seed):
                if episode.index not in finished:
                    version = version_for(cell, episode)
                    item = ((cell, version), PolicySpec(cell.policy, url, version), episode, cell.key)
                    by_state.setdefault(episode, []).append(item)
        with worker_pool(
            EvalWorkerInit(self.config.robot_env, record, self.reuse_observations),
            run_items,
            self.config.eval.workers,
            self.backend,
        ) as pool:
            total = sum(cells.values())
            done_total = total - sum(len(items) for items in by_state.values())
            with progress_bar("evaluate", total=total) as update:
                update(done_total)
                for rows in pool.imap_unordered(list(by_state.values())):
                    for (cell, version), row in rows:
                        logs[cell].append({**row, "version": version})
                        done_total += 1
                        update(done_total, cell.key)

    def _import_adapted(self, url: str, token: str | None) -> None:
        """Adapted versions kept on disk, back into a fresh server (a resumed run)."""
        from client import BiAdaptClient

        with BiAdaptClient(url, token=token, timeout=300.0) as client:
            have = {v.name for v in client.checkpoints().versions}
            for bundle in sorted((self.dir / "adapt").glob("*/*/bundles/*.tar")):
                if bundle.stem not in have:
                    client.import_checkpoint(bundle.read_bytes(), bundle.stem)

    def episode_path(self, cell: Cell) -> Path:
        return self.dir / "episodes" / f"{cell.key}.jsonl"

    def cell_results(self, cell: Cell, n: int) -> list[dict]:
        """The first ``n`` episodes of a cell (raises if the cell is incomplete)."""
        done = EpisodeLog(self.episode_path(cell)).done()
        missing = [i for i in range(n) if i not in done]
        if missing:
            raise RuntimeError(f"cell {cell.key} lacks episodes {missing[:5]}: rerun the experiment to finish it")
        return [done[i] for i in range(n)]
