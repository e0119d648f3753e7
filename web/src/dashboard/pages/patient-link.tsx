// The patient's join link: made on request (POST /sessions/{id}/join), shown with a copy button.
import { useSignal } from "@preact/signals";
import { api } from "../../lib/api";
import type { JoinAnswer } from "../../lib/rest";

const key = (id: number) => `cg.join.${id}`;

async function copy(text: string): Promise<boolean> {
  try {
    await navigator.clipboard.writeText(text);
    return true;
  } catch {
    const area = document.createElement("textarea");
    area.value = text;
    document.body.append(area);
    area.select();
    const ok = document.execCommand("copy");
    area.remove();
    return ok;
  }
}

export function PatientLink({ sessionId }: { sessionId: number }) {
  const url = useSignal<string | null>(sessionStorage.getItem(key(sessionId)));
  const note = useSignal("");
  const make = async () => {
    try {
      const ans = await api.post<JoinAnswer>(`/sessions/${sessionId}/join`);
      url.value = new URL(ans.url, location.origin).href;
      sessionStorage.setItem(key(sessionId), url.value);
      note.value = "";
    } catch (e) {
      note.value = `Could not make the link: ${(e as Error).message}`;
    }
  };
  return (
    <div class="patient-link">
      <h2 class="card-title">Patient link</h2>
      {!url.value && <button type="button" onClick={() => void make()}>Make patient link</button>}
      {url.value && (
        <>
          <label for="join-url" class="small">Send this to the patient (works until the session ends)</label>
          <div class="row">
            <input id="join-url" readOnly value={url.value} onFocus={(e) => e.currentTarget.select()} />
            <button type="button" class="primary"
                    onClick={async () => { note.value = (await copy(url.value!)) ? "Copied." : "Copy failed: select the link and copy it."; }}>
              Copy patient link
            </button>
          </div>
          <a href={url.value} target="_blank" rel="noopener" class="small">Open the game in a new tab</a>
        </>
      )}
      <p class="small" role="status">{note.value}</p>
    </div>
  );
}
