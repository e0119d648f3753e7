// REST shapes of /api/v1. Every body the server describes with a Pydantic model is generated from its
// OpenAPI document (shared/openapi.json → ./rest.gen.ts, `npm run gen`) and re-exported here under the names
// the app uses; only what the document does not describe (routes that answer a plain dict) is written by hand
// below, each saying so. The WebSocket messages are generated from shared/schemas into ../contracts.ts.
import type * as gen from "./rest.gen";

/** An error answer (API: ErrorOut). Partial: a non-ok answer may come from a proxy rather than the API. */
export type ApiErrorBody = Partial<gen.ErrorOut>;
/** One request-validation error of a 422 answer (API: ValidationIssue). */
export type ValidationIssue = gen.ValidationIssue;

/** The signed-in account (API: UserOut). */
export type User = gen.UserOut;
/** Answer of POST /auth/login and GET /auth/me (API: SessionOut — a sign-in session, not a therapy session). */
export type LoginAnswer = gen.SessionOut;
/** An account as an admin sees it (API: UserAdminOut). */
export type UserAdmin = gen.UserAdminOut;

/** API: PatientOut. */
export type Patient = gen.PatientOut;
/** Body of POST /patients (API: PatientIn). */
export type NewPatient = gen.PatientIn;
/** Body of PATCH /patients/{id} (API: PatientPatch). */
export type PatientPatch = gen.PatientPatch;
/** A clinician with access to a patient (API: ClinicianOut). */
export type PatientClinician = gen.ClinicianOut;

/** API: CalibrationOut. Its `values` are a free-form object in the API: numbers and labels; a strength test
 *  also keeps its evidence series (`evidence_*` arrays), an F/R fit its `sessions`. */
export type Calibration = gen.CalibrationOut;

/** A device as GET /devices lists it (API: Device). */
export type DeviceSummary = gen.Device;

// Sessions (server/cuffguard/api/routes/sessions.py). The request body is in the OpenAPI document; the answers
// are plain dicts there (no response model), so their shapes below are hand-written.

/** Body of POST /sessions (API: SessionIn; omitted fields take the server's defaults). */
export type NewSession = gen.SessionIn;
export type SessionMode = gen.SessionIn["mode"];

/** Hand-written: not in the OpenAPI document (the session answers have no response model). */
export type SessionState = "created" | "running" | "paused" | "completed" | "stopped" | "safety_stop" | "interrupted";

/** Hand-written: not in the OpenAPI document (part of the session answer, a plain dict). */
export interface SessionResult {
  overshoot: Record<string, number>;
  thesis_overshoot: number;
  final_fatigue: Record<string, number>;
  duration_s: number;
  score: number;
  end_reason: string;
}

/** Hand-written: not in the OpenAPI document (GET/POST /sessions… answer a plain dict). The request fields
 *  reuse SessionIn's types so that the two cannot drift apart. */
export interface Session {
  id: number;
  patient_id: number;
  device_id: string | null;
  mode: SessionMode;
  targets: Record<string, number>;
  version: NonNullable<gen.SessionIn["version"]>;
  balancer: NonNullable<gen.SessionIn["balancer"]>;
  margin: number;
  max_duration_s: number;
  state: SessionState;
  created_at: string | number;
  started_at: string | number | null;
  ended_at: string | number | null;
  solver_failures: number;
  result: SessionResult | null;
  /** Robot sessions: the browser may send pose intents from the pointer (set by the server). */
  browser_intent?: boolean;
}

/** Hand-written: not in the OpenAPI document (GET /sessions/{id}/events answers a list of dicts). */
export interface SessionEvent {
  t_s: number;
  kind: string;
  detail: unknown;
}

/** Hand-written: not in the OpenAPI document (GET /sessions/{id}/samples has no response model: JSON or CSV). */
export interface SamplesPage {
  columns: string[];
  rows: (number | string | null)[][];
  next_offset: number | null;
}

/** Hand-written: not in the OpenAPI document (POST /sessions/{id}/join answers a plain dict). */
export interface JoinAnswer {
  token: string;
  url: string;
}

export const ENDED: ReadonlySet<SessionState> = new Set(["completed", "stopped", "safety_stop", "interrupted"]);

// Camera calibration (server/cuffguard/api/routes/calibrations.py; docs/camera-sessions.md). The request bodies
// are in the OpenAPI document; the answers are plain dicts there, so their shapes below are hand-written.

/** Body of POST /patients/{id}/strength-tests (API: StrengthTestIn). */
export type NewStrengthTest = gen.StrengthTestIn;
/** Body of POST /patients/{id}/calibrations/dynamometer (API: DynamometerIn). */
export type DynamometerBody = gen.DynamometerIn;
/** Body of POST /patients/{id}/calibrations/fr-fit (API: FrFitIn). */
export type FrFitBody = gen.FrFitIn;

/** Hand-written: not in the OpenAPI document. Phase of a strength test: `waiting` for a horizontal arm,
 *  `holding`, then `done` or `refused`. */
export type StrengthPhase = "waiting" | "holding" | "done" | "refused";

/** Hand-written: not in the OpenAPI document. The newest camera frame of a strength test (only `t_s` and
 *  `tracking` when the arm was not tracked). */
export interface StrengthLive {
  t_s?: number;
  tracking?: boolean;
  /** Elevation of shoulder → hand minus 90° [deg]: negative = below horizontal. */
  deviation_deg?: number;
  torque_nm?: number;
  /** Time since the hold began [s] (0 while waiting). */
  hold_s?: number;
}

/** Hand-written: not in the OpenAPI document (part of the strength-test answer, a plain dict). */
export interface StrengthResult {
  method: "hold";
  tmax_nm: number;
  tavg_nm: number;
  endurance_s: number;
  mvc_pct: number;
  held_kg: number;
  /** How the hold ended: "the arm dropped" or "stopped by the clinician". */
  end: string;
  mean_deviation_deg: number;
  frames: number;
  skipped_frames: number;
}

/** Hand-written: not in the OpenAPI document (the strength-test routes answer a plain dict). */
export interface StrengthTest {
  id: number;
  patient_id: number;
  device_id: string;
  held_weight_kg: number;
  apply: boolean;
  state: StrengthPhase;
  /** Why the test was refused (hold too short, arm not horizontal, tracking lost, …). */
  reason: string | null;
  live: StrengthLive;
  frames: number;
  skipped_frames: number;
  result: StrengthResult | null;
  calibration_id: number | null;
  created_at: number;
}

/** Hand-written: not in the OpenAPI document (POST …/calibrations/dynamometer answers a plain dict). */
export interface DynamometerAnswer {
  id: number;
  patient_id: number;
  kind: "tmax";
  values: { method: "dynamometer"; fmax_n: number; tmax_nm: number };
  applied: boolean;
}

/** Hand-written: not in the OpenAPI document (POST …/calibrations/fr-fit answers a plain dict). */
export interface FrFitAnswer {
  id: number;
  patient_id: number;
  kind: "fr_fit";
  values: { F: number; R: number; rmse: number; sessions: number[]; n_ratings: number; evaluations: number;
            method: string };
  evidence_session_id: number;
}

/** Default hand weight of the strength test by sex [kg] (Jang et al. 2017; the server's default too). */
export const HOLD_WEIGHT_KG: Readonly<Record<Patient["sex"], number>> = { male: 2.27, female: 1.36 };
