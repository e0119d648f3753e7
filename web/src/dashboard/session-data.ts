// A stored session's samples (all pages of /samples JSON) and events, turned into plot columns.
import type uPlot from "uplot";
import { api } from "../lib/api";
import type { SessionEvent } from "../lib/rest";
import { samplePages } from "../lib/samples";
import type { Marker } from "./components/plot";
import { eventText } from "./live-model";

export interface SessionData {
  columns: string[];
  rows: (number | string | null)[][];
  events: SessionEvent[];
  col: (name: string) => number[];
  has: (name: string) => boolean;
}

export async function loadSessionData(id: number): Promise<SessionData> {
  const rows: SessionData["rows"] = [];
  let columns: string[] = [];
  for await (const page of samplePages(id)) {
    columns = page.columns;
    rows.push(...page.rows);
  }
  const events = await api.get<SessionEvent[]>(`/sessions/${id}/events`);
  const cache = new Map<string, number[]>();
  const col = (name: string): number[] => {
    let c = cache.get(name);
    if (!c) {
      const i = columns.indexOf(name);
      c = i < 0 ? [] : rows.map((r) => (r[i] === null || r[i] === "" ? NaN : Number(r[i])));
      cache.set(name, c);
    }
    return c;
  };
  return { columns, rows, events, col, has: (n) => columns.includes(n) };
}

/** Every nth row so a long session stays light to draw (uPlot handles ~10⁵ points well). */
export function stride(n: number, max = 20_000): number { return Math.max(1, Math.ceil(n / max)); }

export function thin(values: number[], step: number): number[] {
  return step === 1 ? values : values.filter((_, i) => i % step === 0);
}

export function fatiguePlot(d: SessionData, groups: string[], targets: Record<string, number>): uPlot.AlignedData {
  const step = stride(d.rows.length);
  const t = thin(d.col("t_s"), step);
  const out: number[][] = [t];
  for (const g of groups) {
    out.push(thin(d.col(`fatigue_${g}`), step));
    out.push(t.map(() => targets[g] ?? NaN));
  }
  return out as uPlot.AlignedData;
}

export function isRating(e: SessionEvent): boolean { return e.kind === "rating" || e.kind.startsWith("rating"); }

export function ratingValue(e: SessionEvent): number | null {
  const d = e.detail as Record<string, unknown> | number | null;
  if (typeof d === "number") return d;
  if (d && typeof d === "object" && typeof d.value === "number") return d.value;
  return null;
}

export function markers(events: SessionEvent[]): Marker[] {
  return events.map((e) => isRating(e)
    ? { t: e.t_s, text: `rating ${ratingValue(e) ?? "?"}`, color: "#0a5f8a" }
    : { t: e.t_s, text: eventText(e).slice(0, 28), color: e.kind.includes("safety") ? "#b00020" : "#6b5600" });
}
