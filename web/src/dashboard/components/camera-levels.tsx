// Camera sessions: the torque-level fatigue M_F (Jang et al. 2017 three-compartment model on the
// camera's shoulder torque; stored as `mf_pct`, %MVC 0–100, drawn as a fraction 0–1) against the
// muscle-level fatigue of each protected group (`fatigue_<group>`, 0–1, the level that steers the
// game) over time, on one axis. Frames the camera could not use are gaps, never filled in.
import type uPlot from "uplot";
import { useMemo } from "preact/hooks";
import { label, SERIES, SERIES_NAMES } from "../../lib/format";
import type { SessionData } from "../session-data";
import { stride, thin } from "../session-data";
import { type Marker, Plot, type SeriesDef } from "./plot";

/** True for a session whose samples carry the torque level (a camera session on a skeleton device). */
export function hasTorqueLevel(d: SessionData): boolean { return d.has("mf_pct"); }

const gap = (v: number): number | null => (Number.isFinite(v) ? v : null);

export function cameraLevelsData(d: SessionData, groups: string[]): uPlot.AlignedData {
  const step = stride(d.rows.length);
  const t = thin(d.col("t_s"), step);
  const mf = thin(d.col("mf_pct"), step).map((v) => gap(v / 100));
  const muscle = groups.map((g) => thin(d.col(`fatigue_${g}`), step).map(gap));
  return [t, mf, ...muscle] as unknown as uPlot.AlignedData;
}

export function CameraLevels({ d, groups, markers }: { d: SessionData; groups: string[]; markers?: Marker[] }) {
  const data = useMemo(() => cameraLevelsData(d, groups), [d]);
  const mfColour = groups.length % SERIES.length;
  const series: SeriesDef[] = [
    { label: "M_F torque level (fraction)", color: SERIES[mfColour]!, width: 2.5 },
    ...groups.map((g, i) => ({ label: `${label(g)} muscle level`, color: SERIES[i % SERIES.length]! })),
  ];
  const caption = `${SERIES_NAMES[mfColour]} = torque-level fatigue M_F of the shoulder (camera torque, three-compartment `
    + `model; %MVC ÷ 100, so 0.3 = 30 %MVC) · ${groups.map((g, i) => `${SERIES_NAMES[i % SERIES_NAMES.length]} = `
    + `${label(g)}`).join(" · ")} (muscle-level fatigue 0–1, the estimate that steers the game) · gaps = camera frames `
    + "that could not be used";
  return (
    <section class="card" aria-labelledby="rcam-h">
      <h2 id="rcam-h" class="card-title">Camera session: torque-level against muscle-level fatigue</h2>
      <Plot title="Torque-level fatigue M_F as a fraction against the muscle-level fatigue of each protected group over time"
            series={series} data={data} markers={markers} height={240} caption={caption} yLabel="fatigue (0–1)"
            y={{ min: 0, atLeast: 0.1 }} />
    </section>
  );
}
