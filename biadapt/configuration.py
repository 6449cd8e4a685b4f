"""Settings that several packages spell, declared once and torch-free (LeRobot's
``configuration_*.py`` habit): the experiment config embeds these, and the models' configs,
the ``biadapt`` commands' options and the HTTP schemas take their defaults from here
(``tests/test_settings_declared_once.py`` checks that none drifts).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

REGULARISERS = ("anchor", "l2", "none")  # what holds fine-tuned weights near the base (models/finetune.py)


@dataclass(frozen=True)
class CollectSettings:
    """Offline collection (``biadapt collect``, the experiment's collect stage)."""

    n_interactions: int = 2000  # random interactions per task on training instances
    interactions_per_state: int = 20
    workers: int = 1


@dataclass(frozen=True)
class TrainSettings:
    """Training one task's Perception Module (``biadapt train``, the experiment's train stage)."""

    epochs: int = 40  # phase 1 (backbone, M2, A1)
    c1_steps: int = 2000  # optimizer steps of the C1 phase
    affordance_steps: int = 2000  # optimizer steps of the affordance-head phase
    eval_every: int = 100  # steps between held-out validations of those two phases
    n_points: int = 1024
    patience: int = 6  # validations without a better held-out AUC before a phase stops
    threads: int = 2  # torch CPU threads (training, and the experiment's local server)


@dataclass(frozen=True)
class FinetuneRecipe:
    """Few-shot fine-tuning (``/adapt``, ``models.finetune``, the adaptation loop's recipe)."""

    steps: int = 100  # 0 keeps the base weights
    lr: float = 1e-4
    regulariser: str = "anchor"  # one of REGULARISERS
    reg_weight: float = 1.0
    invalid_negatives: bool = True  # invalid trials teach the critics as failures
    push_weight: float = 0.0  # how hard proposals are pushed from failed orientations
    rehearsal_weight: float = 0.0  # > 0: rehearse the base checkpoint's offline trials (models/rehearsal.py); 0: off


DEVICES = ("auto", "cpu", "cuda")  # where the networks run; auto = CUDA when torch sees one (models/device.py)


@dataclass(frozen=True)
class DeviceSettings:
    """Where the networks run (``biadapt train``, fine-tuning, ``biadapt serve``)."""

    device: str = "auto"  # one of DEVICES
    amp: bool = False  # bf16 autocast while training and fine-tuning; CUDA only (refused on the CPU)


@dataclass(frozen=True)
class BatchingSettings:
    """Dynamic batching of concurrent /propose requests in the service (service/batching.py)."""

    propose_batching: bool = False  # off: each request runs alone, as before
    batch_window_ms: float = 5.0  # how long the first request of a batch waits for others
    max_batch: int = 8  # requests stacked into one backbone pass at most


@dataclass(frozen=True)
class EvaluationSettings:
    """How the experiment's evaluation stage runs (``biadapt experiment``); not part of a
    run's config, because it changes no episode's record (tests/harness/test_observation_cache.py)."""

    reuse_observations: bool = True  # render each (task, instance, seed) start state once for all cells


def known_keys(cls: type, data: object, where: str) -> dict:
    """``data``, a JSON object of the dataclass ``cls``' fields, with a clear error for anything
    else or for an unknown key (a typo should not silently use a default)."""
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected an object, got {type(data).__name__}")
    fields = [f.name for f in dataclasses.fields(cls)]
    unknown = set(data) - set(fields)
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)}; known: {', '.join(fields)}")
    return data
