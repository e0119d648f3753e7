// Sign in with labelled Email and Password inputs; back to ?next= afterwards.
import { useSignal } from "@preact/signals";
import { ApiError } from "../../lib/api";
import { navigate, query } from "../router";
import { signIn } from "../session-user";

function nextPath(): string {
  const next = new URLSearchParams(query.value).get("next") ?? "";
  // Only same-site paths: never redirect to another origin.
  return next.startsWith("/") && !next.startsWith("//") && !next.startsWith("/login") ? next : "/patients";
}

export function LoginPage() {
  const email = useSignal("");
  const password = useSignal("");
  const error = useSignal("");
  const busy = useSignal(false);
  const submit = async (ev: Event) => {
    ev.preventDefault();
    busy.value = true;
    error.value = "";
    try {
      await signIn(email.value.trim(), password.value);
      navigate(nextPath(), true);
    } catch (err) {
      error.value = err instanceof ApiError && err.status === 401
        ? "Email or password is not right." : `Sign-in failed: ${String((err as Error).message)}`;
    } finally {
      busy.value = false;
    }
  };
  return (
    <main class="page narrow">
      <h1>Sign in</h1>
      <form class="card form" onSubmit={submit} aria-describedby={error.value ? "login-error" : undefined}>
        <label for="login-email">Email</label>
        <input id="login-email" type="email" name="email" autocomplete="username" required
               value={email.value} onInput={(e) => (email.value = e.currentTarget.value)} />
        <label for="login-password">Password</label>
        <input id="login-password" type="password" name="password" autocomplete="current-password" required
               value={password.value} onInput={(e) => (password.value = e.currentTarget.value)} />
        {error.value && <p id="login-error" class="error" role="alert">{error.value}</p>}
        <button type="submit" class="primary" disabled={busy.value}>Sign in</button>
      </form>
    </main>
  );
}
