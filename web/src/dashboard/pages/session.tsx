// /sessions/{id}: the live view while the session can still run, the review once it has ended.
import { api } from "../../lib/api";
import { ENDED, type Patient, type Session } from "../../lib/rest";
import { Problem, useLoad } from "../components/common";
import { Link } from "../router";
import { LiveView } from "./live";
import { ReviewView } from "./review";

export function SessionPage({ id }: { id: number }) {
  const s = useLoad(() => api.get<Session>(`/sessions/${id}`), [id]);
  const p = useLoad(() => (s.data ? api.get<Patient>(`/patients/${s.data.patient_id}`) : Promise.resolve(null)),
                    [s.data?.patient_id]);
  const session = s.data;
  const patient = p.data;
  return (
    <main class="page wide">
      <p class="crumbs">
        <Link href="/patients">Patients</Link> ›{" "}
        {session && <><Link href={`/patients/${session.patient_id}`}>{patient?.code ?? `Patient ${session.patient_id}`}</Link> ›{" "}</>}
        <span aria-current="page">Session #{id}</span>
      </p>
      <Problem error={s.error} />
      {session && !ENDED.has(session.state) && <LiveView session={session} patient={patient} onEnded={s.reload} />}
      {session && ENDED.has(session.state) && <ReviewView session={session} patient={patient} />}
    </main>
  );
}
