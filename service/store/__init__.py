"""The DuckDB store: opening, the commit protocol, raw segments, queries."""
