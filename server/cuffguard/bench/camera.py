"""``cuffguard bench camera``: frames per second of the whole offline camera path (Jang 2017).

Generates a Kinect-style pointing recording (default 5 min at 50 Hz = 15,000 frames, 5 mm noise),
writes it as CSV, then times read → angles → filters → RNEA → TCM → Borg → CE → CSV output, on
one core. Target (MISSION.md): the 15,000 frames in under 1 s.
"""

from __future__ import annotations

import argparse
import io
import os
import tempfile
import time

NAME = "camera"
HELP = "offline camera pipeline (read, inverse dynamics, TCM, CE, write) on a synthetic recording"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--duration-s", type=float, default=300.0, help="recording length [s] (default 300)")
    parser.add_argument("--rate-hz", type=float, default=50.0, help="frame rate [Hz] (default 50)")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs; the best is reported (default 3)")


def run(args: argparse.Namespace) -> dict:
    from cuffguard.biomech.camera_pipeline import (
        CameraConfig,
        fatigue_from_torque,
        required_joints,
        shoulder_torque_series,
    )
    from cuffguard.recordings.analysis_io import write_analysis_csv
    from cuffguard.recordings.skeleton_io import read_skeleton, write_skeleton_csv
    from cuffguard.recordings.synthetic import pointing_protocol

    syn = pointing_protocol(args.duration_s, args.rate_hz, noise_m=0.005)
    config = CameraConfig(tmax_nm=60.0)
    stages: dict[str, list[float]] = {"read": [], "torque": [], "fatigue": [], "write": [], "total": []}
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "rec.csv")
        write_skeleton_csv(path, syn.recording)
        for _ in range(max(1, args.repeats)):
            t0 = time.perf_counter()
            rec = read_skeleton(path, required_joints("right"), optional=["WristRight", "HandRight", "HandTipRight"])
            t1 = time.perf_counter()
            torque = shoulder_torque_series(rec.t, rec.joints, config)
            t2 = time.perf_counter()
            res = fatigue_from_torque(rec.t, torque, config)
            t3 = time.perf_counter()
            cols = {"t_s": rec.t, "shoulder_torque_nm": torque.shoulder_torque_nm, "mvc_pct": res.mvc_pct,
                    "ma_pct": res.ma_pct, "mr_pct": res.mr_pct, "mf_pct": res.mf_pct, "borg": res.borg,
                    "ce_pct": res.ce_pct}
            write_analysis_csv(io.StringIO(), cols)
            t4 = time.perf_counter()
            for k, v in zip(stages, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0), strict=True):
                stages[k].append(v)
    best = min(range(len(stages["total"])), key=lambda i: stages["total"][i])
    n = rec.n_frames
    return {
        "frames": n,
        "total_s": round(stages["total"][best], 4),
        "frames_per_s": round(n / stages["total"][best]),
        **{f"{k}_s": round(v[best], 4) for k, v in stages.items() if k != "total"},
        "per_15000_frames_s": round(stages["total"][best] * 15000 / n, 4),
        "target": "15000 frames < 1 s",
        "meets_target": bool(stages["total"][best] * 15000 / n < 1.0),
    }
