"""Who may do what: bearer tokens with scopes, shared by the service and the policy server.

Four scopes. ``read``: GET routes (open unless a read token is configured); ``write``:
every POST that stores something (surveys, frames, analyses, rewards); ``sql``: the read-only
SQL endpoint; ``admin``: operations on the running process (``/v1/admin/*``, the policy
server's reload). A token grants its own scope; the admin token grants every scope, and the
write and SQL tokens grant ``read`` too.

Outside dev mode a process refuses to start while a token it needs is unset, left at
:data:`DEFAULT_TOKEN`, shorter than :data:`MIN_TOKEN_CHARS` or shared by two scopes
(:func:`check_tokens`). In dev mode nothing is asked and the process says so loudly at start,
in ``/readyz`` and in a response header on every answer.
"""

from __future__ import annotations

import hmac
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum

log = logging.getLogger(__name__)

DEFAULT_TOKEN = "change-me"
"""The placeholder of every token setting: refused outside dev mode."""
MIN_TOKEN_CHARS = 16
DEV_MODE_HEADER = "X-ScanCloud-Dev-Mode"
DEV_MODE_WARNING = (
    "DEV MODE: no token is asked; anyone who reaches this port can write, query and administer "
    "it. Set the tokens (SCANCLOUD_*_TOKEN) and SCANCLOUD_DEV_MODE=false outside a laptop."
)


class Scope(StrEnum):
    READ = "read"
    WRITE = "write"
    SQL = "sql"
    ADMIN = "admin"


GRANTS: Mapping[Scope, frozenset[Scope]] = {
    Scope.READ: frozenset({Scope.READ}),
    Scope.WRITE: frozenset({Scope.WRITE, Scope.READ}),
    Scope.SQL: frozenset({Scope.SQL, Scope.READ}),
    Scope.ADMIN: frozenset(Scope),
}
"""The scopes each token's holder may use."""


class InsecureConfigError(ValueError):
    """Tokens that must not be used outside dev mode (the message lists them)."""


@dataclass(frozen=True)
class Tokens:
    """The configured token of each scope (None: no token of that scope).

    Attributes
    ----------
    dev_mode : bool
        True: every request is allowed (and the process warns about it).
    by_scope : mapping of Scope to str or None
        The token of each scope; a scope without one is open (``read``) or closed (the others).
    """

    dev_mode: bool
    by_scope: Mapping[Scope, str | None]

    def scopes_of(self, token: str | None) -> frozenset[Scope]:
        """The scopes ``token`` grants (empty for None or an unknown token)."""
        if token is None:
            return frozenset()
        granted: set[Scope] = set()
        for scope, expected in self.by_scope.items():
            # compare_digest on every configured token: the time does not say which matched
            if expected is not None and hmac.compare_digest(token.encode(), expected.encode()):
                granted |= GRANTS[scope]
        return frozenset(granted)

    def is_open(self, scope: Scope) -> bool:
        """Whether ``scope`` needs no token: dev mode, or reads without a read token."""
        return self.dev_mode or (scope is Scope.READ and self.by_scope.get(Scope.READ) is None)


def check_tokens(
    tokens: Tokens, required: tuple[Scope, ...], env_prefix: str = "SCANCLOUD_"
) -> None:
    """Refuse tokens that are unsafe outside dev mode; log the dev-mode warning in it.

    ``env_prefix`` names the settings in the message (``SCANCLOUD_POLICY_`` for the policy
    server).

    Raises
    ------
    InsecureConfigError
        A required scope without a token, a token left at :data:`DEFAULT_TOKEN` or shorter
        than :data:`MIN_TOKEN_CHARS`, or one token used for two scopes.
    """
    if tokens.dev_mode:
        log.warning(DEV_MODE_WARNING)
        return
    problems = []
    for scope in Scope:
        token = tokens.by_scope.get(scope)
        name = f"{env_prefix}{scope.value.upper()}_TOKEN"
        if token is None:
            if scope in required:
                problems.append(f"{name} is not set")
        elif token == DEFAULT_TOKEN:
            problems.append(f"{name} is the default {DEFAULT_TOKEN!r}")
        elif len(token) < MIN_TOKEN_CHARS:
            problems.append(f"{name} is shorter than {MIN_TOKEN_CHARS} characters")
    given = [t for t in tokens.by_scope.values() if t is not None]
    if len(set(given)) < len(given):
        problems.append("two scopes share one token")
    if problems:
        raise InsecureConfigError(
            "refusing to start outside dev mode: "
            + "; ".join(problems)
            + f" (set the tokens, or {env_prefix}DEV_MODE=true on a trusted machine)"
        )


def bearer_token(authorization: str | None) -> str | None:
    """The token of an ``Authorization: Bearer <token>`` header (None when absent)."""
    if not authorization:
        return None
    kind, _, value = authorization.partition(" ")
    if kind.lower() != "bearer" or not value.strip():
        return None
    return value.strip()
