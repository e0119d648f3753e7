"""F/R calibration from stored camera sessions: their %MVC series and the patient's exertion ratings
→ :func:`cuffguard.fatigue.fit.fit_fr` (Jang et al. CHI 2017, "Model Fitting": pattern search on the
RMSE of φ(M_F) = 0.0875·M_F against the Borg CR10 ratings).

Per session: ``t_s`` and ``mvc_pct`` of its samples (rows whose camera frame was unusable are left
out, not filled in) and its ``rating`` events (session time ``t_s``, value 0–10) inside the series.
Each session must be this patient's, a camera session with torque-level columns, and hold at least
one rating; otherwise ValueError naming the session and the reason.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cuffguard.fatigue.fit import Session, fit_fr
from cuffguard.store.db import Database
from cuffguard.store.samples import SampleRepository
from cuffguard.store.sessions import SessionRepository

MAX_SESSIONS = 20


def session_for_fit(db: Database, patient_id: int, session_id: int) -> Session:
    rec = SessionRepository(db).get(session_id)
    if rec is None or rec.patient_id != patient_id:
        raise ValueError(f"session {session_id} is not a session of patient {patient_id}")
    if rec.mode != "camera" or "mvc_pct" not in rec.columns:
        raise ValueError(f"session {session_id} has no torque-level samples (not a camera session on a skeleton "
                         "device)")
    samples = SampleRepository(db)
    i_t, i_mvc = rec.columns.index("t_s"), rec.columns.index("mvc_pct")
    rows = np.array([(r[i_t], r[i_mvc]) for r in samples.iter_rows(session_id)], dtype=float).reshape(-1, 2)
    rows = rows[np.all(np.isfinite(rows), axis=1)]
    if rows.shape[0] < 2:
        raise ValueError(f"session {session_id} has fewer than two usable camera samples")
    rows = rows[np.r_[True, np.diff(rows[:, 0]) > 0]]  # strictly increasing session time
    ratings = [(e["t_s"], e["detail"].get("value")) for e in samples.events(session_id) if e["kind"] == "rating"]
    ratings = [(t, v) for t, v in ratings if isinstance(v, int | float) and rows[0, 0] <= t <= rows[-1, 0]]
    if not ratings:
        raise ValueError(f"session {session_id} has no exertion ratings during its camera samples")
    rt, rv = np.array(ratings, dtype=float).T
    return Session.of(rows[:, 0], rows[:, 1], rt, rv)


def fit_from_sessions(db: Database, patient_id: int, session_ids: Sequence[int]) -> dict:
    """The ``fr_fit`` calibration values: F, R [1/s], RMSE [Borg units], sessions and ratings used."""
    ids = list(dict.fromkeys(int(s) for s in session_ids))
    if not 1 <= len(ids) <= MAX_SESSIONS:
        raise ValueError(f"name between 1 and {MAX_SESSIONS} sessions, got {len(ids)}")
    sessions = [session_for_fit(db, patient_id, sid) for sid in ids]
    res = fit_fr(sessions)
    return {"F": res.F, "R": res.R, "rmse": res.rmse, "sessions": ids,
            "n_ratings": int(sum(s.rating.size for s in sessions)), "evaluations": res.evaluations,
            "method": "pattern search (Jang 2017)"}
