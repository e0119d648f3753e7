// The game board, drawn the same way for the patient (/play) and the clinician's mirror: the
// background slice of the current axial-rotation layer (purple = allowed, lighter = better;
// black = bad), the player (yellow, with a short trail), the enemy (red) and the bonus (green).
// Board coordinates: x = plane of elevation, y = shoulder elevation, both in radians (SI); the
// limits without a board are the thesis range of motion (Engbers 2025, Table II).

import type { WsBoard } from "../contracts";

export const LIMITS_DEG = { pe: [-80, 80], se: [0, 144], ar: [-80, 90] } as const;
export const toDeg = (rad: number): number => (rad * 180) / Math.PI;
const toRad = (deg: number): number => (deg * Math.PI) / 180;

/** A board slice as the server sends it (the generated `ws_board` contract, without its tag). */
export type BoardData = Omit<WsBoard, "type">;

export interface Pieces {
  player_xy: number[];
  enemy_xy: number[] | null;
  bonus_xy: number[] | null;
  layer: number;
  n_layers: number;
  score: number;
}

/** The layer bar's purple marks (CSS background): one equal segment per layer, purple where the layer
 *  has allowed cells now (the board's `layer_cells`), dark elsewhere. */
export function layerMarks(cells: number[]): string {
  const n = cells.length, stops: string[] = [];
  cells.forEach((c, k) => {
    const colour = c > 0 ? "#8e6cd9" : "#3a3550";
    stops.push(`${colour} ${(k / n) * 100}%`, `${colour} ${((k + 1) / n) * 100}%`);
  });
  return `linear-gradient(to right, ${stops.join(", ")})`;
}

/** Paint a layer bar element (the patient's page, the clinician's mirror) with the marks; its
 *  `data-purple` lists the marked layers (what a test or a screen reader can read). */
export function markLayerBar(bar: HTMLElement, cells: number[]): void {
  bar.style.background = layerMarks(cells);
  bar.dataset.purple = cells.flatMap((c, k) => (c > 0 ? [k] : [])).join(" ");
}

/** Where on the layer bar layer `layer` of `n` is [%]: the middle of its own mark. */
export function layerMarkPos(layer: number, n: number): string {
  return `${((layer + 0.5) / Math.max(1, n)) * 100}%`;
}

interface Extent { x0: number; x1: number; y0: number; y1: number }

function extent(b: BoardData | null): Extent {
  const pe = b?.plane_elv_rad ?? [];
  const se = b?.shoulder_elv_rad ?? [];
  if (pe.length < 2 || se.length < 2) {
    return { x0: toRad(LIMITS_DEG.pe[0]), x1: toRad(LIMITS_DEG.pe[1]),
             y0: toRad(LIMITS_DEG.se[0]), y1: toRad(LIMITS_DEG.se[1]) };
  }
  const dx = (pe[pe.length - 1]! - pe[0]!) / (pe.length - 1) / 2;
  const dy = (se[se.length - 1]! - se[0]!) / (se.length - 1) / 2;
  return { x0: pe[0]! - dx, x1: pe[pe.length - 1]! + dx, y0: se[0]! - dy, y1: se[se.length - 1]! + dy };
}

/** Purple for allowed cells: darker (#6a3cb4) to lighter (#c09cff) with the intensity, always
 *  clearly apart from the near-black of bad cells. */
function purple(intensity: number): [number, number, number] {
  const t = Math.min(1, Math.max(0, intensity));
  return [106 + t * (192 - 106), 60 + t * (156 - 60), 180 + t * (255 - 180)];
}

export class BoardRenderer {
  private readonly ctx: CanvasRenderingContext2D;
  private board: BoardData | null = null;
  private background: HTMLCanvasElement | null = null;
  private trail: [number, number][] = [];
  private ext: Extent = extent(null);

  constructor(readonly canvas: HTMLCanvasElement, private readonly opts: { big?: boolean } = {}) {
    const ctx = canvas.getContext("2d");
    if (!ctx) throw new Error("2D canvas is not available");
    this.ctx = ctx;
  }

  setBoard(b: BoardData): void {
    this.board = b;
    this.ext = extent(b);
    const rows = b.allowed.length;
    const cols = b.allowed[0]?.length ?? 0;
    if (!rows || !cols) { this.background = null; return; }
    const bg = document.createElement("canvas");
    bg.width = cols;
    bg.height = rows;
    const g = bg.getContext("2d");
    if (!g) return;
    const img = g.createImageData(cols, rows);
    for (let r = 0; r < rows; r++) {
      for (let c = 0; c < cols; c++) {
        const i = ((rows - 1 - r) * cols + c) * 4; // row 0 = lowest elevation = bottom
        const ok = b.allowed[r]?.[c] ? true : false;
        const [R, G, B] = ok ? purple(b.intensity[r]?.[c] ?? 0.5) : [12, 10, 16];
        img.data[i] = R; img.data[i + 1] = G; img.data[i + 2] = B; img.data[i + 3] = 255;
      }
    }
    g.putImageData(img, 0, 0);
    this.background = bg;
  }

  hasBoard(): boolean { return this.board !== null; }

  /** Canvas pixel (CSS px, relative to the canvas) → board radians [pe, se]. */
  toBoard(px: number, py: number): [number, number] {
    const r = this.canvas.getBoundingClientRect();
    const { x0, x1, y0, y1 } = this.ext;
    const fx = Math.min(1, Math.max(0, px / Math.max(1, r.width)));
    const fy = Math.min(1, Math.max(0, py / Math.max(1, r.height)));
    return [x0 + fx * (x1 - x0), y1 - fy * (y1 - y0)];
  }

  private toPixel(x: number, y: number, w: number, h: number): [number, number] {
    const { x0, x1, y0, y1 } = this.ext;
    return [((x - x0) / (x1 - x0)) * w, (1 - (y - y0) / (y1 - y0)) * h];
  }

  /** Match the backing store to the displayed size (sharp on high-DPI screens). */
  private fit(): [number, number] {
    const dpr = window.devicePixelRatio || 1;
    const r = this.canvas.getBoundingClientRect();
    const w = Math.max(1, Math.round(r.width * dpr));
    const h = Math.max(1, Math.round(r.height * dpr));
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    return [w, h];
  }

  draw(p: Pieces | null, now = performance.now()): void {
    const [w, h] = this.fit();
    const ctx = this.ctx;
    const unit = Math.max(4, Math.min(w, h) / (this.opts.big ? 40 : 48));
    ctx.imageSmoothingEnabled = false;
    if (this.background) ctx.drawImage(this.background, 0, 0, w, h);
    else { ctx.fillStyle = "#1d1b26"; ctx.fillRect(0, 0, w, h); }
    this.grid(ctx, w, h);
    if (!p) return;
    const [px, py] = this.toPixel(p.player_xy[0] ?? 0, p.player_xy[1] ?? 0, w, h);
    this.trail.push([px, py]);
    if (this.trail.length > 45) this.trail.shift();
    ctx.strokeStyle = "rgba(255, 214, 102, 0.55)";
    ctx.lineWidth = unit / 3;
    ctx.beginPath();
    this.trail.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
    ctx.stroke();
    if (p.bonus_xy) {
      const [bx, by] = this.toPixel(p.bonus_xy[0]!, p.bonus_xy[1]!, w, h);
      const pulse = 1 + 0.15 * Math.sin(now / 200);
      this.dot(bx, by, unit * 0.9 * pulse, "#3ddc84", "#0b3d20");
    }
    if (p.enemy_xy) {
      const [ex, ey] = this.toPixel(p.enemy_xy[0]!, p.enemy_xy[1]!, w, h);
      this.dot(ex, ey, unit * 1.1, "#ff5a5a", "#4a0d0d");
    }
    this.dot(px, py, unit * 1.3, "#ffd23f", "#3b2a00");
    this.canvas.dataset.x = px.toFixed(1);
    this.canvas.dataset.y = py.toFixed(1);
  }

  private dot(x: number, y: number, r: number, fill: string, stroke: string): void {
    const ctx = this.ctx;
    ctx.beginPath();
    ctx.arc(x, y, r, 0, 2 * Math.PI);
    ctx.fillStyle = fill;
    ctx.fill();
    ctx.lineWidth = Math.max(1.5, r / 4);
    ctx.strokeStyle = stroke;
    ctx.stroke();
  }

  private grid(ctx: CanvasRenderingContext2D, w: number, h: number): void {
    ctx.strokeStyle = "rgba(255,255,255,0.08)";
    ctx.lineWidth = 1;
    for (let deg = -80; deg <= 80; deg += 20) {
      const [x] = this.toPixel(toRad(deg), 0, w, h);
      ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, h); ctx.stroke();
    }
    for (let deg = 0; deg <= 144; deg += 24) {
      const [, y] = this.toPixel(0, toRad(deg), w, h);
      ctx.beginPath(); ctx.moveTo(0, y); ctx.lineTo(w, y); ctx.stroke();
    }
  }
}
