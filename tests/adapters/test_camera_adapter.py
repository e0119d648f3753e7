"""The camera adapter over real Zenoh on loopback: replayed frames equal the file, paced in real time."""

from __future__ import annotations

import subprocess
import threading
import time

import numpy as np
import pytest

from cuffguard.adapters.camera import CameraAdapter, CameraAdapterConfig
from cuffguard.adapters.camera_sources import ReplaySource, SyntheticSource, open_source
from cuffguard.bus import codec, keys
from cuffguard.bus.connection import BusConfig, open_connection
from cuffguard.bus.messages import DeviceInfo, Skeleton
from cuffguard.recordings.skeleton_io import SkeletonRecording, available_joints, read_skeleton, write_skeleton_csv
from cuffguard.recordings.synthetic import pointing_protocol
from tests.conftest import CUFFGUARD
from tests.helpers import stop_process, wait_for

pytestmark = pytest.mark.integration


def _recording(path, seconds: float = 2.0, rate: float = 30.0) -> SkeletonRecording:
    syn = pointing_protocol(seconds, rate, noise_m=0.003, seed=2)
    t = syn.recording.t.copy()
    t[30:] += 0.011  # an irregular step
    joints = {k: v.copy() for k, v in syn.recording.joints.items()}
    joints["ElbowRight"][10] = np.nan  # one lost joint
    for v in joints.values():
        v[20] = np.nan  # one lost frame
    rec = SkeletonRecording(t, joints)
    write_skeleton_csv(path, rec)
    return rec


def _collect(session, device_id: str) -> tuple[list[Skeleton], list[float], object]:
    got: list[Skeleton] = []
    arrivals: list[float] = []

    def on_sample(sample) -> None:
        got.append(codec.decode(sample.payload.to_bytes(), Skeleton))
        arrivals.append(time.monotonic())

    return got, arrivals, session.declare_subscriber(keys.key("skeleton", device_id), on_sample)


def test_replay_publishes_the_file_at_its_rate(zenoh_endpoint, tmp_path):
    _recording(tmp_path / "rec.csv")
    file = read_skeleton(tmp_path / "rec.csv", joints=[], optional=available_joints(tmp_path / "rec.csv"))
    with open_connection(BusConfig(listen=(zenoh_endpoint,))) as server, \
            open_connection(BusConfig(connect=(zenoh_endpoint,))) as device_side:
        got, arrivals, sub = _collect(server, "cam-1")
        adapter = CameraAdapter(CameraAdapterConfig(id="cam-1", source=f"replay:{tmp_path / 'rec.csv'}"),
                                device_side)
        adapter.connect()
        wait_for(lambda: adapter.publisher("skeleton").matching_status.matching, what="subscriber matched")
        # The queryable reaches the server's peer independently of the publisher: ask until it answers.
        replies: list = []

        def answered() -> bool:
            replies.extend(r for r in server.get(keys.key("info", "cam-1"), timeout=1.0) if r.ok is not None)
            return bool(replies)

        wait_for(answered, timeout_s=20, what="info reply")
        reply = replies[0]
        info = codec.decode(reply.ok.payload.to_bytes(), DeviceInfo)
        assert (info.kind, info.adapter) == ("skeleton", "camera") and info.rate_hz >= 30.0
        stop = threading.Event()
        t0 = time.monotonic()
        runner = threading.Thread(target=adapter.run, args=(stop,))
        runner.start()
        runner.join(timeout=30.0)  # a replay without --loop ends by itself
        elapsed = time.monotonic() - t0
        assert not runner.is_alive()
        wait_for(lambda: len(got) == file.n_frames, what="every frame")
        adapter.close()
        sub.undeclare()
    assert [m.seq for m in got] == list(range(file.n_frames))
    names = got[0].joints
    assert set(names) == set(file.joints) and names[:4] == ["SpineBase", "SpineMid", "Neck", "Head"]
    pos = np.stack([codec.array(m, "positions") for m in got])
    conf = np.stack([codec.array(m, "confidence") for m in got])
    want = np.stack([file.joints[j] for j in names], axis=1)
    assert np.array_equal(pos, want, equal_nan=True)  # bit for bit, NaN where the file has none
    assert np.array_equal(conf == 0.0, np.isnan(want).any(axis=2))
    assert conf[20].max() == 0.0 and conf[10][names.index("ElbowRight")] == 0.0 and conf[10].sum() == len(names) - 1
    steps_ns = np.diff([m.t_ns for m in got])  # capture time stamps keep the file's own steps
    assert np.abs(steps_ns - np.round(np.diff(file.t) * 1e9)).max() <= 1
    assert 1e9 / np.median(steps_ns) >= 30.0 - 1e-6
    assert elapsed >= file.t[-1] - file.t[0]  # paced in real time: never faster than the recording
    assert arrivals[-1] - arrivals[0] >= 0.9 * (file.t[-1] - file.t[0])


def test_replay_loop_and_speed_keep_the_recording_clock(tmp_path):
    rec = _recording(tmp_path / "rec.csv", seconds=1.0)
    src = ReplaySource(tmp_path / "rec.csv", loop=True)
    frames = src.frames()
    first = [next(frames) for _ in range(2 * rec.t.size)]
    t = np.array([f.t_s for f in first])
    assert np.allclose(t[: rec.t.size], rec.t - rec.t[0])
    assert np.allclose(t[rec.t.size:] - t[: rec.t.size], src.period_s)
    assert np.all(np.diff(t) > 0) and first[20].dropped and not first[21].dropped


def test_synthetic_sources_are_seeded_and_cover_the_protocols():
    for protocol in ("pointing", "hold", "sweep"):
        a, b = (SyntheticSource(protocol, 30.0, seed=4) for _ in range(2))
        fa, fb = a.frames(), b.frames()
        for _ in range(350):  # across a 10 s chunk boundary
            x, y = next(fa), next(fb)
            assert np.array_equal(x.positions, y.positions) and x.t_s == y.t_s
    other = next(SyntheticSource("pointing", 30.0, seed=5).frames())
    assert not np.array_equal(other.positions, next(SyntheticSource("pointing", 30.0, seed=4).frames()).positions)
    with pytest.raises(ValueError, match="protocol"):
        open_source("synthetic:juggling", 30.0)
    with pytest.raises(ValueError, match="source"):
        open_source("kinect", 30.0)
    with pytest.raises(ValueError, match="no such recording"):
        open_source("replay:/nonexistent.csv", 30.0)


def test_cli_adapter_replays_and_exits(zenoh_endpoint, tmp_path):
    rec = _recording(tmp_path / "rec.csv", seconds=1.0)
    with open_connection(BusConfig(listen=(zenoh_endpoint,))) as server:
        alive: list[str] = []
        token_sub = server.liveliness().declare_subscriber(keys.key("alive", "cam-cli"),
                                                           lambda s: alive.append(str(s.kind)), history=True)
        got, _, sub = _collect(server, "cam-cli")
        proc = subprocess.Popen([*CUFFGUARD, "adapter", "camera", "--id", "cam-cli", "--source",
                                 f"replay:{tmp_path / 'rec.csv'}", "--speed", "2", "--connect", zenoh_endpoint],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            assert proc.wait(timeout=60) == 0, proc.stdout.read() if proc.stdout else ""
        finally:
            stop_process(proc)
            if proc.stdout:
                proc.stdout.close()
        wait_for(lambda: "SampleKind.DELETE" in alive, what="token gone when the replay ended")
        assert "SampleKind.PUT" in alive
        # frames put before the subscription matched may be lost; none is invented or reordered
        assert 0 < len(got) <= rec.t.size and [m.seq for m in got] == sorted({m.seq for m in got})
        sub.undeclare()
        token_sub.undeclare()
