"""Admin user management: ``GET/POST /api/v1/users``, ``POST /api/v1/users/{user_id}/disable``."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, HTTPException, Request, status
from pydantic import BaseModel, ConfigDict, Field

from cuffguard.api.deps import DbDep
from cuffguard.api.security import AdminDep, client_address
from cuffguard.store.audit import AuditRepository
from cuffguard.store.users import MAX_PASSWORD_LENGTH, DuplicateEmailError, UserRepository

router = APIRouter(tags=["users"])


class UserIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    email: str = Field(min_length=3, max_length=254)
    role: Literal["clinician", "admin"] = "clinician"
    display_name: str = Field(default="", max_length=200)
    password: str = Field(min_length=1, max_length=MAX_PASSWORD_LENGTH)


class UserAdminOut(BaseModel):
    id: int
    email: str
    display_name: str
    role: Literal["clinician", "admin"]
    disabled: bool
    created_at: float


@router.get("/users", response_model=list[UserAdminOut])
def list_users(admin: AdminDep, db: DbDep) -> list:
    return UserRepository(db).list()


@router.post("/users", response_model=UserAdminOut, status_code=status.HTTP_201_CREATED)
def create_user(body: UserIn, admin: AdminDep, db: DbDep, request: Request):
    try:
        user = UserRepository(db).create(body.email, body.password, role=body.role, display_name=body.display_name)
    except DuplicateEmailError as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    except ValueError as exc:  # email format or password policy: name the field like a 422 from pydantic
        field = "password" if "password" in str(exc) else "email"
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT,
                            [{"loc": ["body", field], "msg": str(exc), "type": "value_error"}]) from None
    AuditRepository(db).record(admin.id, "user.create", client=client_address(request),
                               detail=f"user {user.id} {user.email} ({user.role})")
    return user


@router.post("/users/{user_id}/disable", response_model=UserAdminOut)
def disable_user(user_id: int, admin: AdminDep, db: DbDep, request: Request):
    if user_id == admin.id:
        raise HTTPException(status.HTTP_409_CONFLICT, "an admin cannot disable their own account")
    try:
        user = UserRepository(db).set_disabled(user_id, True)
    except KeyError:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "user not found") from None
    AuditRepository(db).record(admin.id, "user.disable", client=client_address(request), detail=f"user {user_id}")
    return user
