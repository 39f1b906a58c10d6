"""The ScanCloud service: the only process that opens the DuckDB store."""
