"""Typed client of the policy server (``scancloud policy``): actions for observations over REST."""

from __future__ import annotations

from typing import Any

import httpx
import numpy as np

from clients.rest import auth_headers
from schemas.policy import (
    PolicyActBatchPublic,
    PolicyActPublic,
    PolicyPublic,
    PolicyReload,
    PolicyReloadPublic,
)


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
    token : str, optional
        Bearer token (the admin token, for :meth:`reload`); default ``$SCANCLOUD_TOKEN``.
    """

    def __init__(self, base_url: str, timeout_s: float = 10.0, token: str | None = None) -> None:
        self.http = httpx.Client(
            base_url=base_url.rstrip("/"), timeout=timeout_s, headers=auth_headers(token)
        )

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

    def info(self) -> PolicyPublic:
        """``GET /v1/policy``: the model, its version and its spaces."""
        return PolicyPublic.model_validate(self._json(self.http.get("/v1/policy")))

    def act(self, observation: np.ndarray) -> tuple[np.ndarray, str]:
        """The action for one observation and the version of the model that chose it."""
        body = {"observation": np.asarray(observation, np.float64).ravel().tolist()}
        out = PolicyActPublic.model_validate(
            self._json(self.http.post("/v1/policy/act", json=body))
        )
        return np.asarray(out.action, np.float32), out.model_version

    def act_batch(self, observations: np.ndarray) -> tuple[np.ndarray, str]:
        """Actions (n, action_dim) for observations (n, obs_dim), in one forward pass."""
        obs = np.asarray(observations, np.float64)
        body = {"observations": obs.reshape(obs.shape[0], -1).tolist()}
        out = PolicyActBatchPublic.model_validate(
            self._json(self.http.post("/v1/policy/act", json=body))
        )
        return np.asarray(out.actions, np.float32).reshape(obs.shape[0], -1), out.model_version

    def reload(self, path: str | None = None) -> PolicyReloadPublic:
        """Load ``path`` (a checkpoint on the server), or the current file again; requests in
        flight are answered by the model they started with."""
        body = PolicyReload(path=path).model_dump()
        r = self.http.post("/v1/policy/reload", json=body)
        return PolicyReloadPublic.model_validate(self._json(r))

    def health(self) -> dict[str, Any]:
        """``GET /healthz`` of the policy server."""
        return self._json(self.http.get("/healthz"))

    def ready(self) -> bool:
        """Whether the server is ready: a model loaded and serving (``GET /readyz``)."""
        try:
            return self.http.get("/readyz").status_code == 200
        except httpx.TransportError:
            return False
