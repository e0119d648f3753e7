// Patient list with search and a "New patient" form.
import { useSignal } from "@preact/signals";
import { api, ApiError } from "../../lib/api";
import type { NewPatient, Patient } from "../../lib/rest";
import { described, Field, Problem, useLoad } from "../components/common";
import { Link, navigate } from "../router";

/** The form: one text field per field of the API's PatientIn (the compiler checks that none is missing). */
const EMPTY: Record<keyof NewPatient, string> = { code: "", display_name: "", side: "right", sex: "female", mass_kg: "",
  upper_arm_m: "", forearm_m: "", hand_m: "", tmax_nm: "", notes: "" };

const NUMERIC: (keyof NewPatient)[] = ["mass_kg", "upper_arm_m", "forearm_m", "hand_m", "tmax_nm"];

function NewPatientForm({ onDone }: { onDone: () => void }) {
  const values = useSignal({ ...EMPTY });
  const errors = useSignal<Record<string, string>>({});
  const set = (k: keyof NewPatient) => (e: Event) => {
    values.value = { ...values.value, [k]: (e.currentTarget as HTMLInputElement).value };
  };
  const submit = async (ev: Event) => {
    ev.preventDefault();
    const v = values.value;
    // The fields as typed: an empty number field goes as null, so that the server's 422 names it.
    const body: Record<string, unknown> = { ...v };
    for (const k of NUMERIC) body[k] = v[k] === "" ? null : Number(v[k]);
    if (body.tmax_nm === null) delete body.tmax_nm;
    try {
      const p = await api.post<Patient>("/patients", body);
      onDone();
      navigate(`/patients/${p.id}`);
    } catch (err) {
      errors.value = err instanceof ApiError ? err.fieldErrors() : { _: String(err) };
    }
  };
  const input = (k: keyof NewPatient, lab: string, attrs: Record<string, unknown> = {}, hint?: string) => {
    const id = `np-${k}`;
    const f = { error: errors.value[k], hint };
    return (
      <Field id={id} label={lab} {...f}>
        <input id={id} name={k} value={values.value[k]} onInput={set(k)} {...described(id, f)} {...attrs} />
      </Field>
    );
  };
  const num = { type: "number", step: "any", inputMode: "decimal" };
  return (
    <form class="card form grid2" onSubmit={submit} aria-label="New patient">
      <h2 class="span2">New patient</h2>
      {input("code", "Code", { required: true }, "pseudonymous, e.g. P-014")}
      {input("display_name", "Display name")}
      <Field id="np-side" label="Side" error={errors.value.side}>
        <select id="np-side" value={values.value.side} onChange={set("side")}>
          <option value="right">right</option><option value="left">left</option>
        </select>
      </Field>
      <Field id="np-sex" label="Sex" error={errors.value.sex}>
        <select id="np-sex" value={values.value.sex} onChange={set("sex")}>
          <option value="female">female</option><option value="male">male</option>
        </select>
      </Field>
      {input("mass_kg", "Body mass [kg]", { ...num, min: 20, max: 250, required: true })}
      {input("upper_arm_m", "Upper arm [m]", { ...num, min: 0.1, max: 0.6, required: true })}
      {input("forearm_m", "Forearm [m]", { ...num, min: 0.1, max: 0.6, required: true })}
      {input("hand_m", "Hand [m]", { ...num, min: 0.05, max: 0.4, required: true })}
      {input("tmax_nm", "Tmax [N·m] (optional)", num)}
      {input("notes", "Notes")}
      {errors.value._ && <p class="error span2" role="alert">{errors.value._}</p>}
      <div class="span2 actions">
        <button type="submit" class="primary">Create patient</button>
        <button type="button" onClick={onDone}>Cancel</button>
      </div>
    </form>
  );
}

export function PatientsPage() {
  const q = useSignal("");
  const creating = useSignal(false);
  const list = useLoad(() => api.get<Patient[]>("/patients"), []);
  const needle = q.value.trim().toLowerCase();
  const shown = (list.data ?? []).filter((p) =>
    !needle || p.code.toLowerCase().includes(needle) || (p.display_name ?? "").toLowerCase().includes(needle));
  return (
    <main class="page">
      <div class="title-row">
        <h1>Patients</h1>
        <button type="button" class="primary" onClick={() => (creating.value = !creating.value)}
                aria-expanded={creating.value}>New patient</button>
      </div>
      {creating.value && <NewPatientForm onDone={() => { creating.value = false; list.reload(); }} />}
      <div class="search">
        <label for="patient-search">Search patients</label>
        <input id="patient-search" type="search" placeholder="code or name" value={q.value}
               onInput={(e) => (q.value = e.currentTarget.value)} />
      </div>
      <Problem error={list.error} />
      <table class="table">
        <caption class="sr-only">Patients</caption>
        <thead><tr><th scope="col">Code</th><th scope="col">Name</th><th scope="col">Side</th>
          <th scope="col">Mass</th><th scope="col">Tmax</th></tr></thead>
        <tbody>
          {shown.map((p) => (
            <tr key={p.id}>
              <td><Link href={`/patients/${p.id}`}>{p.code}</Link></td>
              <td>{p.display_name || "–"}</td>
              <td>{p.side}</td>
              <td>{p.mass_kg} kg</td>
              <td>{p.tmax_nm === null || p.tmax_nm === undefined ? "–" : `${p.tmax_nm.toFixed(1)} N·m`}</td>
            </tr>
          ))}
        </tbody>
      </table>
      {list.data && shown.length === 0 && <p class="muted">{needle ? "No patient matches." : "No patients yet."}</p>}
    </main>
  );
}
