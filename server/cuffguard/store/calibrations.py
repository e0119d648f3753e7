"""Per-patient calibrations: ``tmax`` (isometric strength test) and ``fr_fit`` (fatigue/recovery rates
fitted to Borg ratings), each with its values, the session that produced it and when.

Values are a JSON object of finite numbers and short strings (e.g. ``{"tmax_nm": 41.2}`` or
``{"F": 0.0146, "R": 0.0022, "rmse": 0.4}``); the newest calibration of a kind is the one in force.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass

from cuffguard.store.db import Database

KINDS: tuple[str, ...] = ("tmax", "fr_fit")


@dataclass(frozen=True)
class Calibration:
    id: int
    patient_id: int
    kind: str
    values: dict
    evidence_session_id: int | None
    created_at: float


def _check_values(values: dict) -> None:
    if not isinstance(values, dict) or not values:
        raise ValueError("calibration values must be a non-empty object")
    for key, value in values.items():
        if not isinstance(key, str):
            raise ValueError("calibration value names must be strings")
        if isinstance(value, bool) or value is None or isinstance(value, str):
            continue
        if isinstance(value, int | float):
            if not math.isfinite(value):
                raise ValueError(f"calibration value {key!r} is not finite")
            continue
        if isinstance(value, list) and all(isinstance(v, int | float) and math.isfinite(v) for v in value):
            continue
        raise ValueError(f"calibration value {key!r} must be a number, a list of numbers or a string")


class CalibrationRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def add(self, patient_id: int, kind: str, values: dict, evidence_session_id: int | None = None) -> int:
        if kind not in KINDS:
            raise ValueError(f"calibration kind must be one of {', '.join(KINDS)}, got {kind!r}")
        _check_values(values)
        with self.db.transaction() as conn:
            cur = conn.execute(
                "INSERT INTO calibrations (patient_id, kind, values_json, evidence_session_id, created_at) "
                "VALUES (?, ?, ?, ?, ?)",
                (patient_id, kind, json.dumps(values, allow_nan=False), evidence_session_id, time.time()))
            return int(cur.lastrowid or 0)

    def list(self, patient_id: int) -> list[Calibration]:
        rows = self.db.query("SELECT * FROM calibrations WHERE patient_id = ? ORDER BY id", (patient_id,))
        return [_row(r) for r in rows]

    def latest(self, patient_id: int, kind: str) -> Calibration | None:
        rows = self.db.query("SELECT * FROM calibrations WHERE patient_id = ? AND kind = ? ORDER BY id DESC LIMIT 1",
                             (patient_id, kind))
        return _row(rows[0]) if rows else None


def _row(r) -> Calibration:
    return Calibration(r["id"], r["patient_id"], r["kind"], json.loads(r["values_json"]), r["evidence_session_id"],
                       r["created_at"])
