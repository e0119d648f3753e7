// REST shapes of /api/v1 (coord contract: accounts and sessions APIs). The WebSocket messages are
// generated from shared/schemas into ../contracts.ts; REST bodies have no schema file, so they are
// written here once, next to the client that uses them.

export interface ApiErrorBody {
  detail?: string | { loc?: (string | number)[]; msg?: string; type?: string }[];
}

export interface User {
  id: number;
  email: string;
  display_name: string;
  role: "clinician" | "admin";
}

export interface LoginAnswer {
  user: User;
  csrf_token: string;
}

export interface Patient {
  id: number;
  code: string;
  display_name: string;
  side: "left" | "right";
  sex: "female" | "male";
  mass_kg: number;
  upper_arm_m: number;
  forearm_m: number;
  hand_m: number;
  tmax_nm: number | null;
  notes: string;
  created_at: string | number;
  archived: boolean;
}

export type NewPatient = Omit<Patient, "id" | "created_at" | "archived" | "tmax_nm"> & { tmax_nm?: number | null };

export interface Calibration {
  id: number;
  patient_id: number;
  kind: "tmax" | "fr_fit";
  /** Numbers and labels; a strength test also keeps its evidence series (`evidence_*` arrays), an F/R fit its
   *  `sessions`. */
  values: Record<string, number | string | null | boolean | (number | string)[]>;
  evidence_session_id: number | null;
  created_at: string | number;
}

export type SessionState = "created" | "running" | "paused" | "completed" | "stopped" | "safety_stop" | "interrupted";
export type SessionMode = "robot" | "camera" | "laptop";

export interface SessionResult {
  overshoot: Record<string, number>;
  thesis_overshoot: number;
  final_fatigue: Record<string, number>;
  duration_s: number;
  score: number;
  end_reason: string;
}

export interface Session {
  id: number;
  patient_id: number;
  device_id: string | null;
  mode: SessionMode;
  targets: Record<string, number>;
  version: "controller" | "baseline";
  balancer: "thesis" | "predictive";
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

export interface NewSession {
  patient_id: number;
  device_id: string | null;
  mode: SessionMode;
  targets: Record<string, number>;
  version: "controller" | "baseline";
  balancer: "thesis" | "predictive";
  margin: number;
  max_duration_s: number;
  /** Seconds between the patient's 0–10 exertion prompts. */
  rating_period_s?: number;
}

export interface SessionEvent {
  t_s: number;
  kind: string;
  detail: unknown;
}

export interface SamplesPage {
  columns: string[];
  rows: (number | string | null)[][];
  next_offset: number | null;
}

export interface JoinAnswer {
  token: string;
  url: string;
}

export interface DeviceSummary {
  id: string;
  kind: string;
  online: boolean;
  last_seen: number | null;
  rate_hz: number;
}

export const ENDED: ReadonlySet<SessionState> = new Set(["completed", "stopped", "safety_stop", "interrupted"]);

// Camera calibration (server/cuffguard/api/routes/calibrations.py; docs/camera-sessions.md).

/** Phase of a strength test: `waiting` for a horizontal arm, `holding`, then `done` or `refused`. */
export type StrengthPhase = "waiting" | "holding" | "done" | "refused";

/** The newest camera frame of a strength test (only `t_s` and `tracking` when the arm was not tracked). */
export interface StrengthLive {
  t_s?: number;
  tracking?: boolean;
  /** Elevation of shoulder → hand minus 90° [deg]: negative = below horizontal. */
  deviation_deg?: number;
  torque_nm?: number;
  /** Time since the hold began [s] (0 while waiting). */
  hold_s?: number;
}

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

export interface NewStrengthTest {
  device_id: string;
  held_weight_kg?: number;
  apply?: boolean;
}

export interface DynamometerAnswer {
  id: number;
  patient_id: number;
  kind: "tmax";
  values: { method: "dynamometer"; fmax_n: number; tmax_nm: number };
  applied: boolean;
}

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
