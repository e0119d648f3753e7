"""Opening the sqlite file and migrating its schema.

Migrations are numbered SQL scripts applied in order inside one transaction each; the applied
versions are recorded in ``schema_migrations``. WAL mode with ``synchronous=NORMAL`` keeps a crash from
losing more than the last committed transaction while writers do not block readers.
"""

from __future__ import annotations

import sqlite3
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

MIGRATIONS: tuple[tuple[int, str], ...] = (
    (
        1,
        """
        CREATE TABLE devices (
            id TEXT PRIMARY KEY,
            kind TEXT NOT NULL DEFAULT 'unknown',
            adapter TEXT NOT NULL DEFAULT '',
            first_seen REAL NOT NULL,
            last_seen REAL NOT NULL
        );
        CREATE TABLE device_events (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            device_id TEXT NOT NULL REFERENCES devices(id),
            event TEXT NOT NULL CHECK (event IN ('online', 'offline')),
            t REAL NOT NULL
        );
        CREATE INDEX device_events_device ON device_events(device_id, t);
        """,
    ),
    (
        # Accounts, patients and the audit trail (issue 9). Times are unix seconds (REAL).
        # audit_log.patient_id has no foreign key on purpose: a denied attempt on an id that does not
        # exist is recorded too. evidence_session_id points at the sessions table of a later migration.
        2,
        """
        CREATE TABLE users (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            email TEXT NOT NULL UNIQUE COLLATE NOCASE,
            display_name TEXT NOT NULL DEFAULT '',
            role TEXT NOT NULL CHECK (role IN ('clinician', 'admin')),
            password_hash TEXT NOT NULL,
            disabled INTEGER NOT NULL DEFAULT 0 CHECK (disabled IN (0, 1)),
            created_at REAL NOT NULL
        );
        CREATE TABLE auth_sessions (
            id_hash TEXT PRIMARY KEY,
            user_id INTEGER NOT NULL REFERENCES users(id) ON DELETE CASCADE,
            created_at REAL NOT NULL,
            last_seen REAL NOT NULL,
            expires_at REAL NOT NULL,
            csrf_token TEXT NOT NULL,
            client TEXT
        );
        CREATE INDEX auth_sessions_user ON auth_sessions(user_id);
        CREATE TABLE patients (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            code TEXT NOT NULL UNIQUE,
            display_name TEXT,
            side TEXT NOT NULL CHECK (side IN ('left', 'right')),
            sex TEXT NOT NULL CHECK (sex IN ('male', 'female')),
            mass_kg REAL NOT NULL CHECK (mass_kg > 0),
            upper_arm_m REAL NOT NULL CHECK (upper_arm_m > 0),
            forearm_m REAL NOT NULL CHECK (forearm_m > 0),
            hand_m REAL NOT NULL CHECK (hand_m > 0),
            tmax_nm REAL CHECK (tmax_nm IS NULL OR tmax_nm > 0),
            notes TEXT NOT NULL DEFAULT '',
            created_at REAL NOT NULL,
            created_by INTEGER REFERENCES users(id),
            archived INTEGER NOT NULL DEFAULT 0 CHECK (archived IN (0, 1))
        );
        CREATE TABLE patient_clinicians (
            patient_id INTEGER NOT NULL REFERENCES patients(id) ON DELETE CASCADE,
            user_id INTEGER NOT NULL REFERENCES users(id) ON DELETE CASCADE,
            role TEXT NOT NULL CHECK (role IN ('owner', 'shared')),
            added_at REAL NOT NULL,
            PRIMARY KEY (patient_id, user_id)
        );
        CREATE INDEX patient_clinicians_user ON patient_clinicians(user_id);
        CREATE TABLE calibrations (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            patient_id INTEGER NOT NULL REFERENCES patients(id) ON DELETE CASCADE,
            kind TEXT NOT NULL CHECK (kind IN ('tmax', 'fr_fit')),
            values_json TEXT NOT NULL,
            evidence_session_id INTEGER,
            created_at REAL NOT NULL
        );
        CREATE INDEX calibrations_patient ON calibrations(patient_id, kind, id);
        CREATE TABLE audit_log (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            t REAL NOT NULL,
            user_id INTEGER REFERENCES users(id),
            action TEXT NOT NULL,
            patient_id INTEGER,
            session_id INTEGER,
            client TEXT,
            allowed INTEGER NOT NULL CHECK (allowed IN (0, 1)),
            detail TEXT
        );
        CREATE INDEX audit_log_t ON audit_log(t);
        CREATE INDEX audit_log_user ON audit_log(user_id, t);
        CREATE INDEX audit_log_patient ON audit_log(patient_id, t)
        """,
    ),
    (
        # Live sessions (issue 10): configuration, state, result; samples (one row per game frame, values
        # as little-endian float64 in the session's column order); events; hashed patient join tokens.
        3,
        """
        CREATE TABLE sessions (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            patient_id INTEGER NOT NULL REFERENCES patients(id),
            device_id TEXT,
            mode TEXT NOT NULL CHECK (mode IN ('robot', 'camera', 'laptop')),
            config_json TEXT NOT NULL,
            models_json TEXT NOT NULL DEFAULT '{}',
            columns_json TEXT NOT NULL DEFAULT '[]',
            state TEXT NOT NULL CHECK (state IN ('created', 'running', 'paused', 'completed', 'stopped',
                                                 'safety_stop', 'interrupted')),
            created_by INTEGER REFERENCES users(id),
            created_at REAL NOT NULL,
            started_at REAL,
            ended_at REAL,
            solver_failures INTEGER NOT NULL DEFAULT 0,
            bad_inputs INTEGER NOT NULL DEFAULT 0,
            result_json TEXT
        );
        CREATE INDEX sessions_patient ON sessions(patient_id, id);
        CREATE TABLE session_samples (
            session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
            seq INTEGER NOT NULL,
            t_s REAL NOT NULL,
            wall_t REAL NOT NULL,
            "values" BLOB NOT NULL,
            PRIMARY KEY (session_id, seq)
        );
        CREATE TABLE session_events (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
            t_s REAL NOT NULL,
            wall_t REAL NOT NULL,
            kind TEXT NOT NULL,
            detail_json TEXT NOT NULL DEFAULT '{}'
        );
        CREATE INDEX session_events_session ON session_events(session_id, id);
        CREATE TABLE session_join_tokens (
            token_hash TEXT PRIMARY KEY,
            session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
            created_by INTEGER REFERENCES users(id),
            created_at REAL NOT NULL,
            expires_at REAL NOT NULL
        )
        """,
    ),
)


class Database:
    """One sqlite connection shared by threads behind a lock (writes are rare and short)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if str(path) != ":memory:":
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self._conn = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None)
        self._conn.row_factory = sqlite3.Row
        self._lock = threading.RLock()
        with self._lock:
            self._conn.execute("PRAGMA journal_mode=WAL")
            self._conn.execute("PRAGMA synchronous=NORMAL")
            self._conn.execute("PRAGMA foreign_keys=ON")
        self.migrate()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """Run statements atomically: all of them are stored, or (on an exception) none."""
        with self._lock:
            self._conn.execute("BEGIN IMMEDIATE")
            try:
                yield self._conn
            except BaseException:
                self._conn.execute("ROLLBACK")
                raise
            self._conn.execute("COMMIT")

    def query(self, sql: str, params: tuple | dict = ()) -> list[sqlite3.Row]:
        with self._lock:
            return self._conn.execute(sql, params).fetchall()

    def schema_version(self) -> int:
        rows = self.query("SELECT MAX(version) AS v FROM schema_migrations")
        return int(rows[0]["v"] or 0)

    def migrate(self) -> None:
        with self._lock:
            self._conn.execute(
                "CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY, applied_at REAL)"
            )
            done = {r[0] for r in self._conn.execute("SELECT version FROM schema_migrations")}
            for version, script in MIGRATIONS:
                if version in done:
                    continue
                with self.transaction() as conn:
                    # Another process (a server and `cuffguard users create` on a fresh file) may have
                    # applied it since we looked: BEGIN IMMEDIATE serialises, so look again inside.
                    if conn.execute("SELECT 1 FROM schema_migrations WHERE version = ?", (version,)).fetchone():
                        continue
                    for statement in filter(str.strip, script.split(";")):
                        conn.execute(statement)
                    conn.execute("INSERT INTO schema_migrations VALUES (?, ?)", (version, time.time()))

    def close(self) -> None:
        with self._lock:
            self._conn.close()
