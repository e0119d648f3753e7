"""Where a view's data comes from: a live session runner or a stored session (scrubbed in time).

:class:`FrameSource` is the in-process interface of a session runner (see the coordination contract:
``latest_frame()`` → newest ``session_frame`` dict, ``board()`` → newest ``board`` dict, ``geometry()``
→ the patient's segment lengths / side and the robot set-up). :class:`ReviewSource` offers the same
interface over stored samples, with a cursor a client moves (``seek``). :func:`scene_geometry_from`
turns whatever ``geometry()`` returns (a mapping or an object with attributes) into a
:class:`~cuffguard.viz.scene_geometry.SceneGeometry`.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from cuffguard.viz.scene_geometry import RobotSetup, SceneGeometry


@runtime_checkable
class FrameSource(Protocol):
    def latest_frame(self) -> Mapping[str, Any] | None: ...

    def board(self) -> Mapping[str, Any] | None: ...

    def geometry(self) -> Any: ...


def _get(obj: Any, name: str, default: Any = None) -> Any:
    if obj is None:
        return default
    if isinstance(obj, Mapping):
        return obj.get(name, default)
    return getattr(obj, name, default)


def _robot_setup(obj: Any) -> RobotSetup | None:
    """A RobotSetup from a mapping/object with the BraceGeometry fields (``shoulder_rot``, ``shoulder_pos``,
    optionally ``brace_in_flange_rot``/``_pos``), e.g. a BraceGeometry or its stored JSON."""
    if obj is None:
        return None
    if isinstance(obj, RobotSetup):
        return obj
    values = {k: _get(obj, k) for k in ("shoulder_rot", "shoulder_pos", "brace_in_flange_rot", "brace_in_flange_pos")}
    if values["shoulder_rot"] is None or values["shoulder_pos"] is None:
        return None
    out: dict[str, tuple] = {}
    for key, v in values.items():
        if v is not None:
            arr = np.asarray(v, dtype=float)
            out[key] = tuple(map(tuple, arr)) if arr.ndim == 2 else tuple(float(x) for x in arr)
    return RobotSetup(**out)


def scene_geometry_from(geometry: Any, mode: str | None = None) -> SceneGeometry:
    """SceneGeometry from a runner's ``geometry()`` (mapping or object); missing lengths take defaults.

    Recognised fields: ``upper_arm_m``, ``forearm_m``, ``hand_m``, ``side``, and for robot sessions a
    robot set-up (BraceGeometry fields) under ``robot_setup`` / ``robot`` / ``device`` / ``brace`` /
    ``setup`` (or at top level); ``upper_arm_m`` falls back to the set-up's ``humerus_m``.
    """
    if isinstance(geometry, SceneGeometry):
        return geometry
    base = SceneGeometry()
    patient = _get(geometry, "patient", geometry)
    values = {k: _get(patient, k, _get(geometry, k)) for k in ("upper_arm_m", "forearm_m", "hand_m")}
    kwargs: dict[str, Any] = {k: float(v) for k, v in values.items() if v is not None}
    side = _get(patient, "side", _get(geometry, "side"))
    if side in ("right", "left"):
        kwargs["side"] = side
    robot = None
    if mode in (None, "robot"):
        for key in ("robot_setup", "robot", "device", "brace", "setup"):
            robot = _robot_setup(_get(geometry, key))
            if robot is not None:
                break
        robot = robot or _robot_setup(geometry)
        if robot is None and mode == "robot":
            robot = RobotSetup()
    if "upper_arm_m" not in kwargs:
        for key in ("robot_setup", "robot", "device", "brace", "setup"):
            humerus = _get(_get(geometry, key), "humerus_m")
            if humerus is not None:
                kwargs["upper_arm_m"] = float(humerus)
                break
    return SceneGeometry(**{**base.__dict__, **kwargs, "robot": robot})


class ReviewSource:
    """A stored session as a FrameSource: ``seek(t_s)`` moves the cursor, frames come from the samples.

    ``columns``/``rows`` are the stored samples (the ``/samples?format=json`` layout): at least ``t_s``,
    ``pe_rad``, ``se_rad``, ``ar_rad``; optional ``fx_n``, ``fy_n``, ``fz_n``, ``layer`` and
    ``fatigue_<name>`` (bundles and groups). Boards are not stored, so :meth:`board` is None.
    """

    def __init__(self, columns: Sequence[str], rows: Sequence[Sequence[Any]] | np.ndarray, geometry: Any = None,
                 mode: str = "laptop", session_id: int | None = None) -> None:
        cols = list(columns)
        missing = [c for c in ("t_s", "pe_rad", "se_rad", "ar_rad") if c not in cols]
        if missing:
            raise ValueError(f"stored samples lack columns {missing}")
        if isinstance(rows, np.ndarray):
            data = np.asarray(rows, dtype=float).reshape(-1, len(cols))
        else:
            data = np.array([[np.nan if v is None else v for v in r] for r in rows], dtype=float)
            data = data.reshape(-1, len(cols))
        order = np.argsort(data[:, cols.index("t_s")], kind="stable")
        data = data[order]
        col = {c: data[:, i] for i, c in enumerate(cols)}
        self.t_s = col["t_s"]
        self.pose = np.stack([col["pe_rad"], col["se_rad"], col["ar_rad"]], axis=1)
        self.force = np.stack([col[c] for c in ("fx_n", "fy_n", "fz_n")], axis=1) if "fx_n" in col else None
        self.layer = col.get("layer")
        self.fatigue = {c[len("fatigue_"):]: col[c] for c in cols if c.startswith("fatigue_")}
        self._geometry, self.mode, self.session_id = geometry, mode, session_id
        self._lock = threading.Lock()
        self._index = len(self.t_s) - 1
        self._seq = 0

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1]) if len(self.t_s) else 0.0

    @property
    def index(self) -> int:
        return self._index

    def seek(self, t_s: float) -> int:
        """Move the cursor to the last sample at or before ``t_s``; returns its index (−1 if none)."""
        with self._lock:
            self._index = int(np.searchsorted(self.t_s, float(t_s), side="right")) - 1
            self._seq += 1
            return self._index

    def path(self, seconds: float = 10.0) -> np.ndarray:
        """Poses (k, 3) of the last ``seconds`` before the cursor (for the trail)."""
        i = self._index
        if i < 0:
            return np.zeros((0, 3))
        j = int(np.searchsorted(self.t_s, self.t_s[i] - seconds, side="left"))
        return self.pose[j:i + 1]

    def latest_frame(self) -> dict[str, Any] | None:
        i = self._index
        if i < 0:
            return None
        bundles = {k: float(v[i]) for k, v in self.fatigue.items()}
        force = None if self.force is None or not np.all(np.isfinite(self.force[i])) else self.force[i].tolist()
        layer = None if self.layer is None or not np.isfinite(self.layer[i]) else int(self.layer[i])
        return {"type": "session_frame", "session_id": self.session_id, "seq": self._seq, "state": "review",
                "t_s": float(self.t_s[i]), "mode": self.mode, "pose_rad": self.pose[i].tolist(), "force_n": force,
                "joints_rad": None, "bundles": bundles, "fatigue": bundles, "layer": layer, "board_seq": None}

    def board(self) -> None:
        return None

    def geometry(self) -> Any:
        return self._geometry
