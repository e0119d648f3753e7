"""A running strength test: a thread that feeds a skeleton device's frames to a
:class:`~cuffguard.session.strength_test.StrengthTest` and stores the result as a ``tmax`` calibration.

One thread per test (never the asyncio loop or a Zenoh callback), subscribed to the device through the
:class:`~cuffguard.session.device_hub.DeviceHub`. Frame times are capture times (``t_ns``) relative to
the first frame; when no frame arrives during a hold the capture clock is extrapolated from the last
frame by the wall clock, so a silent camera is "tracking lost" too. On ``done`` the result (T_max,
T_avg, ET, held weight, mean deviation from horizontal, the torque and deviation series as evidence)
is stored with :class:`~cuffguard.store.calibrations.CalibrationRepository` and, when ``apply``, it
becomes the patient's ``tmax_nm``. The registry (:class:`StrengthTests`) lives on ``app.state``.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time

from cuffguard.bus.messages import Skeleton
from cuffguard.session.camera_stage import camera_config, skeleton_joints
from cuffguard.session.device_hub import DeviceHub
from cuffguard.session.strength_test import HoldRules, StrengthTest
from cuffguard.store.calibrations import CalibrationRepository
from cuffguard.store.db import Database
from cuffguard.store.patients import PatientRepository

log = logging.getLogger(__name__)
#: T_max placeholder of the camera stream: the test uses only its torque, never its %MVC.
_UNUSED_TMAX_NM = 100.0


class StrengthTestRunner:
    def __init__(self, test_id: int, patient, device_id: str, held_kg: float, apply: bool, *, hub: DeviceHub,
                 db: Database, rules: HoldRules | None = None) -> None:
        self.id, self.patient_id, self.device_id = test_id, patient.id, device_id
        self.held_kg, self.apply, self.hub, self.db = float(held_kg), bool(apply), hub, db
        self.test = StrengthTest(camera_config(patient, _UNUSED_TMAX_NM, held_kg=held_kg), rules or HoldRules())
        self.created_at = time.time()
        self.calibration_id: int | None = None
        self._stored = False
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._t0_ns: int | None = None
        self._last: tuple[float, float] | None = None  # (capture t_s, monotonic arrival)
        self.thread = threading.Thread(target=self._run, name=f"strength-test-{test_id}", daemon=True)

    def start(self) -> None:
        self._sub = self.hub.subscribe(self.device_id, notify=None)
        self.thread.start()

    @property
    def finished(self) -> bool:
        return self.test.phase in ("done", "refused")

    def stop(self, timeout_s: float = 5.0) -> None:
        """The clinician ends the test (a hold in progress ends now); returns once it is stored."""
        self._stop.set()
        self.thread.join(timeout_s)

    def _run(self) -> None:
        try:
            while not self.finished:
                self._sub.wait(0.1)
                for item in self._sub.drain():
                    if isinstance(item.msg, Skeleton):
                        self._frame(item.msg)
                with self._lock:
                    if self._last is not None and self.test.phase == "holding":
                        self.test.check_lost(self._last[0] + time.monotonic() - self._last[1])
                    if self._stop.is_set() and not self.finished:
                        self.test.stop()
                    self._store_once()
        except Exception as exc:  # a broken frame must not leave a test running for ever
            log.exception("strength test %s failed", self.id)
            with self._lock:
                self.test.phase, self.test.reason = "refused", f"error: {type(exc).__name__}: {exc}"
        finally:
            self._sub.close()
            with self._lock:
                self._store_once()

    def _frame(self, msg: Skeleton) -> None:
        if self._t0_ns is None:
            self._t0_ns = int(msg.t_ns)
        t = (int(msg.t_ns) - self._t0_ns) * 1e-9
        if self._last is not None and t <= self._last[0]:
            return
        with self._lock:
            self.test.step(skeleton_joints(msg), t)
            self._store_once()
        self._last = (t, time.monotonic())

    def _store_once(self) -> None:
        """Store the result as soon as the test has ended, once; called with the lock held, so that
        :meth:`to_api` never shows a finished test without its calibration."""
        if self.finished and not self._stored:
            self._stored = True
            self._store()

    def _store(self) -> None:
        result = self.test.result
        if self.test.phase != "done" or result is None:
            return
        try:
            self.calibration_id = CalibrationRepository(self.db).add(
                self.patient_id, "tmax", {**result, "device_id": self.device_id, "test_id": self.id})
            if self.apply:
                PatientRepository(self.db).update(self.patient_id, {"tmax_nm": round(result["tmax_nm"], 3)})
        except Exception:
            log.exception("could not store strength test %s", self.id)

    def to_api(self) -> dict:
        with self._lock:
            test = self.test
            result = None if test.result is None else {k: v for k, v in test.result.items()
                                                       if not k.startswith("evidence_")}
            return {"id": self.id, "patient_id": self.patient_id, "device_id": self.device_id,
                    "held_weight_kg": self.held_kg, "apply": self.apply, "state": test.phase,
                    "reason": test.reason, "live": dict(test.last), "frames": test.frames,
                    "skipped_frames": test.skipped, "result": result, "calibration_id": self.calibration_id,
                    "created_at": self.created_at}


class StrengthTests:
    """The running and recent strength tests of this server process (``app.state.strength_tests``)."""

    def __init__(self) -> None:
        self._tests: dict[int, StrengthTestRunner] = {}
        self._ids = itertools.count(1)
        self._lock = threading.Lock()

    def start(self, patient, device_id: str, held_kg: float, apply: bool, hub: DeviceHub, db: Database,
              rules: HoldRules | None = None) -> StrengthTestRunner:
        with self._lock:
            if any(r.device_id == device_id and not r.finished for r in self._tests.values()):
                raise ValueError(f"a strength test is already running on {device_id!r}")
            runner = StrengthTestRunner(next(self._ids), patient, device_id, held_kg, apply, hub=hub, db=db,
                                        rules=rules)
            self._tests[runner.id] = runner
        runner.start()
        return runner

    def get(self, test_id: int) -> StrengthTestRunner | None:
        with self._lock:
            return self._tests.get(test_id)

    def close(self) -> None:
        for runner in list(self._tests.values()):
            if not runner.finished:
                runner.stop(2.0)
