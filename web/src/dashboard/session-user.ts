// Who is signed in (from GET /auth/me after the sign-in form, kept for this tab) and signing out.
import { signal } from "@preact/signals";
import { api, forgetLogin, rememberedUser, setUnauthorizedHandler, loginUrl } from "../lib/api";
import type { User } from "../lib/rest";
import { navigate } from "./router";

export const user = signal<User | null>(rememberedUser<User>());

setUnauthorizedHandler(() => {
  user.value = null;
  navigate(loginUrl(), true);
});

export async function signOut(): Promise<void> {
  try { await api.post("/auth/logout"); } catch { /* signed out anyway */ }
  forgetLogin();
  user.value = null;
  navigate("/login");
}
