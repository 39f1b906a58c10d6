"""The REST API of the service (FastAPI, prefix /v1)."""
