"""Client of the policy server (``scancloud policy``): one action per observation, over REST."""

from __future__ import annotations

from typing import Any

import httpx
import numpy as np


class PolicyError(RuntimeError):
    """An error response of the policy server (its status and message)."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(f"policy server HTTP {status}: {message}")
        self.status, self.message = status, message


class PolicyClient:
    """Blocking client of ``/v1/policy``; one instance keeps one connection.

    Parameters
    ----------
    base_url : str
        The policy server, e.g. ``http://127.0.0.1:8100``.
    timeout_s : float
        Per request.
    """

    def __init__(self, base_url: str, timeout_s: float = 10.0) -> None:
        self.http = httpx.Client(base_url=base_url.rstrip("/"), timeout=timeout_s)

    def __enter__(self) -> PolicyClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.http.close()

    def _json(self, r: httpx.Response) -> Any:
        if r.status_code >= 400:
            try:
                body = r.json()
                message = body.get("message") or body.get("detail") or r.text
            except ValueError:
                message = r.text
            raise PolicyError(r.status_code, str(message))
        return r.json()

    def info(self) -> dict[str, Any]:
        """``GET /v1/policy``: the model, its version and its spaces."""
        return self._json(self.http.get("/v1/policy"))

    def act(self, observation: np.ndarray) -> tuple[np.ndarray, str]:
        """The action for one observation and the version of the model that chose it."""
        body = {"observation": np.asarray(observation, np.float64).ravel().tolist()}
        out = self._json(self.http.post("/v1/policy/act", json=body))
        return np.asarray(out["action"], np.float32), str(out["model_version"])

    def ready(self) -> bool:
        """Whether the server answers its health check."""
        try:
            return self.http.get("/v1/health").status_code == 200
        except httpx.TransportError:
            return False
