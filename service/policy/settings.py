"""Settings of the policy server (environment prefix ``SCANCLOUD_POLICY_``)."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

from service.auth import DEFAULT_TOKEN, Scope, Tokens


def default_policy_path() -> Path:
    """The actor checkpoint the package ships: ``scancloud/data/policy.pt``."""
    return Path(str(files("scancloud"))) / "data" / "policy.pt"


class PolicySettings(BaseSettings):
    """Everything the policy server reads from its environment; built in ``main()``."""

    model_config = SettingsConfigDict(
        env_prefix="SCANCLOUD_POLICY_", env_file=".env", extra="ignore"
    )

    checkpoint: Path = Field(
        default_factory=default_policy_path, description="DDPG checkpoint the actor is read from"
    )
    host: str = Field(default="127.0.0.1", description="HTTP bind address")
    port: int = Field(default=8100, description="HTTP port")
    device: str = Field(default="cpu", description="torch device: cpu, cuda, or auto")
    threads: int = Field(default=1, ge=1, le=256, description="torch intra-op threads")
    max_batch: int = Field(
        default=4096, ge=1, le=1_000_000, description="observations per act request at most"
    )
    reload_poll_s: float = Field(
        default=1.0,
        ge=0,
        description="seconds between two checks of the checkpoint's mtime (0: no auto-reload)",
    )
    log_level: str = Field(default="INFO")
    dev_mode: bool = Field(default=False, description="ask no token for reload (loudly)")
    admin_token: SecretStr = Field(
        default=SecretStr(DEFAULT_TOKEN), description="token of POST /v1/policy/reload"
    )

    def tokens(self) -> Tokens:
        """The access configuration of :mod:`service.auth` (acting is open; reload is admin)."""
        return Tokens(self.dev_mode, {Scope.ADMIN: self.admin_token.get_secret_value()})
