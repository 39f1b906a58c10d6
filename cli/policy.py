"""``scancloud policy``: serve the adaptive cart's DDPG actor over REST."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from service.policy.main import main
from service.policy.settings import PolicySettings, default_policy_path

DEFAULT_CHECKPOINT = default_policy_path()
"""``scancloud/data/policy.pt``: the actor the package ships (made by ``scancloud train``)."""


def policy_command(
    checkpoint: Path, host: str, port: int, device: str, threads: int, dev: bool = False
) -> None:
    """Run the policy server on ``checkpoint`` until Ctrl-C.

    ``device`` is cpu, cuda or auto (CUDA when available); ``threads`` the torch threads.
    Other settings (batch limit, auto-reload period) come from ``SCANCLOUD_POLICY_*``.
    A missing or unusable checkpoint, or (outside ``dev``) a default admin token, prints what
    was wrong and exits with code 2.
    """
    from service.auth import InsecureConfigError
    from service.policy.app import CheckpointError

    console = Console(stderr=True)
    given = {"dev_mode": True} if dev else {}
    settings = PolicySettings(
        checkpoint=checkpoint, host=host, port=port, device=device, threads=threads, **given
    )
    try:
        main(settings)
    except CheckpointError as exc:
        console.print(f"[red]{exc.message}[/red]", soft_wrap=True)
        raise typer.Exit(2) from None
    except InsecureConfigError as exc:
        console.print(f"[red]{exc}[/red]", soft_wrap=True)
        raise typer.Exit(2) from None
