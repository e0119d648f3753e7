// One patient: anthropometrics, calibration history, sessions, and the "New session" form.
import { useSignal } from "@preact/signals";
import { api } from "../../lib/api";
import { label, num, when } from "../../lib/format";
import type { Calibration, DeviceSummary, Patient, Session } from "../../lib/rest";
import { Problem, useLoad } from "../components/common";
import { Link } from "../router";
import { CalibratePanel } from "./calibrate";
import { loadDevices, NewSessionForm } from "./new-session";

function Facts({ p }: { p: Patient }) {
  const rows: [string, string][] = [
    ["Side", p.side], ["Sex", p.sex], ["Body mass", `${p.mass_kg} kg`], ["Upper arm", `${p.upper_arm_m} m`],
    ["Forearm", `${p.forearm_m} m`], ["Hand", `${p.hand_m} m`],
    ["Tmax", p.tmax_nm === null || p.tmax_nm === undefined ? "not measured" : `${num(p.tmax_nm, 1)} N·m`],
  ];
  return (
    <section class="card" aria-labelledby="anthro-h">
      <h2 id="anthro-h">Anthropometrics</h2>
      <dl class="facts">{rows.map(([k, v]) => <><dt>{k}</dt><dd>{v}</dd></>)}</dl>
      {p.notes && <p>{p.notes}</p>}
    </section>
  );
}

/** A calibration's values in one line (the strength test's evidence series are left out). */
function calibrationText(c: Calibration): string {
  return Object.entries(c.values).filter(([k, v]) => !k.startsWith("evidence_") && v !== null)
    .map(([k, v]) => `${label(k)} ${typeof v === "number" ? (Number.isInteger(v) ? String(v) : num(v, 4)) : Array.isArray(v) ? v.join(" ") : String(v)}`)
    .join(", ");
}

function Calibrations({ items, error }: { items: Calibration[] | null; error: string | null }) {
  return (
    <section class="card" aria-labelledby="calib-h">
      <h2 id="calib-h">Calibrations</h2>
      <Problem error={error} />
      {items && items.length === 0 && <p class="muted">None yet.</p>}
      {items && items.length > 0 && (
        <table class="table"><thead><tr><th scope="col">When</th><th scope="col">Kind</th><th scope="col">Values</th></tr></thead>
          <tbody>{items.map((c) => (
            <tr key={c.id}><td>{when(c.created_at)}</td><td>{c.kind}</td>
              <td>{calibrationText(c)}</td></tr>
          ))}</tbody></table>
      )}
    </section>
  );
}

function Sessions({ items }: { items: Session[] }) {
  return (
    <section class="card" aria-labelledby="sessions-h">
      <h2 id="sessions-h">Sessions</h2>
      {items.length === 0 && <p class="muted">No sessions yet.</p>}
      {items.length > 0 && (
        <table class="table"><thead><tr><th scope="col">Session</th><th scope="col">Created</th><th scope="col">Mode</th>
          <th scope="col">State</th><th scope="col">Score</th></tr></thead>
          <tbody>{items.map((s) => (
            <tr key={s.id}><td><Link href={`/sessions/${s.id}`}>#{s.id}</Link></td><td>{when(s.created_at)}</td>
              <td>{s.mode} · {s.version}</td><td><span class={`state state-${s.state}`}>{label(s.state)}</span></td>
              <td>{s.result ? s.result.score.toFixed(0) : "–"}</td></tr>
          ))}</tbody></table>
      )}
    </section>
  );
}

export function PatientPage({ id }: { id: number }) {
  const patient = useLoad(() => api.get<Patient>(`/patients/${id}`), [id]);
  const calib = useLoad(() => api.get<Calibration[]>(`/patients/${id}/calibrations`), [id]);
  const sessions = useLoad(() => api.get<Session[]>(`/sessions?patient_id=${id}`), [id]);
  const devices = useLoad<DeviceSummary[]>(loadDevices, []);
  const showForm = useSignal(false);
  const showCalibrate = useSignal(false);
  const p = patient.data;
  return (
    <main class="page">
      <p class="crumbs"><Link href="/patients">Patients</Link> › <span aria-current="page">{p?.code ?? `Patient ${id}`}</span></p>
      <div class="title-row">
        <h1>{p ? `${p.code}${p.display_name ? ` · ${p.display_name}` : ""}` : `Patient ${id}`}</h1>
        <div class="actions">
          <button type="button" aria-expanded={showCalibrate.value}
                  onClick={() => (showCalibrate.value = !showCalibrate.value)}>Calibrate for camera sessions</button>
          <button type="button" class="primary" aria-expanded={showForm.value}
                  onClick={() => (showForm.value = !showForm.value)}>New session</button>
        </div>
      </div>
      <Problem error={patient.error} />
      {showForm.value && devices.data && <NewSessionForm patientId={id} devices={devices.data} />}
      {showForm.value && devices.error && <Problem error={devices.error} />}
      {showCalibrate.value && p && (
        <CalibratePanel patient={p} sessions={sessions.data} onStored={() => { calib.reload(); patient.reload(); }} />
      )}
      <div class="cols">
        {p && <Facts p={p} />}
        <Calibrations items={calib.data} error={calib.error} />
      </div>
      <Problem error={sessions.error} />
      {sessions.data && <Sessions items={[...sessions.data].sort((a, b) => b.id - a.id)} />}
    </main>
  );
}
