// A WebSocket that reconnects: ws/wss and host from the page (works behind https proxies), backoff
// 0.5 s → 5 s, JSON in and out. Close codes 4401/4403/4404 (not signed in / not allowed / unknown)
// are final: reconnecting would not change the answer.
export type SocketStatus = "connecting" | "open" | "closed" | "final";

export interface SocketOptions<T> {
  onMessage: (msg: T) => void;
  onStatus?: (status: SocketStatus, code?: number) => void;
}

const FINAL_CODES = new Set([4401, 4403, 4404]);

export function wsUrl(path: string): string {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  return `${proto}//${location.host}${path}`;
}

export class LiveSocket<T, Out = never> {
  private ws: WebSocket | null = null;
  private retry = 500;
  private timer: ReturnType<typeof setTimeout> | null = null;
  private closed = false;

  constructor(private readonly path: string, private readonly opts: SocketOptions<T>) {
    this.open();
  }

  private open(): void {
    this.opts.onStatus?.("connecting");
    const ws = new WebSocket(wsUrl(this.path));
    this.ws = ws;
    ws.onopen = () => {
      this.retry = 500;
      this.opts.onStatus?.("open");
    };
    ws.onmessage = (ev: MessageEvent) => {
      if (typeof ev.data !== "string") return;
      let msg: T;
      try { msg = JSON.parse(ev.data) as T; } catch { return; }
      this.opts.onMessage(msg);
    };
    ws.onclose = (ev: CloseEvent) => {
      if (this.ws !== ws) return;
      this.ws = null;
      if (this.closed) return;
      if (FINAL_CODES.has(ev.code)) {
        this.closed = true;
        this.opts.onStatus?.("final", ev.code);
        return;
      }
      this.opts.onStatus?.("closed", ev.code);
      this.timer = setTimeout(() => this.open(), this.retry);
      this.retry = Math.min(5000, this.retry * 2);
    };
  }

  /** Send JSON when connected; returns false (message dropped) otherwise. */
  send(msg: Out): boolean {
    if (this.ws?.readyState !== WebSocket.OPEN) return false;
    this.ws.send(JSON.stringify(msg));
    return true;
  }

  close(): void {
    this.closed = true;
    if (this.timer) clearTimeout(this.timer);
    this.ws?.close(1000);
    this.ws = null;
  }
}
