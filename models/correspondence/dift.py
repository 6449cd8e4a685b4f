"""DIFT backbone (Tang et al., NeurIPS 2023): Stable Diffusion 2.1 U-Net features.

One noising step at t=261 of the VAE latent of a 768 px image in [-1, 1], the output of
U-Net up-block 1 (1/16 resolution), averaged over an ensemble of 8 noise draws, with the
empty prompt.  The prompt embedding comes from the folder's ``text_encoder``/``tokenizer``
when present, else from ``prompt_embedding.safetensors`` (tensor ``embedding``, shape
(1, L, D)), which lets a folder skip the text encoder.  Meant for a GPU.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from models.correspondence.backbone import Backbone, WeightsNotFoundError, normalize_channels
from models.correspondence.weights import folder_version, missing_weights, offline, pick_device, resolve_folder

ENV_VAR = "BIADAPT_DIFT_PATH"
PROMPT_EMBEDDING_FILE = "prompt_embedding.safetensors"


@dataclass(frozen=True)
class DiftConfig:
    path: str | None = None  # local Stable Diffusion 2.1 folder; else $BIADAPT_DIFT_PATH
    t: int = 261
    up_block: int = 1
    ensemble: int = 8
    image_size: int = 768
    prompt: str = ""
    seed: int = 0
    device: str = "auto"


class DiftBackbone(Backbone):
    name = "dift"

    def __init__(self, config: DiftConfig | None = None):
        self.config = config or DiftConfig()
        offline()
        where = resolve_folder(self.config.path, ENV_VAR, "DIFT (Stable Diffusion 2.1)")
        import torch  # after the folder is found: a missing one is told without diffusers' import (seconds)
        from diffusers import AutoencoderKL, DDPMScheduler, UNet2DConditionModel

        try:
            self.unet = UNet2DConditionModel.from_pretrained(where, subfolder="unet", local_files_only=True)
            self.vae = AutoencoderKL.from_pretrained(where, subfolder="vae", local_files_only=True)
            self.scheduler = DDPMScheduler.from_pretrained(where, subfolder="scheduler", local_files_only=True)
        except OSError as err:
            raise missing_weights(err, ENV_VAR, "DIFT", where) from None
        if not 0 <= self.config.up_block < len(self.unet.up_blocks):
            raise ValueError(
                f"up_block {self.config.up_block} out of range: the U-Net has {len(self.unet.up_blocks)} up blocks"
            )
        self.device = pick_device(self.config.device)
        self.dtype = torch.float16 if self.device == "cuda" else torch.float32
        self.unet.eval().to(self.device, self.dtype)
        self.vae.eval().to(self.device, self.dtype)
        self.prompt_embedding = _prompt_embedding(Path(where), self.config.prompt).to(self.device, self.dtype)
        self.version = folder_version("dift-sd", self.unet.config.__repr__() + str(self.vae.config))
        self._torch = torch

    def features(self, rgb, depth, intrinsics, mask) -> np.ndarray:
        torch, cfg = self._torch, self.config
        x = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1)[None].float() / 127.5 - 1.0
        x = torch.nn.functional.interpolate(
            x, size=(cfg.image_size, cfg.image_size), mode="bilinear", align_corners=False, antialias=True
        )
        captured: dict[str, Any] = {}
        hook = self.unet.up_blocks[cfg.up_block].register_forward_hook(
            lambda _m, _i, out: captured.setdefault("ft", out)
        )
        try:
            with torch.inference_mode():
                latent = (
                    self.vae.encode(x.to(self.device, self.dtype)).latent_dist.mode() * self.vae.config.scaling_factor
                )
                latents = latent.expand(cfg.ensemble, -1, -1, -1)
                gen = torch.Generator(device="cpu").manual_seed(cfg.seed)
                noise = torch.randn(latents.shape, generator=gen).to(self.device, self.dtype)
                t = torch.tensor([cfg.t] * cfg.ensemble, device=self.device)
                noisy = self.scheduler.add_noise(latents, noise, t)
                emb = self.prompt_embedding.expand(cfg.ensemble, -1, -1)
                self.unet(noisy, t, encoder_hidden_states=emb)
        finally:
            hook.remove()
        return normalize_channels(captured["ft"].float().mean(0).cpu().numpy())


def _prompt_embedding(folder: Path, prompt: str):
    """(1, L, D) text-encoder states of ``prompt``, from the folder's text encoder if it has
    one, else from its precomputed embedding file (only valid for the empty prompt)."""
    import torch

    if (folder / "text_encoder").is_dir() and (folder / "tokenizer").is_dir():
        from transformers import AutoTokenizer, CLIPTextModel

        tok = AutoTokenizer.from_pretrained(folder / "tokenizer", local_files_only=True)
        enc = CLIPTextModel.from_pretrained(folder / "text_encoder", local_files_only=True).eval()
        ids = tok(
            [prompt], padding="max_length", max_length=tok.model_max_length, truncation=True, return_tensors="pt"
        ).input_ids
        with torch.inference_mode():
            return enc(ids)[0]
    if (folder / PROMPT_EMBEDDING_FILE).exists() and prompt == "":
        from safetensors.torch import load_file

        return load_file(str(folder / PROMPT_EMBEDDING_FILE))["embedding"]
    raise WeightsNotFoundError(
        f"{folder} has no text_encoder/ + tokenizer/ (nor {PROMPT_EMBEDDING_FILE} for the empty prompt); "
        f"point {ENV_VAR} at a full Stable Diffusion 2.1 folder"
    )
