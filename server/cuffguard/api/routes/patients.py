"""Patients: ``GET/POST /api/v1/patients``, ``GET/PATCH /api/v1/patients/{patient_id}``,
``POST …/archive``, ``GET …/calibrations``, ``GET/POST …/clinicians`` (sharing).

A clinician sees only the patients shared with them; any other id answers 404, exactly like an id
that does not exist. Admins manage users and may share a patient, but read patient data only when
it is shared with them. Every read and write, allowed or denied, is audited.
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Request, status
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from cuffguard.api.deps import DbDep
from cuffguard.api.security import PATIENT_NOT_FOUND, CurrentUserDep, client_address, require_patient
from cuffguard.store.audit import AuditRepository
from cuffguard.store.calibrations import CalibrationRepository
from cuffguard.store.patients import DuplicateCodeError, PatientRepository
from cuffguard.store.users import User, UserRepository

router = APIRouter(tags=["patients"])

# Physiological ranges (adults and adolescents, generous): anything outside is a typo or a unit mix-up.
MASS_KG = (20.0, 250.0)
SEGMENT_M = (0.05, 0.6)
TMAX_NM = (1.0, 300.0)

Code = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$",
                            description="pseudonymous patient code, unique in this clinic (no names)")]
Name = Annotated[str, Field(max_length=200)]
MassKg = Annotated[float, Field(ge=MASS_KG[0], le=MASS_KG[1], allow_inf_nan=False, description="body mass [kg]")]
SegmentM = Annotated[float, Field(ge=SEGMENT_M[0], le=SEGMENT_M[1], allow_inf_nan=False,
                                  description="segment length [m]")]
TmaxNm = Annotated[float, Field(ge=TMAX_NM[0], le=TMAX_NM[1], allow_inf_nan=False,
                                description="maximum shoulder torque [N·m]")]
Notes = Annotated[str, Field(max_length=5000)]
_STRICT = ConfigDict(extra="forbid", strict=True)


class PatientIn(BaseModel):
    model_config = _STRICT
    code: Code
    display_name: Name | None = None
    side: Literal["left", "right"]
    sex: Literal["male", "female"]
    mass_kg: MassKg
    upper_arm_m: SegmentM
    forearm_m: SegmentM
    hand_m: SegmentM
    tmax_nm: TmaxNm | None = None
    notes: Notes = ""


class PatientPatch(BaseModel):
    """Only the fields sent are changed; ``display_name`` and ``tmax_nm`` may be set to null."""

    model_config = _STRICT
    code: Code | None = None
    display_name: Name | None = None
    side: Literal["left", "right"] | None = None
    sex: Literal["male", "female"] | None = None
    mass_kg: MassKg | None = None
    upper_arm_m: SegmentM | None = None
    forearm_m: SegmentM | None = None
    hand_m: SegmentM | None = None
    tmax_nm: TmaxNm | None = None
    notes: Notes | None = None

    @field_validator("code", "side", "sex", "mass_kg", "upper_arm_m", "forearm_m", "hand_m", "notes", mode="before")
    @classmethod
    def _not_null(cls, value: object) -> object:
        if value is None:
            raise ValueError("may not be null")
        return value

    @model_validator(mode="after")
    def _something(self) -> PatientPatch:
        if not self.model_fields_set:
            raise ValueError("nothing to change: send at least one field")
        return self

    def changes(self) -> dict:
        return {name: getattr(self, name) for name in self.model_fields_set}


class PatientOut(BaseModel):
    id: int
    code: str
    display_name: str | None
    side: Literal["left", "right"]
    sex: Literal["male", "female"]
    mass_kg: float
    upper_arm_m: float
    forearm_m: float
    hand_m: float
    tmax_nm: float | None
    notes: str
    created_at: float
    archived: bool


class ShareIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    user_id: int | None = None
    email: str | None = Field(default=None, max_length=254)

    @model_validator(mode="after")
    def _one(self) -> ShareIn:
        if (self.user_id is None) == (self.email is None):
            raise ValueError("send exactly one of user_id or email")
        return self


class ClinicianOut(BaseModel):
    user_id: int
    email: str
    display_name: str
    role: Literal["owner", "shared"]  # this clinician's access to the patient
    added_at: float


class CalibrationOut(BaseModel):
    id: int
    patient_id: int
    kind: Literal["tmax", "fr_fit"]
    values: dict
    evidence_session_id: int | None
    created_at: float


def _audit(db, request: Request, user: User, action: str, **kw) -> None:
    AuditRepository(db).record(user.id, action, client=client_address(request), **kw)


def _conflict(exc: DuplicateCodeError) -> HTTPException:
    return HTTPException(status.HTTP_409_CONFLICT, str(exc))


@router.get("/patients", response_model=list[PatientOut])
def list_patients(user: CurrentUserDep, db: DbDep, request: Request, include_archived: bool = False) -> list:
    patients = PatientRepository(db).list_for(user.id, include_archived=include_archived)
    _audit(db, request, user, "patient.list", detail=f"{len(patients)} patients")
    return patients


@router.post("/patients", response_model=PatientOut, status_code=status.HTTP_201_CREATED)
def create_patient(body: PatientIn, user: CurrentUserDep, db: DbDep, request: Request):
    if user.is_admin:
        _audit(db, request, user, "patient.create", allowed=False, detail="admins do not create patients")
        raise HTTPException(status.HTTP_403_FORBIDDEN, "patients are created by clinicians")
    try:
        patient = PatientRepository(db).create(user.id, body.model_dump())
    except DuplicateCodeError as exc:
        _audit(db, request, user, "patient.create", allowed=False, detail="duplicate code")
        raise _conflict(exc) from None
    _audit(db, request, user, "patient.create", patient_id=patient.id)
    return patient


@router.get("/patients/{patient_id}", response_model=PatientOut)
def get_patient(patient_id: int, user: CurrentUserDep, db: DbDep, request: Request):
    return require_patient(db, user, patient_id, "patient.read", client_address(request))


@router.patch("/patients/{patient_id}", response_model=PatientOut)
def update_patient(patient_id: int, body: PatientPatch, user: CurrentUserDep, db: DbDep, request: Request):
    changes = body.changes()
    require_patient(db, user, patient_id, "patient.update", client_address(request))
    try:
        return PatientRepository(db).update(patient_id, changes)
    except DuplicateCodeError as exc:
        raise _conflict(exc) from None


@router.post("/patients/{patient_id}/archive", response_model=PatientOut)
def archive_patient(patient_id: int, user: CurrentUserDep, db: DbDep, request: Request):
    require_patient(db, user, patient_id, "patient.archive", client_address(request))
    return PatientRepository(db).set_archived(patient_id, True)


@router.get("/patients/{patient_id}/calibrations", response_model=list[CalibrationOut])
def list_calibrations(patient_id: int, user: CurrentUserDep, db: DbDep, request: Request) -> list:
    require_patient(db, user, patient_id, "calibration.list", client_address(request))
    return CalibrationRepository(db).list(patient_id)


@router.get("/patients/{patient_id}/clinicians", response_model=list[ClinicianOut])
def list_clinicians(patient_id: int, user: CurrentUserDep, db: DbDep, request: Request) -> list:
    require_patient(db, user, patient_id, "patient.clinicians", client_address(request))
    return PatientRepository(db).clinicians(patient_id)


@router.post("/patients/{patient_id}/clinicians", response_model=list[ClinicianOut])
def share_patient(patient_id: int, body: ShareIn, user: CurrentUserDep, db: DbDep, request: Request) -> list:
    """Give another account access: by the owning clinician or an admin (who need not see the patient)."""
    patients, client = PatientRepository(db), client_address(request)
    if user.is_admin:
        exists = patients.get(patient_id) is not None
        _audit(db, request, user, "patient.share", patient_id=patient_id, allowed=exists,
               detail=None if exists else "no such patient")
        if not exists:
            raise HTTPException(status.HTTP_404_NOT_FOUND, PATIENT_NOT_FOUND)
    else:
        require_patient(db, user, patient_id, "patient.share", client)
        if patients.access_role(patient_id, user.id) != "owner":
            _audit(db, request, user, "patient.share", patient_id=patient_id, allowed=False, detail="not the owner")
            raise HTTPException(status.HTTP_403_FORBIDDEN, "only the owning clinician or an admin can share a patient")
    users = UserRepository(db)
    target = users.get(body.user_id) if body.user_id is not None else users.by_email(body.email or "")
    if target is None or target.disabled:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "user not found (or disabled)")
    added = patients.share(patient_id, target.id)
    _audit(db, request, user, "patient.shared_with", patient_id=patient_id,
           detail=f"user {target.id}" + ("" if added else " (already had access)"))
    return patients.clinicians(patient_id)
