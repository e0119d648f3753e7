// The embedded 3D view (viser, proxied at /viz/<session>/), shown on request: WebGL in a browser
// without a GPU renders in software and can take a whole CPU core, which a clinician's laptop (or a
// machine that also runs the robot) needs for the live plots. The choice is remembered per browser;
// the link opens the same view in its own tab.
import { useSignal } from "@preact/signals";

const KEY = "cuffguard.show3d";

function remembered(): boolean {
  try { return localStorage.getItem(KEY) === "1"; } catch { return false; }
}

export function VizFrame({ sessionId, title }: { sessionId: number; title: string }) {
  const shown = useSignal(remembered());
  const url = `/viz/${sessionId}/`;
  const toggle = () => {
    shown.value = !shown.value;
    try { localStorage.setItem(KEY, shown.value ? "1" : "0"); } catch { /* private mode: not remembered */ }
  };
  return (
    <>
      <p class="controls">
        <button type="button" aria-pressed={shown.value} onClick={toggle}>
          {shown.value ? "Hide 3D view" : "Show 3D view"}</button>
        <a href={url} target="_blank" rel="noopener">Open the 3D view in a new tab</a>
      </p>
      {shown.value && <iframe class="viz" src={url} title={title} />}
    </>
  );
}
