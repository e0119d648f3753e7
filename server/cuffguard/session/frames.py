"""What a session shows and stores: the sample columns and the WebSocket messages built from a pipeline.

Message shapes are in ``shared/schemas/ws_session_frame``, ``ws_board``, ``ws_play_frame``,
``ws_event`` and ``ws_end`` (radians; board x = plane of elevation, y = shoulder elevation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cuffguard.game.pipeline import Pipeline

#: Frame fields a patient may see (no clinical data beyond the game).
PLAY_FIELDS = ("state", "t_s", "score", "layer", "n_layers", "player_xy", "enemy_xy", "bonus_xy", "board_seq",
               "device_online", "rating_due", "mode")


def sample_columns(pipe: Pipeline) -> list[str]:
    """CSV/JSON column names (units in the suffix: rad, N; fatigue and activation are fractions)."""
    names = pipe.grid.names
    return ["t_s", "pe_rad", "se_rad", "ar_rad", "fx_n", "fy_n", "fz_n",
            *(f"fatigue_{g}" for g in pipe.groups), *(f"fatigue_{b}" for b in names),
            *(f"activation_{b}" for b in names),
            "player_x_rad", "player_y_rad", "enemy_x_rad", "enemy_y_rad", "layer", "score", "solver_failures"]


def sample_values(pipe: Pipeline, pose: np.ndarray, force_n: np.ndarray | None) -> np.ndarray:
    """One row in :func:`sample_columns` order (NaN for what is not measured)."""
    n = len(pipe.grid.names)
    act = pipe.activations if pipe.activations is not None else np.full(n, np.nan)
    f = force_n if force_n is not None else np.full(3, np.nan)
    enemy = pipe.state.enemy.xy
    return np.concatenate([[pipe.t_s], pose, f, [pipe.levels[g] for g in pipe.groups], pipe.v, act,
                           pipe.q[:2], enemy, [pipe.layer, pipe.state.score, pipe.solver_failures]]).astype(float)


def _xy(a: np.ndarray | None) -> list[float] | None:
    return None if a is None else [float(a[0]), float(a[1])]


def _finite_list(a: np.ndarray | None) -> list[float] | None:
    if a is None:
        return None
    values = [float(x) for x in a]
    return values if all(math.isfinite(x) for x in values) else None


@dataclass
class FrameContext:
    """Session-level fields of a frame that the pipeline does not know."""

    session_id: int
    mode: str
    version: str
    margin: float
    state: str
    device_online: bool
    rating_due: bool
    safety: str | None
    sample_t_ns: int | None
    pose_rad: np.ndarray
    force_n: np.ndarray | None
    joints_rad: np.ndarray | None


def session_frame(pipe: Pipeline, ctx: FrameContext, seq: int, server_t_ns: int) -> dict:
    """The clinician's ``session_frame`` message."""
    names = pipe.grid.names
    act = pipe.activations
    layer = pipe.layer
    return {
        "type": "session_frame", "session_id": ctx.session_id, "seq": seq, "state": ctx.state,
        "t_s": round(pipe.t_s, 4), "server_t_ns": server_t_ns, "sample_t_ns": ctx.sample_t_ns, "mode": ctx.mode,
        "version": ctx.version, "targets": dict(pipe.targets), "margin": ctx.margin,
        "fatigue": {g: float(x) for g, x in pipe.levels.items()},
        "bundles": {b: float(x) for b, x in zip(names, pipe.v, strict=True)},
        "activations": {} if act is None else {b: float(x) for b, x in zip(names, act, strict=True)
                                               if math.isfinite(float(x))},
        "pose_rad": [float(x) for x in ctx.pose_rad], "force_n": _finite_list(ctx.force_n),
        "joints_rad": _finite_list(ctx.joints_rad), "score": round(float(pipe.state.score), 3), "layer": layer,
        "n_layers": int(pipe.grid.axes.axial_rot.size), "player_xy": _xy(pipe.q[:2]),
        "enemy_xy": _xy(pipe.state.enemy.xy), "bonus_xy": _xy(pipe.bonus_xy(layer)), "board_seq": pipe.board_seq,
        "device_online": ctx.device_online, "solver_failures": pipe.solver_failures, "safety": ctx.safety,
        "rating_due": ctx.rating_due, "camera": None,
    }


def play_frame(frame: dict) -> dict:
    """The patient's ``play_frame``: the game part of a session frame only."""
    return {"type": "play_frame", **{k: frame[k] for k in PLAY_FIELDS}}


def board_message(pipe: Pipeline, layer: int | None = None) -> dict:
    """The ``board`` message: one axial-rotation layer of the balancer's allowed map and intensity, and how
    many cells of every layer are allowed (where the player can find purple on the layers not shown)."""
    k = pipe.layer if layer is None else int(layer)
    axes = pipe.grid.axes
    allowed = pipe.out.allowed[k]
    intensity = np.round(pipe.out.intensity[k], 3)
    return {"type": "board", "board_seq": pipe.board_seq, "layer": k, "n_layers": int(axes.axial_rot.size),
            "plane_elv_rad": [round(float(x), 6) for x in axes.plane_elv],
            "shoulder_elv_rad": [round(float(x), 6) for x in axes.shoulder_elv],
            "axial_rot_rad": [round(float(x), 6) for x in axes.axial_rot],
            "allowed": allowed.astype(int).tolist(), "intensity": intensity.tolist(),
            "layer_cells": pipe.out.allowed.sum(axis=(1, 2)).astype(int).tolist()}
