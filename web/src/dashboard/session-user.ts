// Who is signed in (from the login answer, kept for this tab) and the sign-in/out calls.
import { signal } from "@preact/signals";
import { api, forgetLogin, rememberedUser, rememberLogin, setUnauthorizedHandler, loginUrl } from "../lib/api";
import type { LoginAnswer, User } from "../lib/rest";
import { navigate } from "./router";

export const user = signal<User | null>(rememberedUser<User>());

setUnauthorizedHandler(() => {
  user.value = null;
  navigate(loginUrl(), true);
});

export async function signIn(email: string, password: string): Promise<void> {
  const ans = await api.post<LoginAnswer>("/auth/login", { email, password });
  rememberLogin(ans.csrf_token, ans.user);
  user.value = ans.user;
}

export async function signOut(): Promise<void> {
  try { await api.post("/auth/logout"); } catch { /* signed out anyway */ }
  forgetLogin();
  user.value = null;
  navigate("/login");
}
