// A tiny history-API router: the path is a signal, <Link> and navigate() push history entries,
// the back button pops them. The server answers index.html for every app route (api/app.py).
import { signal } from "@preact/signals";
import type { ComponentChildren } from "preact";

export const path = signal(location.pathname);
export const query = signal(location.search);

export function navigate(to: string, replace = false): void {
  if (to === location.pathname + location.search) return;
  if (replace) history.replaceState(null, "", to);
  else history.pushState(null, "", to);
  path.value = location.pathname;
  query.value = location.search;
  window.scrollTo(0, 0);
}

addEventListener("popstate", () => {
  path.value = location.pathname;
  query.value = location.search;
});

interface Props { href: string; children: ComponentChildren; class?: string; "aria-current"?: "page" | undefined;
                 target?: string; rel?: string }

export function Link({ href, children, ...rest }: Props) {
  const onClick = (ev: MouseEvent) => {
    if (ev.button !== 0 || ev.metaKey || ev.ctrlKey || ev.shiftKey || ev.altKey) return;
    ev.preventDefault();
    navigate(href);
  };
  return <a href={href} onClick={onClick} {...rest}>{children}</a>;
}

/** Match `/sessions/:id/report` style patterns; returns the named parts or null. */
export function match(pattern: string, p: string): Record<string, string> | null {
  const a = pattern.split("/").filter(Boolean);
  const b = p.replace(/\/+$/, "").split("/").filter(Boolean);
  if (a.length !== b.length) return null;
  const out: Record<string, string> = {};
  for (let i = 0; i < a.length; i++) {
    const part = a[i]!;
    if (part.startsWith(":")) out[part.slice(1)] = decodeURIComponent(b[i]!);
    else if (part !== b[i]) return null;
  }
  return out;
}
