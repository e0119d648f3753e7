"""A simulated patient on the other end of the play socket (pure: messages in, replies out).

It rebuilds what a patient sees from ``board`` and ``play_frame`` messages and lets
:class:`~cuffguard.game.players.ControllerPlayer` decide. The patient sees one layer's map and the layer
bar, which marks the layers that have purple now (the board's ``layer_cells``): a layer the bar shows
empty is black whatever it looked like when last seen, and a marked layer whose map the patient has not
seen (or saw without purple) counts as purple everywhere until its map is shown, so the player turns
towards the nearest marked layer and looks for the purple there. Without ``layer_cells`` (an older
server) the layers shown so far are all it knows, and unseen layers count as all black.
Laptop sessions get ``pointer`` and ``layer`` replies (one layer key per ``key_interval_s``), robot
and camera sessions ``intent`` poses [rad] (the dot's aim and the chosen layer's axial rotation).
A patient moving a robot or tracked by a camera does not land exactly where they aim; they see where
the dot went and push further. So the device intent carries a correction that integrates the seen
error (aim − dot, and the layer's axial rotation vs the wanted one) at ``CORRECTION_GAIN`` per second,
clipped to ``MAX_CORRECTION_RAD``, leaking away over ``CORRECTION_LEAK_S`` (so a pose the device cannot
reach is not pushed for ever harder) and never aiming past the board's edges.
Exertion ratings (0–10) when prompted: a made-up rising rating with noise (a behavioural stand-in,
not a fatigue model; the patient sees no fatigue values).
"""

from __future__ import annotations

import numpy as np

from cuffguard.control.balancer import BalancerOutput
from cuffguard.control.fatigue_grid import GridAxes
from cuffguard.game.board import Board
from cuffguard.game.bonus import Bonus
from cuffguard.game.players import ControllerPlayer, PlayerConfig

SEND_PERIOD_S = 1.0 / 20.0
#: How fast the simulated patient corrects a seen aiming error on a device [1/s], and by how much at most [rad].
CORRECTION_GAIN = 1.5
MAX_CORRECTION_RAD = np.radians(15.0)
#: The correction leaks away with this time constant [s]: a patient who pushes and does not get there
#: (a pose the robot cannot reach) eases off instead of pushing ever harder.
CORRECTION_LEAK_S = 2.0
#: While it looks through the layers for purple, the simulated patient turns back after this long [s]
#: on one layer: a device that cannot rotate the arm further (a robot's workspace edge) stops the
#: sweep short of the last layer, and a patient would not push there for the rest of the session.
SWEEP_STALL_S = 2.0


class RemotePlayer:
    def __init__(self, seed: int = 0, config: PlayerConfig | None = None) -> None:
        self.rng = np.random.default_rng(seed)
        self.config = config or PlayerConfig()
        self.board: Board | None = None
        self.player: ControllerPlayer | None = None
        self.allowed: np.ndarray | None = None
        self.layer_cells: np.ndarray | None = None  # purple cells per layer, from the layer bar
        self.intensity: np.ndarray | None = None
        self.ended = False
        self.end: dict | None = None
        self.counts = {"frames": 0, "boards": 0, "ratings": 0, "inputs": 0, "errors": 0}
        self._rated_prompt = False
        self._last_send_t = -np.inf
        self._last_key_t = -np.inf
        self._sweep = 1
        self._sweep_layer: int | None = None
        self._sweep_t = 0.0
        self._last_frame: dict | None = None
        self._correction = np.zeros(3)
        self._last_t: float | None = None

    def handle(self, msg: dict) -> list[dict]:
        """Replies to one server message."""
        kind = msg.get("type")
        if kind == "board":
            self._on_board(msg)
            return []
        if kind == "end":
            self.ended, self.end = True, msg
            return []
        if kind == "error":
            self.counts["errors"] += 1
            return []
        if kind == "play_frame":
            self.counts["frames"] += 1
            self._last_frame = msg
            return self._on_frame(msg)
        return []

    def _on_board(self, msg: dict) -> None:
        self.counts["boards"] += 1
        if self.board is None:
            axes = GridAxes(np.array(msg["plane_elv_rad"]), np.array(msg["shoulder_elv_rad"]),
                            np.array(msg["axial_rot_rad"]))
            self.board = Board(axes)
            self.player = ControllerPlayer(self.board, self.config, self.rng)
            self.allowed = np.zeros(axes.shape, dtype=bool)
            self.intensity = np.zeros(axes.shape)
        assert self.allowed is not None and self.intensity is not None
        k = int(msg["layer"])
        self.allowed[k] = np.asarray(msg["allowed"], dtype=bool)
        self.intensity[k] = np.asarray(msg["intensity"], dtype=float)
        cells = msg.get("layer_cells")
        if cells is not None:
            self.layer_cells = np.asarray(cells, dtype=int)
            empty = self.layer_cells == 0
            self.allowed[empty], self.intensity[empty] = False, 0.0

    def _view(self) -> np.ndarray:
        """The allowed map as the patient knows it (module docstring): marked layers not seen with purple
        count as purple everywhere."""
        assert self.allowed is not None
        if self.layer_cells is None:
            return self.allowed
        guessed = (self.layer_cells > 0) & ~self.allowed.any(axis=(1, 2))
        if not guessed.any():
            return self.allowed
        view = self.allowed.copy()
        view[guessed] = True
        return view

    def _rating(self, frame: dict) -> list[dict]:
        if not frame["rating_due"]:
            self._rated_prompt = False
            return []
        if self._rated_prompt:
            return []
        self._rated_prompt = True
        self.counts["ratings"] += 1
        value = float(np.clip(np.round(1.0 + frame["t_s"] / 60.0 + self.rng.normal(0.0, 0.7)), 0, 10))
        return [{"type": "rating", "value": value}]

    def _on_frame(self, frame: dict) -> list[dict]:
        out = self._rating(frame)
        if frame["state"] != "running" or self.board is None or self.player is None:
            return out
        t = float(frame["t_s"])
        axes = self.board.axes
        layer = int(frame["layer"])
        q = np.array([*frame["player_xy"], axes.axial_rot[layer]])
        assert self.allowed is not None and self.intensity is not None
        known = self._view()
        view = BalancerOutput(allowed=known, intensity=self.intensity, mode="remote", needs=None,
                              ratio=float("nan"), threshold=0.0, widened=0, levels={}, game_over=False)
        bonus = Bonus()
        if frame["bonus_xy"] is not None:
            row, col = self.board.cell_of(frame["bonus_xy"])
            bonus = Bonus(active=True, layer=layer, row=row, col=col)
        intent = self.player.act(t, q, view, np.asarray(frame["enemy_xy"], dtype=float), bonus)
        want = intent.layer
        if not known.any():  # nothing purple known: look through the layers
            want = self._sweep_from(layer, t, axes.axial_rot.size)
        if t - self._last_send_t < SEND_PERIOD_S:
            return out
        self._last_send_t = t
        if frame["mode"] == "laptop":
            out.append({"type": "pointer", "xy": [float(x) for x in intent.mouse_xy]})
            if want != layer and t - self._last_key_t >= self.config.key_interval_s:
                out.append({"type": "layer", "delta": 1 if want > layer else -1})
                self._last_key_t = t
        else:
            k = int(np.clip(want, 0, axes.axial_rot.size - 1))
            aim = np.array([intent.mouse_xy[0], intent.mouse_xy[1], axes.axial_rot[k]], dtype=float)
            pose = self._corrected(aim, q, t)
            out.append({"type": "intent", "pose_rad": [float(x) for x in pose]})
        self.counts["inputs"] += len(out)
        return out

    def _sweep_from(self, layer: int, t: float, layers: int) -> int:
        """The next layer to look at: on towards the last (or first) layer, back at either end, and back
        when the layer has not changed for :data:`SWEEP_STALL_S` (the device stopped short of the end)."""
        if layer != self._sweep_layer:
            self._sweep_layer, self._sweep_t = layer, t
        elif t - self._sweep_t >= SWEEP_STALL_S:
            self._sweep, self._sweep_t = -self._sweep, t
        if layer in (0, layers - 1):
            self._sweep = 1 if layer == 0 else -1
        return layer + self._sweep

    def _corrected(self, aim: np.ndarray, seen: np.ndarray, t: float) -> np.ndarray:
        """The device intent: the aim plus the integrated seen error (module docstring)."""
        dt = 0.0 if self._last_t is None else float(np.clip(t - self._last_t, 0.0, 0.5))
        self._last_t = t
        assert self.board is not None
        ar = self.board.axes.axial_rot
        step = float(ar[1] - ar[0]) if ar.size > 1 else 1.0
        error = aim - seen
        error[2] = 0.0 if abs(error[2]) < 0.5 * step else error[2]  # the layer shows ar to within a layer
        lo = np.array([self.board.axes.plane_elv[0], self.board.axes.shoulder_elv[0], ar[0]])
        hi = np.array([self.board.axes.plane_elv[-1], self.board.axes.shoulder_elv[-1], ar[-1]])
        leaked = self._correction * (1.0 - min(dt / CORRECTION_LEAK_S, 1.0))
        trial = np.clip(leaked + CORRECTION_GAIN * dt * error, -MAX_CORRECTION_RAD, MAX_CORRECTION_RAD)
        # Anti-windup: a patient does not push past the edge of the board (the range of motion the
        # clinician allows), so the correction grows only while the intent stays inside it.
        inside = (aim + trial >= lo) & (aim + trial <= hi)
        self._correction = np.where(inside, trial, leaked)
        return np.clip(aim + self._correction, lo, hi)

    def summary(self) -> dict:
        end = self.end or {}
        last = self._last_frame or {}
        return {"ended": self.ended, "end_reason": end.get("end_reason"), "score": end.get("score", last.get("score")),
                "t_s": last.get("t_s"), "mode": last.get("mode"), **self.counts}
