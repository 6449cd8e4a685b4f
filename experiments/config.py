"""An experiment's config: typed settings, loaded from JSON with unknown keys refused, and
the run folder it claims (a run folder belongs to one config)."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from biadapt.configuration import CollectSettings, TrainSettings, known_keys
from biadapt.tasks import TASK_NAMES, get_task
from experiments.adaptation import AdaptConfig
from experiments.cells import TABLE1_METHODS, TABLE1_ORACLES, TABLE2_VARIANTS
from experiments.rows import HEURISTIC_ROW, OURS_WO_AS_ROW, OURS_WO_FT_ROW


@dataclass(frozen=True)
class EvalSettings:
    episodes: int = 100  # per cell of Tables I and II
    efficiency_episodes: int = 100  # per point of the efficiency curves
    workers: int = 1
    record_every: int = (
        0  # film every k-th episode of each cell to <run>/videos/<cell>/ (sim_harness/recording.py); 0: none
    )

    def __post_init__(self) -> None:
        if self.record_every < 0:
            raise ValueError(f"eval.record_every must be >= 0 (0: no videos), got {self.record_every}")


@dataclass(frozen=True)
class ExperimentConfig:
    name: str
    tasks: tuple[str, ...] = TASK_NAMES
    seed: int = 0
    seeds: tuple[int, ...] | None = None  # replicates: each seed drives its own whole run (see replicates.py)
    collect: CollectSettings = field(default_factory=CollectSettings)
    train: TrainSettings = field(default_factory=TrainSettings)
    max_sources: int | None = 64  # supporting-set sources per task (seeded subsample)
    adapt: AdaptConfig = field(default_factory=AdaptConfig)
    eval: EvalSettings = field(default_factory=EvalSettings)
    table1: tuple[str, ...] = TABLE1_METHODS
    table2: tuple[str, ...] = TABLE2_VARIANTS
    budgets: tuple[int, ...] = (0, 1, 3, 5, 10, 20, 50)  # efficiency curve; () for none
    # The robot's camera in adaptation and evaluation: a structured-light sensor's depth
    # (sim_harness/depth_noise.py); collection stays exact, as simulated training data is.
    depth_noise: bool = False
    splits: str | None = None  # a splits file (repo-relative), e.g. one mixing real and procedural instances
    imports: tuple[dict, ...] = ()  # real folders to import first: {"paths": [...], "category", "task"?, "scale"?}

    def __post_init__(self) -> None:
        for task in self.tasks:
            get_task(task)
        for k, spec in enumerate(self.imports):
            if (
                not isinstance(spec, dict)
                or not {"paths", "category"} <= set(spec)
                or set(spec) - {"paths", "category", "task", "scale"}
            ):
                raise ValueError(
                    f'imports[{k}]: expected {{"paths": [...], "category": NAME, "task"?, "scale"?}}, got {spec!r}'
                )
        _check_names("table1", self.table1, TABLE1_METHODS + TABLE1_ORACLES)
        if self.seeds is not None and (
            not self.seeds or len(set(self.seeds)) != len(self.seeds) or not all(isinstance(x, int) for x in self.seeds)
        ):
            raise ValueError(f"seeds must be a non-empty list of distinct integers, got {list(self.seeds)}")
        _check_names("table2", self.table2, TABLE2_VARIANTS)
        parts = [v for v in (OURS_WO_AS_ROW.key, OURS_WO_FT_ROW.key) if v in self.table2]
        if parts and not self.adapt.add_sources:
            raise ValueError(
                f"table2: {', '.join(parts)} take a part away from adaptation with added sources; "
                "with adapt.add_sources false there is none (ours is already ours-wo-as)"
            )
        bad = [b for b in self.budgets if not 0 <= b <= self.adapt.budget]
        if bad:
            raise ValueError(f"budgets {bad} must lie in [0, adapt.budget={self.adapt.budget}]")

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    @property
    def robot_env(self):
        """The ``sim_harness.env.EnvConfig`` of the stages where the robot observes (adaptation, evaluation)."""
        from sim_harness.env import robot_env_config

        return robot_env_config(self.depth_noise)

    @property
    def learned(self) -> bool:
        """Whether any cell needs trained models (else only assets and the heuristic run)."""
        return bool(set(self.table1) - {HEURISTIC_ROW.key, *TABLE1_ORACLES} or self.table2 or self.budgets)


def _check_names(key: str, names: Iterable[str], allowed: tuple[str, ...]) -> None:
    unknown = [n for n in names if n not in allowed]
    if unknown:
        raise ValueError(f"{key}: unknown {unknown}; expected some of {', '.join(allowed)}")


def _build(cls, data: dict, where: str):
    """A dataclass from JSON, refusing unknown keys (a typo should not silently use a default)."""
    known_keys(cls, data, where)
    nested = {"collect": CollectSettings, "train": TrainSettings, "adapt": AdaptConfig, "eval": EvalSettings}
    kwargs = {}
    for key, value in data.items():
        if cls is ExperimentConfig and key in nested:
            value = _build(nested[key], value, f"{where}.{key}")
        elif isinstance(value, list):
            value = tuple(value)
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except TypeError as err:
        raise ValueError(f"{where}: {err}") from None


def load_config(path: str | Path) -> ExperimentConfig:
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"config {path} not found") from None
    except json.JSONDecodeError as err:
        raise ValueError(f"config {path} is not valid JSON: {err}") from None
    return _build(ExperimentConfig, data, str(path))


def load_run_config(run_dir: str | Path, tasks: str | None = None) -> tuple[ExperimentConfig, tuple[str, ...]]:
    """The config a run folder was started with, and which of its tasks ``tasks``
    (comma-separated; None: all) names, for tools that analyse a finished run."""
    config = load_config(Path(run_dir) / "config.json")
    chosen = tuple(t.strip() for t in tasks.split(",")) if tasks else config.tasks
    unknown = [t for t in chosen if t not in config.tasks]
    if unknown:
        raise ValueError(f"{run_dir} has no task {unknown}; it ran {', '.join(config.tasks)}")
    return config, chosen


def run_harness(run_dir: Path) -> int:
    """The harness a run folder was started on; folders from before it was recorded ran on 1."""
    path = Path(run_dir) / "harness.json"
    return int(json.loads(path.read_text())["version"]) if path.exists() else 1


def check_run_config(run_dir: Path, config: ExperimentConfig) -> None:
    """Raises unless ``run_dir`` was started with ``config``."""
    path = run_dir / "config.json"
    if not path.exists():
        raise ValueError(f"{run_dir} holds no run ({path} is missing)")
    stored = _build(ExperimentConfig, json.loads(path.read_text()), str(path))  # keys added since: their defaults
    if json.loads(json.dumps(stored.to_json())) != json.loads(json.dumps(config.to_json())):
        raise ValueError(f"{run_dir} was started with a different config ({path}); use another --run-dir")


def claim_run_dir(run_dir: Path, config: ExperimentConfig) -> None:
    """A run folder belongs to one config and one harness: resuming with another config, or
    on a harness whose physics moved outcomes since (``harness.json``), would mix results."""
    from sim_harness import HARNESS_VERSION

    path, harness_path = run_dir / "config.json", run_dir / "harness.json"
    if path.exists():
        check_run_config(run_dir, config)
        started_on = run_harness(run_dir)
        if started_on != HARNESS_VERSION:
            raise ValueError(
                f"{run_dir} was started on harness {started_on}, this code is harness {HARNESS_VERSION} "
                "(sim_harness.HARNESS_VERSION: its trials' outcomes differ); use another --run-dir"
            )
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(config.to_json(), indent=2))
        harness_path.write_text(json.dumps({"version": HARNESS_VERSION}))
