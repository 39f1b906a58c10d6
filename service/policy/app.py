"""The policy server's FastAPI app: a DDPG actor behind ``POST /v1/policy/act``.

Routes
------
``POST /v1/policy/act``
    ``{"observation": [...]}`` -> ``{"action": [...], "model_version"}``, or
    ``{"observations": [[...], ...]}`` -> ``{"actions": [[...], ...], "model_version"}`` in one
    forward pass (at most ``max_batch``). A bad body is a 422 that says what was wrong.
``GET /v1/policy``
    The model: checkpoint path, sha256, version, load time, device, spaces, observation layout.
``POST /v1/policy/reload``
    ``{"path": ...}`` (optional): load that checkpoint, or the current file again.
``GET /v1/health``, ``/healthz``, ``/readyz``
    Liveness (``/v1/health``, left out of the schema, is the trivial endpoint that
    ``bench policy`` compares the act route with); ``/readyz`` names the model version.

Model swap
----------
:attr:`PolicyHolder.current` is one reference to an immutable :class:`LoadedPolicy`. A request
reads it once and runs on that model to its end. A reload reads the file, hashes its bytes,
builds and warms the actor in a worker thread while requests go on being answered, and only
then assigns the reference (one atomic store): no request waits for a load or fails because of
one, requests in flight finish on the old model, and a file that does not load leaves the old
model serving. Reloads are serialised by a lock that act requests never take.

Auto-reload is a background task of the app, not a check in the request path: every
``reload_poll_s`` (1 s) it stats the current checkpoint, and when its (mtime, size, inode)
changed it reloads as above. A changed file that does not load is logged and left alone until
it changes again (a half-written copy is retried once it is complete; ``DDPGAgent.save``
writes through a rename, so it is never seen half-written).
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import io
import logging
import os
import re
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated

import numpy as np
import torch
from fastapi import APIRouter, Depends, FastAPI, Request
from fastapi.responses import JSONResponse
from starlette.concurrency import run_in_threadpool

from scancloud.ddpg import DDPGAgent, resolve_device
from scancloud.observation import ObservationConfig, observation_layout, observation_size
from schemas.policy import (
    ObservationError,
    ObservationPartPublic,
    PolicyActBatchPublic,
    PolicyActPublic,
    PolicyActRequest,
    PolicyPublic,
    PolicyReload,
    PolicyReloadPublic,
    SpacePublic,
    body_too_large,
    max_body_bytes,
    parse_act_body,
)
from service.api import auth, errors
from service.policy.settings import PolicySettings

log = logging.getLogger(__name__)

VERSION_HEX = 12
"""Hex digits of the checkpoint's sha256 that make the model version."""
INLINE_BODY_BYTES = 64 * 1024
"""Act bodies up to this size are answered on the event loop; larger ones in a worker thread,
so a big batch does not hold up the single observations queued behind it."""
TRAIN_COMMAND = "scancloud train"
_FORMAT_ERROR = re.compile(r"not a DDPG checkpoint|DDPG checkpoint version")  # _check_format's


class CheckpointError(Exception):
    """A checkpoint that is missing or does not load; ``message`` says which and why."""

    code = "bad_checkpoint"

    def __init__(self, message: str, code: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.code = code or self.code


Stamp = tuple[int, int, int]
"""(mtime_ns, size, inode) of a checkpoint file: a change means a new file to load."""


def file_stamp(path: Path) -> Stamp:
    st = os.stat(path)
    return st.st_mtime_ns, st.st_size, st.st_ino


@dataclass(frozen=True)
class LoadedPolicy:
    """One loaded actor and what the API says about it; never changed once built."""

    actor: torch.nn.Module
    device: torch.device
    path: Path
    stamp: Stamp
    obs_dim: int
    action_shape: tuple[int, ...]
    public: PolicyPublic

    @property
    def version(self) -> str:
        return self.public.model_version

    def actions(self, obs: np.ndarray) -> np.ndarray:
        """float32 (n, *action_shape) for float32 ``obs`` (n, obs_dim), in one forward pass."""
        with torch.inference_mode():
            out = self.actor(torch.from_numpy(obs).to(self.device))
            return out.cpu().numpy().reshape(len(obs), *self.action_shape)


def load_policy(path: Path, settings: PolicySettings) -> LoadedPolicy:
    """Read, hash, load and warm up the actor of a DDPG checkpoint.

    The bytes hashed are the bytes loaded (the file is read once), so ``model_version`` names
    exactly the weights that answer.

    Raises
    ------
    CheckpointError
        The file is missing (``code`` checkpoint_missing), unreadable or not a DDPG checkpoint.
    """
    path = path.expanduser().resolve()
    try:
        stamp = file_stamp(path)  # before the read: a later change is seen as one
        data = path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(
            f"no policy checkpoint at {path}: make one with `{TRAIN_COMMAND}` "
            "(or name another with --checkpoint / SCANCLOUD_POLICY_CHECKPOINT)",
            code="checkpoint_missing",
        ) from None
    except OSError as exc:
        raise CheckpointError(f"cannot read the policy checkpoint {path}: {exc}") from None
    device = resolve_device(settings.device)
    try:
        # torch.load reads file objects as well as paths
        agent = DDPGAgent.load(io.BytesIO(data), device=str(device), actor_only=True)
    except Exception as exc:  # torch's weights-only unpickler raises anything on a foreign file
        first = (str(exc).splitlines() or [""])[0][:200]
        reason = first if _FORMAT_ERROR.match(first) else f"torch cannot read it: {exc!r}"[:200]
        raise CheckpointError(f"{path} is not a DDPG actor checkpoint ({reason})") from None
    actor = agent.actor.eval()
    obs_dim = int(np.prod(agent.observation_space.shape))
    action_shape = tuple(int(k) for k in agent.action_space.shape)
    sha = hashlib.sha256(data).hexdigest()
    public = PolicyPublic(
        checkpoint=str(path),
        sha256=sha,
        model_version=sha[:VERSION_HEX],
        loaded_at=datetime.now(UTC),
        device=str(device),
        torch_threads=torch.get_num_threads(),
        hidden=list(agent.cfg.hidden),
        base_policy=agent.cfg.base_policy,
        base_args=dict(agent.cfg.base_args),
        residual_scale=(
            list(agent.cfg.residual_scale)
            if isinstance(agent.cfg.residual_scale, tuple)
            else agent.cfg.residual_scale
        ),
        max_batch=settings.max_batch,
        auto_reload=(
            f"the checkpoint's mtime is checked every {settings.reload_poll_s:g} s"
            if settings.reload_poll_s > 0
            else "off"
        ),
        observation_space=_space(agent.observation_space),
        action_space=_space(agent.action_space),
        observation_layout=_layout(obs_dim),
    )
    policy = LoadedPolicy(actor, device, path, stamp, obs_dim, action_shape, public)
    policy.actions(np.zeros((1, obs_dim), np.float32))  # warm-up: the first request is not slow
    return policy


def _space(space) -> SpacePublic:
    def bounds(a: np.ndarray) -> list[float | None]:
        return [float(v) if np.isfinite(v) else None for v in np.ravel(a)]

    return SpacePublic(shape=list(space.shape), low=bounds(space.low), high=bounds(space.high))


def _layout(obs_dim: int) -> list[ObservationPartPublic] | None:
    cfg = ObservationConfig()
    if obs_dim != observation_size(cfg):
        return None
    return [
        ObservationPartPublic(name=name, start=s.start, stop=s.stop)
        for name, s in observation_layout(cfg).items()
    ]


class PolicyHolder:
    """The model serving now, its swaps, and the act counters.

    Parameters
    ----------
    current : LoadedPolicy
        The model to serve first.
    settings : PolicySettings
        Device and batch limit of every model loaded later.
    """

    def __init__(self, current: LoadedPolicy, settings: PolicySettings) -> None:
        self.current = current
        self.settings = settings
        self.acts = 0
        self.observations = 0
        self._lock = asyncio.Lock()
        self._refused: Stamp | None = None

    async def reload(self, path: Path | None = None) -> tuple[LoadedPolicy, LoadedPolicy]:
        """Load ``path`` (default: the current file again), then swap; (old, new) models."""
        async with self._lock:
            old = self.current
            new = await asyncio.to_thread(load_policy, path or old.path, self.settings)
            self.current = new
        log.info("policy reloaded: %s -> %s (%s)", old.version, new.version, new.path)
        return old, new

    async def reload_if_changed(self) -> bool:
        """Reload the current file when its stamp changed since it was loaded; whether it did.

        A changed file that does not load is logged and not tried again until it changes.
        """
        async with self._lock:
            old = self.current
            try:
                stamp = file_stamp(old.path)
            except OSError:  # removed, or being replaced: keep serving, look again later
                return False
            if stamp in {old.stamp, self._refused}:
                return False
            try:
                new = await asyncio.to_thread(load_policy, old.path, self.settings)
            except CheckpointError as exc:
                self._refused = stamp
                log.warning(
                    "checkpoint changed but not reloaded: %s; still serving %s",
                    exc.message,
                    old.version,
                )
                return False
            self.current = new
        log.info("checkpoint %s changed: policy %s -> %s", new.path, old.version, new.version)
        return True

    async def watch(self, every_s: float) -> None:
        """Run :meth:`reload_if_changed` every ``every_s`` seconds, until cancelled."""
        while True:
            await asyncio.sleep(every_s)
            try:
                await self.reload_if_changed()
            except Exception:  # the watcher outlives any one failure; the old model serves on
                log.exception("checking the policy checkpoint for a change failed")


def get_holder(request: Request) -> PolicyHolder:
    return request.app.state.policy


HolderDep = Annotated[PolicyHolder, Depends(get_holder)]
router = APIRouter(tags=["policy"])


def act_answer(policy: LoadedPolicy, body: bytes, max_batch: int) -> tuple[dict, int]:
    """The act response of ``body`` on ``policy``, and the observations it held."""
    obs, batched = parse_act_body(body, policy.obs_dim, max_batch)
    actions = policy.actions(obs)
    if batched:
        return {"actions": actions.tolist(), "model_version": policy.version}, len(obs)
    return {"action": actions[0].tolist(), "model_version": policy.version}, 1


async def read_body(request: Request, obs_dim: int, max_batch: int) -> bytes:
    """The request's body, refused (:func:`schemas.policy.body_too_large`) as soon as it passes
    :func:`schemas.policy.max_body_bytes`: an oversized body is never held whole."""
    limit = max_body_bytes(obs_dim, max_batch)
    declared = request.headers.get("content-length", "")
    if declared.isdigit() and int(declared) > limit:
        raise body_too_large(obs_dim, max_batch)
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise body_too_large(obs_dim, max_batch)
        chunks.append(chunk)
    return b"".join(chunks)


_ACT_BODY_DOC = {
    "requestBody": {
        "required": True,
        "content": {"application/json": {"schema": PolicyActRequest.model_json_schema()}},
    }
}


@router.post(
    "/v1/policy/act",
    response_model=PolicyActPublic | PolicyActBatchPublic,
    openapi_extra=_ACT_BODY_DOC,
    responses={422: {"description": "a bad observation; the message says what was wrong"}},
)
async def act(request: Request) -> JSONResponse:
    """The actor's action for one observation, or its actions for a batch (one forward pass).

    The body is parsed from its raw bytes (:func:`schemas.policy.parse_act_body`), not by a
    FastAPI body parameter: same rules, a fraction of the cost per request.
    """
    holder: PolicyHolder = request.app.state.policy  # no dependency resolution on the hot path
    policy = holder.current  # read once: this request runs on this model to its end
    max_batch = holder.settings.max_batch
    body = await read_body(request, policy.obs_dim, max_batch)
    if len(body) <= INLINE_BODY_BYTES:
        content, n = act_answer(policy, body, max_batch)
    else:
        content, n = await run_in_threadpool(act_answer, policy, body, max_batch)
    holder.acts += 1
    holder.observations += n
    return JSONResponse(content)


@router.get("/v1/policy", response_model=PolicyPublic)
async def policy_info(holder: HolderDep) -> PolicyPublic:
    """The model answering now: checkpoint, sha256, version, device, spaces, layout."""
    return holder.current.public


@router.post("/v1/policy/reload", response_model=PolicyReloadPublic)
async def reload(holder: HolderDep, body: PolicyReload | None = None) -> PolicyReloadPublic:
    """Load a checkpoint (default: the current file again) and swap it in once it is loaded.

    Requests keep being answered by the old model meanwhile; a file that does not load is a
    422 and the old model keeps serving.
    """
    path = Path(body.path) if body is not None and body.path else None
    old, new = await holder.reload(path)
    return PolicyReloadPublic(**new.public.model_dump(), previous_version=old.version)


@router.get("/v1/health", include_in_schema=False)  # the trivial baseline of `bench policy`
async def health() -> dict:
    return {"status": "ok"}


@router.get("/healthz")
async def healthz() -> dict:
    return {"status": "ok"}


@router.get("/readyz")
async def readyz(holder: HolderDep) -> dict:
    return {"status": "ready", "model_version": holder.current.version}


def install_errors(app: FastAPI) -> None:
    """The service's error bodies (``service.api.errors``), and the policy's own errors:
    a bad observation or a checkpoint that does not load is a 422 that says what was wrong."""
    errors.install(app)

    @app.exception_handler(ObservationError)
    async def observation_error(_: Request, exc: ObservationError) -> JSONResponse:
        return JSONResponse({"error": "bad_observation", "message": exc.message}, 422)

    @app.exception_handler(CheckpointError)
    async def checkpoint_error(_: Request, exc: CheckpointError) -> JSONResponse:
        return JSONResponse({"error": exc.code, "message": exc.message}, 422)


def create_policy_app(settings: PolicySettings | None = None) -> FastAPI:
    """The policy server with its first model loaded (raises :class:`CheckpointError`).

    Sets torch's intra-op threads of this process to ``settings.threads``.
    """
    settings = settings or PolicySettings()
    torch.set_num_threads(settings.threads)
    holder = PolicyHolder(load_policy(settings.checkpoint, settings), settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        watcher = None
        if settings.reload_poll_s > 0:
            watcher = asyncio.create_task(holder.watch(settings.reload_poll_s))
        try:
            yield
        finally:
            if watcher is not None:
                watcher.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await watcher
            log.info(
                "policy server: answered %d act requests (%d observations); last model %s",
                holder.acts,
                holder.observations,
                holder.current.version,
            )

    app = FastAPI(
        title="ScanCloud policy",
        version="0.1.0",
        lifespan=lifespan,
        dependencies=[auth.dependency(settings.tokens())],
        responses=errors.error_responses(401, 403),
        description="The adaptive cart's DDPG actor: observation in, next move out",
    )
    app.state.policy = holder
    install_errors(app)
    app.include_router(router)
    return app
