"""Server settings, from ``BIADAPT_*`` environment variables (or keyword arguments)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from biadapt.configuration import DEVICES, BatchingSettings, DeviceSettings

MIN_TOKEN_LENGTH = 16


class ServiceSettings(BaseSettings):
    model_config = SettingsConfigDict(
        env_prefix="BIADAPT_", extra="ignore", hide_input_in_errors=True
    )  # no token in a log

    host: str = Field(default="127.0.0.1", description="listen address; loopback unless you mean otherwise")
    port: int = Field(default=8000, ge=0, le=65535)
    token: SecretStr | None = Field(
        default=None,
        description=f"bearer token for /adapt, checkpoint changes and export; unset = those are refused; at least {MIN_TOKEN_LENGTH} printable ASCII characters",
    )
    open_export: bool = Field(
        default=False, description="let GET /checkpoint/{name}/export answer without the token (a trusted network only)"
    )
    checkpoint_dir: Path = Field(default=Path("runs/checkpoints"), description="the version store")
    backbone: str = Field(
        default="geometric", pattern=r"^[A-Za-z0-9_./:@-]{1,128}$", description="correspondence backbone for /map"
    )
    supporting_set_dir: Path | None = Field(
        default=None, description="holds one saved SupportingSet per task, as <dir>/<task>/"
    )
    max_body_bytes: int = Field(default=64 * 2**20, ge=1024, description="larger requests get 413")
    adapt_workers: int = Field(
        default=1, ge=1, le=8, description="concurrent fine-tuning jobs, each in a worker process"
    )
    adapt_niceness: int = Field(
        default=10, ge=0, le=19, description="os.nice of the worker processes, so /map and /propose keep the CPU"
    )
    adapt_threads: int = Field(default=1, ge=1, description="torch threads of each worker process")
    jobs_kept: int = Field(default=200, ge=1, description="finished jobs remembered for GET /adapt/{id}")
    versions_kept: int = Field(
        default=32,
        ge=0,
        description="inactive versions that requests named, kept loaded (least recently used leaves first); an evaluation that names every version of a task in turn reloads each one when they do not all fit",
    )
    map_answers_kept: int = Field(
        default=256,
        ge=0,
        description="/map answers remembered (least recently used leaves first): the same observation, settings and sources are answered without mapping again; 0 maps every request",
    )
    torch_threads: int | None = Field(
        default=None, ge=1, description="torch.set_num_threads at start (unset: torch's default)"
    )
    device: str = Field(
        default=DeviceSettings.device,
        pattern="^(" + "|".join(DEVICES) + ")$",
        description="where the networks run, for /propose and the /adapt workers: auto (CUDA when torch sees one), cpu or cuda (refused at start without one)",
    )
    amp: bool = Field(
        default=DeviceSettings.amp, description="bf16 mixed precision in the /adapt workers' fine-tuning (CUDA only)"
    )
    propose_batching: bool = Field(
        default=BatchingSettings.propose_batching,
        description="stack concurrent /propose requests for the same version into one backbone pass (service/batching.py)",
    )
    batch_window_ms: float = Field(
        default=BatchingSettings.batch_window_ms, ge=0, le=100, description="how long a batch waits for more requests"
    )
    max_batch: int = Field(default=BatchingSettings.max_batch, ge=1, le=64, description="requests per batch at most")

    @field_validator("token")
    @classmethod
    def _usable_token(cls, token: SecretStr | None) -> SecretStr | None:
        """An empty or short token is a mistake to stop at, not a secret to match."""
        if token is None:
            return None
        value = token.get_secret_value()
        if len(value) < MIN_TOKEN_LENGTH or not all(33 <= ord(c) <= 126 for c in value):
            raise ValueError(
                f"BIADAPT_TOKEN must be at least {MIN_TOKEN_LENGTH} printable ASCII characters without spaces (unset it to refuse state changes)"
            )
        return token
