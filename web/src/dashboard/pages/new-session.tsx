// "New session": device, mode, a target per protected muscle group (warning above 0.5), version,
// balancer, margin and maximum duration; the server's 422 answers are shown next to their fields.
import { useSignal } from "@preact/signals";
import { api, ApiError } from "../../lib/api";
import { label } from "../../lib/format";
import type { DeviceSummary, NewSession, Session, SessionMode } from "../../lib/rest";
import { described, Field } from "../components/common";
import { navigate } from "../router";

export const GROUPS = ["infraspinatus", "supraspinatus"] as const;

interface Form {
  device_id: string; mode: SessionMode; version: "controller" | "baseline"; balancer: "thesis" | "predictive";
  margin: string; max_duration_s: string; rating_period_s: string; targets: Record<string, string>;
}

function modeFor(d: DeviceSummary | undefined): SessionMode {
  if (!d) return "laptop";
  return d.kind === "robot" ? "robot" : "camera";
}

export function NewSessionForm({ patientId, devices }: { patientId: number; devices: DeviceSummary[] }) {
  const first = devices.find((d) => d.online);
  const form = useSignal<Form>({
    device_id: first?.id ?? "", mode: modeFor(first), version: "controller", balancer: "predictive",
    margin: "0.05", max_duration_s: "900", rating_period_s: "60", targets: Object.fromEntries(GROUPS.map((g) => [g, "0.20"])),
  });
  const errors = useSignal<Record<string, string>>({});
  const busy = useSignal(false);
  const f = form.value;
  const set = (patch: Partial<Form>) => (form.value = { ...form.value, ...patch });
  const err = (k: string) => errors.value[k];

  const submit = async (ev: Event) => {
    ev.preventDefault();
    busy.value = true;
    errors.value = {};
    const body: NewSession = {
      patient_id: patientId, device_id: f.mode === "laptop" ? null : f.device_id || null, mode: f.mode,
      targets: Object.fromEntries(Object.entries(f.targets).map(([g, v]) => [g, Number(v)])),
      version: f.version, balancer: f.balancer, margin: Number(f.margin), max_duration_s: Number(f.max_duration_s),
      rating_period_s: Number(f.rating_period_s),
    };
    try {
      const s = await api.post<Session>("/sessions", body);
      navigate(`/sessions/${s.id}`);
    } catch (e) {
      errors.value = e instanceof ApiError ? e.fieldErrors() : { _: String(e) };
    } finally {
      busy.value = false;
    }
  };

  const devErr = { error: err("device_id") };
  return (
    <form class="card form grid2" onSubmit={submit} aria-label="New session">
      <h2 class="span2">New session</h2>
      <Field id="ns-mode" label="Mode" error={err("mode")}>
        <select id="ns-mode" value={f.mode} onChange={(e) => set({ mode: e.currentTarget.value as SessionMode })}>
          <option value="robot">robot</option><option value="camera">camera</option><option value="laptop">laptop</option>
        </select>
      </Field>
      <Field id="ns-device" label="Device" {...devErr} hint={f.mode === "laptop" ? "laptop: the pointer drives the game" : undefined}>
        <select id="ns-device" value={f.device_id} disabled={f.mode === "laptop"} {...described("ns-device", devErr)}
                onChange={(e) => {
                  const d = devices.find((x) => x.id === e.currentTarget.value);
                  set({ device_id: e.currentTarget.value, mode: d ? modeFor(d) : f.mode });
                }}>
          <option value="">— none —</option>
          {devices.map((d) => (
            <option key={d.id} value={d.id}>{d.id} ({d.kind}, {d.online ? "online" : "offline"})</option>
          ))}
        </select>
      </Field>
      {GROUPS.map((g) => {
        const id = `ns-target-${g}`;
        const v = Number(f.targets[g]);
        const fld = { error: err(`targets.${g}`) ?? err("targets"),
                      warn: v > 0.5 ? "Above 0.5: a high fatigue target — check it is intended." : undefined,
                      hint: "0.01 – 1 (fraction of capacity)" };
        return (
          <Field key={g} id={id} label={`Target: ${label(g)}`} {...fld}>
            <input id={id} type="number" min="0.01" max="1" step="0.01" required value={f.targets[g]}
                   {...described(id, fld)}
                   onInput={(e) => set({ targets: { ...f.targets, [g]: e.currentTarget.value } })} />
          </Field>
        );
      })}
      <Field id="ns-version" label="Version" error={err("version")}>
        <select id="ns-version" value={f.version} onChange={(e) => set({ version: e.currentTarget.value as Form["version"] })}>
          <option value="controller">controller (adaptive board)</option>
          <option value="baseline">baseline (patient watches a plot)</option>
        </select>
      </Field>
      <Field id="ns-balancer" label="Balancer" error={err("balancer")}>
        <select id="ns-balancer" value={f.balancer} onChange={(e) => set({ balancer: e.currentTarget.value as Form["balancer"] })}>
          <option value="predictive">predictive</option><option value="thesis">thesis</option>
        </select>
      </Field>
      <Field id="ns-margin" label="Safety margin" error={err("margin")} hint="stop when a group passes its target by this much">
        <input id="ns-margin" type="number" min="0" max="0.5" step="0.01" required value={f.margin}
               {...described("ns-margin", { error: err("margin"), hint: "x" })}
               onInput={(e) => set({ margin: e.currentTarget.value })} />
      </Field>
      <Field id="ns-duration" label="Maximum duration [s]" error={err("max_duration_s")}>
        <input id="ns-duration" type="number" min="10" max="7200" step="1" required value={f.max_duration_s}
               {...described("ns-duration", { error: err("max_duration_s") })}
               onInput={(e) => set({ max_duration_s: e.currentTarget.value })} />
      </Field>
      <Field id="ns-rating" label="Exertion prompt every [s]" error={err("rating_period_s")}>
        <input id="ns-rating" type="number" min="1" max="3600" step="1" required value={f.rating_period_s}
               {...described("ns-rating", { error: err("rating_period_s") })}
               onInput={(e) => set({ rating_period_s: e.currentTarget.value })} />
      </Field>
      {(err("_") || err("patient_id")) && <p class="error span2" role="alert">{err("_") ?? err("patient_id")}</p>}
      <div class="span2 actions">
        <button type="submit" class="primary" disabled={busy.value}>Create session</button>
      </div>
    </form>
  );
}

export async function loadDevices(): Promise<DeviceSummary[]> {
  return api.get<DeviceSummary[]>("/devices");
}
