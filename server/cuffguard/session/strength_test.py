"""Jang's strength test (CHI 2017, "Estimating Maximum Shoulder Torque") as a frame-by-frame state
machine (pure: no I/O, threads or clocks; times are the frames' capture times [s]).

The patient holds the straight arm horizontal, with the hand weight, until failure. Per frame the
camera stream (:class:`~cuffguard.biomech.camera_stream.CameraStream`, the held weight on the hand)
gives the shoulder torque; the arm's elevation is the angle between shoulder → hand and gravity
(90° = horizontal). Phases:

* ``waiting`` — until the arm has stayed within ±``horizontal_tol_deg`` of horizontal for
  ``settle_s``; the hold starts at the first of those frames;
* ``holding`` — every usable frame's torque and deviation is kept; the hold ends (failure) when the
  arm has stayed more than ``drop_deg`` off horizontal for ``drop_confirm_s`` (it ends at the first of
  those frames), or when the clinician stops it (:meth:`StrengthTest.stop`: failure called now);
* ``done`` — T_avg = time-weighted mean torque of the hold, ET its duration, T_max by Jang's Eq. 1
  (:func:`cuffguard.fatigue.strength.tmax_from_hold`); or ``refused`` with the reason:
  hold shorter than ``min_hold_s``; arm not horizontal (mean deviation over the hold beyond the
  tolerance, by how many degrees); tracking lost for more than ``lost_s`` during the hold; the arm
  never horizontal before the stop (how far it was); a T_max outside 1–300 N·m.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cuffguard.biomech.camera_pipeline import CameraConfig
from cuffguard.biomech.camera_stream import CameraStream
from cuffguard.fatigue.strength import hold_mean_torque, tmax_from_hold

TMAX_RANGE_NM = (1.0, 300.0)
EVIDENCE_POINTS = 2000


@dataclass(frozen=True)
class HoldRules:
    horizontal_tol_deg: float = 15.0
    settle_s: float = 1.0
    drop_deg: float = 30.0
    drop_confirm_s: float = 0.5
    min_hold_s: float = 10.0
    lost_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("horizontal_tol_deg", "settle_s", "drop_deg", "drop_confirm_s", "min_hold_s", "lost_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v!r}")
        if self.drop_deg <= self.horizontal_tol_deg:
            raise ValueError("drop_deg must exceed horizontal_tol_deg")


class StrengthTest:
    """One test (module docstring). Feed :meth:`step` every frame; read :attr:`phase`, :meth:`live`."""

    def __init__(self, config: CameraConfig, rules: HoldRules = HoldRules()) -> None:
        if config.held_kg < 0:
            raise ValueError("held weight must be ≥ 0 kg")
        self.config, self.rules = config, rules
        self.stream = CameraStream(config)
        g = np.asarray(config.gravity, dtype=float)
        self._down = g / np.linalg.norm(g)
        self._names = config.joint_names()
        self.phase = "waiting"
        self.reason: str | None = None
        self.result: dict | None = None
        self.frames = self.skipped = 0
        self._t: list[float] = []
        self._torque: list[float] = []
        self._dev: list[float] = []
        self._settle_since: float | None = None
        self._off_since: float | None = None
        self._last_good: float | None = None
        self._closest_dev: float | None = None
        self.last: dict = {}

    # -- per frame -----------------------------------------------------------------------------
    def deviation_deg(self, joints: Mapping[str, ArrayLike]) -> float | None:
        """Elevation of shoulder → hand minus 90° [deg] (negative: below horizontal), or None."""
        sh, end = joints.get(self._names[0]), joints.get(self._names[2])
        if sh is None or end is None:
            return None
        v = np.asarray(end, dtype=float) - np.asarray(sh, dtype=float)
        n = float(np.linalg.norm(v))
        if not (math.isfinite(n) and n > 1e-3):
            return None
        return math.degrees(math.acos(float(np.clip(v @ self._down / n, -1.0, 1.0)))) - 90.0

    def step(self, joints: Mapping[str, ArrayLike], t_s: float) -> str:
        if self.phase in ("done", "refused"):
            return self.phase
        self.frames += 1
        sample = self.stream.step(joints, t_s)
        dev = self.deviation_deg(joints) if sample is not None else None
        if sample is None or dev is None:
            self.skipped += 1
            self.last = {"t_s": t_s, "tracking": False}
            self.check_lost(t_s)
            return self.phase
        self._last_good = t_s
        torque = float(sample.shoulder_torque_nm)
        self.last = {"t_s": t_s, "tracking": True, "deviation_deg": dev, "torque_nm": torque,
                     "hold_s": (t_s - self._t[0]) if self._t else 0.0}
        if self.phase == "waiting":
            self._wait(t_s, dev, torque)
        else:
            self._hold(t_s, dev, torque)
        return self.phase

    def _wait(self, t: float, dev: float, torque: float) -> None:
        if self._closest_dev is None or abs(dev) < abs(self._closest_dev):
            self._closest_dev = dev
        if abs(dev) > self.rules.horizontal_tol_deg:
            self._settle_since = None
            self._t.clear()
            self._torque.clear()
            self._dev.clear()
            return
        if self._settle_since is None:
            self._settle_since = t
        self._keep(t, dev, torque)
        if t - self._settle_since >= self.rules.settle_s:
            self.phase = "holding"

    def _hold(self, t: float, dev: float, torque: float) -> None:
        self._keep(t, dev, torque)
        if abs(dev) > self.rules.drop_deg:
            self._off_since = t if self._off_since is None else self._off_since
            if t - self._off_since >= self.rules.drop_confirm_s:
                self._finish(self._off_since, "the arm dropped")
        else:
            self._off_since = None

    def _keep(self, t: float, dev: float, torque: float) -> None:
        self._t.append(t)
        self._torque.append(torque)
        self._dev.append(dev)

    def check_lost(self, t_s: float) -> str:
        """Refuse when tracking has been lost for more than ``lost_s`` during the hold (call it also
        when no frames arrive, with the estimated capture time now)."""
        if self.phase == "holding" and self._last_good is not None and t_s - self._last_good > self.rules.lost_s:
            self._refuse(f"tracking lost for {t_s - self._last_good:.1f} s during the hold "
                         f"(at {self._last_good - self._t[0]:.1f} s into it; at most {self.rules.lost_s:g} s)")
        return self.phase

    def stop(self, t_s: float | None = None) -> str:
        """The clinician ends the test: a hold in progress ends now (failure called), else refused."""
        if self.phase == "holding":
            self._finish(self._t[-1] if t_s is None else min(float(t_s), self._t[-1]), "stopped by the clinician")
        elif self.phase == "waiting":
            if self._closest_dev is None:
                self._refuse("no usable camera frame of the arm arrived (tracking lost)")
            else:
                where = "below" if self._closest_dev < 0 else "above"
                self._refuse(f"arm not horizontal: it came at best {abs(self._closest_dev):.0f}° {where} "
                             f"horizontal (within ±{self.rules.horizontal_tol_deg:g}° needed for "
                             f"{self.rules.settle_s:g} s)")
        return self.phase

    # -- result -----------------------------------------------------------------------------------
    def _refuse(self, reason: str) -> None:
        self.phase, self.reason = "refused", reason

    def _finish(self, end_t: float, how: str) -> None:
        t = np.array(self._t)
        keep = t <= end_t
        t, tq, dev = t[keep], np.array(self._torque)[keep], np.array(self._dev)[keep]
        r = self.rules
        duration = float(t[-1] - t[0]) if t.size else 0.0
        if duration < r.min_hold_s or t.size < 2:
            return self._refuse(f"hold too short: {duration:.1f} s ({how}); at least {r.min_hold_s:g} s needed")
        mean_dev = float(np.mean(dev))
        if abs(mean_dev) > r.horizontal_tol_deg:
            where = "below" if mean_dev < 0 else "above"
            return self._refuse(f"arm not horizontal: on average {abs(mean_dev):.1f}° {where} horizontal during "
                                f"the hold (tolerance ±{r.horizontal_tol_deg:g}°)")
        t_avg = hold_mean_torque(t, tq)
        try:
            tmax = tmax_from_hold(t_avg, duration)
        except ValueError as exc:
            return self._refuse(str(exc))
        if not TMAX_RANGE_NM[0] <= tmax <= TMAX_RANGE_NM[1]:
            return self._refuse(f"T_max = {tmax:.0f} N·m is outside {TMAX_RANGE_NM[0]:g}–{TMAX_RANGE_NM[1]:g} N·m: "
                                "check the held weight and the patient's segment lengths")
        idx = np.unique(np.linspace(0, t.size - 1, min(t.size, EVIDENCE_POINTS)).round().astype(int))
        self.phase = "done"
        self.result = {
            "method": "hold", "tmax_nm": float(tmax), "tavg_nm": float(t_avg), "endurance_s": duration,
            "mvc_pct": 100.0 * t_avg / tmax, "held_kg": float(self.config.held_kg), "end": how,
            "mean_deviation_deg": mean_dev, "frames": self.frames, "skipped_frames": self.skipped,
            "evidence_t_s": [round(float(x - t[0]), 4) for x in t[idx]],
            "evidence_torque_nm": [round(float(x), 4) for x in tq[idx]],
            "evidence_deviation_deg": [round(float(x), 2) for x in dev[idx]],
        }
