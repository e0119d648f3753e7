// Layout (header with navigation and the signed-in user) and the route table.
import { useEffect, useState } from "preact/hooks";
import { csrfToken, loginUrl, request, rememberLogin, signedInHint } from "../lib/api";
import type { LoginAnswer } from "../lib/rest";
import { DevicesPage } from "./pages/devices";
import { LoginPage } from "./pages/login";
import { PatientPage } from "./pages/patient";
import { PatientsPage } from "./pages/patients";
import { ReportPage } from "./pages/report";
import { SessionPage } from "./pages/session";
import { Link, match, navigate, path } from "./router";
import { signOut, user } from "./session-user";

function Header() {
  const u = user.value;
  const here = path.value;
  const current = (p: string) => (here.startsWith(p) ? "page" : undefined);
  return (
    <header class="top">
      <Link href="/patients" class="brand">CuffGuard</Link>
      {u && (
        <nav aria-label="Main">
          <Link href="/patients" aria-current={current("/patients")}>Patients</Link>
          <Link href="/devices" aria-current={current("/devices")}>Devices</Link>
        </nav>
      )}
      <span class="spacer" />
      {u && (
        <span class="who">
          <span>{u.display_name || u.email}</span>
          <button type="button" class="link-button" onClick={() => void signOut()}>Sign out</button>
        </span>
      )}
    </header>
  );
}

/** Without a CSRF token in this tab but with a remembered sign-in, ask the server whether the
 *  cookie is still good (GET /auth/me answers the token); otherwise go to /login. */
function useSignedIn(): boolean {
  const [ok, setOk] = useState(csrfToken() !== null && user.value !== null);
  useEffect(() => {
    if (ok) return;
    if (user.value === null && !signedInHint()) { navigate(loginUrl(), true); return; }
    let live = true;
    request<Partial<LoginAnswer>>("GET", "/auth/me", undefined, { redirectOn401: false })
      .then((ans) => {
        if (!live) return;
        if (ans?.csrf_token && ans.user) {
          rememberLogin(ans.csrf_token, ans.user);
          user.value = ans.user;
          setOk(true);
        } else navigate(loginUrl(), true);
      })
      .catch(() => live && navigate(loginUrl(), true));
    return () => { live = false; };
  }, [ok, user.value]);
  return ok && user.value !== null;
}

function Routes() {
  const p = path.value;
  let m: Record<string, string> | null;
  if ((m = match("/patients/:id", p))) return <PatientPage id={Number(m.id)} />;
  if ((m = match("/sessions/:id/report", p))) return <ReportPage id={Number(m.id)} />;
  if ((m = match("/sessions/:id", p))) return <SessionPage id={Number(m.id)} />;
  if (match("/devices", p)) return <DevicesPage />;
  if (match("/patients", p) || p === "/" || p === "") return <PatientsPage />;
  return (
    <main class="page"><h1>Not found</h1><p>No page at <code>{p}</code>. <Link href="/patients">Patients</Link></p></main>
  );
}

function Guarded() {
  const ok = useSignedIn();
  if (!ok) return <main class="page"><p class="muted" role="status">Checking sign-in…</p></main>;
  return <Routes />;
}

export function App() {
  const isLogin = path.value.startsWith("/login");
  const isReport = match("/sessions/:id/report", path.value) !== null;
  return (
    <>
      <a class="skip" href="#content">Skip to content</a>
      {!isReport && <Header />}
      <div id="content">{isLogin ? <LoginPage /> : <Guarded />}</div>
    </>
  );
}
