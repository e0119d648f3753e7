"""No container engine runs here, so the docker files are checked against the code they drive: every
command parses with the real CLI, every environment name is a setting, ports and endpoints line up, the
health check's URL is a route; and the server's compose command + environment runs for real against a
loopback router, with the image's HEALTHCHECK command passing."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys

import pytest
import yaml

from cuffguard.api.settings import ENV_VARS
from cuffguard.cli import build_parser
from cuffguard.commands.server import settings_from_args
from tests.conftest import REPO_ROOT, free_port
from tests.helpers import stop_process, wait_for
from tests.reliability.procs import Router

DOCKER = REPO_ROOT / "docker"
COMPOSE = yaml.safe_load((DOCKER / "compose.yaml").read_text())
DOCKERFILE = (DOCKER / "Dockerfile").read_text()
SERVICES = COMPOSE["services"]


def _stage(name: str) -> str:
    """The text of one ``FROM ... AS name`` stage of the Dockerfile."""
    m = re.search(rf"^FROM \S+ AS {name}\n(.*?)(?=^FROM |\Z)", DOCKERFILE, re.M | re.S)
    assert m, f"no stage {name}"
    return m.group(1)


def _instruction(stage: str, word: str) -> list[str]:
    return [m.group(1) for m in re.finditer(rf"^{word} (.*?)(?<!\\)$", stage.replace("\\\n", " "), re.M)]


def _exec_form(text: str) -> list[str]:
    return json.loads(text)


def _image_env(stage: str) -> dict[str, str]:
    env = {}
    for line in _instruction(stage, "ENV"):
        env.update(dict(kv.split("=", 1) for kv in shlex.split(line)))
    return env


def _command(service: str) -> list[str]:
    """The full argv a service's container runs (image ENTRYPOINT + compose command)."""
    target = SERVICES[service]["build"]["target"]
    entry = _instruction(_stage(target), "ENTRYPOINT")
    return (_exec_form(entry[0]) if entry else []) + SERVICES[service]["command"]


CUFFGUARD_SERVICES = [name for name, s in SERVICES.items() if "build" in s]


def test_compose_has_the_official_router_and_cuffguard_services() -> None:
    assert SERVICES["zenohd"]["image"].startswith("eclipse/zenoh:")
    assert set(CUFFGUARD_SERVICES) >= {"server", "kuka-sim"}
    stages = set(re.findall(r"^FROM \S+ AS (\S+)$", DOCKERFILE, re.M))
    assert {SERVICES[s]["build"]["target"] for s in CUFFGUARD_SERVICES} <= stages


@pytest.mark.parametrize("service", CUFFGUARD_SERVICES)
def test_service_command_parses_and_reaches_the_router(service: str) -> None:
    argv = _command(service)
    assert argv[0] == "cuffguard"
    args = build_parser().parse_args(argv[1:])  # SystemExit (a failure) on any unknown flag
    router_cmd = SERVICES["zenohd"]["command"]
    router_port = router_cmd[router_cmd.index("--listen") + 1].rsplit(":", 1)[1]
    env = {**_image_env(_stage(SERVICES[service]["build"]["target"])), **SERVICES[service].get("environment", {})}
    assert set(env) - {"PYTHONUNBUFFERED", "PIP_NO_CACHE_DIR", "PIP_DISABLE_PIP_VERSION_CHECK"} <= set(ENV_VARS)
    if args.command == "server":
        with pytest.MonkeyPatch.context() as mp:
            for k in list(os.environ):
                if k.startswith("CUFFGUARD_"):
                    mp.delenv(k)
            for k, v in env.items():
                mp.setenv(k, str(v))
            settings = settings_from_args(args)
        bus = settings.bus
        published = [p.rsplit(":", 1)[1] for p in SERVICES[service]["ports"]]
        assert published == [str(settings.port)]
        assert SERVICES[service]["ports"][0].startswith("127.0.0.1:"), "publish the server on loopback only"
        assert str(settings.db_path).startswith(SERVICES[service]["volumes"][0].split(":")[1] + "/")
        assert settings.demo is False
    else:
        from cuffguard.bus.connection import config_from_args

        bus = config_from_args(args)
    assert bus.mode == "client"
    assert bus.connect == (f"tcp/zenohd:{router_port}",)
    assert json.loads(bus.extra["connect/timeout_ms"]) == -1


def test_server_image_is_non_root_with_a_health_check_on_a_real_route() -> None:
    base, server = _stage("base"), _stage("server")
    assert _instruction(base, "USER") == ["cuffguard"]
    assert not _instruction(server, "USER"), "the server stage keeps the non-root user of base"
    assert "COPY --from=web /src/web/dist" in server
    assert "npm run build" in _stage("web")
    health = _instruction(server, "HEALTHCHECK")[0]
    assert "/api/v1/health" in health
    env = _image_env(server)
    assert _instruction(server, "EXPOSE") == [env["CUFFGUARD_PORT"]]


@pytest.mark.integration
def test_server_runs_from_the_compose_environment_and_passes_the_image_health_check(tmp_path) -> None:
    """The compose server's command and environment as a process (router host → loopback)."""
    router = Router(f"tcp/127.0.0.1:{free_port()}", log=tmp_path / "router.log").start()
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUFFGUARD_")}
    env |= {**_image_env(_stage("server")), **{k: str(v) for k, v in SERVICES["server"]["environment"].items()}}
    port = free_port()
    env |= {"CUFFGUARD_PORT": str(port), "CUFFGUARD_DB": str(tmp_path / "data" / "cuffguard.db"),
            "CUFFGUARD_WEB_DIR": str(REPO_ROOT / "web" / "dist"),
            "CUFFGUARD_ZENOH_CONNECT": env["CUFFGUARD_ZENOH_CONNECT"].replace("zenohd", "127.0.0.1").rsplit(":", 1)[0]
            + ":" + router.endpoint.rsplit(":", 1)[1]}
    argv = _command("server")
    proc = subprocess.Popen([sys.executable, "-m", "cuffguard.cli", *argv[1:], "--log-level", "warning"], env=env)
    health = _exec_form(re.search(r"CMD (\[.*\])", _instruction(_stage("server"), "HEALTHCHECK")[0]).group(1))
    assert health[0] == "python"
    try:
        wait_for(lambda: subprocess.run([sys.executable, *health[1:]], env=env, capture_output=True).returncode == 0
                 or proc.poll() is not None, timeout_s=180, interval_s=1.0, what="the image's health check passing")
        assert proc.poll() is None, f"server exited with {proc.returncode}"
        assert (tmp_path / "data" / "cuffguard.db").is_file()
    finally:
        stop_process(proc)
        router.stop()
