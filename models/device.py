"""Which device the networks run on, and mixed precision there.

Random numbers are always drawn from CPU generators and then moved (``randn``, ``randint``
below), so a seed gives the same samples on every device and CPU results stay exactly what
they were before devices existed."""

from __future__ import annotations

from contextlib import AbstractContextManager

import torch

from biadapt.configuration import DEVICES, DeviceSettings


def resolve_device(name: str = DeviceSettings.device) -> torch.device:
    """``auto`` -> CUDA when available, else the CPU; ``cuda`` without a CUDA device is a
    clear ValueError rather than a failure deep inside the first forward pass."""
    if name not in DEVICES:
        raise ValueError(f"device must be one of {', '.join(DEVICES)}, got {name!r}")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError(
            "device 'cuda' was asked for, but torch sees no CUDA device "
            f"(torch {torch.__version__}, built with CUDA {torch.version.cuda}); use --device cpu or auto"
        )
    return torch.device(name)


def check_amp(device: torch.device, amp: bool) -> None:
    """bf16 autocast is offered on CUDA only: on the CPU it is slower here and changes results."""
    if amp and device.type != "cuda":
        raise ValueError(f"mixed precision (amp) needs a CUDA device; the networks run on {device}")


def autocast(device: torch.device, amp: bool) -> AbstractContextManager:
    """bf16 autocast of the forward passes when ``amp`` (checked by ``check_amp``), else nothing."""
    return torch.autocast(device_type=device.type, dtype=torch.bfloat16, enabled=amp)


def randn(*shape: int, generator: torch.Generator | None, device: torch.device) -> torch.Tensor:
    return torch.randn(*shape, generator=generator).to(device)


def randint(high: int, shape: tuple[int, ...], generator: torch.Generator | None, device: torch.device) -> torch.Tensor:
    return torch.randint(high, shape, generator=generator).to(device)
