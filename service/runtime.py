"""What a running service holds: the store, the ingest pipeline, the Zenoh edge, metrics."""

from __future__ import annotations

import logging
from dataclasses import dataclass

from service.ingest.metrics import IngestMetrics
from service.ingest.pipeline import IngestConfig, IngestPipeline
from service.settings import ServiceSettings
from service.store.database import Store

log = logging.getLogger(__name__)


@dataclass
class Runtime:
    settings: ServiceSettings
    store: Store
    metrics: IngestMetrics
    pipeline: IngestPipeline
    zenoh: object | None  # service.ingest.zenoh_source.ZenohSource when enabled

    @classmethod
    def open(cls, settings: ServiceSettings) -> Runtime:
        store = Store(
            settings.db_path,
            settings.raw_dir,
            settings.duckdb_memory_limit,
            settings.duckdb_checkpoint_threshold,
        )
        metrics = IngestMetrics()
        config = IngestConfig(
            batch_traces=settings.ingest_batch_traces,
            max_latency_s=settings.ingest_max_latency_ms / 1000.0,
            queue_frames=settings.ingest_queue_frames,
            analysis_threads=settings.ingest_analysis_threads,
            amplitude=settings.amplitude_config(),
        )
        pipeline = IngestPipeline(store, config, metrics)
        metrics.track_queue(pipeline.queue_depth)
        pipeline.start()
        source = None
        if settings.zenoh_enabled:
            from service.ingest.zenoh_source import ZenohSource

            source = ZenohSource(
                pipeline,
                settings.zenoh_listen,
                settings.zenoh_connect,
                mode=settings.zenoh_mode,
                tls=settings.zenoh_tls(),
            )
            source.start()
        log.info(
            "store %s at schema version %d; zenoh %s",
            settings.db_path,
            store.version,
            settings.zenoh_listen if source else "off",
        )
        return cls(settings, store, metrics, pipeline, source)

    @property
    def ready(self) -> bool:
        return self.pipeline.alive and (self.zenoh is None or self.zenoh.alive)

    def close(self) -> None:
        if self.zenoh is not None:
            self.zenoh.stop_receiving()
        self.pipeline.stop()  # drains: its commits are still announced on Zenoh
        if self.zenoh is not None:
            self.zenoh.close()
        self.store.close()
