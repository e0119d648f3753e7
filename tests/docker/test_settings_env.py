"""The settings layer: defaults < CUFFGUARD_* environment < CLI flags; bad values are one clear error."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from cuffguard.api.settings import ENV_VARS, Settings
from cuffguard.cli import build_parser
from cuffguard.commands.server import settings_from_args
from tests.conftest import CUFFGUARD


def test_environment_fills_settings_and_the_bus() -> None:
    s = Settings.from_env({"CUFFGUARD_PORT": "9100", "CUFFGUARD_DB": "/data/x.db", "CUFFGUARD_DEMO": "yes",
                           "CUFFGUARD_ZENOH_MODE": "client", "CUFFGUARD_ZENOH_CONNECT": "tcp/a:7447, tcp/b:7447"})
    assert (s.port, s.db_path, s.demo) == (9100, Path("/data/x.db"), True)
    assert s.bus.mode == "client" and s.bus.connect == ("tcp/a:7447", "tcp/b:7447") and s.bus.listen == ()


def test_defaults_without_environment_are_local_and_not_demo() -> None:
    s = Settings.from_env({})
    assert s == Settings()
    assert s.demo is False and s.host == "127.0.0.1" and s.bus.listen == ("tcp/127.0.0.1:7447",)


@pytest.mark.parametrize(("name", "value", "words"), [
    ("CUFFGUARD_PORT", "eighty", "CUFFGUARD_PORT"),
    ("CUFFGUARD_PORT", "70000", "port must be"),
    ("CUFFGUARD_DEMO", "maybe", "CUFFGUARD_DEMO"),
    ("CUFFGUARD_ZENOH_MODE", "server", "zenoh mode"),
    ("CUFFGUARD_ZENOH_CONNECT", "7447", "invalid zenoh endpoint"),
])
def test_bad_environment_values_are_refused_by_name(name: str, value: str, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        Settings.from_env({name: value})


def test_flags_win_over_environment(monkeypatch) -> None:
    for k in ENV_VARS:
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("CUFFGUARD_PORT", "9100")
    monkeypatch.setenv("CUFFGUARD_ZENOH_MODE", "client")
    monkeypatch.setenv("CUFFGUARD_ZENOH_CONNECT", "tcp/router:7447")
    parser = build_parser()
    s = settings_from_args(parser.parse_args(["server"]))
    assert s.port == 9100 and s.bus.connect == ("tcp/router:7447",) and not s.demo
    s = settings_from_args(parser.parse_args(["server", "--port", "9200", "--connect", "tcp/other:1", "--demo"]))
    assert s.port == 9200 and s.bus.mode == "client" and s.bus.connect == ("tcp/other:1",) and s.demo


def test_server_refuses_a_bad_environment_with_one_line(tmp_path) -> None:
    env = {"PATH": "/usr/bin:/bin", "CUFFGUARD_PORT": "eighty"}
    r = subprocess.run([*CUFFGUARD, "server", "--db", str(tmp_path / "x.db")], env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2
    assert "CUFFGUARD_PORT='eighty'" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x.db").exists(), "nothing stored"
