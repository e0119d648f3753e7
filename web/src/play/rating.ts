// The 0–10 exertion prompt: our own neutral wording (not a licensed scale's anchors), eleven big
// buttons, keys 0–9, and "1" then "0" for 10 (a lone "1" counts after a short pause).

export const ANCHORS: Record<number, string> = {
  0: "no effort",
  2: "a little effort",
  4: "some effort",
  6: "quite a lot of effort",
  8: "a great deal of effort",
  10: "as much effort as I can imagine",
};

export class RatingPrompt {
  private readonly root: HTMLElement;
  private pendingOne: ReturnType<typeof setTimeout> | null = null;
  private openSince = 0;

  constructor(parent: HTMLElement, private readonly onRate: (value: number) => void) {
    this.root = document.createElement("div");
    this.root.className = "rating";
    this.root.hidden = true;
    this.root.setAttribute("role", "dialog");
    this.root.setAttribute("aria-modal", "true");
    this.root.setAttribute("aria-labelledby", "rating-q");
    const q = document.createElement("h2");
    q.id = "rating-q";
    q.textContent = "How much effort does your arm feel right now?";
    const hint = document.createElement("p");
    hint.textContent = "Choose 0 (no effort) to 10 (as much effort as you can imagine). Keys 0–9, or 1 then 0 for 10.";
    const row = document.createElement("div");
    row.className = "rating-buttons";
    for (let v = 0; v <= 10; v++) {
      const b = document.createElement("button");
      b.type = "button";
      b.dataset.value = String(v);
      const n = document.createElement("span");
      n.className = "n";
      n.textContent = String(v);
      b.append(n);
      if (ANCHORS[v]) {
        const a = document.createElement("span");
        a.className = "anchor";
        a.textContent = ANCHORS[v]!;
        b.append(a);
      }
      b.setAttribute("aria-label", ANCHORS[v] ? `${v}: ${ANCHORS[v]}` : String(v));
      b.addEventListener("click", () => this.choose(v));
      row.append(b);
    }
    this.root.append(q, hint, row);
    parent.append(this.root);
    addEventListener("keydown", (ev) => this.key(ev));
  }

  get open(): boolean { return !this.root.hidden; }

  show(): void {
    if (this.open) return;
    this.root.hidden = false;
    this.openSince = performance.now();
    this.root.querySelector<HTMLButtonElement>("button")?.focus();
  }

  hide(): void {
    this.root.hidden = true;
    if (this.pendingOne) clearTimeout(this.pendingOne);
    this.pendingOne = null;
  }

  private choose(v: number): void {
    this.hide();
    this.onRate(v);
  }

  private key(ev: KeyboardEvent): void {
    if (!this.open || !/^[0-9]$/.test(ev.key)) return;
    // Ignore keys typed in the instant the prompt appears (they were meant for the game).
    if (performance.now() - this.openSince < 250) return;
    ev.preventDefault();
    const d = Number(ev.key);
    if (this.pendingOne) {
      clearTimeout(this.pendingOne);
      this.pendingOne = null;
      if (d === 0) { this.choose(10); return; }
      this.choose(1);
      return;
    }
    if (d === 1) {
      this.pendingOne = setTimeout(() => { this.pendingOne = null; this.choose(1); }, 700);
      return;
    }
    this.choose(d);
  }
}
