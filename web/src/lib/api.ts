// The REST client: relative URLs (works behind any host or proxy), the session cookie, and the
// CSRF token from the login answer (kept in sessionStorage: a reload keeps it, other sites never
// see it). Who signed in is also kept in localStorage as a hint, so a new tab asks GET /auth/me
// for its own token instead of sending the clinician to /login (and a signed-out browser is sent
// straight to /login without a failing request). A 401 sends the browser to /login?next=<here>.
import type { ApiErrorBody } from "./rest";

const CSRF_KEY = "cg.csrf";
const USER_KEY = "cg.user";

export class ApiError extends Error {
  constructor(readonly status: number, readonly body: ApiErrorBody | null, message: string) {
    super(message);
  }
  /** FastAPI validation errors (422) as `field → message`. */
  fieldErrors(): Record<string, string> {
    const out: Record<string, string> = {};
    const detail = this.body?.detail;
    if (Array.isArray(detail)) {
      for (const d of detail) {
        const loc = (d.loc ?? []).filter((p) => p !== "body").join(".");
        out[loc || "_"] = d.msg ?? String(d);
      }
    } else if (typeof detail === "string") {
      out._ = detail;
    }
    return out;
  }
}

export function csrfToken(): string | null {
  try { return sessionStorage.getItem(CSRF_KEY); } catch { return null; }
}

export function rememberLogin(token: string, user: unknown): void {
  sessionStorage.setItem(CSRF_KEY, token);
  localStorage.setItem(USER_KEY, JSON.stringify(user));
}

export function forgetLogin(): void {
  sessionStorage.removeItem(CSRF_KEY);
  localStorage.removeItem(USER_KEY);
}

/** The user who signed in last in this browser (a hint: the cookie decides). */
export function rememberedUser<T>(): T | null {
  try {
    const raw = localStorage.getItem(USER_KEY);
    return raw ? (JSON.parse(raw) as T) : null;
  } catch { return null; }
}

/** True when the server's readable `cg_signed_in` hint cookie is here (set at sign-in beside the
 *  HttpOnly session cookie, cleared at sign-out): worth asking GET /auth/me before /login. */
export function signedInHint(): boolean {
  return document.cookie.split(";").some((c) => c.trim().startsWith("cg_signed_in="));
}

/** Where to sign in from the current page (and come back afterwards). */
export function loginUrl(): string {
  const here = location.pathname + location.search;
  return here.startsWith("/login") ? "/login" : `/login?next=${encodeURIComponent(here)}`;
}

let onUnauthorized: () => void = () => { location.assign(loginUrl()); };
/** The dashboard routes a 401 through its router instead of a full page load. */
export function setUnauthorizedHandler(fn: () => void): void { onUnauthorized = fn; }

function message(status: number, body: ApiErrorBody | null): string {
  const d = body?.detail;
  if (typeof d === "string") return d;
  if (Array.isArray(d) && d[0]) return d.map((x) => x.msg).join("; ");
  return `HTTP ${status}`;
}

export async function request<T>(method: string, path: string, body?: unknown,
                                 opts: { redirectOn401?: boolean } = {}): Promise<T> {
  const headers: Record<string, string> = { Accept: "application/json" };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const token = csrfToken();
  if (method !== "GET" && token) headers["X-CSRF-Token"] = token;
  const res = await fetch(`/api/v1${path}`, {
    method, headers, credentials: "same-origin",
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  if (res.status === 401 && opts.redirectOn401 !== false) {
    forgetLogin();
    onUnauthorized();
  }
  if (!res.ok) {
    let parsed: ApiErrorBody | null = null;
    try { parsed = (await res.json()) as ApiErrorBody; } catch { /* not JSON */ }
    throw new ApiError(res.status, parsed, message(res.status, parsed));
  }
  if (res.status === 204) return undefined as T;
  const type = res.headers.get("content-type") ?? "";
  return (type.includes("json") ? await res.json() : await res.text()) as T;
}

export const api = {
  get: <T>(path: string) => request<T>("GET", path),
  post: <T>(path: string, body?: unknown) => request<T>("POST", path, body ?? {}),
  patch: <T>(path: string, body: unknown) => request<T>("PATCH", path, body),
  put: <T>(path: string, body: unknown) => request<T>("PUT", path, body),
  del: <T>(path: string) => request<T>("DELETE", path),
};

/** Download a server file (CSV/JSON export) through fetch so the cookie and errors are handled. */
export async function download(path: string, filename: string): Promise<void> {
  const res = await fetch(`/api/v1${path}`, { credentials: "same-origin" });
  if (res.status === 401) { forgetLogin(); onUnauthorized(); }
  if (!res.ok) throw new ApiError(res.status, null, `export failed: HTTP ${res.status}`);
  const url = URL.createObjectURL(await res.blob());
  const a = document.createElement("a");
  a.href = url;
  a.download = filename;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}
