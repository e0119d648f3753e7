// The printable report of one session: facts, result, fatigue plot, ratings and events on one or
// two A4 pages (print styles in style.css hide the screen chrome).
import { api } from "../../lib/api";
import { fatigueCaption, label, num, when } from "../../lib/format";
import { ENDED, type Patient, type Session } from "../../lib/rest";
import { Problem, useLoad } from "../components/common";
import { Plot } from "../components/plot";
import { topOf } from "../live-model";
import { Link } from "../router";
import { fatiguePlot, isRating, loadSessionData, markers, ratingValue } from "../session-data";
import { EventList, fatigueSeries, ResultTable } from "./review";

export function ReportPage({ id }: { id: number }) {
  const s = useLoad(() => api.get<Session>(`/sessions/${id}`), [id]);
  const p = useLoad(() => (s.data ? api.get<Patient>(`/patients/${s.data.patient_id}`) : Promise.resolve(null)),
                    [s.data?.patient_id]);
  const d = useLoad(() => loadSessionData(id), [id]);
  const session = s.data;
  const patient = p.data;
  const groups = session ? Object.keys(session.targets) : [];
  const ratings = d.data?.events.filter(isRating) ?? [];
  return (
    <main class="report">
      <div class="no-print actions">
        <Link href={`/sessions/${id}`}>← Back to the session</Link>
        <button type="button" class="primary" onClick={() => print()}>Print</button>
      </div>
      <Problem error={s.error ?? d.error} />
      <h1>CuffGuard session report</h1>
      {session && (
        <>
          <dl class="facts report-facts">
            <dt>Patient</dt><dd>{patient ? `${patient.code} · ${patient.side} arm` : `#${session.patient_id}`}</dd>
            <dt>Session</dt><dd>#{session.id} · {label(session.state)}{ENDED.has(session.state) ? "" : " (not ended yet)"}</dd>
            <dt>Started</dt><dd>{when(session.started_at)}</dd>
            <dt>Ended</dt><dd>{when(session.ended_at)}</dd>
            <dt>Device</dt><dd>{session.device_id ?? "browser"} · {session.mode}</dd>
            <dt>Game</dt><dd>{session.version} · {session.balancer} balancer · margin {num(session.margin, 2)}</dd>
            <dt>Solver failures</dt><dd>{session.solver_failures}</dd>
          </dl>
          <h2>Result</h2>
          <ResultTable s={session} />
          <h2>Fatigue vs target</h2>
          {d.data && <Plot title="Fatigue of each protected group over the session" series={fatigueSeries(groups)}
                           data={fatiguePlot(d.data, groups, session.targets)} markers={markers(d.data.events)} caption={fatigueCaption(groups)}
                           height={260} yLabel="fatigue" y={{ min: 0, atLeast: topOf(session) }} />}
          <h2>Exertion ratings</h2>
          {ratings.length === 0 ? <p>No ratings given.</p> : (
            <p>{ratings.map((e) => `${Math.round(e.t_s)} s: ${ratingValue(e) ?? "?"}/10`).join(" · ")}</p>
          )}
          <h2>Events</h2>
          {d.data && <EventList events={d.data.events} />}
          <p class="small muted">Printed {new Date().toLocaleString()} · CuffGuard</p>
        </>
      )}
    </main>
  );
}
