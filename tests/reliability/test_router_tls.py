"""The committed router configurations (docker/zenoh/*.json5) on loopback with certificates made here:
TLS (server authentication), and mutual TLS with access control by certificate common name."""

from __future__ import annotations

import json
import shutil

import pytest
import zenoh

from cuffguard.bus import codec, keys
from cuffguard.bus.messages import ShoulderAngles
from tests.conftest import REPO_ROOT, free_port
from tests.helpers import stop_process, wait_for
from tests.reliability.pki import make_pki
from tests.reliability.procs import Router, Server, start_adapter

pytestmark = [pytest.mark.integration, pytest.mark.reliability,
              pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")]
CONFIGS = REPO_ROOT / "docker" / "zenoh"


def _tls_cfg(certs, *, ca: bool = True, client: str | None = None) -> list[str]:
    out = []
    if ca:
        out += ["--cfg", f"transport/link/tls/root_ca_certificate:{json.dumps(str(certs / 'ca.pem'))}"]
    if client:
        out += ["--cfg", f"transport/link/tls/connect_private_key:{json.dumps(str(certs / f'{client}.key.pem'))}",
                "--cfg", f"transport/link/tls/connect_certificate:{json.dumps(str(certs / f'{client}.pem'))}",
                "--cfg", "transport/link/tls/enable_mtls:true"]
    return out


def _client_config(endpoint: str, cfg: list[str]) -> zenoh.Config:
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    for path, value in (c.split(":", 1) for c in cfg[1::2]):
        config.insert_json5(path, value)
    return config


def _start_router(tmp_path, name: str) -> Router:
    return Router(f"tls/localhost:{free_port()}", config=CONFIGS / name, cwd=tmp_path,
                  log=tmp_path / "router.log").start()


def test_tls_router_carries_a_device_and_refuses_clients_without_the_ca(tmp_path) -> None:
    certs = make_pki(tmp_path)
    router = _start_router(tmp_path, "router-tls.json5")
    bus = ["--mode", "client", "--connect", router.endpoint, *_tls_cfg(certs)]
    server = Server(tmp_path / "cg.db", bus)
    adapter = None
    try:
        server.start()
        adapter = start_adapter("synthetic", "tls-dev", bus, "--rate-hz", "50")
        wait_for(lambda: server.online("tls-dev"), timeout_s=20, what="device online over TLS")
        with pytest.raises(zenoh.ZError):  # the router's certificate is not trusted without the CA
            zenoh.open(_client_config(router.endpoint, [*_tls_cfg(certs, ca=False), "--cfg", "connect/timeout_ms:0"]))
        plain = router.endpoint.replace("tls/localhost", "tcp/127.0.0.1")
        with pytest.raises(zenoh.ZError):  # and plain TCP does not speak to a TLS listener
            zenoh.open(_client_config(plain, ["--cfg", "connect/timeout_ms:0"]))
    finally:
        if adapter:
            stop_process(adapter)
        server.stop()
        router.stop()


def test_mtls_access_control_lets_a_device_publish_only_its_own_keys(tmp_path) -> None:
    certs = make_pki(tmp_path, {"server": "cuffguard-server", "sim-1": "device-sim-1", "rogue": "rogue"})
    router = _start_router(tmp_path, "router-mtls-acl.json5")
    server = Server(tmp_path / "cg.db", ["--mode", "client", "--connect", router.endpoint,
                                         *_tls_cfg(certs, client="server")])
    adapter = None
    try:
        server.start()
        adapter = start_adapter("synthetic", "sim-1", ["--mode", "client", "--connect", router.endpoint,
                                                       *_tls_cfg(certs, client="sim-1")], "--rate-hz", "50")
        wait_for(lambda: server.online("sim-1"), timeout_s=20, what="sim-1 online over mutual TLS")
        # sim-1's certificate may not speak for another device; a certificate not in the policy not at all.
        for who, device in (("sim-1", "sim-2"), ("rogue", "rogue-1")):
            cfg = _tls_cfg(certs, client=who)
            with zenoh.open(_client_config(router.endpoint, cfg)) as session:
                token = session.liveliness().declare_token(keys.key("alive", device))
                pub = session.declare_publisher(keys.key("angles", device))
                for seq in range(50):
                    pub.put(codec.encode(codec.new(ShoulderAngles, seq=seq, angles=[0.1, 0.5, 0.0])))
                pub.undeclare()
                token.undeclare()
        # the legitimate device kept flowing while the others tried: then the others were not heard
        wait_for(lambda: server.devices()["sim-1"]["rate_hz"] > 40, what="sim-1 still flowing")
        assert set(server.devices()) == {"sim-1"}
    finally:
        if adapter:
            stop_process(adapter)
        server.stop()
        router.stop()
