"""``camera``: skeleton frames from a recording, a synthetic protocol or a webcam.

``cuffguard adapter camera --id ID --source replay:FILE|synthetic:PROTOCOL|webcam:INDEX`` publishes
``skeleton`` messages on ``cuffguard/device/<id>/skeleton`` at the source's own rate, holds the
liveliness token and answers ``info`` (kind ``skeleton``) like every adapter (``base``). The
message and the conventions an external tracker (Kinect v2 / Azure Kinect host) must follow to
publish the same frames are in docs/recordings.md ("Live skeleton frames"):

* ``joints`` Kinect v2 names, ``positions`` (n, 3) float64 metres in camera space (y up),
  ``confidence`` (n,) float32 in [0, 1]; a lost joint is NaN with confidence 0; a lost frame is
  published all NaN / all 0 (marked, never invented or repeated).
* ``t_ns`` is the **capture** time. Live sources: the wall clock at capture. Replay and synthetic
  sources: the adapter's start time plus the frame's own time on the recording's clock, so frame
  steps are exactly the recorded ones (with ``--speed`` ≠ 1 the pacing changes, the time stamps do
  not; with ``--loop`` they continue across repetitions).

Replay and synthetic frames are paced in real time (divided by ``--speed``); a replay without
``--loop`` ends the adapter after its last frame.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

from cuffguard.adapters.base import Adapter, AdapterConfig, register
from cuffguard.bus.messages import DeviceInfo, Skeleton


@dataclass(frozen=True)
class CameraAdapterConfig(AdapterConfig):
    rate_hz: float = field(default=30.0, metadata={"help": "frame rate of synthetic and webcam sources [Hz] "
                                                           "(replay: the file's own)"})
    source: str = field(default="synthetic:pointing",
                        metadata={"help": "replay:FILE, synthetic:pointing|hold|sweep or webcam:INDEX"})
    speed: float = field(default=1.0, metadata={"help": "replay/synthetic pacing factor (2 = twice as fast)"})
    loop: bool = field(default=False, metadata={"help": "replay: start again after the last frame"})
    seed: int = field(default=0, metadata={"help": "synthetic: noise seed"})
    noise_m: float = field(default=0.003, metadata={"help": "synthetic: joint noise SD [m]"})
    side: str = field(default="right", metadata={"help": "synthetic: moving arm (right or left)"})

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.01 <= self.speed <= 100.0:
            raise ValueError(f"speed must lie in [0.01, 100], got {self.speed}")
        check_source(self.source)


def check_source(spec: str) -> None:
    """ValueError with the reason when ``spec`` cannot work (checked before anything is opened)."""
    import importlib.util
    from pathlib import Path

    kind, _, arg = spec.partition(":")
    if kind not in ("replay", "synthetic", "webcam") or not arg:
        raise ValueError(f"source must be replay:FILE, synthetic:PROTOCOL or webcam:INDEX, got {spec!r}")
    if kind == "replay" and not Path(arg).is_file():
        raise ValueError(f"replay source: no such recording: {arg}")
    if kind == "synthetic" and arg not in ("pointing", "hold", "sweep"):
        raise ValueError(f"unknown synthetic protocol {arg!r}; known: pointing, hold, sweep")
    if kind == "webcam":
        if not arg.isdigit():
            raise ValueError(f"webcam index must be a number, got {arg!r}")
        if importlib.util.find_spec("mediapipe") is None or importlib.util.find_spec("cv2") is None:
            raise ValueError("webcam source needs the optional extra: pip install 'cuffguard[webcam]'")


@register
class CameraAdapter(Adapter):
    name = "camera"
    kind = "skeleton"
    config_class = CameraAdapterConfig
    description = "skeleton frames (Kinect-style joints) from replay:FILE, synthetic:PROTOCOL or webcam:INDEX"
    config: CameraAdapterConfig

    def __init__(self, config: CameraAdapterConfig, session) -> None:
        super().__init__(config, session)
        from cuffguard.adapters.camera_sources import open_source

        self.source = open_source(config.source, config.rate_hz, config.loop, config.seed, config.noise_m,
                                  config.side)
        self._frames: Iterator | None = None
        self._start_ns = 0
        self.published = 0
        self.dropped = 0

    def info(self) -> DeviceInfo:
        msg = super().info()
        rate = self.source.rate_hz * (1.0 if self.source.live else self.config.speed)
        return DeviceInfo(v=msg.v, seq=msg.seq, t_ns=msg.t_ns, device_id=msg.device_id, kind=msg.kind,
                          adapter=msg.adapter, rate_hz=float(rate))

    def _publish(self, frame) -> None:
        t_ns = frame.capture_ns if frame.capture_ns is not None else self._start_ns + round(frame.t_s * 1e9)
        self.publish("skeleton", Skeleton, t_ns=t_ns, joints=list(self.source.joints),
                     positions=frame.positions, confidence=frame.confidence)
        self.published += 1
        self.dropped += int(frame.dropped)

    def tick(self, t_s: float) -> None:
        """Publish the next frame (for the fixed-rate base loop; :meth:`run` paces by the source)."""
        if self._frames is None:
            self._frames, self._start_ns = self.source.frames(), time.time_ns()
        frame = next(self._frames, None)
        if frame is not None:
            self._publish(frame)

    def run(self, stop: threading.Event, duration_s: float | None = None) -> int:
        """Publish frames at the source's pace until it ends, ``stop`` or ``duration_s``."""
        self.connect()
        start = time.monotonic()
        self._start_ns = time.time_ns()
        speed = self.config.speed
        count = 0
        for frame in self.source.frames():
            if stop.is_set():
                break
            if not self.source.live:
                due = start + frame.t_s / speed
                now = time.monotonic()
                if due > now and stop.wait(due - now):
                    break
            if duration_s is not None and time.monotonic() - start >= duration_s:
                break
            self._publish(frame)
            count += 1
        return count

    def close(self) -> None:
        super().close()
        self.source.close()
