// Sign in with labelled Email and Password inputs; back to ?next= afterwards.
// The form posts natively to POST /login (api/routes/login_form.py): a full page load that works
// before this script runs and lands on the page asked for with the session cookies set; the app then
// gets its CSRF token from GET /auth/me (see useSignedIn in app.tsx). Errors come back as ?error=.
import { useSignal } from "@preact/signals";
import { forgetLogin } from "../../lib/api";
import { query } from "../router";

const ERRORS: Record<string, string> = {
  credentials: "Email or password is not right.",
  rate: "Too many failed sign-ins. Please wait a few minutes and try again.",
  missing: "Please enter your email and password.",
};

function nextPath(): string {
  const next = new URLSearchParams(query.value).get("next") ?? "";
  // Only same-site paths: never redirect to another origin (the server checks this too).
  return next.startsWith("/") && !next.startsWith("//") && !next.startsWith("/login") ? next : "/patients";
}

export function LoginPage() {
  const busy = useSignal(false);
  const code = new URLSearchParams(query.value).get("error");
  const error = code ? (ERRORS[code] ?? "Sign-in failed. Please try again.") : "";
  const submit = () => {
    forgetLogin(); // a token of an earlier sign-in in this tab must not outlive it
    busy.value = true; // the browser now loads the answer page
  };
  return (
    <main class="page narrow">
      <h1>Sign in</h1>
      <form class="card form" method="post" action="/login" onSubmit={submit}
            aria-describedby={error ? "login-error" : undefined}>
        <input type="hidden" name="next" value={nextPath()} />
        <label for="login-email">Email</label>
        <input id="login-email" type="email" name="email" autocomplete="username" required />
        <label for="login-password">Password</label>
        <input id="login-password" type="password" name="password" autocomplete="current-password" required />
        {error && <p id="login-error" class="error" role="alert">{error}</p>}
        <button type="submit" class="primary" disabled={busy.value}>{busy.value ? "Signing in…" : "Sign in"}</button>
      </form>
    </main>
  );
}
