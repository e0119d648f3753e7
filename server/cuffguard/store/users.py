"""Users (clinicians and admins) and their password hashes.

Passwords are hashed with argon2id (``argon2-cffi``, its default RFC 9106 "low memory" profile:
time cost 3, 64 MiB, parallelism 4, 16-byte salt, 32-byte tag). The check is argon2's own
constant-time comparison; :meth:`UserRepository.authenticate` verifies a dummy hash for an unknown
email so that a missing account takes as long as a wrong password.
"""

from __future__ import annotations

import re
import sqlite3
import time
from dataclasses import dataclass
from typing import Literal

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError, VerifyMismatchError

from cuffguard.store.db import Database

Role = Literal["clinician", "admin"]
ROLES: tuple[str, ...] = ("clinician", "admin")
MIN_PASSWORD_LENGTH = 12
MAX_PASSWORD_LENGTH = 1024
_EMAIL = re.compile(r"^[^@\s]{1,64}@[^@\s]+\.[^@\s]+$")

_hasher = PasswordHasher()  # argon2id, library defaults (see the module docstring)
_DUMMY_HASH = _hasher.hash("not-a-password-of-anyone")


@dataclass(frozen=True)
class User:
    id: int
    email: str
    display_name: str
    role: str  # 'clinician' | 'admin'
    disabled: bool
    created_at: float

    @property
    def is_admin(self) -> bool:
        return self.role == "admin"

    def public(self) -> dict:
        """The fields a client may see (never the hash)."""
        return {"id": self.id, "email": self.email, "display_name": self.display_name, "role": self.role}


class DuplicateEmailError(ValueError):
    pass


def normalise_email(email: str) -> str:
    email = email.strip().lower()
    if len(email) > 254 or not _EMAIL.match(email):
        raise ValueError(f"not an email address: {email!r}")
    return email


def check_password_policy(password: str) -> None:
    """Raise ValueError with a message a person can act on when the password is not acceptable."""
    if len(password) < MIN_PASSWORD_LENGTH:
        raise ValueError(f"password must be at least {MIN_PASSWORD_LENGTH} characters long "
                         f"(got {len(password)}); a few unrelated words make a good one")
    if len(password) > MAX_PASSWORD_LENGTH:
        raise ValueError(f"password must be at most {MAX_PASSWORD_LENGTH} characters long")


def hash_password(password: str) -> str:
    check_password_policy(password)
    return _hasher.hash(password)


def _row_user(row: sqlite3.Row) -> User:
    return User(id=row["id"], email=row["email"], display_name=row["display_name"], role=row["role"],
                disabled=bool(row["disabled"]), created_at=row["created_at"])


class UserRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def create(self, email: str, password: str, role: str = "clinician", display_name: str = "") -> User:
        email = normalise_email(email)
        if role not in ROLES:
            raise ValueError(f"role must be one of {', '.join(ROLES)}, got {role!r}")
        display_name = display_name.strip()
        if len(display_name) > 200:
            raise ValueError("display name must be at most 200 characters")
        hashed = hash_password(password)
        try:
            with self.db.transaction() as conn:
                cur = conn.execute(
                    "INSERT INTO users (email, display_name, role, password_hash, disabled, created_at) "
                    "VALUES (?, ?, ?, ?, 0, ?)", (email, display_name, role, hashed, time.time()))
                user_id = cur.lastrowid
        except sqlite3.IntegrityError:
            raise DuplicateEmailError(f"a user with email {email} already exists") from None
        assert user_id is not None  # sqlite3 sets lastrowid after every successful INSERT
        user = self.get(user_id)
        assert user is not None
        return user

    def get(self, user_id: int) -> User | None:
        rows = self.db.query("SELECT * FROM users WHERE id = ?", (user_id,))
        return _row_user(rows[0]) if rows else None

    def by_email(self, email: str) -> User | None:
        rows = self.db.query("SELECT * FROM users WHERE email = ?", (email.strip().lower(),))
        return _row_user(rows[0]) if rows else None

    def list(self) -> list[User]:
        return [_row_user(r) for r in self.db.query("SELECT * FROM users ORDER BY id")]

    def count(self) -> int:
        return int(self.db.query("SELECT COUNT(*) AS n FROM users")[0]["n"])

    def authenticate(self, email: str, password: str) -> User | None:
        """The user when ``password`` is theirs and the account is enabled, else None.

        Always runs one argon2 verification (a dummy one for an unknown email), so the answer time
        does not tell whether the email exists."""
        rows = self.db.query("SELECT * FROM users WHERE email = ?", (email.strip().lower(),))
        stored = rows[0]["password_hash"] if rows else _DUMMY_HASH
        try:
            _hasher.verify(stored, password)
        except (VerifyMismatchError, VerificationError, InvalidHashError):
            return None
        if not rows:
            return None
        user = _row_user(rows[0])
        if user.disabled:
            return None
        if _hasher.check_needs_rehash(stored):  # parameters were raised since this hash was made
            self._store_hash(user.id, _hasher.hash(password))
        return user

    def set_password(self, user_id: int, password: str) -> None:
        """Change the password and end every session of the user."""
        self._store_hash(user_id, hash_password(password))
        with self.db.transaction() as conn:
            conn.execute("DELETE FROM auth_sessions WHERE user_id = ?", (user_id,))

    def set_disabled(self, user_id: int, disabled: bool = True) -> User:
        with self.db.transaction() as conn:
            cur = conn.execute("UPDATE users SET disabled = ? WHERE id = ?", (int(disabled), user_id))
            if cur.rowcount == 0:
                raise KeyError(user_id)
            if disabled:
                conn.execute("DELETE FROM auth_sessions WHERE user_id = ?", (user_id,))
        user = self.get(user_id)
        assert user is not None
        return user

    def _store_hash(self, user_id: int, hashed: str) -> None:
        with self.db.transaction() as conn:
            cur = conn.execute("UPDATE users SET password_hash = ? WHERE id = ?", (hashed, user_id))
            if cur.rowcount == 0:
                raise KeyError(user_id)
