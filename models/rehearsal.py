"""A checkpoint's rehearsal sample: a few offline training trials of its task, kept beside the
weights (``rehearsal.safetensors``) so that ``/adapt`` can rehearse them while it fine-tunes
(``models.finetune``'s ``rehearsal``) without the training data at hand.

The sample is the trials of ``REHEARSAL_OBSERVATIONS`` observations (fine-tuning encodes each
observation once, so the observation count, not the trial count, sets its cost); about 1.6 MB
at 8192 points.  ``biadapt train`` writes it; ``biadapt rehearsal-sample`` adds it to a
checkpoint trained before it existed.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import load_file, save_file

from biadapt.checkpoint_layout import REHEARSAL_FILE
from biadapt.tasks import TASK_NAMES
from models.checkpoint import read_meta
from models.data import InteractionSet, load_dataset

REHEARSAL_FORMAT = "biadapt-rehearsal"
REHEARSAL_OBSERVATIONS = 16  # offline observations whose trials a sample (and each fine-tune's rehearsal pool) holds
_TENSORS = ("clouds", "obs_index", "p1", "r1", "p2", "r2", "success")
_SHAPES = {"clouds": (None, None, 3), "p1": (None, 3), "r1": (None, 3, 3), "p2": (None, 3), "r2": (None, 3, 3)}


def rehearsal_sample(
    data: InteractionSet, gen: torch.Generator, observations: int = REHEARSAL_OBSERVATIONS
) -> InteractionSet:
    """The trials of ``observations`` observations of ``data`` drawn with ``gen`` (all of them
    when it has no more), holding only their clouds."""
    present = torch.unique(data.obs_index)
    keep = present[torch.randperm(len(present), generator=gen)[:observations]]
    return data.subset(torch.isin(data.obs_index, keep).nonzero()[:, 0]).compact()


def save_rehearsal(data: InteractionSet, directory: str | Path) -> Path:
    """Write ``data`` as ``directory/rehearsal.safetensors`` (task, fingerprint and groups in
    its metadata)."""
    path = Path(directory) / REHEARSAL_FILE
    tensors = {name: getattr(data, name).detach().cpu().contiguous() for name in _TENSORS}
    metadata = {
        "format": REHEARSAL_FORMAT,
        "task": data.task,
        "fingerprint": data.fingerprint,
        "group": json.dumps(data.group),
    }
    save_file(tensors, str(path), metadata=metadata)
    return path


def load_rehearsal(directory: str | Path) -> InteractionSet:
    """The sample in ``directory``; FileNotFoundError without one, ValueError naming what is
    wrong with a broken one."""
    path = Path(directory) / REHEARSAL_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: the checkpoint holds no rehearsal sample")
    try:
        with safe_open(str(path), framework="pt") as f:
            metadata = f.metadata() or {}
        tensors = load_file(str(path), device="cpu")
    except (SafetensorError, OSError) as err:
        raise ValueError(f"{path} is not a safetensors file ({err})") from None
    if metadata.get("format") != REHEARSAL_FORMAT or metadata.get("task") not in TASK_NAMES:
        raise ValueError(
            f"{path}: not a rehearsal sample (format {metadata.get('format')!r}, task {metadata.get('task')!r})"
        )
    if sorted(tensors) != sorted(_TENSORS):
        raise ValueError(f"{path} holds tensors {sorted(tensors)}, expected {sorted(_TENSORS)}")
    group = json.loads(metadata.get("group", "[]"))
    n = len(tensors["obs_index"])
    for name, shape in _SHAPES.items():
        t = tensors[name]
        if t.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, t.shape, strict=True)):
            raise ValueError(f"{path}: {name} has shape {tuple(t.shape)}")
        if name != "clouds" and len(t) != n:
            raise ValueError(f"{path}: {name} has {len(t)} rows for {n} trials")
    if n == 0 or len(tensors["success"]) != n or len(group) != n:
        raise ValueError(f"{path}: the trials' fields disagree in length")
    index = tensors["obs_index"].long()
    if int(index.min()) < 0 or int(index.max()) >= len(tensors["clouds"]):
        raise ValueError(f"{path}: obs_index points outside its {len(tensors['clouds'])} clouds")
    if not all(torch.isfinite(tensors[k]).all() for k in ("clouds", "p1", "r1", "p2", "r2", "success")):
        raise ValueError(f"{path} holds non-finite values")
    return InteractionSet(
        task=metadata["task"],
        clouds=tensors["clouds"].float(),
        obs_index=index,
        p1=tensors["p1"].float(),
        r1=tensors["r1"].float(),
        p2=tensors["p2"].float(),
        r2=tensors["r2"].float(),
        success=tensors["success"].float(),
        group=[str(g) for g in group],
        fingerprint=str(metadata.get("fingerprint", "")),
    )


def add_rehearsal_sample(
    checkpoint: str | Path, data: Sequence[Path | str] | None = None, seed: int | None = None
) -> InteractionSet:
    """Write ``checkpoint``'s sample from its training data (default: the folders its
    meta.json names) drawn with ``seed`` (default: its training seed, as ``biadapt train``
    draws it), and return it.  ValueError (FileNotFoundError: nothing there) when the folder
    is not a checkpoint or the data is not what it was trained on."""
    checkpoint = Path(checkpoint)
    meta = read_meta(checkpoint)
    folders: list[Path | str] = list(data) if data else [Path(d) for d in meta.get("data", [])]
    if not folders:
        raise ValueError(f"{checkpoint / 'meta.json'} names no training data; give the data folders")
    dataset = load_dataset(folders, meta["task"])
    trained_on = meta.get("data_fingerprint")
    if trained_on is not None and dataset.fingerprint != trained_on:
        raise ValueError(
            f"{', '.join(map(str, folders))} is not the data {checkpoint} was trained on "
            f"(fingerprint {dataset.fingerprint}, its meta.json says {trained_on})"
        )
    drawn = seed if seed is not None else int(meta.get("train_config", {}).get("seed", 0))
    return write_rehearsal_sample(dataset, drawn, checkpoint)


def write_rehearsal_sample(dataset: InteractionSet, seed: int, checkpoint: str | Path) -> InteractionSet:
    """Draw ``checkpoint``'s sample from its training ``dataset`` with ``seed`` (the draw
    ``biadapt train`` makes with its own seed), write it there, and return it."""
    sample = rehearsal_sample(dataset, torch.Generator().manual_seed(seed))
    save_rehearsal(sample, checkpoint)
    return sample
