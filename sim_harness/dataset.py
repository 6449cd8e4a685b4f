"""The on-disk offline dataset (format in docs/contracts.md, "Offline dataset").

Append-only JSON lines plus one ``.npz`` per observed object state, so an interrupted
collection resumes where it stopped: a state counts as done once its interactions line is
written, and its observation file is written before that line.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from biadapt.observation import Observation
from sim_harness.jsonl import append_json_lines, read_json_lines

FORMAT = "biadapt-interactions"
VERSION = 1


class DatasetMismatch(ValueError):
    """The folder already holds a dataset of another task, split, cloud size or collection
    config (appending would mix two kinds of data)."""


# Config fields a resume may change: where the work runs, not what it produces.
RESUMABLE_WITH_OTHER = ("workers",)


class DatasetWriter:
    def __init__(self, root: str | Path, header: dict):
        self.root = Path(root)
        (self.root / "observations").mkdir(parents=True, exist_ok=True)
        header_path = self.root / "dataset.json"
        header = {"format": FORMAT, "version": VERSION, **header}
        if header_path.exists():
            existing = json.loads(header_path.read_text())
            for key in ("task", "split", "n_points"):
                if existing.get(key) != header.get(key):
                    raise DatasetMismatch(
                        f"{self.root} holds a dataset with {key}={existing.get(key)!r}, not {header.get(key)!r}"
                    )
            old, new = existing.get("config", {}), json.loads(json.dumps(header.get("config", {})))
            # a field the older header lacks was added since: its default is not known to match
            differ = sorted(k for k in old.keys() & new.keys() if k not in RESUMABLE_WITH_OTHER and old[k] != new[k])
            if differ:
                raise DatasetMismatch(
                    f"{self.root} was collected with "
                    + ", ".join(f"{k}={old[k]!r}" for k in differ)
                    + ", not "
                    + ", ".join(f"{k}={new[k]!r}" for k in differ)
                    + ": use another --out or the same settings"
                )
        else:
            header_path.write_text(json.dumps(header, indent=2) + "\n")

    def done_units(self) -> set[int]:
        return {int(row["unit"]) for row in read_json_lines(self.root / "observations.jsonl")}

    def write_state(self, unit: int, observation: Observation, records: list[dict]) -> None:
        obs_id = records[0]["obs_id"] if records else f"unit{unit}"
        observation.save(self.root / "observations" / f"{obs_id}.npz")
        append_json_lines(self.root / "interactions.jsonl", records)
        assert observation.meta is not None  # collection keeps the ground truth
        append_json_lines(self.root / "observations.jsonl", [{"unit": unit, "obs_id": obs_id, **observation.meta}])


def read_interactions(root: str | Path) -> list[dict]:
    """Interactions of completed states only, each once (a state interrupted between its
    two appends is redone on resume, so its first, partial copy is ignored)."""
    root = Path(root)
    complete = {row["obs_id"] for row in read_json_lines(root / "observations.jsonl")}
    seen, records = set(), []
    for record in read_json_lines(root / "interactions.jsonl"):
        if record["obs_id"] in complete and record["id"] not in seen:
            seen.add(record["id"])
            records.append(record)
    return records


def to_jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value
