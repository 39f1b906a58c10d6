"""Hypothesis strategies and hand-made Arrow IPC for the tests (never used by the service)."""
