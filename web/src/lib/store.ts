// "Newest state wins": frames overwrite each other, readers take the newest when they draw (one
// animation frame, at most 30 a second), so a slow tab never queues frames up. Frames that
// carry a sequence number older than the newest one are dropped.
export class Latest<T> {
  private value: T | null = null;
  private version = 0;
  private seen = 0;
  private lastSeq = -Infinity;

  /** Offer a frame; `seq` (when given) must increase or the frame is ignored. */
  put(value: T, seq?: number): boolean {
    if (seq !== undefined) {
      if (seq <= this.lastSeq) return false;
      this.lastSeq = seq;
    }
    this.value = value;
    this.version += 1;
    return true;
  }

  /** The newest value, whether or not it was read before. */
  get(): T | null { return this.value; }

  /** The newest value if it arrived since the last `take()`, else null. */
  take(): T | null {
    if (this.seen === this.version) return null;
    this.seen = this.version;
    return this.value;
  }

  /** Forget the sequence (after a reconnect the server may restart its numbering). */
  resetSeq(): void { this.lastSeq = -Infinity; }
}

/** Run `draw` on animation frames, at most `maxFps` times a second (the server sends 30 frames a
 *  second, so drawing faster shows nothing new; a browser without a GPU draws canvases in software,
 *  and a 60 Hz redraw can take a core from the robot's computer). Returns a stop function. */
export function animate(draw: (now: number) => void, maxFps = 30): () => void {
  let id = 0;
  let running = true;
  let last = -Infinity;
  const period = 1000 / maxFps - 1;  // a little slack: a 60 Hz screen then draws every other refresh
  const tick = (now: number) => {
    if (!running) return;
    if (now - last >= period) {
      last = now;
      draw(now);
    }
    id = requestAnimationFrame(tick);
  };
  id = requestAnimationFrame(tick);
  return () => { running = false; cancelAnimationFrame(id); };
}
