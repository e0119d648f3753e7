// Small shared pieces: data loading with error display, form fields with inline errors.
import type { ComponentChildren } from "preact";
import { useCallback, useEffect, useState } from "preact/hooks";

export interface Loaded<T> { data: T | null; error: string | null; reload: () => void }

/** Load once (and on `reload()`); errors are shown, a 401 already went to /login. */
export function useLoad<T>(load: () => Promise<T>, deps: unknown[]): Loaded<T> {
  const [data, setData] = useState<T | null>(null);
  const [error, setError] = useState<string | null>(null);
  const [n, setN] = useState(0);
  useEffect(() => {
    let live = true;
    load().then((d) => { if (live) { setData(d); setError(null); } })
      .catch((e: Error) => { if (live) setError(e.message); });
    return () => { live = false; };
  }, [...deps, n]);
  const reload = useCallback(() => setN((x) => x + 1), []);
  return { data, error, reload };
}

export function Problem({ error }: { error: string | null }) {
  return error ? <p class="error" role="alert">{error}</p> : null;
}

export function Field(props: { id: string; label: string; error?: string; hint?: string; warn?: string;
                               children: ComponentChildren }) {
  const { id, label, error, hint, warn, children } = props;
  return (
    <div class="field">
      <label for={id}>{label}</label>
      {children}
      {hint && <small id={`${id}-hint`} class="muted">{hint}</small>}
      {warn && <small id={`${id}-warn`} class="warn" role="status">{warn}</small>}
      {error && <small id={`${id}-error`} class="error">{error}</small>}
    </div>
  );
}

/** aria attributes linking an input to its hint / warning / error text. */
export function described(id: string, f: { error?: string; hint?: string; warn?: string }) {
  const ids = [f.hint && `${id}-hint`, f.warn && `${id}-warn`, f.error && `${id}-error`].filter(Boolean);
  return { "aria-invalid": f.error ? true : undefined, "aria-describedby": ids.length ? ids.join(" ") : undefined };
}
