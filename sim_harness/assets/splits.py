"""Which instances each task trains, tests and adapts on (``splits.json``).

Training categories split their instances into ``train`` and ``train-test``; novel
categories into ``novel-seen`` (< 30%, only for few-shot adaptation) and ``novel-unseen``
(evaluation only). A category is a training or a novel one for every task it appears in.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from biadapt.tasks import get_task

SPLITS_PATH = Path(__file__).with_name("splits.json")
TRAIN_SPLITS = ("train", "train-test")
NOVEL_SPLITS = ("novel-seen", "novel-unseen")
SPLIT_NAMES = TRAIN_SPLITS + NOVEL_SPLITS


@dataclass(frozen=True)
class TaskCategories:
    train: tuple[str, ...]
    novel: tuple[str, ...]


@dataclass(frozen=True)
class Splits:
    version: int
    tasks: dict[str, TaskCategories]
    instances: dict[str, dict[str, tuple[int, ...]]]  # category -> split -> indices

    def instances_for(self, task: str, split: str) -> list[tuple[str, int]]:
        if split not in SPLIT_NAMES:
            raise ValueError(f"unknown split {split!r}; expected one of {', '.join(SPLIT_NAMES)}")
        cats = self.tasks[get_task(task).name]
        categories = cats.train if split in TRAIN_SPLITS else cats.novel
        return [(c, i) for c in categories for i in self.instances[c][split]]


def parse_splits(data: dict) -> Splits:
    """Typed, validated splits from the JSON structure (errors name the offending entry)."""
    tasks = {name: TaskCategories(tuple(v["train"]), tuple(v["novel"])) for name, v in data["tasks"].items()}
    for name in tasks:
        get_task(name)
    instances = {c: {s: tuple(int(i) for i in v) for s, v in per.items()} for c, per in data["instances"].items()}
    for name, cats in tasks.items():
        for c in cats.train + cats.novel:
            expected = TRAIN_SPLITS if c in cats.train else NOVEL_SPLITS
            if c not in instances or set(instances[c]) != set(expected):
                raise ValueError(f"task {name!r}: category {c!r} needs instance splits {expected}")
    return Splits(int(data["version"]), tasks, instances)


@lru_cache(maxsize=1)
def load_splits(path: str | Path = SPLITS_PATH) -> Splits:
    return parse_splits(json.loads(Path(path).read_text()))


def instances_for(task: str, split: str) -> list[tuple[str, int]]:
    """(category, index) pairs of ``split`` for ``task``, from the shipped splits.json."""
    return load_splits().instances_for(task, split)
