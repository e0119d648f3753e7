"""Accounts in a real sqlite file: migrations (from empty and from v1), users, sessions, patients,
calibrations and the audit log."""

from __future__ import annotations

import sqlite3
import time

import pytest

from cuffguard.store.audit import AuditRepository
from cuffguard.store.auth_sessions import AuthSessionRepository, hash_session_id
from cuffguard.store.calibrations import CalibrationRepository
from cuffguard.store.db import MIGRATIONS, Database
from cuffguard.store.devices import DeviceRepository
from cuffguard.store.patients import DuplicateCodeError, PatientRepository
from cuffguard.store.users import DuplicateEmailError, UserRepository

PW = "correct-horse-battery-staple"
V2_TABLES = {"users", "auth_sessions", "patients", "patient_clinicians", "calibrations", "audit_log"}
PATIENT = {"code": "P-001", "display_name": None, "side": "right", "sex": "female", "mass_kg": 61.0,
           "upper_arm_m": 0.29, "forearm_m": 0.25, "hand_m": 0.18, "tmax_nm": None, "notes": ""}


def _tables(path) -> set[str]:
    with sqlite3.connect(path) as conn:
        return {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}


@pytest.fixture
def db(tmp_path):
    database = Database(tmp_path / "cg.db")
    yield database
    database.close()


def test_migrations_from_empty_create_every_table(tmp_path) -> None:
    db = Database(tmp_path / "new.db")
    assert db.schema_version() >= 2
    db.close()
    assert V2_TABLES | {"devices", "device_events"} <= _tables(tmp_path / "new.db")


def test_migration_from_a_v1_file_keeps_its_device_events(tmp_path) -> None:
    path = tmp_path / "v1.db"
    with sqlite3.connect(path) as conn:  # a database as the v1 server left it
        conn.execute("CREATE TABLE schema_migrations (version INTEGER PRIMARY KEY, applied_at REAL)")
        conn.executescript(dict(MIGRATIONS)[1])
        conn.execute("INSERT INTO schema_migrations VALUES (1, 0)")
        conn.execute("INSERT INTO devices VALUES ('kuka-1', 'robot', 'kuka-sim', 1.0, 2.0)")
        conn.executemany("INSERT INTO device_events (device_id, event, t) VALUES ('kuka-1', ?, ?)",
                         [("online", 1.0), ("offline", 2.0)])
    assert not V2_TABLES & _tables(path)
    db = Database(path)
    assert db.schema_version() == MIGRATIONS[-1][0]
    assert [e.event for e in DeviceRepository(db).events("kuka-1")] == ["online", "offline"]
    assert DeviceRepository(db).known()[0]["adapter"] == "kuka-sim"
    user = UserRepository(db).create("a@clinic.test", PW)  # the new tables work on the old file
    PatientRepository(db).create(user.id, PATIENT)
    db.close()
    assert _tables(path) >= V2_TABLES
    db = Database(path)  # reopening applies nothing twice
    assert len(UserRepository(db).list()) == 1
    db.close()


def test_users_email_unique_case_insensitive_and_password_policy(db) -> None:
    users = UserRepository(db)
    a = users.create("A@Clinic.Test", PW, role="admin", display_name="Ann")
    assert (a.email, a.role, a.disabled) == ("a@clinic.test", "admin", False)
    with pytest.raises(DuplicateEmailError):
        users.create("a@clinic.test", PW)
    with pytest.raises(ValueError, match="at least 12 characters"):
        users.create("b@clinic.test", "short-pw")
    with pytest.raises(ValueError, match="role"):
        users.create("c@clinic.test", PW, role="root")
    with pytest.raises(ValueError, match="email"):
        users.create("not-an-email", PW)
    assert [u.email for u in users.list()] == ["a@clinic.test"]
    stored = db.query("SELECT password_hash FROM users")[0]["password_hash"]
    assert stored.startswith("$argon2id$") and PW not in stored


def test_authenticate_wrong_unknown_disabled_and_new_password(db) -> None:
    users, sessions = UserRepository(db), AuthSessionRepository(db)
    user = users.create("a@clinic.test", PW)
    assert users.authenticate("A@clinic.test", PW) == user
    assert users.authenticate("a@clinic.test", PW + "x") is None
    assert users.authenticate("nobody@clinic.test", PW) is None
    cookie, _ = sessions.create(user.id, absolute_s=100)
    users.set_password(user.id, "another-long-password")
    assert sessions.resolve(cookie, idle_s=100) is None, "a new password ends the old sessions"
    assert users.authenticate("a@clinic.test", PW) is None
    assert users.authenticate("a@clinic.test", "another-long-password") is not None
    cookie, _ = sessions.create(user.id, absolute_s=100)
    users.set_disabled(user.id)
    assert users.authenticate("a@clinic.test", "another-long-password") is None
    assert sessions.resolve(cookie, idle_s=100) is None


def test_sessions_store_only_a_hash_and_expire_idle_and_absolute(db) -> None:
    user = UserRepository(db).create("a@clinic.test", PW)
    sessions = AuthSessionRepository(db)
    cookie, record = sessions.create(user.id, absolute_s=100.0, now=1000.0)
    stored = [r["id_hash"] for r in db.query("SELECT id_hash FROM auth_sessions")]
    assert stored == [hash_session_id(cookie)] and cookie not in stored
    assert sessions.resolve(stored[0], idle_s=10.0, now=1001.0) is None, "the stored hash is not a cookie"
    for t in (1005.0, 1014.0, 1023.0, 1032.0):  # activity keeps it alive ...
        found = sessions.resolve(cookie, idle_s=10.0, now=t)
        assert found is not None and found[1] == user and found[0].csrf_token == record.csrf_token
    assert sessions.resolve(cookie, idle_s=10.0, now=1042.5) is None  # ... idle 10.5 s ends it
    cookie, _ = sessions.create(user.id, absolute_s=30.0, now=2000.0)
    for t in range(2005, 2030, 5):
        assert sessions.resolve(cookie, idle_s=10.0, now=float(t)) is not None
    assert sessions.resolve(cookie, idle_s=10.0, now=2030.5) is None  # active, but past its lifetime
    assert sessions.count_for(user.id) == 0
    cookie, _ = sessions.create(user.id, absolute_s=30.0)
    sessions.delete(cookie)
    assert sessions.resolve(cookie, idle_s=10.0) is None


def test_patients_owner_sharing_listing_and_unique_code(db) -> None:
    users, patients = UserRepository(db), PatientRepository(db)
    a, b = users.create("a@clinic.test", PW), users.create("b@clinic.test", PW)
    p1 = patients.create(a.id, PATIENT)
    p2 = patients.create(b.id, {**PATIENT, "code": "P-002", "tmax_nm": 40.5})
    assert (p1.code, p1.mass_kg, p1.tmax_nm, p1.archived) == ("P-001", 61.0, None, False)
    assert [p.id for p in patients.list_for(a.id)] == [p1.id]
    assert (patients.access_role(p1.id, a.id), patients.access_role(p1.id, b.id)) == ("owner", None)
    with pytest.raises(DuplicateCodeError):
        patients.create(b.id, PATIENT)
    assert patients.share(p1.id, b.id) is True and patients.share(p1.id, b.id) is False
    assert [p.id for p in patients.list_for(b.id)] == [p1.id, p2.id]
    assert [(c.email, c.role) for c in patients.clinicians(p1.id)] == [("a@clinic.test", "owner"),
                                                                       ("b@clinic.test", "shared")]
    assert patients.update(p1.id, {"mass_kg": 62.5, "notes": None}).mass_kg == 62.5
    with pytest.raises(DuplicateCodeError):
        patients.update(p1.id, {"code": "P-002"})
    patients.set_archived(p2.id)
    assert [p.id for p in patients.list_for(b.id)] == [p1.id]
    assert len(patients.list_for(b.id, include_archived=True)) == 2
    with pytest.raises(sqlite3.IntegrityError):  # the table's own checks: nothing stored
        patients.create(a.id, {**PATIENT, "code": "P-003", "side": "up"})
    assert patients.by_code("P-003") is None


def test_calibrations_latest_wins_and_bad_values_are_refused(db) -> None:
    user = UserRepository(db).create("a@clinic.test", PW)
    pid = PatientRepository(db).create(user.id, PATIENT).id
    cal = CalibrationRepository(db)
    cal.add(pid, "tmax", {"tmax_nm": 38.0})
    newest = cal.add(pid, "tmax", {"tmax_nm": 41.2}, evidence_session_id=7)
    cal.add(pid, "fr_fit", {"F": 0.0146, "R": 0.0022, "rmse": 0.4})
    latest = cal.latest(pid, "tmax")
    assert latest is not None
    assert (latest.id, latest.values, latest.evidence_session_id) == (newest, {"tmax_nm": 41.2}, 7)
    assert [c.kind for c in cal.list(pid)] == ["tmax", "tmax", "fr_fit"]
    for kind, values in (("mvc", {"x": 1.0}), ("tmax", {"tmax_nm": float("nan")}), ("tmax", {}),
                         ("tmax", {"x": {"nested": 1}})):
        with pytest.raises(ValueError):
            cal.add(pid, kind, values)
    assert len(cal.list(pid)) == 3
    assert cal.latest(pid + 1, "tmax") is None


def test_audit_filters(db) -> None:
    user = UserRepository(db).create("a@clinic.test", PW)
    audit = AuditRepository(db)
    t0 = time.time()
    audit.record(user.id, "patient.read", patient_id=1, client="10.0.0.1")
    audit.record(None, "auth.denied", patient_id=2, allowed=False, detail="x" * 2000)
    audit.record(user.id, "patient.read", patient_id=2, allowed=False)
    assert [e.action for e in audit.query()] == ["patient.read", "auth.denied", "patient.read"]  # newest first
    assert len(audit.query(user_id=user.id)) == 2
    assert [e.allowed for e in audit.query(patient_id=2)] == [False, False]
    assert len(audit.query(patient_id=2, allowed=False, user_id=user.id)) == 1
    assert len(audit.query(since=t0 - 1, until=time.time() + 1)) == 3
    assert audit.query(since=time.time() + 10) == []
    assert len(audit.query(limit=1)) == 1
    assert len(audit.query(action="auth.denied")[0].detail or "") == 500
