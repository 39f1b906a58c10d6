"""Numbered schema migrations of the ScanCloud DuckDB store and their runner."""
