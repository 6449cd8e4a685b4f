"""One experiment replicated over several seeds, and the pooled report.

A single seed cannot carry a conclusion: the training seed moves a cell by more than its
episode interval.  With ``"seeds": [0, 1, 2]`` in a config, each seed runs the whole
pipeline in ``<run>/seed-<s>/`` (its collection, training, supporting set, adaptation loop
and evaluation episodes all drawn from that seed) with its own per-seed results, and
``<run>/results/`` pools them: every cell's episodes of all seeds together (Wilson
interval over all of them) with the per-seed rates beside it, and the paired tests pooled
(the discordant episodes of every seed together) and per seed.  Rerunning the command
resumes whichever seed stopped; a subset of the seeds (``biadapt experiment --seeds``) runs
and pools only those, so a run longer than a working session can go one seed at a time.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from biadapt.configuration import EvaluationSettings
from experiments.cells import Cell
from experiments.config import ExperimentConfig, check_run_config, claim_run_dir
from experiments.pipeline import Experiment
from experiments.provenance import record_run_start
from sim_harness.pool import Backend, engine_session


def seed_config(config: ExperimentConfig, seed: int) -> ExperimentConfig:
    """The config of one replicate: ``seed`` drives every stage, the adaptation loop too."""
    return dataclasses.replace(config, seed=seed, seeds=None, adapt=dataclasses.replace(config.adapt, seed=seed))


class Replicates:
    """The per-seed runs of a config with ``seeds``; quacks like ``Experiment`` for the report."""

    def __init__(
        self,
        config: ExperimentConfig,
        run_dir: str | Path,
        backend: Backend = Backend(),
        reuse_observations: bool = EvaluationSettings.reuse_observations,
        seeds: tuple[int, ...] | None = None,
    ):
        """``seeds``: the subset of the config's seeds this invocation runs and pools (default all)."""
        if not config.seeds:
            raise ValueError("Replicates needs a config with seeds")
        unknown = sorted(set(seeds or ()) - set(config.seeds))
        if unknown:
            raise ValueError(f"seeds {unknown} are not among the config's seeds {list(config.seeds)}")
        chosen = tuple(config.seeds if seeds is None else seeds)
        self.run_config = config  # what the run folder was started with
        self.config = dataclasses.replace(config, seeds=chosen)
        self.dir = Path(run_dir)
        self.results_dir = self.dir / "results"
        self.backend = backend
        self.runs = [
            Experiment(seed_config(config, s), self.dir / f"seed-{s}", backend, reuse_observations) for s in chosen
        ]

    def run(self, stop_after: str | None = None) -> dict | None:
        """Every seed in turn (up to ``stop_after``, see ``Experiment.run``), then the pooled report."""
        from experiments.report import write_results
        from sim_harness.progress import stderr

        claim_run_dir(self.dir, self.run_config)
        record_run_start(self.dir)
        with engine_session(self.backend):  # one Ray session for every seed's stages
            for run in self.runs:
                stderr.rule(f"seed {run.config.seed}")
                run.run(stop_after)
        return write_results(self, self.runs) if stop_after in (None, "evaluate") else None

    def report(self) -> dict:
        """Every seed's report and the pooled one, rewritten from the episodes on disk."""
        from experiments.report import write_results

        check_run_config(self.dir, self.run_config)
        for run in self.runs:
            run.report()
        return write_results(self, self.runs)

    def cell_results(self, cell: Cell, n: int) -> list[dict]:
        """The cell's first ``n`` episodes of every seed, seed after seed (paired rows of two
        cells then line up episode by episode)."""
        return [row | {"replicate": run.config.seed} for run in self.runs for row in run.cell_results(cell, n)]


def open_experiment(
    config: ExperimentConfig,
    run_dir: str | Path,
    backend: Backend = Backend(),
    reuse_observations: bool = EvaluationSettings.reuse_observations,
    seeds: tuple[int, ...] | None = None,
) -> Experiment | Replicates:
    if config.seeds:
        return Replicates(config, run_dir, backend, reuse_observations, seeds)
    if seeds is not None:
        raise ValueError("the config names no seeds to choose from")
    return Experiment(config, run_dir, backend, reuse_observations)
