// The review of an ended session: result (overshoot, score), fatigue vs target over the whole
// session with events and ratings on the time axis, score and pose plots, the path on the board
// per layer, the event list, CSV/JSON export and the printable report.
import { useSignal } from "@preact/signals";
import type uPlot from "uplot";
import { useMemo } from "preact/hooks";
import { download } from "../../lib/api";
import { clock, fatigueCaption, label, num, SERIES, when } from "../../lib/format";
import type { Patient, Session, SessionEvent } from "../../lib/rest";
import { CameraLevels, hasTorqueLevel } from "../components/camera-levels";
import { Problem, useLoad } from "../components/common";
import { PathMap } from "../components/path-map";
import { Plot, type SeriesDef } from "../components/plot";
import { VizFrame } from "../components/viz-frame";
import { eventText, topOf } from "../live-model";
import { Link } from "../router";
import { fatiguePlot, isRating, loadSessionData, markers, ratingValue, type SessionData, stride, thin } from "../session-data";

export function ResultTable({ s }: { s: Session }) {
  const r = s.result;
  if (!r) return <p class="muted">No result stored.</p>;
  return (
    <table class="table result">
      <thead><tr><th scope="col">Group</th><th scope="col">Target</th><th scope="col">Final fatigue</th>
        <th scope="col">Overshoot</th></tr></thead>
      <tbody>
        {Object.keys(s.targets).map((g) => (
          <tr key={g}><th scope="row">{label(g)}</th><td>{num(s.targets[g], 3)}</td><td>{num(r.final_fatigue[g], 3)}</td>
            <td>{num(r.overshoot[g], 4)}</td></tr>
        ))}
      </tbody>
      <tfoot>
        <tr><th scope="row">Overshoot (thesis metric)</th><td colspan={3}>{num(r.thesis_overshoot, 4)}</td></tr>
        <tr><th scope="row">Score</th><td colspan={3}>{r.score.toFixed(0)}</td></tr>
        <tr><th scope="row">Duration</th><td colspan={3}>{clock(r.duration_s)}</td></tr>
        <tr><th scope="row">End</th><td colspan={3}>{label(r.end_reason)}</td></tr>
      </tfoot>
    </table>
  );
}

export function fatigueSeries(groups: string[]): SeriesDef[] {
  return groups.flatMap((g, i) => [
    { label: label(g), color: SERIES[i % SERIES.length]! },
    { label: `${label(g)} target`, color: SERIES[i % SERIES.length]!, dash: [6, 4], width: 1.5 },
  ]);
}

/** Fatigue rate along the path (sum over groups of dV/dt, ≥ 0), for the path map colours. */
function rate(d: SessionData, groups: string[]): number[] {
  const t = d.col("t_s");
  const cols = groups.map((g) => d.col(`fatigue_${g}`));
  return t.map((tv, i) => {
    if (i === 0) return 0;
    const dt = tv - t[i - 1]!;
    return dt > 0 ? cols.reduce((acc, c) => acc + Math.max(0, (c[i]! - c[i - 1]!) / dt), 0) : 0;
  });
}

function Plots({ s, d }: { s: Session; d: SessionData }) {
  const groups = Object.keys(s.targets);
  const mk = useMemo(() => markers(d.events), [d]);
  const fatigue = useMemo(() => fatiguePlot(d, groups, s.targets), [d]);
  const step = stride(d.rows.length);
  const t = useMemo(() => thin(d.col("t_s"), step), [d]);
  const ratings = d.events.filter(isRating);
  const scoreData = useMemo(() => {
    const rt = t.map(() => null as number | null);
    for (const e of ratings) {
      let k = t.findIndex((x) => x >= e.t_s);
      if (k < 0) k = t.length - 1;
      if (k >= 0) rt[k] = ratingValue(e);
    }
    return [t, thin(d.col("score"), step), rt] as unknown as uPlot.AlignedData;
  }, [d]);
  const degs = (c: number[]) => thin(c, step).map((v) => (v * 180) / Math.PI);
  const pose = useMemo(() => [t, degs(d.col("pe_rad")), degs(d.col("se_rad")), degs(d.col("ar_rad"))] as uPlot.AlignedData, [d]);
  const px = d.has("player_x_rad") ? "player_x_rad" : "pe_rad";
  const py = d.has("player_y_rad") ? "player_y_rad" : "se_rad";
  return (
    <>
      <section class="card" aria-labelledby="rf-h">
        <h2 id="rf-h" class="card-title">Fatigue vs target (whole session; events and ratings on the time axis)</h2>
        <Plot title="Fatigue of each protected group over the whole session" series={fatigueSeries(groups)}
              data={fatigue} markers={mk} height={260} caption={fatigueCaption(groups)} yLabel="fatigue" y={{ min: 0, atLeast: topOf(s) }} />
      </section>
      {hasTorqueLevel(d) && <CameraLevels d={d} groups={groups} markers={mk} />}
      <div class="cols">
        <section class="card" aria-labelledby="rs-h">
          <h2 id="rs-h" class="card-title">Score and exertion ratings</h2>
          <Plot title="Score over time with the patient's exertion ratings" height={220}
                series={[{ label: "score", color: "#6a3fb5" }, { label: "rating (0–10)", color: "#0a5f8a", scale: "y2", points: true }]}
                data={scoreData} markers={mk} yLabel="score" y2={{ label: "rating", min: 0, max: 10 }} />
        </section>
        <section class="card" aria-labelledby="rp-h">
          <h2 id="rp-h" class="card-title">Pose</h2>
          <Plot title="Shoulder angles over time in degrees" height={220} yLabel="angle [°]"
                series={[{ label: "plane of elevation", color: SERIES[2]! }, { label: "elevation", color: SERIES[3]! },
                         { label: "axial rotation", color: SERIES[4]! }]} data={pose} />
        </section>
      </div>
      <section class="card" aria-labelledby="rv-h">
        <h2 id="rv-h" class="card-title">3D view (scrub the session with its time slider)</h2>
        <VizFrame sessionId={s.id} title="3D view of the stored session: arm, robot and path" />
      </section>
      <section class="card" aria-labelledby="rm-h">
        <h2 id="rm-h" class="card-title">Path on the fatigue map, per layer</h2>
        <PathMap x={thin(d.col(px), step)} y={thin(d.col(py), step)} layer={thin(d.col("layer"), step)}
                 rate={thin(rate(d, groups), step)} />
      </section>
    </>
  );
}

export function EventList({ events }: { events: SessionEvent[] }) {
  if (!events.length) return <p class="muted">No events.</p>;
  return (
    <ol class="events long" aria-label="Events">
      {events.map((e, i) => <li key={i}><span class="t">{clock(e.t_s)}</span> {eventText(e)}</li>)}
    </ol>
  );
}

export function ReviewView({ session, patient }: { session: Session; patient: Patient | null }) {
  const data = useLoad(() => loadSessionData(session.id), [session.id]);
  const note = useSignal("");
  const exportCsv = async () => {
    note.value = "Preparing CSV…";
    try { await download(`/sessions/${session.id}/samples?format=csv`, `cuffguard-session-${session.id}.csv`); note.value = "CSV downloaded."; }
    catch (e) { note.value = (e as Error).message; }
  };
  const exportJson = () => {
    const d = data.data;
    if (!d) return;
    const blob = new Blob([JSON.stringify({ session, patient_code: patient?.code, columns: d.columns, rows: d.rows,
                                            events: d.events }, null, 1)], { type: "application/json" });
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = `cuffguard-session-${session.id}.json`;
    a.click();
    setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
    note.value = "JSON downloaded.";
  };
  return (
    <>
      <div class="title-row">
        <h1>Session #{session.id} review · <span class={`state state-${session.state}`}>{label(session.state)}</span></h1>
        <div class="actions">
          <button type="button" onClick={() => void exportCsv()}>Download CSV</button>
          <button type="button" onClick={exportJson} disabled={!data.data}>Download JSON</button>
          <Link href={`/sessions/${session.id}/report`} class="button">Printable report</Link>
        </div>
      </div>
      <p class="small" role="status">{note.value}</p>
      {session.state === "safety_stop" && <div class="safety-alert" role="alert"><strong>Ended by a safety stop.</strong> {session.result?.end_reason ?? ""}</div>}
      <div class="cols">
        <section class="card" aria-labelledby="res-h">
          <h2 id="res-h" class="card-title">Result</h2>
          <ResultTable s={session} />
        </section>
        <section class="card" aria-labelledby="cfg-h">
          <h2 id="cfg-h" class="card-title">Configuration</h2>
          <dl class="facts">
            <dt>Patient</dt><dd>{patient?.code ?? `#${session.patient_id}`}</dd>
            <dt>Device</dt><dd>{session.device_id ?? "browser"} · {session.mode}</dd>
            <dt>Version</dt><dd>{session.version} · {session.balancer} balancer</dd>
            <dt>Margin</dt><dd>{num(session.margin, 2)}</dd>
            <dt>Started</dt><dd>{when(session.started_at)}</dd>
            <dt>Ended</dt><dd>{when(session.ended_at)}</dd>
            <dt>Solver failures</dt><dd>{session.solver_failures}</dd>
          </dl>
        </section>
      </div>
      <Problem error={data.error} />
      {!data.data && !data.error && <p class="muted" role="status">Loading samples…</p>}
      {data.data && <Plots s={session} d={data.data} />}
      {data.data && (
        <section class="card" aria-labelledby="ev-h">
          <h2 id="ev-h" class="card-title">Events</h2>
          <EventList events={data.data.events} />
        </section>
      )}
    </>
  );
}
