"""Where the patient was during recorded robot sessions (``KEEP_LOGS=DIR docs/campaigns/robot-sessions.sh``).

    .venv/bin/python docs/campaigns/where-the-patient-was.py DIR

Per session (``DIR/live<id>.jsonl``, the clinician socket's messages): the share of running frames on a
purple cell, the share in a layer without any purple, the median distance [deg] to the nearest purple
cell in the frames off purple in a layer that has some, and how often a new board for the layer the
player stays in keeps less than half its cells.
"""

from __future__ import annotations

import json
import pathlib
import sys

import numpy as np


def session(path: pathlib.Path) -> dict[str, float]:
    boards: dict[int, np.ndarray] = {}
    last_layer: int | None = None
    axes: tuple[np.ndarray, np.ndarray] | None = None
    on = empty = frames = 0
    dist: list[float] = []
    kept: list[float] = []
    for line in path.open():
        m = json.loads(line)["m"]
        if m["type"] == "board":
            allowed = np.array(m["allowed"], dtype=bool)
            # churn: a new board for the layer the previous board message was for (the player stayed)
            if last_layer == m["layer"] and (boards[last_layer].any() or allowed.any()):
                before = boards[last_layer]
                kept.append((before & allowed).sum() / (before | allowed).sum())
            boards[m["layer"]], last_layer = allowed, m["layer"]
            axes = np.array(m["plane_elv_rad"]), np.array(m["shoulder_elv_rad"])
        elif m["type"] == "session_frame" and m["state"] == "running" and axes is not None:
            board = boards.get(m["layer"])
            if board is None:
                continue
            pe, se, _ = m["pose_rad"]
            frames += 1
            if not board.any():
                empty += 1
                continue
            rows, cols = np.nonzero(board)
            d = float(np.degrees(np.min(np.hypot(axes[0][cols] - pe, axes[1][rows] - se))))
            at = board[int(np.abs(axes[1] - se).argmin()), int(np.abs(axes[0] - pe).argmin())]
            on += bool(at)
            if not at:
                dist.append(d)
    n = max(frames, 1)
    return {"frames": frames, "on_purple": on / n, "layer_without_purple": empty / n,
            "median_distance_off_purple_deg": float(np.median(dist)) if dist else float("nan"),
            "boards_keeping_under_half": float(np.mean(np.array(kept) < 0.5)) if kept else float("nan")}


def main(directory: str) -> None:
    paths = sorted(pathlib.Path(directory).glob("live*.jsonl"), key=lambda p: int(p.stem[4:]))
    if not paths:
        sys.exit(f"no live*.jsonl in {directory}")
    for path in paths:
        print(json.dumps({"session": int(path.stem[4:]), **{k: round(v, 3) for k, v in session(path).items()}}))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else ".")
