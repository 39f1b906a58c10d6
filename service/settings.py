"""Settings of the service process (environment prefix ``SCANCLOUD_``, see .env.example)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

from scancloud.amplitude import AmplitudeConfig
from schemas.zenoh_config import ZenohTls
from service.auth import DEFAULT_TOKEN, Scope, Tokens


class ServiceSettings(BaseSettings):
    """Everything the service reads from its environment; built in ``main()``/``create_app``."""

    model_config = SettingsConfigDict(env_prefix="SCANCLOUD_", env_file=".env", extra="ignore")

    data_dir: Path = Field(default=Path("data"), description="folder of the DuckDB file and raw/")
    db_file: str = Field(default="scancloud.duckdb", description="DuckDB file name in data_dir")
    host: str = Field(default="127.0.0.1", description="HTTP bind address")
    port: int = Field(default=8000, description="HTTP port")
    zenoh_listen: list[str] = Field(
        default=["tcp/127.0.0.1:7447"], description="Zenoh endpoints the ingest listens on"
    )
    zenoh_connect: list[str] = Field(default=[], description="Zenoh endpoints to connect to")
    zenoh_mode: str = Field(default="peer", description="Zenoh session mode: peer or client")
    zenoh_tls_root_ca: str | None = Field(
        default=None, description="CA of the Zenoh tls/ endpoints (PEM path)"
    )
    zenoh_tls_certificate: str | None = Field(
        default=None, description="the ingest's certificate for tls/ endpoints (PEM path)"
    )
    zenoh_tls_private_key: str | None = Field(
        default=None, description="its private key (PEM path)"
    )
    zenoh_enabled: bool = Field(default=True, description="subscribe to A-scan frames over Zenoh")
    ingest_batch_traces: int = Field(default=16384, ge=1, description="traces per commit at most")
    ingest_max_latency_ms: float = Field(
        default=100.0, gt=0, description="longest a received trace waits for its batch to commit"
    )
    ingest_analysis_threads: int = Field(
        default=2, ge=1, le=64, description="threads that pick envelope peaks of a batch"
    )
    ingest_queue_frames: int = Field(default=256, ge=1, description="bounded ingest queue length")
    k_peaks: int = Field(default=3, ge=1, le=32, description="points kept per A-scan at most")
    threshold: float = Field(default=0.002, ge=0, description="h: normalised amplitude threshold")
    stack_threshold_exponent: float = Field(
        default=0.5,
        ge=0,
        description="e: a trace of beta stacked shots is picked against h beta^-e (0: fixed h)",
    )
    background_span: int = Field(default=256, ge=1, description="traces of the running background")
    stack: int = Field(default=1, ge=1, description="lateral stack of the analyser, traces")
    query_row_limit: int = Field(
        default=100_000, ge=1, description="rows /v1/query returns at most"
    )
    query_timeout_s: float = Field(default=10.0, gt=0, description="time limit of one /v1/query")
    duckdb_memory_limit: str = Field(default="4GB", description="DuckDB memory_limit")
    duckdb_checkpoint_threshold: str = Field(
        default="256MB", description="WAL size that triggers a DuckDB checkpoint"
    )
    log_level: str = Field(default="INFO")
    dev_mode: bool = Field(
        default=False, description="ask no token (loudly); only on a trusted machine"
    )
    read_token: SecretStr | None = Field(
        default=None, description="token of the GET routes (unset: reads are open)"
    )
    write_token: SecretStr = Field(
        default=SecretStr(DEFAULT_TOKEN), description="token of surveys, frames, analyses, rewards"
    )
    sql_token: SecretStr = Field(
        default=SecretStr(DEFAULT_TOKEN), description="token of POST /v1/query"
    )
    admin_token: SecretStr = Field(
        default=SecretStr(DEFAULT_TOKEN), description="token of /v1/admin/* (grants every scope)"
    )

    def zenoh_tls(self) -> ZenohTls | None:
        """The ingest session's TLS (None without a root CA)."""
        if self.zenoh_tls_root_ca is None:
            return None
        return ZenohTls(
            self.zenoh_tls_root_ca, self.zenoh_tls_certificate, self.zenoh_tls_private_key
        )

    def tokens(self) -> Tokens:
        """The access configuration of :mod:`service.auth`."""
        return Tokens(
            self.dev_mode,
            {
                # unset or empty (compose's ${SCANCLOUD_READ_TOKEN:-}): the reads are open
                Scope.READ: self.read_token.get_secret_value() or None if self.read_token else None,
                Scope.WRITE: self.write_token.get_secret_value(),
                Scope.SQL: self.sql_token.get_secret_value(),
                Scope.ADMIN: self.admin_token.get_secret_value(),
            },
        )

    def amplitude_config(self) -> AmplitudeConfig:
        """The ingest's amplitude analysis (:class:`scancloud.amplitude.AmplitudeConfig`)."""
        return AmplitudeConfig(
            k_peaks=self.k_peaks,
            threshold=self.threshold,
            stack_threshold_exponent=self.stack_threshold_exponent,
            background_span=self.background_span,
            stack=self.stack,
        )

    @property
    def db_path(self) -> Path:
        return self.data_dir / self.db_file

    @property
    def raw_dir(self) -> Path:
        return self.data_dir / "raw"
