"""Per-patient calibrations for camera sessions (Jang et al. CHI 2017):

* ``POST /api/v1/patients/{id}/strength-tests`` ``{device_id, held_weight_kg?, apply?}`` → 201, a running
  strength test on a skeleton device (T_max from an isometric hold to failure, Eq. 1);
  ``GET …/strength-tests/{test_id}`` (poll: phase, live torque and deviation from horizontal, result or
  refusal); ``POST …/strength-tests/{test_id}/stop`` (the clinician calls failure now, or aborts a test
  that never started — then refused with the reason);
* ``POST /api/v1/patients/{id}/calibrations/dynamometer`` ``{fmax_n, apply?}`` → 201, T_max,D;
* ``POST /api/v1/patients/{id}/calibrations/fr-fit`` ``{session_ids}`` → 201, F and R fitted to the
  ratings of those camera sessions, with the fit's RMSE.

``apply`` (default true) also sets the patient's ``tmax_nm``. Every call is audited through
:func:`cuffguard.api.security.require_patient` (404 for a patient the user may not open).
"""

from __future__ import annotations

import threading
from typing import Annotated

from fastapi import APIRouter, HTTPException, Request, status
from pydantic import BaseModel, ConfigDict, Field

from cuffguard.api.deps import DbDep
from cuffguard.api.security import CurrentUserDep, client_address, require_patient
from cuffguard.session.camera_stage import resolve_calibration
from cuffguard.session.fr_fit import fit_from_sessions
from cuffguard.session.strength_runner import StrengthTests
from cuffguard.session.strength_test import TMAX_RANGE_NM
from cuffguard.store.calibrations import CalibrationRepository
from cuffguard.store.db import Database
from cuffguard.store.patients import Patient, PatientRepository

router = APIRouter(tags=["calibrations"])
_registry_lock = threading.Lock()
TEST_NOT_FOUND = "strength test not found"


class StrengthTestIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    device_id: str = Field(min_length=1, max_length=128)
    held_weight_kg: float | None = Field(None, ge=0.0, le=10.0, allow_inf_nan=False,
                                         description="weight in the hand [kg] (default 2.27 male / 1.36 female)")
    apply: bool = True


class DynamometerIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    fmax_n: float = Field(ge=0.0, le=1000.0, allow_inf_nan=False, description="best of three maximal pushes [N]")
    apply: bool = True


class FrFitIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    # ids are sqlite INTEGERs (64-bit): a larger number is no id, and is refused before any query.
    session_ids: list[Annotated[int, Field(ge=1, le=2**63 - 1)]] = Field(min_length=1, max_length=20)


def check_camera_session(db: Database, patient: Patient, calibration_id: int | None, device_kind: str) -> None:
    """422 for a camera session that cannot run: no T_max (unless the device streams angles, which
    have no torque level), or a ``calibration_id`` that is not this patient's F/R fit."""
    try:
        if device_kind != "angles" or calibration_id is not None:
            resolve_calibration(db, patient, calibration_id)
    except ValueError as exc:
        if device_kind == "angles" and "T_max" in str(exc):
            return
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_ENTITY, str(exc)) from None


def _tests(request: Request) -> StrengthTests:
    with _registry_lock:
        reg = getattr(request.app.state, "strength_tests", None)
        if reg is None:
            reg = request.app.state.strength_tests = StrengthTests()
        return reg


def _apply_tmax(db: Database, patient_id: int, tmax_nm: float) -> None:
    PatientRepository(db).update(patient_id, {"tmax_nm": round(tmax_nm, 3)})


@router.post("/patients/{patient_id}/strength-tests", status_code=status.HTTP_201_CREATED)
def start_strength_test(patient_id: int, body: StrengthTestIn, request: Request, user: CurrentUserDep,
                        db: DbDep) -> dict:
    from cuffguard.fatigue.strength import HOLD_WEIGHT_KG

    patient = require_patient(db, user, patient_id, "calibration.strength_test", client_address(request))
    hub = request.app.state.hub
    state = hub.latest(body.device_id)
    if state is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"device {body.device_id!r} not found")
    if state.kind not in ("skeleton", "unknown"):
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_ENTITY,
                            f"device {body.device_id!r} is a {state.kind} device; the strength test needs a camera "
                            "(skeleton) device")
    if not state.online:
        raise HTTPException(status.HTTP_409_CONFLICT, f"device {body.device_id!r} is not online")
    held = HOLD_WEIGHT_KG[patient.sex] if body.held_weight_kg is None else body.held_weight_kg
    try:
        runner = _tests(request).start(patient, body.device_id, held, body.apply, hub, db)
    except ValueError as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    return runner.to_api()


def _test(request: Request, patient_id: int, test_id: int):
    runner = _tests(request).get(test_id)
    if runner is None or runner.patient_id != patient_id:
        raise HTTPException(status.HTTP_404_NOT_FOUND, TEST_NOT_FOUND)
    return runner


@router.get("/patients/{patient_id}/strength-tests/{test_id}")
def get_strength_test(patient_id: int, test_id: int, request: Request, user: CurrentUserDep, db: DbDep) -> dict:
    require_patient(db, user, patient_id, "calibration.strength_test.read", client_address(request))
    return _test(request, patient_id, test_id).to_api()


@router.post("/patients/{patient_id}/strength-tests/{test_id}/stop")
def stop_strength_test(patient_id: int, test_id: int, request: Request, user: CurrentUserDep, db: DbDep) -> dict:
    require_patient(db, user, patient_id, "calibration.strength_test.stop", client_address(request))
    runner = _test(request, patient_id, test_id)
    runner.stop()
    return runner.to_api()


@router.post("/patients/{patient_id}/calibrations/dynamometer", status_code=status.HTTP_201_CREATED)
def dynamometer(patient_id: int, body: DynamometerIn, request: Request, user: CurrentUserDep, db: DbDep) -> dict:
    """T_max,D = (m_UA + m_LA + m_H)·G·C + F_max·(L_UA + L_LA) with the patient's De Leva arm."""
    from cuffguard.biomech.segments import arm_params
    from cuffguard.fatigue.strength import tmax_direct

    patient = require_patient(db, user, patient_id, "calibration.dynamometer", client_address(request))
    arm = arm_params(patient.sex, patient.mass_kg, patient.upper_arm_m, patient.forearm_m, patient.hand_m)
    tmax = tmax_direct(body.fmax_n, arm)
    if not TMAX_RANGE_NM[0] <= tmax <= TMAX_RANGE_NM[1]:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_ENTITY,
                            f"T_max,D = {tmax:.0f} N·m is outside {TMAX_RANGE_NM[0]:g}–{TMAX_RANGE_NM[1]:g} N·m")
    values = {"method": "dynamometer", "fmax_n": body.fmax_n, "tmax_nm": tmax}
    cal_id = CalibrationRepository(db).add(patient.id, "tmax", values)
    if body.apply:
        _apply_tmax(db, patient.id, tmax)
    return {"id": cal_id, "patient_id": patient.id, "kind": "tmax", "values": values, "applied": body.apply}


@router.post("/patients/{patient_id}/calibrations/fr-fit", status_code=status.HTTP_201_CREATED)
def fr_fit(patient_id: int, body: FrFitIn, request: Request, user: CurrentUserDep, db: DbDep) -> dict:
    """Fit F and R to the exertion ratings of the named camera sessions; the newest fit is used by the
    patient's next camera sessions unless a session names another (``calibration_id``)."""
    patient = require_patient(db, user, patient_id, "calibration.fr_fit", client_address(request))
    try:
        values = fit_from_sessions(db, patient.id, body.session_ids)
    except ValueError as exc:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_ENTITY, str(exc)) from None
    evidence = body.session_ids[-1]
    cal_id = CalibrationRepository(db).add(patient.id, "fr_fit", values, evidence_session_id=evidence)
    return {"id": cal_id, "patient_id": patient.id, "kind": "fr_fit", "values": values,
            "evidence_session_id": evidence}
