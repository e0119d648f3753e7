"""Server settings (one frozen dataclass): built-in defaults < ``CUFFGUARD_*`` environment < CLI flags.

:meth:`Settings.from_env` reads the environment (:data:`ENV_VARS` lists every name; the docker files use
them). CuffGuard has no configured secret to leave at a default: sign-in tokens are random per login and
the demo account (random password, printed once) exists only in demo mode (``--demo`` / ``CUFFGUARD_DEMO=1``;
``cuffguard run`` turns it on unless ``--no-demo``), which is never on unless asked for.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from cuffguard.bus.connection import DEFAULT_ENDPOINT, BusConfig

REPO_ROOT = Path(__file__).resolve().parents[3]

#: Environment variable → what it sets (``zenoh_*`` are the bus; lists are comma-separated).
ENV_VARS: dict[str, str] = {
    "CUFFGUARD_HOST": "host",
    "CUFFGUARD_PORT": "port",
    "CUFFGUARD_DB": "db_path",
    "CUFFGUARD_WEB_DIR": "web_dir",
    "CUFFGUARD_DEMO": "demo",
    "CUFFGUARD_SESSION_IDLE_S": "session_idle_s",
    "CUFFGUARD_SESSION_ABSOLUTE_S": "session_absolute_s",
    "CUFFGUARD_COOKIE_SECURE": "cookie_secure",
    "CUFFGUARD_GRID_RESOLUTION_DEG": "grid_resolution_deg",
    "CUFFGUARD_ZENOH_MODE": "zenoh_mode",
    "CUFFGUARD_ZENOH_LISTEN": "zenoh_listen",
    "CUFFGUARD_ZENOH_CONNECT": "zenoh_connect",
}
_TRUE, _FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off", "")


@dataclass(frozen=True)
class Settings:
    host: str = "127.0.0.1"
    port: int = 8000
    bus: BusConfig = field(default_factory=lambda: BusConfig(listen=(DEFAULT_ENDPOINT,)))
    db_path: Path = Path("var/cuffguard.db")
    web_dir: Path = REPO_ROOT / "web" / "dist"
    #: WebSocket frames per second to a browser (newest state wins between frames).
    ws_rate_hz: float = 60.0
    #: A device counts as offline when it has sent nothing for this long [s].
    device_silence_s: float = 1.0
    #: Live sessions: step of the balancer's static force grid [deg] (5 = thesis-like; tests use coarser).
    grid_resolution_deg: float = 5.0
    #: Patient join links expire after this long at most [s] (and when their session ends).
    join_token_ttl_s: float = 12 * 3600.0
    #: A signed-in session ends after this long without a request [s] (default 30 min).
    session_idle_s: float = 1800.0
    #: ... and this long after sign-in, active or not [s] (default 12 h).
    session_absolute_s: float = 43200.0
    #: Session cookie ``Secure`` flag: None = when the request is https; True/False forces it.
    cookie_secure: bool | None = None
    #: Demo mode: demo accounts with published passwords may exist; never for patients' data.
    demo: bool = False
    #: Serve the 3D view (a loopback viser server, proxied at /viz/<session_id>/).
    viz: bool = True

    def __post_init__(self) -> None:
        if not 1 <= self.port <= 65535:
            raise ValueError(f"port must be 1..65535, got {self.port}")
        if not 1.0 <= self.ws_rate_hz <= 240.0:
            raise ValueError(f"ws_rate_hz must be 1..240, got {self.ws_rate_hz}")
        if not 0.0 < self.session_idle_s <= self.session_absolute_s:
            raise ValueError("session_idle_s must be > 0 and <= session_absolute_s, "
                             f"got {self.session_idle_s} and {self.session_absolute_s}")

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None, **overrides) -> Settings:
        """Settings from ``CUFFGUARD_*`` variables (:data:`ENV_VARS`), then ``overrides`` (e.g. CLI flags)."""
        env = os.environ if environ is None else environ
        values: dict = {}
        for name, target in ENV_VARS.items():
            raw = env.get(name)
            if raw is not None and not target.startswith("zenoh_"):
                values[target] = _parse_env(name, target, raw)
        values["bus"] = bus_from_env(env)
        known = {f.name for f in fields(cls)}
        values.update({k: v for k, v in overrides.items() if k in known and v is not None})
        return cls(**values)


def bus_from_env(env: Mapping[str, str], base: BusConfig | None = None) -> BusConfig:
    """The bus part of the environment over ``base`` (default: listen on :data:`DEFAULT_ENDPOINT`)."""
    base = base or BusConfig(listen=(DEFAULT_ENDPOINT,))
    listen, connect = _env_list(env, "CUFFGUARD_ZENOH_LISTEN"), _env_list(env, "CUFFGUARD_ZENOH_CONNECT")
    if listen is not None or connect is not None:  # endpoints given: only those
        base = replace(base, listen=listen or (), connect=connect or ())
    mode = env.get("CUFFGUARD_ZENOH_MODE")
    return replace(base, mode=mode.strip()) if mode else base


def _env_list(env: Mapping[str, str], name: str) -> tuple[str, ...] | None:
    raw = env.get(name)
    return None if raw is None else tuple(x.strip() for x in raw.split(",") if x.strip())


def _parse_env(name: str, target: str, raw: str):
    try:
        if target == "port":
            return int(raw)
        if target == "demo":
            if raw.strip().lower() not in (*_TRUE, *_FALSE):
                raise ValueError(f"expected one of {_TRUE + _FALSE[:-1]}")
            return raw.strip().lower() in _TRUE
        if target in ("session_idle_s", "session_absolute_s", "grid_resolution_deg"):
            return float(raw)
        if target == "cookie_secure":  # auto (by request scheme) unless set
            value = raw.strip().lower()
            if value not in (*_TRUE, *_FALSE, "auto"):
                raise ValueError("expected auto, 1 or 0")
            return None if value in ("auto", "") else value in _TRUE
        if target in ("db_path", "web_dir"):
            return Path(raw)
        return raw
    except ValueError as exc:
        raise ValueError(f"environment variable {name}={raw!r}: {exc}") from None
