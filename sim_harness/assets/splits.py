"""Which instances each task trains, tests and adapts on (``splits.json``, or the file that
``$BIADAPT_SPLITS`` names: an experiment's ``splits`` key and ``--splits`` set it).

A category's split lists procedural indices (``3``) or imported instance ids
(``"partnet:Box/100141"``), so one file can mix procedural and real categories.

Training categories split their instances into ``train`` and ``train-test``; novel
categories into ``novel-seen`` (< 30%, only for few-shot adaptation) and ``novel-unseen``
(evaluation only). A category is a training or a novel one for every task it appears in.
"""

from __future__ import annotations

import json
import os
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
    instances: dict[str, dict[str, tuple[int | str, ...]]]  # category -> split -> indices or ids

    def instances_for(self, task: str, split: str) -> list[tuple[str, int | str]]:
        if split not in SPLIT_NAMES:
            raise ValueError(f"unknown split {split!r}; expected one of {', '.join(SPLIT_NAMES)}")
        name = get_task(task).name
        if name not in self.tasks:
            raise ValueError(f"the splits file has no task {name!r}; it has {', '.join(self.tasks)}")
        cats = self.tasks[name]
        categories = cats.train if split in TRAIN_SPLITS else cats.novel
        return [(c, i) for c in categories for i in self.instances[c][split]]

    def instance_ids(self, task: str, split: str) -> list[str]:
        """Instance ids of ``split`` for ``task``: ``laptop-3`` or ``partnet:Box/100141``."""
        return [i if isinstance(i, str) else f"{c}-{i}" for c, i in self.instances_for(task, split)]

    def all_instance_ids(self, categories) -> list[str]:
        return [
            i if isinstance(i, str) else f"{c}-{i}" for c in categories for s in self.instances[c].values() for i in s
        ]


def parse_splits(data: dict) -> Splits:
    """Typed, validated splits from the JSON structure (errors name the offending entry)."""
    tasks = {name: TaskCategories(tuple(v["train"]), tuple(v["novel"])) for name, v in data["tasks"].items()}
    for name in tasks:
        get_task(name)
    instances = {c: {s: tuple(_entry(c, i) for i in v) for s, v in per.items()} for c, per in data["instances"].items()}
    for name, cats in tasks.items():
        for c in cats.train + cats.novel:
            expected = TRAIN_SPLITS if c in cats.train else NOVEL_SPLITS
            if c not in instances or set(instances[c]) != set(expected):
                raise ValueError(f"task {name!r}: category {c!r} needs instance splits {expected}")
    return Splits(int(data["version"]), tasks, instances)


def _entry(category: str, value) -> int | str:
    """A procedural index, or an imported id of the same category."""
    if isinstance(value, str):
        if value.rpartition("/")[0] != category:
            raise ValueError(f"category {category!r}: instance {value!r} belongs to another category")
        return value
    return int(value)


def active_splits_path() -> Path:
    return Path(os.environ.get("BIADAPT_SPLITS") or SPLITS_PATH)


def load_splits(path: str | Path | None = None) -> Splits:
    """The splits of ``path``, else of ``$BIADAPT_SPLITS``, else the shipped splits.json."""
    return _load(str(Path(path).resolve() if path is not None else active_splits_path().resolve()))


@lru_cache(maxsize=8)
def _load(path: str) -> Splits:
    if not Path(path).is_file():
        raise ValueError(f"splits file {path} not found (from $BIADAPT_SPLITS or --splits)")
    return parse_splits(json.loads(Path(path).read_text()))


def instances_for(task: str, split: str) -> list[tuple[str, int | str]]:
    """(category, index or id) pairs of ``split`` for ``task``, from the active splits."""
    return load_splits().instances_for(task, split)


def instance_ids_for(task: str, split: str) -> list[str]:
    """Instance ids of ``split`` for ``task``, from the active splits."""
    return load_splits().instance_ids(task, split)
