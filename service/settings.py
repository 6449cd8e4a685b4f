"""Server settings, from ``BIADAPT_*`` environment variables (or keyword arguments)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict


class ServiceSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="BIADAPT_", extra="ignore")

    host: str = Field(default="127.0.0.1", description="listen address; loopback unless you mean otherwise")
    port: int = Field(default=8000, ge=0, le=65535)
    token: SecretStr | None = Field(default=None, description="bearer token for /adapt and checkpoint changes; unset = those are refused")
    checkpoint_dir: Path = Field(default=Path("runs/checkpoints"), description="the version store")
    backbone: str = Field(default="geometric", description="correspondence backbone for /map")
    supporting_set_dir: Path | None = Field(default=None, description="holds one saved SupportingSet per task, as <dir>/<task>/")
    max_body_bytes: int = Field(default=64 * 2**20, ge=1024, description="larger requests get 413")
    adapt_workers: int = Field(default=1, ge=1, le=8, description="concurrent fine-tuning jobs")
    jobs_kept: int = Field(default=200, ge=1, description="finished jobs remembered for GET /adapt/{id}")
    torch_threads: int | None = Field(default=None, ge=1, description="torch.set_num_threads at start (unset: torch's default)")
