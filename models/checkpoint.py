"""Checkpoints: ``model.safetensors`` (weights) + ``meta.json`` (task, config, data
fingerprint, metrics, code version). No pickle anywhere."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

import biadapt
from biadapt.checkpoint_layout import META_FILE, MODEL_FILE
from models.networks import PerceptionConfig, PerceptionModel

CHECKPOINT_FORMAT = "biadapt-perception"
# Ranking quality on held-out training instances (models.ranking), in every meta.json's
# "metrics"; null where the checkpoint was not measured (untrained, or adapted online).
RANKING_METRICS = ("c1_auc", "c2_auc", "affordance1_auc", "affordance2_auc")


def code_version() -> str:
    """Package version plus a hash of the models/ sources (correspondence excluded)."""
    root = Path(__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.glob("*.py")):
        digest.update(path.name.encode() + path.read_bytes())
    return f"{biadapt.__version__}+{digest.hexdigest()[:10]}"


def save_checkpoint(model: PerceptionModel, path: str | Path, meta: dict | None = None) -> Path:
    """Write the folder ``path``; ``meta`` adds fields such as data_fingerprint and metrics
    (the ranking metrics default to null)."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    tensors = {k: v.detach().cpu().contiguous().clone() for k, v in model.state_dict().items()}  # loads anywhere
    save_file(tensors, str(path / MODEL_FILE))
    record = {"data_fingerprint": None, "metrics": {}, **(meta or {})}
    record["metrics"] = {**dict.fromkeys(RANKING_METRICS), **record["metrics"]}
    record.update(format=CHECKPOINT_FORMAT, task=model.task, config=model.cfg.to_dict(), code_version=code_version())
    (path / META_FILE).write_text(json.dumps(record, indent=2, sort_keys=True))
    return path


def read_meta(path: str | Path) -> dict:
    meta_path = Path(path) / META_FILE
    if not meta_path.is_file():
        raise FileNotFoundError(f"{meta_path} not found: not a perception checkpoint folder")
    meta = json.loads(meta_path.read_text())
    if meta.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{meta_path}: format {meta.get('format')!r}, expected {CHECKPOINT_FORMAT!r}")
    return meta


def load_checkpoint(
    path: str | Path, expected: PerceptionConfig | None = None, device: torch.device | str = "cpu"
) -> PerceptionModel:
    """The model saved at ``path``, in eval mode, on ``device`` (the weights are read to the
    CPU and moved, so a checkpoint loads wherever it was saved). Fails with a message naming
    the mismatch when the stored config differs from ``expected`` or from the weights."""
    path = Path(path)
    meta = read_meta(path)
    cfg = PerceptionConfig.from_dict(meta["config"])
    if expected is not None and cfg != expected:
        diff = {k: (v, getattr(expected, k)) for k, v in cfg.to_dict().items() if expected.to_dict()[k] != v}
        raise ValueError(
            f"checkpoint {path} config does not match the expected one: "
            + "; ".join(f"{k}: stored {a!r}, expected {b!r}" for k, (a, b) in diff.items())
        )
    model = PerceptionModel(cfg)
    tensors = load_file(str(path / MODEL_FILE), device="cpu")
    own = model.state_dict()
    missing, unexpected = sorted(set(own) - set(tensors)), sorted(set(tensors) - set(own))
    wrong = [
        f"{k}: stored {tuple(tensors[k].shape)}, config gives {tuple(v.shape)}"
        for k, v in own.items()
        if k in tensors and tensors[k].shape != v.shape
    ]
    if missing or unexpected or wrong:
        raise ValueError(
            f"checkpoint {path}: weights do not match its config (missing {missing[:3]}, unexpected {unexpected[:3]}, shape {wrong[:3]})"
        )
    model.load_state_dict(tensors)
    model.to(device)
    model.eval()
    model.meta = meta
    return model
