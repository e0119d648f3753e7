// uPlot in Preact: one chart per <Plot>, resized with its box. Either `data` (re-set when it
// changes) or `live` (a getter polled at ~10 Hz, for the live view). `markers` draws vertical
// lines with short labels on the time axis (events, ratings).
import { useEffect, useRef } from "preact/hooks";
import uPlot from "uplot";

export interface SeriesDef { label: string; color: string; dash?: number[]; width?: number; scale?: string;
                             points?: boolean }
export interface Marker { t: number; text: string; color?: string }

interface Props {
  title: string;
  series: SeriesDef[];
  data?: uPlot.AlignedData;
  live?: () => uPlot.AlignedData | null;
  markers?: Marker[];
  height?: number;
  yLabel?: string;
  /** y from `min` (default 0) to at least `atLeast`, growing with the data (×1.1 headroom). */
  y?: { min?: number; max?: number; atLeast?: number };
  y2?: { label: string; min: number; max: number };
  xLabel?: string;
  /** A caption instead of uPlot's legend (e.g. "purple infraspinatus · dashed = targets"). */
  caption?: string;
}

function drawMarkers(u: uPlot, markers: Marker[]): void {
  const ctx = u.ctx;
  const { top, height } = u.bbox;
  const dpr = uPlot.pxRatio;
  ctx.save();
  ctx.font = `${11 * dpr}px system-ui, sans-serif`;
  ctx.textBaseline = "top";
  const right = u.bbox.left + u.bbox.width;
  let lastX = -Infinity;
  for (const m of markers) {
    const x = Math.round(u.valToPos(m.t, "x", true));
    if (x < u.bbox.left || x > u.bbox.left + u.bbox.width) continue;
    ctx.strokeStyle = m.color ?? "#8a6d00";
    ctx.setLineDash([3 * dpr, 3 * dpr]);
    ctx.lineWidth = dpr;
    ctx.beginPath(); ctx.moveTo(x, top); ctx.lineTo(x, top + height); ctx.stroke();
    if (x - lastX > 60 * dpr) {
      ctx.fillStyle = m.color ?? "#5c4800";
      const w = ctx.measureText(m.text).width;
      const leftSide = x + 3 * dpr + w > right;  // near the right edge: label to the left of the line
      ctx.textAlign = leftSide ? "right" : "left";
      ctx.fillText(m.text, leftSide ? x - 3 * dpr : x + 3 * dpr, top + 2 * dpr);
      lastX = x;
    }
  }
  ctx.restore();
}

export function Plot(props: Props) {
  const box = useRef<HTMLDivElement>(null);
  const chart = useRef<uPlot | null>(null);
  const markers = useRef<Marker[]>(props.markers ?? []);
  markers.current = props.markers ?? [];

  useEffect(() => {
    const el = box.current;
    if (!el) return;
    const yr = props.y;
    const yRange: uPlot.Range.Function | undefined = yr === undefined ? undefined
      : (_u, _lo, hi) => [yr.min ?? 0, yr.max ?? Math.max(yr.atLeast ?? 0, Number.isFinite(hi) ? hi : 0, 1e-3) * 1.1];
    const scales: uPlot.Scales = { x: { time: false }, y: { auto: yr === undefined, range: yRange } };
    const axes: uPlot.Axis[] = [
      { label: props.xLabel ?? "time [s]", stroke: "#3d3a4a", grid: { stroke: "#e4e1ee" } },
      { label: props.yLabel, stroke: "#3d3a4a", grid: { stroke: "#e4e1ee" } },
    ];
    if (props.y2) {
      scales.y2 = { auto: false, range: [props.y2.min, props.y2.max] };
      axes.push({ scale: "y2", side: 1, label: props.y2.label, stroke: "#3d3a4a", grid: { show: false } });
    }
    const opts: uPlot.Options = {
      width: Math.max(200, el.clientWidth), height: props.height ?? 220,
      scales, axes, legend: { show: !props.caption },
      cursor: { drag: { x: true, y: false } },
      series: [{ label: "t [s]" }, ...props.series.map((s) => ({
        label: s.label, stroke: s.color, dash: s.dash, width: s.width ?? 2, scale: s.scale ?? "y",
        points: { show: s.points ?? false, size: 7, fill: s.color },
        paths: s.points ? () => null : undefined,
      }))],
      hooks: { draw: [(u: uPlot) => drawMarkers(u, markers.current)] },
    };
    const empty: uPlot.AlignedData = [[], ...props.series.map(() => [])];
    const u = new uPlot(opts, props.data ?? empty, el);
    chart.current = u;
    const canvas = el.querySelector("canvas");
    canvas?.setAttribute("role", "img");
    canvas?.setAttribute("aria-label", props.title);
    const ro = new ResizeObserver(() => u.setSize({ width: Math.max(200, el.clientWidth), height: props.height ?? 220 }));
    ro.observe(el);
    let timer: ReturnType<typeof setInterval> | null = null;
    if (props.live) {
      const get = props.live;
      timer = setInterval(() => { const d = get(); if (d) u.setData(d); }, 100);
    }
    return () => { ro.disconnect(); if (timer) clearInterval(timer); u.destroy(); chart.current = null; };
  }, [props.series.map((s) => s.label).join("|"), props.height]);

  useEffect(() => {
    if (props.data && chart.current) chart.current.setData(props.data);
  }, [props.data]);
  useEffect(() => { chart.current?.redraw(false, false); }, [props.markers]);

  return (
    <figure class="plot" aria-label={props.title}><div ref={box} />
      {props.caption && <figcaption class="legend small">{props.caption}</figcaption>}</figure>
  );
}
