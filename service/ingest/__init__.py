"""Ingest: Zenoh (or HTTP) frames -> amplitude analysis -> committed ScanCloud batches."""
