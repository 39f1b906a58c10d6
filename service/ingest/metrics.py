"""Prometheus metrics of the ingest, on a registry owned by one app (not the global one)."""

from __future__ import annotations

from collections.abc import Callable

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram


class IngestMetrics:
    """Counters and histograms of frames, traces, points and commits."""

    def __init__(self, registry: CollectorRegistry | None = None) -> None:
        self.registry = registry or CollectorRegistry()
        r = self.registry
        self.frames_received = Counter(
            "scancloud_frames_received", "A-scan frames submitted to the ingest", registry=r
        )
        self.frames_rejected = Counter(
            "scancloud_frames_rejected", "frames refused whole, by reason", ["reason"], registry=r
        )
        self.traces_stored = Counter(
            "scancloud_traces_stored", "A-scans committed (raw samples and points)", registry=r
        )
        self.traces_duplicate = Counter(
            "scancloud_traces_duplicate", "A-scans dropped as already stored", registry=r
        )
        self.points_stored = Counter(
            "scancloud_points_stored", "ScanCloud points committed", registry=r
        )
        self.batches_committed = Counter(
            "scancloud_batches_committed", "ingest commits", registry=r
        )
        self.batches_failed = Counter(
            "scancloud_batches_failed", "ingest commits that failed", registry=r
        )
        self.commit_seconds = Histogram(
            "scancloud_commit_seconds",
            "time to seal segments and commit one batch",
            registry=r,
            buckets=(0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5),
        )
        self.ingest_latency_seconds = Histogram(
            "scancloud_ingest_latency_seconds",
            "first frame of a batch received -> committed",
            registry=r,
            buckets=(0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0),
        )
        self.queue_depth = Gauge("scancloud_ingest_queue_frames", "frames waiting", registry=r)

    def observe_commit(self, traces: int, points: int, commit_s: float, latency_s: float) -> None:
        self.traces_stored.inc(traces)
        self.points_stored.inc(points)
        self.batches_committed.inc()
        self.commit_seconds.observe(commit_s)
        self.ingest_latency_seconds.observe(latency_s)

    def track_queue(self, depth: Callable[[], int]) -> None:
        self.queue_depth.set_function(depth)
