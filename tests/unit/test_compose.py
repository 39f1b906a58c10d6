"""docker-compose.yml and the Dockerfile, checked without a Docker engine.

Every ScanCloud container runs a ``scancloud`` subcommand (the image's entry point): each
command must parse as the real CLI would parse it, each ``SCANCLOUD_*`` variable must be a
setting some process reads, each mounted file must exist, and the image must hold every package
the project installs.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest
import typer
import yaml
import zenoh

from cli.main import app
from service.policy.settings import PolicySettings
from service.settings import ServiceSettings
from workers.adaptive_cart import AdaptiveCartSettings
from workers.roi_worker import RoiWorkerSettings

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
SERVICES: dict = COMPOSE["services"]
OURS = {name: s for name, s in SERVICES.items() if "build" in s}
SETTINGS = [ServiceSettings, PolicySettings, RoiWorkerSettings, AdaptiveCartSettings]


def _commands() -> dict:
    """The CLI's subcommands by name, as typer builds them (parsers, not invocations)."""
    return typer.main.get_command(app).commands


def test_the_file_has_every_part_of_the_system() -> None:
    assert {"zenoh", "service", "policy", "roi-worker", "simulator"} <= set(SERVICES)
    assert SERVICES["zenoh"]["image"].startswith("eclipse/zenoh:")
    assert "scancloud-data" in COMPOSE["volumes"]
    assert any(v.startswith("scancloud-data:") for v in SERVICES["service"]["volumes"])


@pytest.mark.parametrize("name", sorted(OURS))
def test_every_command_is_a_real_cli_command(name: str) -> None:
    command = [str(a) for a in OURS[name]["command"]]
    sub = _commands().get(command[0])
    assert sub is not None, f"{name}: `scancloud {command[0]}` is not a command"
    # parses the options as the CLI does: an unknown option or a bad value raises
    with sub.make_context(command[0], command[1:]) as ctx:
        assert ctx.command.name == command[0]


def test_a_wrong_command_would_be_caught() -> None:
    commands = _commands()
    with pytest.raises(Exception, match="No such option"):
        commands["serve"].make_context("serve", ["--no-such-option", "1"])
    with pytest.raises(Exception, match="valid integer"):
        commands["serve"].make_context("serve", ["--port", "eighty"])
    assert "no-such-command" not in commands


def test_containers_reach_each_other_by_name_not_loopback() -> None:
    for name, s in OURS.items():
        args = " ".join(str(a) for a in s["command"])
        assert "127.0.0.1" not in args and "localhost" not in args, name
    for name in ("service", "policy"):  # bound to every interface of their container
        command = [str(a) for a in SERVICES[name]["command"]]
        assert command[command.index("--host") + 1] == "0.0.0.0"


def test_dependencies_and_health_checks_name_real_services_and_routes() -> None:
    for name, s in SERVICES.items():
        for dep in s.get("depends_on", {}):
            assert dep in SERVICES, f"{name} depends on unknown {dep}"
    ready = {"service": "/readyz", "policy": "/readyz"}
    for name, path in ready.items():
        assert path in " ".join(SERVICES[name]["healthcheck"]["test"])


def test_every_environment_variable_is_a_setting() -> None:
    known = set()
    for cls in SETTINGS:
        prefix = cls.model_config["env_prefix"]
        known |= {f"{prefix}{field}".upper() for field in cls.model_fields}
    for name, s in SERVICES.items():
        for key in s.get("environment", {}):
            if key.startswith("SCANCLOUD_"):
                assert key in known, f"{name}: {key} is read by no process"


def test_the_router_config_is_mounted_and_valid() -> None:
    mounts = [v.split(":") for v in SERVICES["zenoh"]["volumes"]]
    (source, target, _mode) = mounts[0]
    assert target in " ".join(SERVICES["zenoh"]["command"])
    conf = zenoh.Config.from_file(str(ROOT / source))
    assert conf.get_json("mode") == '"router"'
    assert conf.get_json("scouting/multicast/enabled") == "false"


def test_the_image_holds_every_package_and_runs_the_cli() -> None:
    dockerfile = (ROOT / "Dockerfile").read_text()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    packages = [p.rstrip("*") for p in project["tool"]["setuptools"]["packages"]["find"]["include"]]
    copied = set(re.findall(r"^COPY (\S+) \1$", dockerfile, flags=re.M))
    assert set(packages) <= copied, f"not copied into the image: {set(packages) - copied}"
    assert 'ENTRYPOINT ["scancloud"]' in dockerfile
    assert "torch==2.13.0" in dockerfile  # pinned first: never the CUDA build
