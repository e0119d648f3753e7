"""Repository of a session's time series and events.

A sample row is the session's values at one game frame in the column order stored with the session
(:attr:`cuffguard.store.sessions.SessionRecord.columns`), packed as little-endian float64 — compact,
and one ``INSERT`` per row inside one transaction per batch (the runner writes a batch at most every
0.5 s, so a crash loses at most that; WAL keeps committed batches).
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence

import numpy as np

from cuffguard.store.db import Database

#: (seq, t_s, wall_t, values) of one sample.
SampleRow = tuple[int, float, float, np.ndarray]
#: (t_s, wall_t, kind, detail) of one event.
EventRow = tuple[float, float, str, dict]


class SampleRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def append(self, session_id: int, samples: Sequence[SampleRow], events: Sequence[EventRow] = ()) -> None:
        """Store a batch of samples and events atomically."""
        if not samples and not events:
            return
        with self.db.transaction() as conn:
            conn.executemany(
                'INSERT INTO session_samples (session_id, seq, t_s, wall_t, "values") VALUES (?, ?, ?, ?, ?)',
                [(session_id, int(seq), float(t), float(w), np.ascontiguousarray(v, dtype="<f8").tobytes())
                 for seq, t, w, v in samples])
            conn.executemany(
                "INSERT INTO session_events (session_id, t_s, wall_t, kind, detail_json) VALUES (?, ?, ?, ?, ?)",
                [(session_id, float(t), float(w), kind, json.dumps(detail)) for t, w, kind, detail in events])

    def count(self, session_id: int) -> int:
        return int(self.db.query("SELECT COUNT(*) AS n FROM session_samples WHERE session_id = ?",
                                 (session_id,))[0]["n"])

    def page(self, session_id: int, offset: int, limit: int) -> list[list[float | None]]:
        """Rows ``offset`` … ``offset + limit − 1`` (by sequence), NaN as None (JSON has no NaN)."""
        rows = self.db.query('SELECT "values" FROM session_samples WHERE session_id = ? ORDER BY seq '
                             "LIMIT ? OFFSET ?", (session_id, int(limit), int(offset)))
        out = []
        for r in rows:
            v = np.frombuffer(r["values"], dtype="<f8")
            out.append([None if not np.isfinite(x) else float(x) for x in v])
        return out

    def iter_rows(self, session_id: int, batch: int = 2000) -> Iterator[np.ndarray]:
        """Every row as a float array, in order, read in batches (for streaming exports)."""
        last = -1
        while True:
            rows = self.db.query('SELECT seq, "values" FROM session_samples WHERE session_id = ? AND seq > ? '
                                 "ORDER BY seq LIMIT ?", (session_id, last, batch))
            if not rows:
                return
            for r in rows:
                yield np.frombuffer(r["values"], dtype="<f8")
            last = int(rows[-1]["seq"])

    def last_wall_t(self, session_id: int) -> float | None:
        rows = self.db.query("SELECT MAX(wall_t) AS w FROM session_samples WHERE session_id = ?", (session_id,))
        return rows[0]["w"]

    def events(self, session_id: int) -> list[dict]:
        rows = self.db.query("SELECT t_s, kind, detail_json FROM session_events WHERE session_id = ? ORDER BY id",
                             (session_id,))
        return [{"t_s": r["t_s"], "kind": r["kind"], "detail": json.loads(r["detail_json"])} for r in rows]
