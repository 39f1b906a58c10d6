"""docker-compose.yml and the Dockerfile, checked without a Docker engine.

Every ScanCloud container runs a ``scancloud`` subcommand (the image's entry point): each
command must parse as the real CLI would parse it, each ``SCANCLOUD_*`` variable must be a
setting some process reads, each mounted file must exist, and the image must hold every package
the project installs.
"""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import pytest
import typer
import yaml
import zenoh

from cli.main import app
from clients.rest import TOKEN_ENV
from clients.stream import TLS_ENV
from schemas.zenoh_config import zenoh_config_json5
from service.policy.settings import PolicySettings
from service.settings import ServiceSettings
from workers.adaptive_cart import AdaptiveCartSettings
from workers.roi_worker import RoiWorkerSettings

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
SECURE = yaml.safe_load((ROOT / "docker-compose.secure.yml").read_text())
SERVICES: dict = COMPOSE["services"]
OURS = {name: s for name, s in SERVICES.items() if "build" in s}
SECURE_COMMANDS = {name: s for name, s in SECURE["services"].items() if "command" in s}
SETTINGS = [ServiceSettings, PolicySettings, RoiWorkerSettings, AdaptiveCartSettings]
CLIENT_ENV = {TOKEN_ENV, *TLS_ENV}  # read by clients.rest / clients.stream, not a settings class


def _commands() -> dict:
    """The CLI's subcommands by name, as typer builds them (parsers, not invocations)."""
    return typer.main.get_command(app).commands


def test_the_file_has_every_part_of_the_system() -> None:
    assert {"zenoh", "service", "policy", "roi-worker", "simulator"} <= set(SERVICES)
    assert SERVICES["zenoh"]["image"].startswith("eclipse/zenoh:")
    assert "scancloud-data" in COMPOSE["volumes"]
    assert any(v.startswith("scancloud-data:") for v in SERVICES["service"]["volumes"])


@pytest.mark.parametrize(
    "command",
    [pytest.param(s["command"], id=n) for n, s in sorted(OURS.items())]
    + [pytest.param(s["command"], id=f"secure-{n}") for n, s in sorted(SECURE_COMMANDS.items())],
)
def test_every_command_is_a_real_cli_command(command: list) -> None:
    command = [str(a) for a in command]
    name = command[0]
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
    known = set(CLIENT_ENV)
    for cls in SETTINGS:
        prefix = cls.model_config["env_prefix"]
        known |= {f"{prefix}{field}".upper() for field in cls.model_fields}
    for name, s in [*SERVICES.items(), *SECURE["services"].items()]:
        for key in s.get("environment", {}):
            if key.startswith("SCANCLOUD_"):
                assert key in known, f"{name}: {key} is read by no process"


def test_the_tokens_come_from_the_environment_never_from_the_file() -> None:
    service_env = SERVICES["service"]["environment"]
    for scope in ("WRITE", "SQL", "ADMIN"):
        value = service_env[f"SCANCLOUD_{scope}_TOKEN"]
        assert value.startswith("${") and ":?" in value, value  # compose stops when unset
    assert "SCANCLOUD_DEV_MODE" not in service_env
    assert SERVICES["policy"]["environment"]["SCANCLOUD_POLICY_ADMIN_TOKEN"].startswith("${")
    assert all(s["environment"]["SCANCLOUD_ZENOH_MODE"] == "client" for s in OURS.values())


@pytest.mark.parametrize("name", ["zenoh-router.json5", "zenoh-router.secure.json5"])
def test_the_routers_wait_out_back_pressure_as_every_session_does(name: str) -> None:
    router = zenoh.Config.from_file(str(ROOT / "deploy" / name))
    session = zenoh.Config.from_json5(zenoh_config_json5(["tcp/127.0.0.1:7447"]))
    for key in ("transport/link/tx/lease", "transport/link/tx/queue/congestion_control/block"):
        assert router.get_json(key) == session.get_json(key), key


def test_the_secure_router_names_the_certificates_make_certs_writes() -> None:
    conf = zenoh.Config.from_file(str(ROOT / "deploy" / "zenoh-router.secure.json5"))
    assert conf.get_json("listen/endpoints") == '["tls/0.0.0.0:7447"]'
    assert conf.get_json("transport/link/tls/enable_mtls") == "true"
    acl = json.loads(conf.get_json("access_control"))
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    script = (ROOT / "deploy" / "make-certs.sh").read_text()
    made = set(re.search(r"for cn in ([\w\s-]+); do", script).group(1).split())
    named = {cn for subject in acl["subjects"] for cn in subject["cert_common_names"]}
    assert named <= made and "zenoh-router" in made
    tls = json.loads(conf.get_json("transport/link/tls"))
    files = {
        Path(v).name for k, v in tls.items() if v and k.endswith(("certificate", "private_key"))
    }
    assert files <= {"ca.pem"} | {f"{cn}{s}" for cn in made for s in (".pem", "-key.pem")}
    for name, s in SECURE["services"].items():
        for key, value in s.get("environment", {}).items():
            if key in TLS_ENV:
                assert Path(value).name in {"ca.pem"} | {
                    f"{cn}{x}" for cn in made for x in (".pem", "-key.pem")
                }, (name, value)
        if name != "zenoh" and "command" in s:
            assert "tls/zenoh:7447" in s["command"], name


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
