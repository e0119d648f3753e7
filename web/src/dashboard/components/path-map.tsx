// The path on the fatigue map, one small board per axial-rotation layer the player visited: the
// player's path over plane of elevation × elevation, each step coloured by how fast the protected
// groups fatigued there (blue = resting, yellow → red = fatiguing fast).
import { useEffect, useRef } from "preact/hooks";
import { LIMITS_DEG } from "../../lib/board";

interface Props { x: number[]; y: number[]; layer: number[]; rate: number[]; nLayers?: number }

const rad = (d: number) => (d * Math.PI) / 180;

function colour(v: number): string {
  const t = Math.min(1, Math.max(0, v));
  if (t < 0.5) return `rgb(${Math.round(80 + t * 2 * 175)}, ${Math.round(140 + t * 2 * 80)}, ${Math.round(230 - t * 2 * 200)})`;
  return `rgb(255, ${Math.round(220 - (t - 0.5) * 2 * 180)}, 30)`;
}

function LayerMap({ pts, title }: { pts: [number, number, number][]; title: string }) {
  const ref = useRef<HTMLCanvasElement>(null);
  useEffect(() => {
    const c = ref.current;
    const ctx = c?.getContext("2d");
    if (!c || !ctx) return;
    const w = (c.width = 240), h = (c.height = 216);
    ctx.fillStyle = "#1d1b26";
    ctx.fillRect(0, 0, w, h);
    const [x0, x1] = LIMITS_DEG.pe.map(rad) as [number, number];
    const [y0, y1] = LIMITS_DEG.se.map(rad) as [number, number];
    const px = (x: number) => ((x - x0) / (x1 - x0)) * w;
    const py = (y: number) => (1 - (y - y0) / (y1 - y0)) * h;
    ctx.strokeStyle = "rgba(255,255,255,0.12)";
    for (let d = -80; d <= 80; d += 40) { ctx.beginPath(); ctx.moveTo(px(rad(d)), 0); ctx.lineTo(px(rad(d)), h); ctx.stroke(); }
    for (let d = 0; d <= 144; d += 36) { ctx.beginPath(); ctx.moveTo(0, py(rad(d))); ctx.lineTo(w, py(rad(d))); ctx.stroke(); }
    ctx.lineWidth = 2;
    for (let i = 1; i < pts.length; i++) {
      const [ax, ay] = pts[i - 1]!;
      const [bx, by, r] = pts[i]!;
      ctx.strokeStyle = colour(r);
      ctx.beginPath(); ctx.moveTo(px(ax), py(ay)); ctx.lineTo(px(bx), py(by)); ctx.stroke();
    }
  }, [pts]);
  return (
    <figure class="layer-map">
      <canvas ref={ref} role="img" aria-label={`Path on the board, ${title}`} />
      <figcaption>{title} · {pts.length} samples</figcaption>
    </figure>
  );
}

export function PathMap({ x, y, layer, rate }: Props) {
  const finite = rate.filter(Number.isFinite);
  const top = finite.length ? [...finite].sort((a, b) => a - b)[Math.floor(finite.length * 0.98)]! : 1;
  const by = new Map<number, [number, number, number][]>();
  for (let i = 0; i < x.length; i++) {
    if (!Number.isFinite(x[i]) || !Number.isFinite(y[i])) continue;
    const l = Number.isFinite(layer[i]) ? layer[i]! : 0;
    if (!by.has(l)) by.set(l, []);
    by.get(l)!.push([x[i]!, y[i]!, top > 0 ? Math.max(0, rate[i] ?? 0) / top : 0]);
  }
  // The nine layers with the most samples, in layer order (a session rarely uses more).
  const layers = [...by.keys()].sort((a, b) => by.get(b)!.length - by.get(a)!.length).slice(0, 9).sort((a, b) => a - b);
  if (!layers.length) return <p class="muted">No positions stored.</p>;
  return (
    <div class="layer-maps">
      {layers.map((l) => <LayerMap key={l} pts={by.get(l)!} title={`layer ${l + 1}`} />)}
      <p class="legend small">x: plane of elevation −80°…80° · y: elevation 0°…144° · colour: fatigue rate
        (blue resting → red fastest)</p>
    </div>
  );
}
