// The live session's data outside Preact: the socket, the newest frame and board (newest wins),
// the fatigue history for the plots, the recent events. The view polls it at ~10 Hz; the mirror
// draws from it every animation frame.
import { signal } from "@preact/signals";
import type uPlot from "uplot";
import { api } from "../lib/api";
import { clock } from "../lib/format";
import type { BoardData, Pieces } from "../lib/board";
import type { BoardMsg, EventMsg, LiveMessage, SessionFrame } from "../lib/messages";
import type { SessionEvent } from "../lib/rest";
import { samplePages } from "../lib/samples";
import { Latest } from "../lib/store";
import { LiveSocket, type SocketStatus } from "../lib/ws";

const MAX_POINTS = 40_000;

export class LiveModel {
  readonly frame = new Latest<SessionFrame>();
  readonly boardMsg = new Latest<BoardMsg>();
  readonly status = signal<SocketStatus>("connecting");
  readonly events = signal<SessionEvent[]>([]);
  readonly error = signal<string | null>(null);
  /** Whose set-up a robot session's angles use, from its start event (kept: events scroll away):
   * the server's key ("session" | "robot" | "lab_defaults") and its text for the clinician. */
  readonly robotSetup = signal<{ source: string; text: string } | null>(null);
  /** A robot session's board holds only the poses its robot can reach: the share of the grid it
   * keeps, or why the server could not tell (then the board is not limited). From the start event, or
   * the `robot_reach` event when the set-up's map was still being computed at the start. */
  readonly robotReach = signal<{ fraction: number | null; error: string | null } | null>(null);
  /** Since when [s of session time] no group below its target has gained fatigue (the server's
   * `no_progress` event), until its `progress` event; null while the session gets somewhere. */
  readonly stalledSince = signal<number | null>(null);
  private stallEventT = -Infinity;  // events reach note() from the socket and the REST backfill: newest wins
  private readonly t: number[] = [];
  private readonly series: number[][];
  private socket: LiveSocket<LiveMessage> | null = null;
  private dirty = false;

  constructor(readonly sessionId: number, readonly groups: string[], readonly targets: Record<string, number>) {
    this.series = groups.map(() => []);
  }

  start(backfill: boolean): void {
    api.get<SessionEvent[]>(`/sessions/${this.sessionId}/events`)
      .then((ev) => {
        ev.forEach((e) => this.note(e));
        // The socket may already have sent some of these (it starts with the session's events so far).
        const stored = new Set(ev.map(eventKey));
        this.events.value = [...ev, ...this.events.value.filter((e) => !stored.has(eventKey(e)))].slice(-200);
      })
      .catch(() => { /* shown via the socket's events */ });
    if (backfill) void this.backfill();
    this.socket = new LiveSocket<LiveMessage>(`/api/v1/sessions/${this.sessionId}/live`, {
      onMessage: (m) => this.onMessage(m),
      onStatus: (s, code) => {
        this.status.value = s;
        if (s === "open") this.frame.resetSeq();
        if (s === "final") this.error.value = code === 4401 ? "Signed out: sign in again." : `Live view refused (${code}).`;
      },
    });
  }

  close(): void { this.socket?.close(); }

  private offlineSince: number | null = null;

  /** How long the device has been reported offline without a break [ms] (0 when online). */
  offlineFor(): number {
    return this.offlineSince === null ? 0 : performance.now() - this.offlineSince;
  }

  private onMessage(m: LiveMessage): void {
    if (m.type === "session_frame") {
      if (m.device_online) this.offlineSince = null;
      else this.offlineSince ??= performance.now();
      if (this.frame.put(m, m.seq)) this.append(m);
    } else if (m.type === "board") {
      this.boardMsg.put(m);
    } else if (m.type === "event") {
      this.note(m);
      const e = { t_s: m.t_s, kind: m.kind, detail: m.detail }, key = eventKey(e);
      // The socket starts with the session's events so far, which the REST backfill may have brought.
      if (!this.events.value.some((x) => eventKey(x) === key)) this.events.value = [...this.events.value, e].slice(-200);
    } else if (m.type === "error") {
      this.error.value = m.detail;
    }
  }

  private note(e: SessionEvent | EventMsg): void {
    const detail = (e.detail ?? {}) as Record<string, unknown>;
    if ((e.kind === "no_progress" || e.kind === "progress") && e.t_s >= this.stallEventT) {
      this.stallEventT = e.t_s;
      const since = detail["since_t_s"];
      this.stalledSince.value = e.kind === "no_progress" && typeof since === "number" ? since : null;
      return;
    }
    if (e.kind === "robot_reach") {  // a new set-up's map arrives a few seconds after the start
      this.reach(detail);
      return;
    }
    if (e.kind !== "start") return;
    const source = detail["robot_setup_source"], text = detail["robot_setup"];
    if (typeof source === "string" && typeof text === "string") this.robotSetup.value = { source, text };
    const reach = detail["robot_reach"];  // the map already there at the start: a robot_reach event's detail
    if (typeof reach === "object" && reach !== null) this.reach(reach as Record<string, unknown>);
    // sessions stored before 2026-12-18 flattened it into the start event
    else if ("robot_reach_fraction" in detail) {
      this.reach({ reachable_fraction: detail["robot_reach_fraction"], error: detail["robot_reach_error"] });
    }
  }

  private reach(detail: Record<string, unknown>): void {
    const fraction = detail["reachable_fraction"], error = detail["error"];
    this.robotReach.value = { fraction: typeof fraction === "number" ? fraction : null,
                              error: typeof error === "string" ? error : null };
  }

  private append(f: SessionFrame): void {
    const last = this.t[this.t.length - 1];
    if (last !== undefined && f.t_s <= last) return;
    this.t.push(f.t_s);
    this.groups.forEach((g, i) => this.series[i]!.push(f.fatigue[g] ?? NaN));
    if (this.t.length > MAX_POINTS) {
      this.t.splice(0, this.t.length - MAX_POINTS);
      for (const s of this.series) s.splice(0, s.length - MAX_POINTS);
    }
    this.dirty = true;
  }

  /** History since the start (for a page opened mid-session), from the stored samples (pages of at
   *  most 10,000 rows, the API's limit), up to the first live frame; the newest MAX_POINTS are kept. */
  private async backfill(): Promise<void> {
    try {
      const first = this.t[0] ?? Infinity;
      const t: number[] = [];
      const s: number[][] = this.groups.map(() => []);
      pages: for await (const page of samplePages(this.sessionId, 100)) {
        const ti = page.columns.indexOf("t_s");
        const gi = this.groups.map((g) => page.columns.indexOf(`fatigue_${g}`));
        if (ti < 0) return;
        for (const row of page.rows) {
          const tv = Number(row[ti]);
          if (!(tv < first)) break pages;
          t.push(tv);
          gi.forEach((c, i) => s[i]!.push(c >= 0 ? Number(row[c]) : NaN));
        }
      }
      const from = Math.max(0, t.length - Math.max(0, MAX_POINTS - this.t.length));
      this.t.unshift(...t.slice(from));
      s.forEach((vals, i) => this.series[i]!.unshift(...vals.slice(from)));
      this.dirty = true;
    } catch { /* the live stream is enough */ }
  }

  /** uPlot data [t, g1, target1, g2, target2, ...], or null when nothing changed. */
  plotData = (): uPlot.AlignedData | null => {
    if (!this.dirty) return null;
    this.dirty = false;
    const out: (number | null)[][] = [this.t];
    this.groups.forEach((g, i) => {
      out.push(this.series[i]!);
      const target = this.frame.get()?.targets[g] ?? this.targets[g] ?? NaN;
      out.push(this.t.map(() => target));
    });
    return out as uPlot.AlignedData;
  };

  board = (): BoardData | null => this.boardMsg.get();

  pieces = (): Pieces | null => {
    const f = this.frame.get();
    return f ? { player_xy: f.player_xy, enemy_xy: f.enemy_xy, bonus_xy: f.bonus_xy, layer: f.layer,
                 n_layers: f.n_layers, score: f.score } : null;
  };
}

function eventKey(e: { t_s: number; kind: string; detail?: unknown }): string {
  return JSON.stringify([e.t_s, e.kind, e.detail ?? null]);
}

/** Events whose details read better as a sentence than as "key value" pairs. */
function sentence(kind: string, d: Record<string, unknown>): string | null {
  const num = (v: unknown) => (typeof v === "number" ? v : null);
  const since = num(d["since_t_s"]), stalled = num(d["stalled_s"]), fraction = num(d["reachable_fraction"]);
  if (kind === "no_progress" && since !== null) return `no progress since ${clock(since)}`;
  if (kind === "progress" && stalled !== null) return `progress again after ${Math.round(stalled)} s`;
  if (kind === "robot_reach") {
    return fraction !== null ? `robot reach: ${Math.round(fraction * 100)} % of the poses`
      : `robot reach unknown: ${String(d["error"] ?? "no map")}`;
  }
  return null;
}

export function eventText(e: SessionEvent | EventMsg): string {
  const d = e.detail;
  if (typeof d === "object" && d !== null) {
    const s = sentence(e.kind, d as Record<string, unknown>);
    if (s !== null) return s;
  }
  if (d === null || d === undefined || d === "") return e.kind.replaceAll("_", " ");
  if (typeof d === "object") {
    if (Object.keys(d).length === 0) return e.kind.replaceAll("_", " ");
    // Nested details (e.g. a camera session's start settings) are left out: "[object Object]" says nothing.
    const parts = Object.entries(d as Record<string, unknown>)
      .filter(([, v]) => v === null || typeof v !== "object").slice(0, 3)
      .map(([k, v]) => `${k.replaceAll("_", " ")} ${typeof v === "number" ? +v.toFixed(3) : String(v)}`);
    if (!parts.length) return e.kind.replaceAll("_", " ");
    return `${e.kind.replaceAll("_", " ")}: ${parts.join(", ")}`;
  }
  return `${e.kind.replaceAll("_", " ")}: ${String(d)}`;
}

/** The fatigue axis shows at least up to the highest target plus the safety margin. */
export function topOf(s: { targets: Record<string, number>; margin: number }): number {
  return Math.max(0, ...Object.values(s.targets)) + s.margin;
}
