"""Patients (pseudonymous records) and which clinicians may open them.

Values arrive here already validated (``api/routes/patients.py`` models); the table's CHECK
constraints are the last line of defence. The clinician who creates a patient is its ``owner``;
others get access by sharing (role ``shared``).
"""

from __future__ import annotations

import sqlite3
import time
from dataclasses import dataclass, fields

from cuffguard.store.db import Database

#: Columns a PATCH may change.
EDITABLE: tuple[str, ...] = ("code", "display_name", "side", "sex", "mass_kg", "upper_arm_m", "forearm_m",
                             "hand_m", "tmax_nm", "notes")


@dataclass(frozen=True)
class Patient:
    id: int
    code: str
    display_name: str | None
    side: str  # 'left' | 'right'
    sex: str  # 'male' | 'female'
    mass_kg: float
    upper_arm_m: float
    forearm_m: float
    hand_m: float
    tmax_nm: float | None
    notes: str
    created_at: float
    archived: bool


@dataclass(frozen=True)
class PatientClinician:
    user_id: int
    email: str
    display_name: str
    role: str  # 'owner' | 'shared'
    added_at: float


class DuplicateCodeError(ValueError):
    pass


_COLUMNS = [f.name for f in fields(Patient)]


def _row_patient(row: sqlite3.Row) -> Patient:
    values = {name: row[name] for name in _COLUMNS}
    values["archived"] = bool(values["archived"])
    return Patient(**values)


class PatientRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def create(self, owner_id: int, values: dict) -> Patient:
        """Store a patient with ``owner_id`` as its owning clinician (one transaction)."""
        unknown = set(values) - set(EDITABLE)
        if unknown:
            raise ValueError(f"unknown patient fields: {sorted(unknown)}")
        row = {name: values.get(name) for name in EDITABLE}
        row["notes"] = row["notes"] or ""
        now = time.time()
        try:
            with self.db.transaction() as conn:
                cur = conn.execute(
                    f"INSERT INTO patients ({', '.join(EDITABLE)}, created_at, created_by, archived) "
                    f"VALUES ({', '.join('?' * len(EDITABLE))}, ?, ?, 0)",
                    (*row.values(), now, owner_id))
                patient_id = int(cur.lastrowid or 0)
                conn.execute("INSERT INTO patient_clinicians (patient_id, user_id, role, added_at) "
                             "VALUES (?, ?, 'owner', ?)", (patient_id, owner_id, now))
        except sqlite3.IntegrityError as exc:
            if "patients.code" in str(exc):
                raise DuplicateCodeError(f"a patient with code {values.get('code')!r} already exists") from None
            raise
        patient = self.get(patient_id)
        assert patient is not None
        return patient

    def get(self, patient_id: int) -> Patient | None:
        rows = self.db.query("SELECT * FROM patients WHERE id = ?", (patient_id,))
        return _row_patient(rows[0]) if rows else None

    def by_code(self, code: str) -> Patient | None:
        rows = self.db.query("SELECT * FROM patients WHERE code = ?", (code,))
        return _row_patient(rows[0]) if rows else None

    def list_for(self, user_id: int, include_archived: bool = False) -> list[Patient]:
        """The patients shared with (or owned by) ``user_id``."""
        sql = ("SELECT p.* FROM patients p JOIN patient_clinicians pc ON pc.patient_id = p.id "
               "WHERE pc.user_id = ?" + ("" if include_archived else " AND p.archived = 0") + " ORDER BY p.id")
        return [_row_patient(r) for r in self.db.query(sql, (user_id,))]

    def access_role(self, patient_id: int, user_id: int) -> str | None:
        """'owner' or 'shared' when the user may open the patient, else None."""
        rows = self.db.query("SELECT role FROM patient_clinicians WHERE patient_id = ? AND user_id = ?",
                             (patient_id, user_id))
        return rows[0]["role"] if rows else None

    def update(self, patient_id: int, changes: dict) -> Patient:
        unknown = set(changes) - set(EDITABLE)
        if unknown:
            raise ValueError(f"unknown patient fields: {sorted(unknown)}")
        if changes:
            if "notes" in changes and changes["notes"] is None:
                changes = {**changes, "notes": ""}
            assignments = ", ".join(f"{name} = ?" for name in changes)
            try:
                with self.db.transaction() as conn:
                    cur = conn.execute(f"UPDATE patients SET {assignments} WHERE id = ?",
                                       (*changes.values(), patient_id))
                    if cur.rowcount == 0:
                        raise KeyError(patient_id)
            except sqlite3.IntegrityError as exc:
                if "patients.code" in str(exc):
                    raise DuplicateCodeError(f"a patient with code {changes.get('code')!r} already exists") from None
                raise
        patient = self.get(patient_id)
        if patient is None:
            raise KeyError(patient_id)
        return patient

    def set_archived(self, patient_id: int, archived: bool = True) -> Patient:
        with self.db.transaction() as conn:
            conn.execute("UPDATE patients SET archived = ? WHERE id = ?", (int(archived), patient_id))
        patient = self.get(patient_id)
        if patient is None:
            raise KeyError(patient_id)
        return patient

    def share(self, patient_id: int, user_id: int) -> bool:
        """Give ``user_id`` access; False when they already had it."""
        with self.db.transaction() as conn:
            cur = conn.execute("INSERT OR IGNORE INTO patient_clinicians (patient_id, user_id, role, added_at) "
                               "VALUES (?, ?, 'shared', ?)", (patient_id, user_id, time.time()))
            return cur.rowcount == 1

    def clinicians(self, patient_id: int) -> list[PatientClinician]:
        rows = self.db.query(
            "SELECT u.id, u.email, u.display_name, pc.role, pc.added_at FROM patient_clinicians pc "
            "JOIN users u ON u.id = pc.user_id WHERE pc.patient_id = ? ORDER BY pc.added_at, u.id", (patient_id,))
        return [PatientClinician(r["id"], r["email"], r["display_name"], r["role"], r["added_at"]) for r in rows]
