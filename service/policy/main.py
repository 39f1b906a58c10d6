"""Entry point of the policy server process: ``scancloud policy`` or
``python -m service.policy.main`` (settings from ``SCANCLOUD_POLICY_*``)."""

from __future__ import annotations

import logging
import sys

import uvicorn

from service.auth import InsecureConfigError, Scope, check_tokens
from service.policy.app import CheckpointError, create_policy_app
from service.policy.settings import PolicySettings

log = logging.getLogger("service.policy.main")  # also when run as __main__


def main(settings: PolicySettings | None = None) -> None:
    """Load the checkpoint, then serve until interrupted.

    Raises
    ------
    CheckpointError
        The checkpoint is missing or does not load (nothing is served).
    InsecureConfigError
        Outside dev mode, when the admin token (of reload) is the default or too short.
    """
    settings = settings or PolicySettings()
    logging.basicConfig(
        level=settings.log_level, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    check_tokens(settings.tokens(), (Scope.ADMIN,), env_prefix="SCANCLOUD_POLICY_")
    app = create_policy_app(settings)
    policy = app.state.policy.current
    log.info(
        "policy server: %s (model %s, observation %d values, action %s) on %s, "
        "http://%s:%d; auto-reload: %s",
        policy.path,
        policy.version,
        policy.obs_dim,
        list(policy.action_shape),
        policy.device,
        settings.host,
        settings.port,
        policy.public.auto_reload,
    )
    uvicorn.run(
        app,
        host=settings.host,
        port=settings.port,
        log_level=settings.log_level.lower(),
        access_log=False,
    )


if __name__ == "__main__":
    try:
        main()
    except CheckpointError as exc:
        log.error("%s", exc.message)
        sys.exit(2)
    except InsecureConfigError as exc:
        log.error("%s", exc)
        sys.exit(2)
