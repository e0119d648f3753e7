"""Server-side sign-in sessions.

The cookie carries a random 256-bit id; the table keeps only its SHA-256, so a copy of the database
cannot be turned into a working cookie. A session ends after ``idle_s`` without a request or
``absolute_s`` after sign-in, whichever comes first, and at logout.
"""

from __future__ import annotations

import hashlib
import secrets
import time
from dataclasses import dataclass

from cuffguard.store.db import Database
from cuffguard.store.users import User, _row_user


@dataclass(frozen=True)
class AuthSession:
    id_hash: str
    user_id: int
    created_at: float
    last_seen: float
    expires_at: float
    csrf_token: str


def hash_session_id(session_id: str) -> str:
    return hashlib.sha256(session_id.encode()).hexdigest()


class AuthSessionRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def create(self, user_id: int, absolute_s: float, client: str | None = None,
               now: float | None = None) -> tuple[str, AuthSession]:
        """A new session: (the cookie value, to be given to the client once; the stored record)."""
        now = time.time() if now is None else now
        session_id = secrets.token_urlsafe(32)
        record = AuthSession(hash_session_id(session_id), user_id, now, now, now + absolute_s,
                             secrets.token_urlsafe(32))
        with self.db.transaction() as conn:
            conn.execute("DELETE FROM auth_sessions WHERE expires_at < ?", (now,))  # housekeeping
            conn.execute(
                "INSERT INTO auth_sessions (id_hash, user_id, created_at, last_seen, expires_at, csrf_token, client) "
                "VALUES (?, ?, ?, ?, ?, ?, ?)",
                (record.id_hash, user_id, now, now, record.expires_at, record.csrf_token, client))
        return session_id, record

    def resolve(self, session_id: str, idle_s: float, now: float | None = None) -> tuple[AuthSession, User] | None:
        """The live session and its (enabled) user, refreshing its idle clock; None (and the record
        deleted) when it is unknown, idle too long, past its lifetime or its user is disabled."""
        now = time.time() if now is None else now
        id_hash = hash_session_id(session_id)
        with self.db.transaction() as conn:
            row = conn.execute(
                "SELECT s.id_hash, s.user_id, s.created_at, s.last_seen, s.expires_at, s.csrf_token, "
                "u.id, u.email, u.display_name, u.role, u.disabled, u.created_at AS u_created "
                "FROM auth_sessions s JOIN users u ON u.id = s.user_id WHERE s.id_hash = ?", (id_hash,)).fetchone()
            if row is None:
                return None
            if row["disabled"] or now > row["expires_at"] or now - row["last_seen"] > idle_s:
                conn.execute("DELETE FROM auth_sessions WHERE id_hash = ?", (id_hash,))
                return None
            conn.execute("UPDATE auth_sessions SET last_seen = ? WHERE id_hash = ?", (now, id_hash))
        session = AuthSession(row["id_hash"], row["user_id"], row["created_at"], now, row["expires_at"],
                              row["csrf_token"])
        user = _row_user({**dict(row), "created_at": row["u_created"]})  # type: ignore[arg-type]
        return session, user

    def delete(self, session_id: str) -> None:
        with self.db.transaction() as conn:
            conn.execute("DELETE FROM auth_sessions WHERE id_hash = ?", (hash_session_id(session_id),))

    def count_for(self, user_id: int) -> int:
        return int(self.db.query("SELECT COUNT(*) AS n FROM auth_sessions WHERE user_id = ?", (user_id,))[0]["n"])
