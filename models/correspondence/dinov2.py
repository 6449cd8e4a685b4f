"""DINOv2 backbone: final-layer normalised patch tokens of a local ``Dinov2Model``.

The image is resized to a multiple of the patch size (14) and ImageNet-normalised; the
features stay at patch resolution (448 px -> 32 x 32).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.correspondence.backbone import Backbone, normalize_channels
from models.correspondence.weights import folder_version, missing_weights, offline, pick_device, resolve_folder

ENV_VAR = "BIADAPT_DINOV2_PATH"
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@dataclass(frozen=True)
class Dinov2Config:
    path: str | None = None  # local folder; else $BIADAPT_DINOV2_PATH; else the HF cache
    hf_id: str = "facebook/dinov2-small"
    image_size: int = 448  # rounded down to a multiple of the patch size
    device: str = "auto"


class Dinov2Backbone(Backbone):
    name = "dinov2"

    def __init__(self, config: Dinov2Config | None = None):
        self.config = config or Dinov2Config()
        offline()
        where = resolve_folder(self.config.path, ENV_VAR, "DINOv2", self.config.hf_id)
        import torch  # after the folder is found: a missing one is told without transformers' import
        from transformers import Dinov2Model

        try:
            self.model = Dinov2Model.from_pretrained(where, local_files_only=True)
        except OSError as err:
            raise missing_weights(err, ENV_VAR, "DINOv2", where) from None
        self.device = pick_device(self.config.device)
        self.model.eval().to(self.device)
        self.patch = int(self.model.config.patch_size)  # type: ignore[arg-type]  # DINOv2's patch size is one int
        self.side = max(self.patch, self.config.image_size // self.patch * self.patch)
        self.version = folder_version("dinov2", self.model.config.to_json_string())
        self._torch = torch

    def features(self, rgb, depth, intrinsics, mask) -> np.ndarray:
        torch = self._torch
        x = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1)[None].float() / 255.0
        x = torch.nn.functional.interpolate(
            x, size=(self.side, self.side), mode="bilinear", align_corners=False, antialias=True
        )
        x = (x - torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1)) / torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)
        with torch.inference_mode():
            tokens = self.model(pixel_values=x.to(self.device)).last_hidden_state[0, 1:]  # layer-normed, CLS dropped
        n = self.side // self.patch
        return normalize_channels(tokens.float().cpu().numpy().T.reshape(-1, n, n))
