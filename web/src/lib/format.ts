// Formatting at the UI edge: radians → degrees, seconds → mm:ss, group names → labels.
import { toDeg } from "./board";

export function deg(rad: number | null | undefined, digits = 0): string {
  if (rad === null || rad === undefined || !Number.isFinite(rad)) return "–";
  const text = toDeg(rad).toFixed(digits);
  return `${Number(text) === 0 ? (0).toFixed(digits) : text}°`;  // no "-0°"
}

export function clock(s: number | null | undefined): string {
  if (s === null || s === undefined || !Number.isFinite(s)) return "–";
  const t = Math.max(0, Math.floor(s));
  return `${String(Math.floor(t / 60)).padStart(2, "0")}:${String(t % 60).padStart(2, "0")}`;
}

export const num = (x: number | null | undefined, digits = 3): string =>
  x === null || x === undefined || !Number.isFinite(x) ? "–" : x.toFixed(digits);

export const label = (name: string): string => name.replaceAll("_", " ");

/** Distinct, colour-blind-friendly series colours (Okabe–Ito), AA on white as lines. */
export const SERIES = ["#6a3fb5", "#c45f00", "#0072b2", "#009e73", "#cc79a7", "#7a6a00"];

export function when(t: string | number | null | undefined): string {
  if (t === null || t === undefined) return "–";
  const d = typeof t === "number" ? new Date(t > 1e12 ? t : t * 1000) : new Date(t);
  return Number.isNaN(d.getTime()) ? String(t) : d.toLocaleString();
}

export const SERIES_NAMES = ["purple", "orange", "blue", "green", "pink", "olive"];

/** "purple infraspinatus · orange supraspinatus · dashed = targets" */
export function fatigueCaption(groups: string[]): string {
  return `${groups.map((g, i) => `${SERIES_NAMES[i % SERIES_NAMES.length]} ${label(g)}`).join(" · ")} · dashed = targets`;
}
