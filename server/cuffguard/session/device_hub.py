"""The device hub: transport only — which devices are on the bus, their newest messages, subscriptions.

Zenoh callbacks (on Zenoh's threads) only decode and hand the message over under a lock; nothing here
interprets what a message means for the shoulder (that is :mod:`cuffguard.session.device_setup`).
Readers take snapshots (:meth:`DeviceHub.latest`) or hold a :class:`Subscription` handle, which keeps
the newest messages of one device (bounded: old ones are dropped, never queued without limit), wakes
a waiting thread, and optionally calls a tiny ``notify`` (e.g. ``loop.call_soon_threadsafe``).

A device is ``online`` while its liveliness token exists and, once it has published, while its last
sample is younger than :attr:`DeviceHub.silence_s`. Its ``kind``/``adapter`` come from the adapter's
``info`` queryable, asked when its token appears (and again, once a second, while it sends samples
but no info has arrived). :meth:`DeviceHub.send` puts a message on a
device's topic (``robot_cmd`` with congestion control BLOCK, others DROP).
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import zenoh

from cuffguard.bus import codec, keys
from cuffguard.bus.messages import BY_KEY, DeviceInfo, Message

log = logging.getLogger(__name__)

#: Topics a device publishes (the others are addressed to devices).
DATA_TOPICS = ("angles", "skeleton", "robot_state")
KIND_OF_TOPIC = {"angles": "angles", "skeleton": "skeleton", "robot_state": "robot"}
#: Topics the server sends to devices; commands must not be dropped.
BLOCKING_TOPICS = ("robot_cmd",)


@dataclass(frozen=True)
class Received:
    """One message as it arrived: ``arrival`` is the server's monotonic clock [s]."""

    msg: Message
    arrival: float


@dataclass(frozen=True)
class DeviceState:
    """The newest state of a device: ``alive`` = liveliness token present; ``age_s`` since the last sample."""

    id: str
    kind: str
    adapter: str
    alive: bool
    online: bool
    latest: Received | None
    age_s: float | None
    setup: str = ""  # the set-up the adapter reported in its ``info`` (JSON object text, "" = none)
    info_seen: bool = False  # whether the adapter's ``info`` has arrived (its set-up is known, or known empty)


def setup_status(kind: str, setup: str, info_seen: bool) -> str | None:
    """Whether a robot told the server its set-up (brace mount, patient placement): "reported", "none"
    (its info came without one: sessions use the lab defaults) or "pending" (no info yet); None for
    devices without a set-up (cameras)."""
    if kind != "robot":
        return None
    if not info_seen:
        return "pending"
    return "reported" if setup else "none"


#: While a device sends samples but its ``info`` has not arrived, ask again at most this often [s].
INFO_RETRY_S = 1.0


class Subscription:
    """Newest messages of one device for one reader; close it (or use ``with``) when done."""

    def __init__(self, hub: DeviceHub, device_id: str, keep: int, notify: Callable[[], None] | None) -> None:
        self.hub, self.device_id, self.notify = hub, device_id, notify
        self._buf: deque[Received] = deque(maxlen=keep)
        self._cond = threading.Condition()
        self._alive_changed = False
        self.dropped = 0

    def _push(self, item: Received) -> None:
        with self._cond:
            if len(self._buf) == self._buf.maxlen:
                self.dropped += 1
            self._buf.append(item)
            self._cond.notify_all()
        if self.notify is not None:
            self.notify()

    def _liveliness(self) -> None:
        with self._cond:
            self._alive_changed = True
            self._cond.notify_all()
        if self.notify is not None:
            self.notify()

    def drain(self) -> list[Received]:
        """Every message kept since the last drain, oldest first."""
        with self._cond:
            out = list(self._buf)
            self._buf.clear()
            self._alive_changed = False
            return out

    def wait(self, timeout_s: float) -> bool:
        """Block until a message (or a liveliness change) arrives or ``timeout_s`` passes; True if one did."""
        with self._cond:
            if self._buf or self._alive_changed:
                return True
            return self._cond.wait_for(lambda: bool(self._buf) or self._alive_changed, timeout=max(timeout_s, 0.0))

    def close(self) -> None:
        self.hub._unsubscribe(self)

    def __enter__(self) -> Subscription:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class DeviceRecord:
    id: str
    kind: str = "unknown"
    adapter: str = ""
    setup: str = ""
    info_seen: bool = False
    info_asked: float = -float("inf")  # monotonic [s] of the last info query
    alive: bool = False
    last_seen: float | None = None  # wall clock [s] of the newest sample
    last_arrival: float | None = None  # monotonic [s] of the newest sample
    arrivals: deque = field(default_factory=lambda: deque(maxlen=256))  # monotonic arrival times [s]
    latest: Received | None = None


class DeviceHub:
    def __init__(self, connection: zenoh.Session, repo: object | None = None, *, silence_s: float = 1.0) -> None:
        self.connection = connection
        self.repo = repo  # a DeviceRepository (record_event / set_kind), or None
        self.silence_s = silence_s
        self.rejected = codec.DecodeStats()
        self._lock = threading.Lock()
        self._devices: dict[str, DeviceRecord] = {}
        self._entities: list = []
        self._subs: dict[str, set[Subscription]] = {}
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._seq: dict[str, int] = {}
        self._send_lock = threading.Lock()

    @property
    def session(self) -> zenoh.Session:
        """The Zenoh connection (old name, kept for callers that ask for ``zid()``)."""
        return self.connection

    def start(self) -> None:
        self._entities.append(self.connection.declare_subscriber(keys.ALL_DEVICE_DATA, self._on_sample))
        self._entities.append(
            self.connection.liveliness().declare_subscriber(keys.ALL_ALIVE, self._on_alive, history=True)
        )

    def close(self) -> None:
        with self._send_lock:
            entities = [*self._entities, *self._publishers.values()]
            self._entities.clear()
            self._publishers.clear()
        for entity in entities:
            with contextlib.suppress(Exception):  # the connection may already be closing
                entity.undeclare()

    # -- Zenoh callbacks -------------------------------------------------------------------------
    def _record(self, device_id: str) -> DeviceRecord:
        rec = self._devices.get(device_id)
        if rec is None:
            rec = self._devices[device_id] = DeviceRecord(device_id)
        return rec

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key_expr = str(sample.key_expr)
        try:
            name, device_id = keys.parse(key_expr)
        except ValueError:
            return
        if name not in DATA_TOPICS:
            return
        try:
            msg = codec.decode(sample.payload.to_bytes(), BY_KEY[name])
        except codec.DecodeError as exc:
            self.rejected.record(key_expr, exc)
            return
        now = time.monotonic()
        item = Received(msg, now)
        with self._lock:
            rec = self._record(device_id)
            if rec.kind == "unknown":
                rec.kind = KIND_OF_TOPIC[name]
            rec.latest = item
            rec.last_seen, rec.last_arrival = time.time(), now
            rec.arrivals.append(now)
            subs = tuple(self._subs.get(device_id, ()))
            # A sample before the info's reply (or a lost query): ask again, so its set-up is not missed.
            ask = not rec.info_seen and now - rec.info_asked >= INFO_RETRY_S
            if ask:
                rec.info_asked = now
        for sub in subs:
            sub._push(item)
        if ask:
            self._ask_info(device_id)

    def _on_alive(self, sample: zenoh.Sample) -> None:
        try:
            _, device_id = keys.parse(str(sample.key_expr))
        except ValueError:
            return
        alive = sample.kind == zenoh.SampleKind.PUT
        with self._lock:
            rec = self._record(device_id)
            rec.alive = alive
            if not alive:
                rec.arrivals.clear()
            subs = tuple(self._subs.get(device_id, ()))
        for sub in subs:
            sub._liveliness()
        event = "online" if alive else "offline"
        if self.repo is not None:
            try:
                self.repo.record_event(device_id, event, time.time())  # type: ignore[attr-defined]
            except Exception:
                log.exception("could not store the %s event of %s", event, device_id)
        if alive:
            with self._lock:
                self._record(device_id).info_asked = time.monotonic()
            self._ask_info(device_id)

    def _ask_info(self, device_id: str) -> None:
        try:
            self.connection.get(keys.key("info", device_id), self._on_info, timeout=2.0)
        except Exception:  # a closing session: the next sample asks again
            log.debug("info query for %s failed", device_id, exc_info=True)

    def _on_info(self, reply: zenoh.Reply) -> None:
        if reply.ok is None:
            return
        try:
            info = codec.decode(reply.ok.payload.to_bytes(), DeviceInfo)
        except codec.DecodeError as exc:
            self.rejected.record(str(reply.ok.key_expr), exc)
            return
        with self._lock:
            rec = self._record(info.device_id)
            rec.kind, rec.adapter, rec.setup, rec.info_seen = info.kind, info.adapter, info.setup, True
        if self.repo is not None:
            try:
                self.repo.set_kind(info.device_id, info.kind, info.adapter)  # type: ignore[attr-defined]
            except Exception:
                log.exception("could not store the kind of %s", info.device_id)

    # -- subscriptions and sending -----------------------------------------------------------------
    def subscribe(self, device_id: str, *, keep: int = 512, notify: Callable[[], None] | None = None) -> Subscription:
        """A handle on the newest ``keep`` messages of ``device_id``; ``notify`` runs on a Zenoh thread."""
        sub = Subscription(self, device_id, keep, notify)
        with self._lock:
            self._subs.setdefault(device_id, set()).add(sub)
        return sub

    def _unsubscribe(self, sub: Subscription) -> None:
        with self._lock:
            self._subs.get(sub.device_id, set()).discard(sub)

    def send(self, device_id: str, key_name: str, msg_type: type[Message], **fields: Any) -> Message:
        """Build and put one message on a device's ``key_name`` topic (thread-safe; per-topic ``seq``)."""
        key = keys.key(key_name, device_id)
        with self._send_lock:
            pub = self._publishers.get(key)
            if pub is None:
                congestion = (zenoh.CongestionControl.BLOCK if key_name in BLOCKING_TOPICS
                              else zenoh.CongestionControl.DROP)
                pub = self._publishers[key] = self.connection.declare_publisher(
                    key, express=True, congestion_control=congestion)
            seq = self._seq.get(key, 0)
            self._seq[key] = seq + 1
            msg = codec.new(msg_type, seq=seq, **fields)
            pub.put(codec.encode(msg))
        return msg

    # -- readers ---------------------------------------------------------------------------------
    def _online(self, rec: DeviceRecord, now_wall: float) -> bool:
        if not rec.alive:
            return False
        return rec.last_seen is None or now_wall - rec.last_seen < self.silence_s

    @staticmethod
    def _rate(rec: DeviceRecord, now: float) -> float:
        recent = [t for t in rec.arrivals if now - t <= 2.0]
        if len(recent) < 2:
            return 0.0
        span = recent[-1] - recent[0]
        return (len(recent) - 1) / span if span > 0 else 0.0

    def devices(self) -> list[dict]:
        now, now_wall = time.monotonic(), time.time()
        with self._lock:
            return [
                {
                    "id": rec.id,
                    "kind": rec.kind,
                    "online": self._online(rec, now_wall),
                    "last_seen": rec.last_seen,
                    "rate_hz": round(self._rate(rec, now), 2),
                    "setup": setup_status(rec.kind, rec.setup, rec.info_seen),
                }
                for rec in sorted(self._devices.values(), key=lambda r: r.id)
            ]

    def exists(self, device_id: str) -> bool:
        with self._lock:
            return device_id in self._devices

    def latest(self, device_id: str) -> DeviceState | None:
        """The newest state of one device, or None if it was never seen."""
        now, now_wall = time.monotonic(), time.time()
        with self._lock:
            rec = self._devices.get(device_id)
            if rec is None:
                return None
            age = None if rec.last_arrival is None else now - rec.last_arrival
            return DeviceState(rec.id, rec.kind, rec.adapter, rec.alive, self._online(rec, now_wall), rec.latest, age,
                               rec.setup, rec.info_seen)

    def listen(self, device_id: str, notify: Callable[[], None]) -> Callable[[], None]:
        """Call ``notify()`` (on a Zenoh thread: keep it tiny) after each new sample; returns the remover."""
        sub = self.subscribe(device_id, keep=1, notify=notify)
        return sub.close
