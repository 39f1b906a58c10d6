"""Bodies of the policy server (``service.policy``) and the parser of its act requests.

``POST /v1/policy/act`` is the hot path of an adaptive survey: the cart asks for its next move
every step. Its body is parsed by :func:`parse_act_body` from the raw bytes (pydantic-core's
JSON parser into a strict model, then one numpy conversion), about 25 us for one observation
of 160 values on the development machine, and every refusal is an :class:`ObservationError`
whose message says exactly what was wrong ("observation has 12 values, the model expects 160").
"""

from __future__ import annotations

import math
from datetime import datetime

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

MAX_BYTES_PER_VALUE = 64
"""Body bytes allowed per observation value (a float32 in JSON takes about 20), for the size cap."""
_SHOWN_INPUT_CHARS = 40
_NEEDS = "the body needs observation (a list of numbers) or observations (a list of such lists)"


class ObservationError(ValueError):
    """An act request the policy cannot answer; ``message`` says what was wrong."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class PolicyActRequest(BaseModel):
    """One observation, or a batch of them: exactly one of the two fields.

    Values are JSON numbers (no strings, no booleans) and finite; values outside the
    observation space's bounds are passed to the actor as they are.
    """

    model_config = ConfigDict(extra="forbid", strict=True)

    observation: list[float] | None = Field(
        default=None, description="one observation, as many values as the model expects"
    )
    observations: list[list[float]] | None = Field(
        default=None, description="a batch of observations, answered in one forward pass"
    )


class PolicyActPublic(BaseModel):
    """The action for one observation, and the model that chose it."""

    action: list[float] = Field(description="within the action space's bounds")
    model_version: str = Field(description="first 12 hex digits of the checkpoint's sha256")


class PolicyActBatchPublic(BaseModel):
    """The actions for a batch of observations, in order, and the model that chose them."""

    actions: list[list[float]]
    model_version: str


class SpacePublic(BaseModel):
    """A Box space: shape and bounds (flattened; null where a bound is infinite)."""

    shape: list[int]
    low: list[float | None]
    high: list[float | None]


class ObservationPartPublic(BaseModel):
    """One named part of the observation vector: ``observation[start:stop]``."""

    name: str
    start: int
    stop: int


class PolicyPublic(BaseModel):
    """The model the policy server answers with now."""

    checkpoint: str = Field(description="absolute path of the checkpoint file")
    sha256: str = Field(description="sha256 of the checkpoint file's bytes, hex")
    model_version: str = Field(description="first 12 hex digits of sha256")
    loaded_at: datetime
    device: str = Field(description="torch device of the actor")
    torch_threads: int
    hidden: list[int] = Field(description="hidden-layer widths of the actor")
    base_policy: str = Field(
        default="",
        description="a residual actor's base policy ('module:factory'; '' for a plain actor): "
        "the action is the base's plus the network's correction",
    )
    base_args: dict[str, float | int | str] = Field(
        default_factory=dict, description="the base policy's parameters"
    )
    residual_scale: float | list[float] = Field(
        default=1.0,
        description="a residual actor's largest correction, in half-ranges (one, or one per "
        "action dimension)",
    )
    max_batch: int = Field(description="observations one act request may hold at most")
    auto_reload: str = Field(description="how a changed checkpoint file is picked up")
    observation_space: SpacePublic
    action_space: SpacePublic
    observation_layout: list[ObservationPartPublic] | None = Field(
        default=None,
        description="the parts of scancloud.observation's default layout, when the model's "
        "observation has its size",
    )


class PolicyReload(BaseModel):
    """What to reload: another checkpoint, or (no path) the current file again."""

    model_config = ConfigDict(extra="forbid")

    path: str | None = Field(default=None, description="checkpoint path on the server")


class PolicyReloadPublic(PolicyPublic):
    """The model now serving, after a reload, and the one it replaced."""

    previous_version: str


def max_body_bytes(obs_dim: int, max_batch: int) -> int:
    """The largest act body accepted, bytes: ``max_batch`` observations of ``obs_dim`` values."""
    return 1024 + MAX_BYTES_PER_VALUE * obs_dim * max_batch


def body_too_large(obs_dim: int, max_batch: int) -> ObservationError:
    """The refusal of a body over :func:`max_body_bytes` (raised before it is read whole)."""
    return ObservationError(
        f"the body is larger than the {max_body_bytes(obs_dim, max_batch):,} bytes that "
        f"{max_batch} observations of {obs_dim} values need at most"
    )


def parse_act_body(body: bytes, obs_dim: int, max_batch: int) -> tuple[np.ndarray, bool]:
    """Observations of an act request body.

    Parameters
    ----------
    body : bytes
        The request's JSON body, a :class:`PolicyActRequest`.
    obs_dim : int
        Values the model expects per observation.
    max_batch : int
        Observations one request may hold at most.

    Returns
    -------
    observations : numpy.ndarray
        float32 (n, obs_dim), finite; n = 1 for a single ``observation``.
    batched : bool
        Whether the body held ``observations`` (answer with ``actions``).

    Raises
    ------
    ObservationError
        The body is not JSON, has the wrong fields, a value that is not a number, a wrong
        length, a non-finite value (or one beyond float32's range), no or too many
        observations, or is too large.
    """
    if len(body) > max_body_bytes(obs_dim, max_batch):
        raise body_too_large(obs_dim, max_batch)
    if not body.strip():
        raise ObservationError(_NEEDS)
    try:
        req = PolicyActRequest.model_validate_json(body)
    except ValidationError as exc:
        raise ObservationError(_describe(exc)) from None
    if req.observation is not None and req.observations is not None:
        raise ObservationError("send either observation or observations, not both")
    if req.observation is not None:
        rows, batched = [req.observation], False
    elif req.observations is not None:
        rows, batched = req.observations, True
        if not rows:
            raise ObservationError(f"observations is empty; send 1 to {max_batch} observations")
        if len(rows) > max_batch:
            raise ObservationError(
                f"observations holds {len(rows)} observations, at most {max_batch} per request"
            )
    else:
        raise ObservationError(_NEEDS)
    for i, row in enumerate(rows):
        if len(row) != obs_dim:
            name = f"observations[{i}]" if batched else "observation"
            raise ObservationError(f"{name} has {len(row)} values, the model expects {obs_dim}")
    with np.errstate(over="ignore"):  # beyond float32's range -> inf, refused below
        obs = np.asarray(rows, dtype=np.float32)
    if not np.isfinite(obs).all():
        i, j = (int(k) for k in np.argwhere(~np.isfinite(obs))[0])
        value = rows[i][j]
        name = f"observations[{i}][{j}]" if batched else f"observation[{j}]"
        if math.isfinite(value):
            raise ObservationError(f"{name} is {value!r}, beyond float32's range (3.4e38)")
        raise ObservationError(f"{name} is {value}; observation values must be finite")
    return obs, batched


def _describe(exc: ValidationError) -> str:
    """The first error of a :class:`PolicyActRequest` validation, in words."""
    errors = exc.errors(include_url=False)
    first = errors[0]
    kind, loc, shown = first["type"], first.get("loc", ()), _shown(first.get("input"))
    where = _where(loc)
    if kind == "json_invalid":
        text = f"the body is not valid JSON ({first.get('ctx', {}).get('error', first['msg'])})"
    elif kind == "model_type":
        text = f"the body must be a JSON object, got {shown}; {_NEEDS}"
    elif kind == "extra_forbidden":
        text = f"unknown field {where!r}; {_NEEDS}"
    elif kind == "list_type":
        text = f"{where} must be a list of numbers, got {shown}"
    elif kind in {"float_type", "float_parsing"}:
        text = f"{where} is not a number (got {shown})"
    else:
        text = f"{where or 'body'}: {first['msg']}"
    more = len(errors) - 1
    return text + (f" (and {more} more error{'s' if more > 1 else ''})" if more else "")


def _where(loc: tuple) -> str:
    """``("observations", 2, 5)`` -> ``observations[2][5]``."""
    if not loc:
        return ""
    return str(loc[0]) + "".join(f"[{k}]" for k in loc[1:])


def _shown(value: object) -> str:
    text = repr(value)
    return text if len(text) <= _SHOWN_INPUT_CHARS else text[: _SHOWN_INPUT_CHARS - 3] + "..."
