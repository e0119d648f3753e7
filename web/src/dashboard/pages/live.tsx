// The live view (wireframe: shared/design/live-view-wireframe.png): session facts and controls on
// the left (Start/Pause/Resume/Stop, patient link, safety alert, recent events), fatigue per group
// against its target, pose and force, the game mirror, and the embedded 3D view below.
import { useSignal } from "@preact/signals";
import { useEffect, useMemo } from "preact/hooks";
import { api, ApiError, download } from "../../lib/api";
import { clock, deg, fatigueCaption, label, num, SERIES } from "../../lib/format";
import type { SessionFrame } from "../../lib/messages";
import { ENDED, type Patient, type Session } from "../../lib/rest";
import { Mirror } from "../components/mirror";
import { Plot, type SeriesDef } from "../components/plot";
import { VizFrame } from "../components/viz-frame";
import { eventText, LiveModel, topOf } from "../live-model";
import { PatientLink } from "./patient-link";

function Controls({ id, state, onError, onState }: { id: number; state: string; onError: (e: string | null) => void;
                                                   onState: (s: Session["state"]) => void }) {
  const pending = useSignal<string | null>(null);
  const act = (what: string) => async () => {
    pending.value = what;
    onError(null);
    try { onState((await api.post<Session>(`/sessions/${id}/${what}`)).state); } catch (e) {
      onError(e instanceof ApiError ? `${what}: ${e.message}` : String(e));
    } finally { pending.value = null; }
  };
  const b = pending.value !== null;
  return (
    <>
      <div class="controls" role="group" aria-label="Session controls">
        {state === "created" && <button type="button" class="primary" disabled={b} onClick={act("start")}>Start</button>}
        {state === "running" && <button type="button" disabled={b} onClick={act("pause")}>Pause</button>}
        {state === "paused" && <button type="button" class="primary" disabled={b} onClick={act("resume")}>Resume</button>}
        {(state === "running" || state === "paused") &&
          <button type="button" class="danger" disabled={b} onClick={act("stop")}>Stop</button>}
      </div>
      {pending.value === "start" && <p class="small" role="status">Starting… (the first start loads the muscle models)</p>}
    </>
  );
}

function Facts({ s, f, patient, reach }: {
  s: Session; f: SessionFrame | null; patient: Patient | null; reach: number | null;
}) {
  const targets = f?.targets ?? s.targets;
  const online = f ? f.device_online : null;
  const rows: [string, preact.ComponentChildren][] = [
    ["Patient", patient?.code ?? `#${s.patient_id}`],
    ["Device", <>{s.device_id ?? "browser"}{" · "}
      <span class={online === false ? "offline" : online ? "online" : "muted"}>
        {online === null ? "waiting" : online ? "online" : "OFFLINE"}</span></>],
    ["Mode", `${s.mode} · ${s.version}`],
    ["Balancer", s.balancer],
    // One line per group: joined with " · " the pair wrapped over four lines in the narrow side card.
    ["Targets", <>{Object.entries(targets).map(([g, v]) => <span key={g} class="line">{label(g)} {v.toFixed(2)}</span>)}</>],
    ["Margin", s.margin.toFixed(2)],
    ["Elapsed", clock(f?.t_s ?? 0)],
    ["Score", f ? f.score.toFixed(0) : "–"],
    ["Solver failures", String(f?.solver_failures ?? s.solver_failures)],
  ];
  if (reach !== null) rows.push(["Robot reach", `${Math.round(reach * 100)} % of the poses`]);
  return <dl class="facts">{rows.map(([k, v]) => <><dt>{k}</dt><dd>{v}</dd></>)}</dl>;
}

function PoseForce({ f }: { f: SessionFrame | null }) {
  const force = f?.force_n;
  const mag = force ? Math.hypot(force[0] ?? 0, force[1] ?? 0, force[2] ?? 0) : null;
  return (
    <dl class="facts readout">
      <dt>Plane of elevation</dt><dd>{deg(f?.pose_rad[0])}</dd>
      <dt>Elevation</dt><dd>{deg(f?.pose_rad[1])}</dd>
      <dt>Axial rotation</dt><dd>{deg(f?.pose_rad[2])}{f ? ` (layer ${f.layer + 1} of ${f.n_layers})` : ""}</dd>
      <dt>Interaction force</dt><dd>{mag === null ? "–" : `${mag.toFixed(1)} N`}</dd>
      {f && Object.entries(f.fatigue).map(([g, v]) => <><dt>Fatigue {label(g)}</dt><dd>{num(v, 3)}</dd></>)}
      {f?.camera && <>
        <dt>Shoulder torque (camera)</dt><dd>{f.camera.shoulder_torque_nm === null ? "–" : `${num(f.camera.shoulder_torque_nm, 1)} N·m`}</dd>
        <dt>Load</dt><dd>{f.camera.mvc_pct === null ? "–" : `${num(f.camera.mvc_pct, 0)} %MVC`}</dd>
        <dt>Torque-level fatigue M_F</dt><dd>{f.camera.mf_pct === null ? "–" : `${num(f.camera.mf_pct, 1)} %MVC`}</dd>
      </>}
    </dl>
  );
}

export function LiveView({ session, patient, onEnded }: { session: Session; patient: Patient | null; onEnded: () => void }) {
  const groups = Object.keys(session.targets);
  const model = useMemo(() => new LiveModel(session.id, groups, session.targets), [session.id]);
  const snap = useSignal<SessionFrame | null>(null);
  const actionError = useSignal<string | null>(null);
  // The state a control answered, until a newer frame arrives (a paused session may send no frames).
  const answered = useSignal<{ state: Session["state"]; seq: number } | null>(null);
  useEffect(() => {
    model.start(session.state !== "created");
    let lastReload = -Infinity;
    const timer = setInterval(() => {
      const f = model.frame.get();
      if (f !== snap.value) snap.value = f;
      const a = answered.value;
      if (a && f && f.seq > a.seq + 1) answered.value = null;
      const st = model.error.value === "session has ended" ? "stopped" : answered.value?.state ?? f?.state;
      // Ended: reload the session (until the stored state says so too) to switch to the review.
      const now = performance.now();
      if (st && ENDED.has(st) && now - lastReload > 1000) { lastReload = now; onEnded(); }
    }, 100);
    return () => { clearInterval(timer); model.close(); };
  }, [model]);

  const f = snap.value;
  const state = answered.value?.state ?? f?.state ?? session.state;
  const series: SeriesDef[] = groups.flatMap((g, i) => [
    { label: label(g), color: SERIES[i % SERIES.length]! },
    { label: `${label(g)} target`, color: SERIES[i % SERIES.length]!, dash: [6, 4], width: 1.5 },
  ]);
  const safety = f?.safety ?? null;
  const recent = model.events.value.slice(-8).reverse();
  return (
    <>
      {safety && (
        <div class="safety-alert" role="alert">
          <strong>Safety stop:</strong> {safety}
        </div>
      )}
      {f && !f.device_online && (state === "paused" || model.offlineFor() > 1000) && (
        <div class="device-alert" role="alert">Device {session.device_id} is not sending: the session pauses
          while it is away; press Resume once it is back online.</div>
      )}
      {model.robotSetup.value?.source === "lab_defaults" && (
        <div class="device-alert" role="alert" id="setup-alert">Robot set-up: {model.robotSetup.value.text}. The shoulder
          angles use the lab's default placement and brace mount; if the robot is set up otherwise, stop the
          session and give the set-up in the session or the robot's configuration.</div>
      )}
      {model.stalledSince.value !== null && state === "running" && (
        <div class="device-alert" role="alert" id="progress-alert">No progress since {clock(model.stalledSince.value)}:
          neither muscle group below its target has gained fatigue for a while. The patient may have stopped,
          stay off the purple areas or be unable to get to them; check on them, or stop the session.</div>
      )}
      {model.robotReach.value?.error && (
        <div class="device-alert" role="alert" id="reach-alert">The board is not limited to what the robot can
          reach ({model.robotReach.value.error}): it may offer poses the robot cannot take the arm to.</div>
      )}
      <div class="live-grid">
        <aside class="card side" aria-labelledby="session-h">
          <h1 id="session-h" class="card-title">Session #{session.id} · <span class={`state state-${state}`}>{label(state)}</span></h1>
          <Facts s={session} f={f} patient={patient} reach={model.robotReach.value?.fraction ?? null} />
          <Controls id={session.id} state={state} onError={(e) => (actionError.value = e)}
                    onState={(st) => (answered.value = { state: st, seq: model.frame.get()?.seq ?? -1 })} />
          {actionError.value && <p class="error" role="alert">{actionError.value}</p>}
          {model.error.value && <p class="error" role="alert">{model.error.value}</p>}
          <p class="muted small" role="status">Live: {model.status.value}</p>
          <PatientLink sessionId={session.id} />
          {state !== "created" && <SoFar id={session.id} />}
          <h2 class="card-title">Recent events</h2>
          <ol class="events" aria-label="Recent events">
            {recent.length === 0 && <li class="muted">none yet</li>}
            {recent.map((e, i) => <li key={i}><span class="t">{clock(e.t_s)}</span> {eventText(e)}</li>)}
          </ol>
        </aside>
        <section class="card" aria-labelledby="fatigue-h">
          <h2 id="fatigue-h" class="card-title">Fatigue vs target</h2>
          <Plot title="Fatigue of each protected muscle group over time, dashed lines are the targets"
                series={series} live={model.plotData} height={230} caption={fatigueCaption(groups)} yLabel="fatigue" y={{ min: 0, atLeast: topOf(session) }} />
          <h2 class="card-title">Pose and force</h2>
          <PoseForce f={f} />
        </section>
        <section class="card" aria-labelledby="mirror-h">
          <h2 id="mirror-h" class="card-title">Game mirror (what the patient sees)</h2>
          <Mirror source={model} label="Game board as the patient sees it" />
          <p class="legend small">yellow player · red enemy · green bonus · purple = good area · black = bad
            · bar: the layers with purple now
            {f ? ` · layer ${f.layer + 1}/${f.n_layers} · score ${f.score.toFixed(0)}` : ""}</p>
        </section>
        <section class="card span-3d" aria-labelledby="viz-h">
          <h2 id="viz-h" class="card-title">3D view</h2>
          <VizFrame sessionId={session.id} title="3D view of the arm, robot and fatigue grid" />
        </section>
      </div>
    </>
  );
}

/** The samples stored so far, e.g. of a session paused for a long time (written at most 1 s behind). */
function SoFar({ id }: { id: number }) {
  const note = useSignal("");
  const get = async () => {
    note.value = "Preparing CSV…";
    try { await download(`/sessions/${id}/samples?format=csv`, `cuffguard-session-${id}-so-far.csv`); note.value = "CSV downloaded."; }
    catch (err) { note.value = `Export failed: ${(err as Error).message}`; }
  };
  return (
    <>
      <h2 class="card-title">Recorded so far</h2>
      <p><button type="button" onClick={() => void get()}>Download CSV so far</button></p>
      {note.value && <p class="muted small" role="status">{note.value}</p>}
    </>
  );
}
