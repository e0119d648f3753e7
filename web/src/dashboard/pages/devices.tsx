// The devices on the bus (refreshed every two seconds) and a live check of one: its shoulder
// angles as a dot on the board, interaction force and robot mode, from WS /api/v1/devices/{id}/live.
import { useSignal } from "@preact/signals";
import { useEffect, useMemo } from "preact/hooks";
import { api } from "../../lib/api";
import type { WsDeviceState, WsError } from "../../contracts";
import { deg, when } from "../../lib/format";
import type { DeviceSummary } from "../../lib/rest";
import { Latest } from "../../lib/store";
import { LiveSocket } from "../../lib/ws";
import { Problem, useLoad } from "../components/common";
import { Mirror, type MirrorSource } from "../components/mirror";
import { navigate, query } from "../router";

function DeviceCheck({ id }: { id: string }) {
  const latest = useMemo(() => new Latest<WsDeviceState>(), [id]);
  const snap = useSignal<WsDeviceState | null>(null);
  const problem = useSignal<string | null>(null);
  useEffect(() => {
    const sock = new LiveSocket<WsDeviceState | WsError>(`/api/v1/devices/${encodeURIComponent(id)}/live`, {
      onMessage: (m) => { if (m.type === "error") problem.value = m.detail; else latest.put(m, m.seq); },
    });
    const t = setInterval(() => { snap.value = latest.get(); }, 100);
    return () => { clearInterval(t); sock.close(); };
  }, [id]);
  const source: MirrorSource = useMemo(() => ({
    board: () => null,
    pieces: () => {
      const a = latest.get()?.angles_rad;
      return a ? { player_xy: [a[0]!, a[1]!], enemy_xy: null, bonus_xy: null, layer: 0, n_layers: 1, score: 0 } : null;
    },
  }), [latest]);
  const s = snap.value;
  const w = s?.wrench;
  return (
    <section class="card device-check" aria-labelledby="check-h">
      <h2 id="check-h" class="card-title">Live check: {id}</h2>
      <Problem error={problem.value} />
      <div class="cols">
        <div><Mirror source={source} label={`Shoulder angles of ${id} on the board`} id="board" /></div>
        <dl class="facts readout">
          <dt>Status</dt><dd class={s?.online ? "online" : "offline"}>{s ? (s.online ? "online" : "offline") : "waiting"}</dd>
          <dt>Plane of elevation</dt><dd id="pe">{deg(s?.angles_rad?.[0], 1)}</dd>
          <dt>Elevation</dt><dd id="se">{deg(s?.angles_rad?.[1], 1)}</dd>
          <dt>Axial rotation</dt><dd id="ar">{deg(s?.angles_rad?.[2], 1)}</dd>
          <dt>Interaction force</dt><dd>{w ? `${Math.hypot(w[0]!, w[1]!, w[2]!).toFixed(1)} N` : "–"}</dd>
          <dt>Robot mode</dt><dd>{s?.robot_mode ?? "–"}</dd>
          <dt>Sequence</dt><dd>{s ? s.seq : "–"}</dd>
        </dl>
      </div>
    </section>
  );
}

// A robot's set-up (brace mount, where the patient sits) turns its flange pose into shoulder angles;
// one that reports none is read with the lab's defaults, which the clinician should know.
const SETUP_TEXT: Record<string, string> = {
  reported: "reported by the robot",
  none: "not reported: sessions use the lab defaults",
  pending: "waiting for the robot's info",
};

export function DevicesPage() {
  const list = useLoad(() => api.get<DeviceSummary[]>("/devices"), []);
  useEffect(() => {
    const t = setInterval(list.reload, 2000);
    return () => clearInterval(t);
  }, []);
  const selected = new URLSearchParams(query.value).get("device");
  return (
    <main class="page">
      <h1>Devices</h1>
      <Problem error={list.error} />
      <table class="table" id="devices">
        <caption class="sr-only">Devices on the bus</caption>
        <thead><tr><th scope="col">Device</th><th scope="col">Kind</th><th scope="col">Status</th>
          <th scope="col">Rate</th><th scope="col">Last seen</th><th scope="col">Set-up</th>
          <th scope="col"><span class="sr-only">Check</span></th></tr></thead>
        <tbody>
          {(list.data ?? []).map((d) => (
            <tr key={d.id} data-device={d.id} class={d.id === selected ? "selected" : ""}>
              <td>{d.id}</td><td>{d.kind}</td>
              <td><span class={d.online ? "online" : "offline"}>{d.online ? "online" : "offline"}</span></td>
              <td>{d.online ? `${d.rate_hz.toFixed(0)} Hz` : "–"}</td>
              <td>{d.last_seen ? when(d.last_seen) : "–"}</td>
              <td class={d.setup === "none" ? "warn" : ""}>{SETUP_TEXT[d.setup ?? ""] ?? "–"}</td>
              <td><button type="button" onClick={() => navigate(`/devices?device=${encodeURIComponent(d.id)}`, true)}
                          aria-pressed={d.id === selected}>Check {d.id}</button></td>
            </tr>
          ))}
        </tbody>
      </table>
      {list.data && list.data.length === 0 && <p class="muted">No device on the bus yet.</p>}
      {selected && <DeviceCheck id={selected} />}
    </main>
  );
}
