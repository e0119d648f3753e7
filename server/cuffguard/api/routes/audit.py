"""``GET /api/v1/audit`` (admins): the audit trail, newest first, filtered by user, patient and time."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request
from pydantic import BaseModel

from cuffguard.api.deps import DbDep
from cuffguard.api.security import AdminDep, client_address
from cuffguard.store.audit import MAX_ROWS, AuditRepository

router = APIRouter(tags=["audit"])


class AuditOut(BaseModel):
    id: int
    t: float
    user_id: int | None
    action: str
    patient_id: int | None
    session_id: int | None
    client: str | None
    allowed: bool
    detail: str | None


@router.get("/audit", response_model=list[AuditOut])
def read_audit(admin: AdminDep, db: DbDep, request: Request,
               user_id: int | None = None, patient_id: int | None = None,
               since: Annotated[float | None, Query(description="unix time [s], inclusive")] = None,
               until: Annotated[float | None, Query(description="unix time [s], inclusive")] = None,
               action: str | None = None, allowed: bool | None = None,
               limit: Annotated[int, Query(ge=1, le=MAX_ROWS)] = 1000) -> list:
    repo = AuditRepository(db)
    rows = repo.query(user_id=user_id, patient_id=patient_id, since=since, until=until, action=action,
                      allowed=allowed, limit=limit)
    repo.record(admin.id, "audit.read", client=client_address(request), detail=f"{len(rows)} rows")
    return rows
