"""The viser server of the 3D view: loopback only, one scene per connected client, one update thread.

Viser has no authentication. The FastAPI app proxies ``/viz/<session_id>/`` to it after checking the
clinician's cookie and patient access, and tells it which session a connection is for with a one-time
*ticket*: ``issue_ticket(session_id, source)`` returns a random token that the proxy appends to the
upstream WebSocket URL (``ws://127.0.0.1:<port>/?cg_ticket=<token>``). When viser reports the client
(on its first camera message), :class:`VizServer` reads the token from that connection's request path,
consumes it (valid once, for ``TICKET_TTL_S``) and builds that client's scene. A connection without a
valid ticket — e.g. a local process talking to the port directly — gets an empty scene and a notice.

Updates: a thread of its own (not the session pipeline's, not the asyncio loop) ticks at ≤ ``rate_hz``
(and slower when a tick's work would exceed ``CPU_BUDGET`` of a core, e.g. with many viewers),
asks each client's source for its newest frame and sends, in one ``client.atomic()`` batch, only what
changed (pose every new frame, the grid when ``board_seq`` or the shown layer changes). With no clients
it waits on an event: idle views cost nothing.
"""

from __future__ import annotations

import contextlib
import io
import logging
import secrets
import threading
import time
import urllib.parse
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal

import msgspec
import numpy as np
import viser
from viser import _messages as viser_messages

from cuffguard.viz.scene import ClientScene
from cuffguard.viz.source import FrameSource

log = logging.getLogger(__name__)
TICKET_TTL_S = 30.0
TICKET_PARAM = "cg_ticket"
#: Share of one core the update thread may use; beyond it the update rate drops below ``rate_hz``.
CPU_BUDGET = 0.25


@dataclass
class _Ticket:
    session_id: int
    source: FrameSource
    expires: float


@dataclass
class TickStats:
    """Counters of the update thread (read by the benchmark and tests); ``tick_ms`` keeps the duration
    of the last ticks that sent something."""

    ticks: int = 0
    updates: int = 0
    busy_s: float = 0.0
    tick_ms: deque = field(default_factory=lambda: deque(maxlen=20_000))
    #: CPU time of the update thread per such tick [ms] (robust to a busy machine, unlike wall time).
    tick_cpu_ms: deque = field(default_factory=lambda: deque(maxlen=20_000))


class VizServer:
    """Owns the ViserServer, the tickets, the per-client scenes and the update thread."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0, rate_hz: float = 30.0,
                 muscle_directions: Callable[[np.ndarray], Mapping[str, np.ndarray]] | Literal["table"] | None
                 = "table") -> None:
        if host not in ("127.0.0.1", "localhost", "::1"):
            raise ValueError(f"the viser server has no authentication: bind it to loopback, not {host!r}")
        if not 0.5 <= rate_hz <= 30.0:
            raise ValueError(f"rate_hz must be in [0.5, 30], got {rate_hz}")
        self._host, self._port, self.rate_hz = host, port, rate_hz
        #: "table": the committed muscle table's protected bundles (loaded on first use); None: no lines.
        self._muscle_directions = LazyMuscleLines() if isinstance(muscle_directions, str) else muscle_directions
        self._tickets: dict[str, _Ticket] = {}
        self._scenes: dict[int, ClientScene] = {}
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._server: viser.ViserServer | None = None
        self.stats = TickStats()

    # ---- lifecycle ----------------------------------------------------------------------------------
    def start(self) -> VizServer:
        with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner with its (internal) URL
            self._server = viser.ViserServer(host=self._host, port=self._port, label="CuffGuard", verbose=False)
        log.info("3D view: viser on %s:%d (loopback; browsers reach it through /viz/<session_id>/)",
                 self._host, self._server.get_port())
        self._server.on_client_connect(self._on_connect)
        self._server.on_client_disconnect(self._on_disconnect)
        if isinstance(self._muscle_directions, LazyMuscleLines):
            self._muscle_directions.load()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="cuffguard-viz", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        if self._server is not None:
            with contextlib.redirect_stdout(io.StringIO()):
                self._server.stop()
            self._server = None
        with self._lock:
            self._scenes.clear()
            self._tickets.clear()

    def __enter__(self) -> VizServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def port(self) -> int:
        if self._server is None:
            raise RuntimeError("the viz server is not running")
        return self._server.get_port()

    @property
    def upstream_http(self) -> str:
        return f"http://{self._host}:{self.port}"

    def upstream_ws(self, ticket: str) -> str:
        return f"ws://{self._host}:{self.port}/?{TICKET_PARAM}={urllib.parse.quote(ticket)}"

    # ---- tickets ------------------------------------------------------------------------------------
    def issue_ticket(self, session_id: int, source: FrameSource) -> str:
        """A one-time token that binds the next viser connection carrying it to ``source``."""
        token = secrets.token_urlsafe(24)
        now = time.monotonic()
        with self._lock:
            for key in [k for k, t in self._tickets.items() if t.expires < now]:
                del self._tickets[key]
            self._tickets[token] = _Ticket(session_id, source, now + TICKET_TTL_S)
        return token

    def _take_ticket(self, token: str | None) -> _Ticket | None:
        with self._lock:
            ticket = self._tickets.pop(token, None) if token else None
        return ticket if ticket is not None and ticket.expires >= time.monotonic() else None

    def _client_ticket(self, client: viser.ClientHandle) -> str | None:
        """The ticket in the query of this client's WebSocket request (viser keeps the connection
        per client id; it exposes no public accessor for the request, hence the private lookup)."""
        assert self._server is not None
        conn = self._server._websock_server._live_connections.get(client.client_id)
        request = getattr(conn, "request", None)
        if request is None:
            return None
        query = urllib.parse.urlsplit(request.path).query
        values = urllib.parse.parse_qs(query).get(TICKET_PARAM)
        return values[0] if values else None

    # ---- clients ------------------------------------------------------------------------------------
    def _on_connect(self, client: viser.ClientHandle) -> None:
        ticket = self._take_ticket(self._client_ticket(client))
        if ticket is None:
            client.gui.add_markdown("This view opens only through CuffGuard's dashboard.")
            return
        try:
            scene = ClientScene(client, ticket.source, ticket.session_id, self._muscle_directions)
        except Exception:
            log.exception("viz: could not build the scene of session %s", ticket.session_id)
            client.gui.add_markdown("The 3D view could not be built for this session.")
            return
        with self._lock:
            self._scenes[client.client_id] = scene
        self._wake.set()

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._scenes.pop(client.client_id, None)

    def clients(self) -> dict[int, int]:
        """client id → session id of the connected, ticketed clients."""
        with self._lock:
            return {cid: s.session_id for cid, s in self._scenes.items()}

    def scene_of(self, client_id: int) -> ClientScene | None:
        with self._lock:
            return self._scenes.get(client_id)

    # ---- update thread ------------------------------------------------------------------------------
    def _run(self) -> None:
        period = 1.0 / self.rate_hz
        next_t = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                scenes = list(self._scenes.values())
            if not scenes:
                self._wake.wait()  # nobody watching: sleep until a client arrives or stop
                self._wake.clear()
                next_t = time.monotonic()
                continue
            start, cpu = time.perf_counter(), time.thread_time()
            sent = self.tick(scenes)
            elapsed = time.perf_counter() - start
            self.stats.busy_s += elapsed
            if sent:
                self.stats.tick_ms.append(elapsed * 1e3)
                self.stats.tick_cpu_ms.append((time.thread_time() - cpu) * 1e3)
            # CPU budget: the view may use at most CPU_BUDGET of a core (it shares the GIL with the
            # session pipelines), so many viewers lower the frame rate instead of slowing sessions.
            next_t += max(period, elapsed / CPU_BUDGET)
            delay = next_t - time.monotonic()
            if delay < 0:
                next_t = time.monotonic()
            else:
                self._stop.wait(delay)

    def tick(self, scenes: list[ClientScene] | None = None) -> int:
        """One update pass over the given scenes (default: all); returns how many sent something."""
        if scenes is None:
            with self._lock:
                scenes = list(self._scenes.values())
        sent = 0
        cache: dict = {}  # posed geometry shared by the viewers of one frame
        for scene in scenes:
            try:
                sent += scene.tick(cache)
            except Exception:  # a broken frame must not kill the thread or other views
                log.exception("viz: update of session %s failed", scene.session_id)
        self.stats.ticks += 1
        self.stats.updates += sent
        return sent



def subprotocol() -> str:
    """The WebSocket subprotocol a viser client of this version offers."""
    return f"viser-v{viser.__version__}"


def camera_message() -> bytes:
    """The first message a viser browser client sends (its camera); viser reports a client only after it.
    For headless clients (tests, benchmark)."""
    msg = viser_messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(2.0, 0.0, 0.0), fov=1.0, near=0.01, far=100.0, image_height=480,
        image_width=640, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0))
    return msgspec.msgpack.encode(msg.as_serializable_dict())


class LazyMuscleLines:
    """The protected bundles' lines of action from the committed table, loaded in a background thread
    (started by :meth:`load`), so neither the server start nor the update thread waits for it: until
    it is ready (or if it fails) there are simply no lines."""

    def __init__(self) -> None:
        self._lines: Callable[[np.ndarray], Mapping[str, np.ndarray]] | None = None
        self._thread: threading.Thread | None = None

    def load(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._load, name="cuffguard-viz-table", daemon=True)
            self._thread.start()

    def _load(self) -> None:
        try:
            from cuffguard.modeltools.table_io import load_table
            from cuffguard.viz.scene_geometry import ProtectedLines

            self._lines = ProtectedLines(load_table(None))
        except Exception:
            log.exception("viz: muscle table unavailable, no lines of action")

    def __call__(self, q: np.ndarray) -> Mapping[str, np.ndarray]:
        lines = self._lines
        return {} if lines is None else lines(q)


def decode_batch(raw: bytes) -> list[dict]:
    """The messages of one viser WebSocket frame (zstd-compressed msgpack + raw buffers), as dicts with
    ``type`` and (for scene messages) ``name``; binary arrays stay placeholders. For headless clients."""
    import zstandard

    compressed_len = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16:16 + compressed_len],
                                                    max_output_size=int.from_bytes(raw[:8], "little"))
    return list(msgspec.msgpack.decode(inner).get("messages", ()))
