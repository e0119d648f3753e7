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
  values: Record<string, number | string | null>;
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
