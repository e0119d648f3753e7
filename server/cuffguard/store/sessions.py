"""Repository of live sessions: configuration, model versions, state, result and patient join tokens.

States: ``created`` → ``running`` ⇄ ``paused`` → one of the ended states ``completed``, ``stopped``,
``safety_stop``; a session that was running or paused when the server died is ``interrupted`` on the
next start (:meth:`SessionRepository.interrupt_unfinished`), keeping its samples. Times are unix seconds.
Join tokens are stored as SHA-256 hashes only.
"""

from __future__ import annotations

import builtins
import json
import time
from dataclasses import dataclass

from cuffguard.store.db import Database

STATES = ("created", "running", "paused", "completed", "stopped", "safety_stop", "interrupted")
ACTIVE = ("running", "paused")
ENDED = ("completed", "stopped", "safety_stop", "interrupted")
MODES = ("robot", "camera", "laptop")


@dataclass(frozen=True)
class SessionRecord:
    id: int
    patient_id: int
    device_id: str | None
    mode: str
    config: dict
    models: dict
    columns: list[str]
    state: str
    created_by: int | None
    created_at: float
    started_at: float | None
    ended_at: float | None
    solver_failures: int
    bad_inputs: int
    result: dict | None

    def to_api(self) -> dict:
        """The session object of the REST API (CONTRACTS.md, "Session API")."""
        c = self.config
        return {"id": self.id, "patient_id": self.patient_id, "device_id": self.device_id, "mode": self.mode,
                "targets": c["targets"], "version": c["version"], "balancer": c["balancer"], "margin": c["margin"],
                "max_duration_s": c["max_duration_s"], "state": self.state, "created_at": self.created_at,
                "started_at": self.started_at, "ended_at": self.ended_at, "solver_failures": self.solver_failures,
                "bad_inputs": self.bad_inputs, "result": self.result, "models": self.models}


def _record(row) -> SessionRecord:
    return SessionRecord(
        id=int(row["id"]), patient_id=int(row["patient_id"]), device_id=row["device_id"], mode=row["mode"],
        config=json.loads(row["config_json"]), models=json.loads(row["models_json"]),
        columns=json.loads(row["columns_json"]), state=row["state"], created_by=row["created_by"],
        created_at=row["created_at"], started_at=row["started_at"], ended_at=row["ended_at"],
        solver_failures=int(row["solver_failures"]), bad_inputs=int(row["bad_inputs"]),
        result=None if row["result_json"] is None else json.loads(row["result_json"]))


class SessionRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def create(self, patient_id: int, device_id: str | None, mode: str, config: dict, models: dict,
               created_by: int | None) -> SessionRecord:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        with self.db.transaction() as conn:
            cur = conn.execute(
                "INSERT INTO sessions (patient_id, device_id, mode, config_json, models_json, state, created_by, "
                "created_at) VALUES (?, ?, ?, ?, ?, 'created', ?, ?)",
                (patient_id, device_id, mode, json.dumps(config), json.dumps(models), created_by, time.time()))
            assert cur.lastrowid is not None  # sqlite3 sets it after every successful INSERT
            sid = cur.lastrowid
        rec = self.get(sid)
        assert rec is not None
        return rec

    def get(self, session_id: int) -> SessionRecord | None:
        rows = self.db.query("SELECT * FROM sessions WHERE id = ?", (session_id,))
        return _record(rows[0]) if rows else None

    def list(self, patient_id: int | None = None) -> list[SessionRecord]:
        if patient_id is None:
            rows = self.db.query("SELECT * FROM sessions ORDER BY id")
        else:
            rows = self.db.query("SELECT * FROM sessions WHERE patient_id = ? ORDER BY id", (patient_id,))
        return [_record(r) for r in rows]

    def update(self, session_id: int, *, state: str | None = None, started_at: float | None = None,
               ended_at: float | None = None, result: dict | None = None, solver_failures: int | None = None,
               bad_inputs: int | None = None, columns: builtins.list[str] | None = None,
               models: dict | None = None) -> None:
        """Set the given fields (None = leave as is)."""
        if state is not None and state not in STATES:
            raise ValueError(f"state must be one of {STATES}, got {state!r}")
        sets: dict[str, object] = {"state": state, "started_at": started_at, "ended_at": ended_at,
                                   "result_json": None if result is None else json.dumps(result),
                                   "solver_failures": solver_failures, "bad_inputs": bad_inputs,
                                   "columns_json": None if columns is None else json.dumps(columns),
                                   "models_json": None if models is None else json.dumps(models)}
        sets = {k: v for k, v in sets.items() if v is not None}
        if not sets:
            return
        with self.db.transaction() as conn:
            conn.execute(f"UPDATE sessions SET {', '.join(f'{k} = ?' for k in sets)} WHERE id = ?",
                         (*sets.values(), session_id))

    def interrupt_unfinished(self) -> builtins.list[int]:
        """Mark sessions left running/paused by a dead server as ``interrupted``; returns their ids."""
        now = time.time()
        with self.db.transaction() as conn:
            ids = [int(r[0]) for r in conn.execute("SELECT id FROM sessions WHERE state IN ('running', 'paused')")]
            for sid in ids:
                last = conn.execute("SELECT MAX(wall_t) FROM session_samples WHERE session_id = ?", (sid,)).fetchone()
                conn.execute("UPDATE sessions SET state = 'interrupted', ended_at = ? WHERE id = ?",
                             (last[0] if last and last[0] is not None else now, sid))
                conn.execute("INSERT INTO session_events (session_id, t_s, wall_t, kind, detail_json) "
                             "VALUES (?, COALESCE((SELECT MAX(t_s) FROM session_samples WHERE session_id = ?), 0), "
                             "?, 'interrupted', ?)", (sid, sid, now, json.dumps({"reason": "server restarted"})))
            conn.execute("UPDATE session_join_tokens SET expires_at = ? WHERE session_id IN "
                         "(SELECT id FROM sessions WHERE state IN ('completed', 'stopped', 'safety_stop', "
                         "'interrupted')) AND expires_at > ?", (now, now))
        return ids

    # -- patient join tokens -----------------------------------------------------------------------
    def add_join_token(self, session_id: int, token_hash: str, expires_at: float, created_by: int | None) -> None:
        with self.db.transaction() as conn:
            conn.execute("INSERT INTO session_join_tokens VALUES (?, ?, ?, ?, ?)",
                         (token_hash, session_id, created_by, time.time(), expires_at))

    def session_of_token(self, token_hash: str, now: float | None = None) -> int | None:
        """The session a (hashed) token opens, if it has not expired."""
        rows = self.db.query("SELECT session_id FROM session_join_tokens WHERE token_hash = ? AND expires_at > ?",
                             (token_hash, time.time() if now is None else now))
        return int(rows[0]["session_id"]) if rows else None

    def expire_tokens(self, session_id: int, grace_s: float = 0.0) -> None:
        """Tokens expire with their session (after ``grace_s``, in which a link shows only the end)."""
        until = time.time() + grace_s
        with self.db.transaction() as conn:
            conn.execute("UPDATE session_join_tokens SET expires_at = ? WHERE session_id = ? AND expires_at > ?",
                         (until, session_id, until))
