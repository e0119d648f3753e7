"""The audit trail: who did (or tried) what to which patient or session, when, from where.

Rows are only ever appended. ``user_id`` is None for attempts without a valid session (anonymous,
expired, forged cookie); ``allowed`` is False for every refused attempt.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from cuffguard.store.db import Database

MAX_ROWS = 10_000


@dataclass(frozen=True)
class AuditEntry:
    id: int
    t: float
    user_id: int | None
    action: str
    patient_id: int | None
    session_id: int | None
    client: str | None
    allowed: bool
    detail: str | None


class AuditRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def record(self, user_id: int | None, action: str, *, patient_id: int | None = None,
               session_id: int | None = None, client: str | None = None, allowed: bool = True,
               detail: str | None = None) -> int:
        with self.db.transaction() as conn:
            cur = conn.execute(
                "INSERT INTO audit_log (t, user_id, action, patient_id, session_id, client, allowed, detail) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (time.time(), user_id, action, patient_id, session_id, client, int(bool(allowed)),
                 None if detail is None else str(detail)[:500]))
            return int(cur.lastrowid or 0)

    def query(self, *, user_id: int | None = None, patient_id: int | None = None, since: float | None = None,
              until: float | None = None, action: str | None = None, allowed: bool | None = None,
              limit: int = 1000) -> list[AuditEntry]:
        """Entries matching every given filter, newest first (at most ``limit``, capped at 10 000)."""
        where: list[str] = []
        params: list[object] = []
        for column, value in (("user_id", user_id), ("patient_id", patient_id), ("action", action)):
            if value is not None:
                where.append(f"{column} = ?")
                params.append(value)
        if allowed is not None:
            where.append("allowed = ?")
            params.append(int(allowed))
        if since is not None:
            where.append("t >= ?")
            params.append(since)
        if until is not None:
            where.append("t <= ?")
            params.append(until)
        sql = "SELECT * FROM audit_log" + (" WHERE " + " AND ".join(where) if where else "")
        sql += " ORDER BY id DESC LIMIT ?"
        params.append(max(1, min(int(limit), MAX_ROWS)))
        rows = self.db.query(sql, tuple(params))
        return [AuditEntry(r["id"], r["t"], r["user_id"], r["action"], r["patient_id"], r["session_id"],
                           r["client"], bool(r["allowed"]), r["detail"]) for r in rows]
