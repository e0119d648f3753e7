// The guided strength test (Jang's T_max protocol) on a camera (skeleton) device: pick the camera and
// the hand weight, read the instructions to the patient, Start; a live readout (phase, torque,
// deviation from horizontal with a hint, hold and elapsed time) polled from the server until the test
// ends by itself (the arm dropped) or the clinician presses Stop; then T_max and the endurance time,
// or the server's refusal. API: POST/GET /patients/{id}/strength-tests[/{test_id}[/stop]].
import { useSignal } from "@preact/signals";
import { useEffect, useRef } from "preact/hooks";
import { api, ApiError } from "../../lib/api";
import { clock, num } from "../../lib/format";
import { type DeviceSummary, HOLD_WEIGHT_KG, type NewStrengthTest, type Patient, type StrengthPhase,
         type StrengthTest } from "../../lib/rest";
import { described, Field, Problem } from "../components/common";

const POLL_MS = 300;
/** The server's tolerance for "horizontal" (session/strength_test.py HoldRules.horizontal_tol_deg). */
const HORIZONTAL_TOL_DEG = 15;

const PHASE_TEXT: Record<StrengthPhase, string> = {
  waiting: "Waiting for the arm to be horizontal",
  holding: "Holding — measuring",
  done: "Done",
  refused: "Refused",
};

export function isCamera(d: DeviceSummary): boolean { return d.kind === "skeleton"; }

function finished(t: StrengthTest | null): boolean { return t !== null && (t.state === "done" || t.state === "refused"); }

/** Plain-words hint about the arm's angle (deviation < 0: below horizontal). */
export function horizontalHint(dev: number | undefined, tracking: boolean | undefined): { text: string; ok: boolean } {
  if (tracking === false) return { text: "The camera does not see the arm: check the patient is in view.", ok: false };
  if (dev === undefined || !Number.isFinite(dev)) return { text: "No camera frame yet.", ok: false };
  const d = Math.abs(dev);
  if (d <= HORIZONTAL_TOL_DEG) return { text: "Arm horizontal.", ok: true };
  return dev < 0
    ? { text: `Arm ${d.toFixed(0)}° below horizontal: raise it to shoulder height.`, ok: false }
    : { text: `Arm ${d.toFixed(0)}° above horizontal: lower it to shoulder height.`, ok: false };
}

function Readout({ t, elapsedS }: { t: StrengthTest; elapsedS: number }) {
  const live = t.live;
  const hint = horizontalHint(live.deviation_deg, live.tracking);
  const dev = live.deviation_deg;
  return (
    <>
      <p class={`phase phase-${t.state}`} role="status" aria-live="polite">
        <strong>{PHASE_TEXT[t.state]}</strong>
      </p>
      <dl class="facts readout" aria-label="Strength test live readout" data-test-id={t.id} data-state={t.state}
          data-hold-s={live.hold_s ?? 0}>
        <dt>Phase</dt><dd>{t.state}</dd>
        <dt>Shoulder torque</dt><dd>{live.torque_nm === undefined ? "–" : `${num(live.torque_nm, 1)} N·m`}</dd>
        <dt>Deviation from horizontal</dt>
        <dd>{dev === undefined ? "–" : `${Math.abs(dev) < 0.5 ? "0" : dev.toFixed(0)}°`}
          {dev !== undefined && Math.abs(dev) >= 0.5 ? (dev < 0 ? " (below)" : " (above)") : ""}</dd>
        <dt>Hold time</dt><dd>{num(live.hold_s ?? 0, 1)} s</dd>
        <dt>Elapsed</dt><dd>{clock(elapsedS)}</dd>
        <dt>Camera frames</dt><dd>{t.frames} ({t.skipped_frames} unusable)</dd>
      </dl>
      {!finished(t) && <p class={hint.ok ? "ok-hint" : "warn"}>{hint.text}</p>}
    </>
  );
}

function Outcome({ t }: { t: StrengthTest }) {
  if (t.state === "refused") {
    return (
      <div class="error" role="alert">
        <p>The test was refused: {t.reason ?? "no reason given"}.</p>
        <p class="small">Nothing was stored. Let the patient rest, then start a new test.</p>
      </div>
    );
  }
  const r = t.result;
  if (t.state !== "done" || !r) return null;
  return (
    <section class="result-box" aria-labelledby="st-result-h">
      <h3 id="st-result-h">Result</h3>
      <dl class="facts" aria-label="Strength test result">
        <dt>T_max</dt><dd>{num(r.tmax_nm, 1)} N·m</dd>
        <dt>Endurance time</dt><dd>{num(r.endurance_s, 1)} s</dd>
        <dt>Mean torque during the hold</dt><dd>{num(r.tavg_nm, 1)} N·m ({num(r.mvc_pct, 0)} %MVC)</dd>
        <dt>Mean deviation from horizontal</dt><dd>{num(r.mean_deviation_deg, 1)}°</dd>
        <dt>Held weight</dt><dd>{num(r.held_kg, 2)} kg</dd>
        <dt>Ended</dt><dd>{r.end}</dd>
      </dl>
      <p class="small" role="status">
        Stored as calibration #{t.calibration_id ?? "?"}{t.apply ? "; it is now the patient's Tmax." : " (the patient's Tmax was not changed)."}
      </p>
    </section>
  );
}

export function StrengthTestPanel({ patient, devices, devicesError, onReloadDevices, onStored }: {
  patient: Patient; devices: DeviceSummary[] | null; devicesError: string | null; onReloadDevices: () => void;
  onStored: () => void;
}) {
  const cams = (devices ?? []).filter(isCamera);
  const deviceId = useSignal("");
  const weight = useSignal(String(HOLD_WEIGHT_KG[patient.sex]));
  const apply = useSignal(true);
  const test = useSignal<StrengthTest | null>(null);
  const errors = useSignal<Record<string, string>>({});
  const pollError = useSignal<string | null>(null);
  const busy = useSignal(false);
  const startedAt = useRef(0);
  const elapsed = useSignal(0);
  const chosen = deviceId.value || cams.find((d) => d.online)?.id || cams[0]?.id || "";
  const memo = `cg.strength-test.${patient.id}`;

  // A test started from this tab and still running when the panel closed (or the page was reloaded):
  // show it again (the server keeps running it) instead of losing sight of it.
  useEffect(() => {
    let id: string | null = null;
    try { id = sessionStorage.getItem(memo); } catch { /* storage blocked: nothing to resume */ }
    if (!id) return;
    let live = true;
    api.get<StrengthTest>(`/patients/${patient.id}/strength-tests/${id}`).then((t) => {
      if (!live) return;
      startedAt.current = performance.now() - Math.max(0, Date.now() / 1000 - t.created_at) * 1000;
      test.value = t;
    }).catch(() => { try { sessionStorage.removeItem(memo); } catch { /* ignore */ } });
    return () => { live = false; };
  }, [patient.id]);
  const remember = (t: StrengthTest | null) => {
    try {
      if (t && !finished(t)) sessionStorage.setItem(memo, String(t.id)); else sessionStorage.removeItem(memo);
    } catch { /* storage blocked: the test still runs, only a reload forgets it */ }
  };

  // Poll while a test runs: one request at a time, stopped when the test ends or the page goes away.
  const running = test.value !== null && !finished(test.value);
  const testId = test.value?.id;
  useEffect(() => {
    if (!running || testId === undefined) return;
    let live = true;
    let timer: ReturnType<typeof setTimeout> | null = null;
    const tick = async () => {
      try {
        const t = await api.get<StrengthTest>(`/patients/${patient.id}/strength-tests/${testId}`);
        if (!live) return;
        pollError.value = null;
        test.value = t;
        if (finished(t)) { remember(t); onStored(); return; }
      } catch (e) {
        if (!live) return;
        pollError.value = e instanceof ApiError && e.status === 404
          ? "The server no longer knows this test (was it restarted?). Start a new test." : `Live readout: ${(e as Error).message}`;
        if (e instanceof ApiError && e.status === 404) { test.value = null; remember(null); return; }
      }
      elapsed.value = (performance.now() - startedAt.current) / 1000;
      timer = setTimeout(() => void tick(), POLL_MS);
    };
    timer = setTimeout(() => void tick(), POLL_MS);
    const clockTimer = setInterval(() => { elapsed.value = (performance.now() - startedAt.current) / 1000; }, 500);
    return () => { live = false; if (timer) clearTimeout(timer); clearInterval(clockTimer); };
  }, [running, testId, patient.id]);

  const start = async (ev: Event) => {
    ev.preventDefault();
    errors.value = {};
    pollError.value = null;
    if (!chosen) { errors.value = { device_id: "Choose a camera device." }; return; }
    busy.value = true;
    const body: NewStrengthTest = { device_id: chosen, held_weight_kg: Number(weight.value), apply: apply.value };
    try {
      const t = await api.post<StrengthTest>(`/patients/${patient.id}/strength-tests`, body);
      startedAt.current = performance.now();
      elapsed.value = 0;
      test.value = t;
      remember(t);
      if (finished(t)) onStored();
    } catch (e) {
      errors.value = e instanceof ApiError ? e.fieldErrors() : { _: String(e) };
    } finally {
      busy.value = false;
    }
  };

  const stop = async () => {
    const t = test.value;
    if (!t) return;
    busy.value = true;
    try {
      const answer = await api.post<StrengthTest>(`/patients/${patient.id}/strength-tests/${t.id}/stop`);
      test.value = answer;
      remember(answer);
      if (finished(answer)) onStored();
    } catch (e) {
      pollError.value = `Stop: ${(e as Error).message}`;
    } finally {
      busy.value = false;
    }
  };

  const err = (k: string) => errors.value[k];
  const devFld = { error: err("device_id"), hint: cams.length ? undefined
    : "No camera device is connected: start one (cuffguard adapter camera), then Refresh devices." };
  const wFld = { error: err("held_weight_kg"), hint: `default for a ${patient.sex} patient: ${HOLD_WEIGHT_KG[patient.sex]} kg` };
  const t = test.value;
  return (
    <section class="card" aria-labelledby="st-h">
      <h2 id="st-h">Strength test (Tmax from the camera)</h2>
      <p>Ask the patient to <strong>hold the straight arm out in front, horizontally at shoulder height, with the
        weight in the hand, for as long as they can</strong>. The camera measures the shoulder torque and the time.
        The hold starts once the arm has been horizontal for a second; it ends when the arm drops, or when you
        press <em>Stop</em> because the patient could not hold any longer. At least 10 s of holding are needed.</p>
      <Problem error={devicesError} />
      {!running && (
        <form class="form grid2" onSubmit={start} aria-label="Strength test">
          <Field id="st-device" label="Camera device" {...devFld}>
            <select id="st-device" value={chosen} {...described("st-device", devFld)}
                    onChange={(e) => (deviceId.value = e.currentTarget.value)}>
              {cams.length === 0 && <option value="">— no camera device —</option>}
              {cams.map((d) => <option key={d.id} value={d.id}>{d.id} ({d.online ? "online" : "offline"})</option>)}
            </select>
          </Field>
          <Field id="st-weight" label="Held weight [kg]" {...wFld}>
            <input id="st-weight" type="number" min="0" max="10" step="0.01" required value={weight.value}
                   {...described("st-weight", wFld)} onInput={(e) => (weight.value = e.currentTarget.value)} />
          </Field>
          <div class="field span2">
            <label class="check"><input type="checkbox" checked={apply.value}
                                        onChange={(e) => (apply.value = e.currentTarget.checked)} /> Use the result as the
              patient's Tmax</label>
          </div>
          {err("_") && <p class="error span2" role="alert">{err("_")}</p>}
          <div class="span2 actions">
            <button type="submit" class="primary" disabled={busy.value || !chosen}>
              {t ? "Start a new strength test" : "Start strength test"}</button>
            <button type="button" onClick={onReloadDevices}>Refresh devices</button>
          </div>
        </form>
      )}
      <Problem error={pollError.value} />
      {t && (
        <div class="strength-live">
          <Readout t={t} elapsedS={elapsed.value} />
          {running && (
            <div class="controls">
              <button type="button" class="danger" disabled={busy.value} onClick={() => void stop()}
                      aria-describedby="st-stop-hint">Stop</button>
              <small id="st-stop-hint" class="muted">Press when the patient could not hold any longer (before the
                hold began: cancels the test).</small>
            </div>
          )}
          <Outcome t={t} />
        </div>
      )}
    </section>
  );
}
