"""Finding foundation-model weights on this machine, never on the network."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from models.correspondence.backbone import WeightsNotFoundError


def offline() -> None:
    """Forbid the Hugging Face libraries any network access for this process."""
    os.environ["HF_HUB_OFFLINE"] = "1"
    os.environ["TRANSFORMERS_OFFLINE"] = "1"


def resolve_folder(path: str | None, env_var: str, what: str, hf_id: str | None = None) -> str:
    """The weights folder from the config, else the environment variable, else the HF
    cache id (resolved offline by ``from_pretrained``); a clear error when none exists."""
    chosen = path or os.environ.get(env_var)
    if chosen:
        if not Path(chosen).is_dir():
            raise WeightsNotFoundError(
                f"{what} weights folder {chosen!r} does not exist (set {env_var} or the backbone's `path`)"
            )
        return chosen
    if hf_id:
        return hf_id
    raise WeightsNotFoundError(f"no {what} weights: set {env_var} (or the backbone's `path` config) to a local folder")


def missing_weights(err: Exception, env_var: str, what: str, where: str) -> WeightsNotFoundError:
    return WeightsNotFoundError(
        f"{what} weights could not be loaded from {where!r} without network ({err.__class__.__name__}: {err}). "
        f"Set {env_var} (or the backbone's `path` config) to a local folder written by save_pretrained."
    )


def folder_version(model_name: str, config_json: str) -> str:
    """A short version that changes with the model's architecture config."""
    return f"{model_name}-{hashlib.sha1(config_json.encode()).hexdigest()[:8]}"


def pick_device(device: str) -> str:
    """``models.device.resolve_device`` as text: auto, cpu or cuda (refused without one)."""
    from models.device import resolve_device

    return str(resolve_device(device))
