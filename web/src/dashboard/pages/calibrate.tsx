// Calibrating a patient for camera sessions (patient page, "Calibrate"): the strength test
// (strength-test.tsx), the dynamometer route (Fmax → T_max,D) and the F/R fit on the ratings of ended
// camera sessions. API: server/cuffguard/api/routes/calibrations.py; docs/camera-sessions.md.
import { useSignal } from "@preact/signals";
import { api, ApiError } from "../../lib/api";
import { num, when } from "../../lib/format";
import { type DeviceSummary, type DynamometerAnswer, type DynamometerBody, ENDED, type FrFitAnswer,
         type FrFitBody, type Patient, type Session, type SessionEvent } from "../../lib/rest";
import { described, Field, Problem, useLoad } from "../components/common";
import { Link } from "../router";
import { loadDevices } from "./new-session";
import { StrengthTestPanel } from "./strength-test";

function DynamometerForm({ patient, onStored }: { patient: Patient; onStored: () => void }) {
  const fmax = useSignal("");
  const apply = useSignal(true);
  const errors = useSignal<Record<string, string>>({});
  const answer = useSignal<DynamometerAnswer | null>(null);
  const busy = useSignal(false);
  const submit = async (ev: Event) => {
    ev.preventDefault();
    errors.value = {};
    answer.value = null;
    busy.value = true;
    try {
      const body: DynamometerBody = { fmax_n: Number(fmax.value), apply: apply.value };
      answer.value = await api.post<DynamometerAnswer>(`/patients/${patient.id}/calibrations/dynamometer`, body);
      onStored();
    } catch (e) {
      errors.value = e instanceof ApiError ? e.fieldErrors() : { _: String(e) };
    } finally {
      busy.value = false;
    }
  };
  const fld = { error: errors.value.fmax_n, hint: "best of three maximal pushes of the straight arm, 0–1000 N" };
  const a = answer.value;
  return (
    <form class="card form" onSubmit={submit} aria-labelledby="dyn-h">
      <h2 id="dyn-h">Dynamometer (Tmax,D)</h2>
      <p class="small">Measured with a hand-held dynamometer instead of the camera: the patient pushes up against it
        with the straight arm horizontal in front. Tmax,D adds the arm's own weight (from the anthropometrics).</p>
      <Field id="dyn-fmax" label="Fmax [N]" {...fld}>
        <input id="dyn-fmax" type="number" min="0" max="1000" step="0.1" required value={fmax.value}
               {...described("dyn-fmax", fld)} onInput={(e) => (fmax.value = e.currentTarget.value)} />
      </Field>
      <label class="check"><input type="checkbox" checked={apply.value}
                                  onChange={(e) => (apply.value = e.currentTarget.checked)} /> Use the result as the
        patient's Tmax</label>
      {errors.value._ && <p class="error" role="alert">{errors.value._}</p>}
      <div class="actions"><button type="submit" class="primary" disabled={busy.value}>Compute Tmax,D</button></div>
      {a && (
        <p role="status"><strong>Tmax,D = {num(a.values.tmax_nm, 1)} N·m</strong> from Fmax {num(a.values.fmax_n, 1)} N ·
          stored as calibration #{a.id}{a.applied ? "; it is now the patient's Tmax." : "."}</p>
      )}
    </form>
  );
}

interface Candidate { session: Session; ratings: number }

async function loadCandidates(sessions: Session[]): Promise<Candidate[]> {
  const camera = sessions.filter((s) => s.mode === "camera" && ENDED.has(s.state)).sort((a, b) => b.id - a.id).slice(0, 20);
  return Promise.all(camera.map(async (s) => {
    const events = await api.get<SessionEvent[]>(`/sessions/${s.id}/events`);
    return { session: s, ratings: events.filter((e) => e.kind === "rating").length };
  }));
}

function FrFitPanel({ patient, sessions, onStored }: { patient: Patient; sessions: Session[]; onStored: () => void }) {
  const key = sessions.map((s) => `${s.id}:${s.state}`).join(",");
  const cands = useLoad(() => loadCandidates(sessions), [key]);
  const picked = useSignal<number[]>([]);
  const error = useSignal<string | null>(null);
  const answer = useSignal<FrFitAnswer | null>(null);
  const busy = useSignal(false);
  const usable = (cands.data ?? []).filter((c) => c.ratings > 0);
  const toggle = (id: number, on: boolean) => {
    picked.value = on ? [...picked.value.filter((x) => x !== id), id] : picked.value.filter((x) => x !== id);
  };
  const fit = async () => {
    error.value = null;
    answer.value = null;
    busy.value = true;
    try {
      const ids = [...picked.value].sort((a, b) => a - b);
      const body: FrFitBody = { session_ids: ids };
      answer.value = await api.post<FrFitAnswer>(`/patients/${patient.id}/calibrations/fr-fit`, body);
      onStored();
    } catch (e) {
      error.value = (e as Error).message;
    } finally {
      busy.value = false;
    }
  };
  const a = answer.value;
  return (
    <section class="card" aria-labelledby="fr-h">
      <h2 id="fr-h">Fatigue parameters F and R (fit to the exertion ratings)</h2>
      <p class="small">Fits how fast this patient tires (F) and recovers (R) to the exertion ratings they gave during
        ended camera sessions. The patient's next camera sessions use the newest fit.</p>
      <Problem error={cands.error} />
      {cands.data && usable.length === 0 && (
        <p class="muted">No ended camera session with exertion ratings yet
          {cands.data.length ? ` (${cands.data.length} camera session${cands.data.length > 1 ? "s" : ""} without ratings)` : ""}.</p>
      )}
      {usable.length > 0 && (
        <fieldset class="checks">
          <legend>Sessions to fit</legend>
          {usable.map(({ session: s, ratings }) => (
            <label key={s.id} class="check">
              <input type="checkbox" checked={picked.value.includes(s.id)}
                     onChange={(e) => toggle(s.id, e.currentTarget.checked)} />
              {" "}Session #{s.id} · {when(s.ended_at ?? s.created_at)} · {ratings} rating{ratings === 1 ? "" : "s"}
            </label>
          ))}
        </fieldset>
      )}
      {usable.length > 0 && (
        <div class="actions">
          <button type="button" class="primary" disabled={busy.value || picked.value.length === 0}
                  onClick={() => void fit()}>Fit F and R</button>
          {busy.value && <span class="small" role="status">Fitting…</span>}
        </div>
      )}
      <Problem error={error.value} />
      {a && (
        <div role="status"><dl class="facts" aria-label="F and R fit">
          <dt>F</dt><dd>{num(a.values.F, 5)} /s</dd>
          <dt>R</dt><dd>{num(a.values.R, 5)} /s</dd>
          <dt>RMSE</dt><dd>{num(a.values.rmse, 2)} rating points ({a.values.n_ratings} ratings)</dd>
          <dt>Sessions</dt><dd>{a.values.sessions.map((id, i) => <>{i ? ", " : ""}<Link href={`/sessions/${id}`}>#{id}</Link></>)}</dd>
          <dt>Stored</dt><dd>calibration #{a.id}</dd>
        </dl></div>
      )}
    </section>
  );
}

/** The three calibration routes for camera sessions; `onStored` reloads the patient and the calibration list. */
export function CalibratePanel({ patient, sessions, onStored }: { patient: Patient; sessions: Session[] | null;
                                                                   onStored: () => void }) {
  const devices = useLoad<DeviceSummary[]>(loadDevices, []);
  return (
    <div class="calibrate" aria-label="Calibrate for camera sessions" role="region">
      <StrengthTestPanel patient={patient} devices={devices.data} devicesError={devices.error}
                         onReloadDevices={devices.reload} onStored={onStored} />
      <div class="cols">
        <DynamometerForm patient={patient} onStored={onStored} />
        <FrFitPanel patient={patient} sessions={sessions ?? []} onStored={onStored} />
      </div>
    </div>
  );
}
