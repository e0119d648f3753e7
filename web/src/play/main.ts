// The patient's game at /play/{token}: a full-window canvas (plain TypeScript, requestAnimationFrame),
// fed by WS /api/v1/play/{token}. Laptop mode: the pointer moves the player and the arrow keys
// change the layer. Robot/camera mode: the arm drives the player and this page only shows it — unless
// the session lets the browser send pose intents from the pointer (frame.browser_intent).
import { BoardRenderer, type BoardData, layerMarkPos, markLayerBar } from "../lib/board";
import type { BoardMsg, PlayFrame, PlayInput, PlayMessage } from "../lib/messages";
import { animate, Latest } from "../lib/store";
import { LiveSocket } from "../lib/ws";
import { RatingPrompt } from "./rating";

const $ = <T extends HTMLElement>(id: string): T => {
  const el = document.getElementById(id);
  if (!el) throw new Error(`missing #${id}`);
  return el as T;
};

const token = decodeURIComponent(location.pathname.replace(/^\/play\/?/, "").replace(/\/+$/, ""));
const canvas = $<HTMLCanvasElement>("game");
const renderer = new BoardRenderer(canvas, { big: true });
const frames = new Latest<PlayFrame>();
const boards = new Latest<BoardMsg>();
let ended: { score: number; end_reason: string } | null = null;
let ratedAt = -Infinity;
let pointer: [number, number] | null = null;
let intentLayer: number | null = null;

const overlay = $("overlay");
const overlayTitle = $("overlay-title");
const overlayText = $("overlay-text");

function show(title: string, text: string): void {
  overlay.hidden = false;
  overlayTitle.textContent = title;
  overlayText.textContent = text;
}

const socket = new LiveSocket<PlayMessage, PlayInput>(`/api/v1/play/${encodeURIComponent(token)}`, {
  onMessage: (m) => {
    if (m.type === "play_frame") frames.put(m);
    else if (m.type === "board") boards.put(m);
    else if (m.type === "end") { ended = { score: m.score, end_reason: m.end_reason }; socket.close(); }
  },
  onStatus: (s, code) => {
    $("conn").textContent = s === "open" || s === "final" ? "" : "connecting…";
    if (s === "open" && !frames.get() && !ended) show("Get ready", "Your therapist will start the game in a moment.");
    if (s === "final") {
      show("This link does not work", code === 4404 || code === 4401
        ? "The game link is not valid any more. Ask your therapist for a new one." : "The game was closed.");
    }
  },
});

const rating = new RatingPrompt($("stage"), (value) => {
  socket.send({ type: "rating", value });
  ratedAt = performance.now();
  canvas.focus();
});

// Robot/camera sessions: the pointer sends pose intents when the session's frames say so or the
// link carries ?intent=1 (a virtual patient driven from the browser, e.g. `kuka-sim --patient input`).
const intentByLink = new URLSearchParams(location.search).get("intent") === "1";

function driving(f: PlayFrame | null): "pointer" | "intent" | "none" {
  if (!f) return "none";
  if (f.mode === "laptop") return "pointer";
  return f.browser_intent || intentByLink ? "intent" : "none";
}

function axial(b: BoardData | null, layer: number): number {
  const ar = b?.axial_rot_rad ?? [];
  return ar[Math.min(ar.length - 1, Math.max(0, layer))] ?? 0;
}

canvas.addEventListener("pointermove", (ev) => {
  const r = canvas.getBoundingClientRect();
  pointer = renderer.toBoard(ev.clientX - r.left, ev.clientY - r.top);
});
canvas.addEventListener("pointerdown", (ev) => {
  canvas.setPointerCapture(ev.pointerId);
  const r = canvas.getBoundingClientRect();
  pointer = renderer.toBoard(ev.clientX - r.left, ev.clientY - r.top);
});

function changeLayer(delta: 1 | -1): void {
  const f = frames.get();
  const how = driving(f);
  if (how === "pointer") socket.send({ type: "layer", delta });
  else if (how === "intent" && f) {
    intentLayer = Math.min(f.n_layers - 1, Math.max(0, (intentLayer ?? f.layer) + delta));
  }
}

addEventListener("keydown", (ev) => {
  if (rating.open) return;
  if (ev.key === "ArrowUp") { ev.preventDefault(); changeLayer(1); }
  else if (ev.key === "ArrowDown") { ev.preventDefault(); changeLayer(-1); }
});
$("layer-up").addEventListener("click", () => changeLayer(1));
$("layer-down").addEventListener("click", () => changeLayer(-1));

// Pointer input at ≤ 30 Hz (the server's rules limit the player's speed anyway).
setInterval(() => {
  const f = frames.get();
  const how = driving(f);
  if (!pointer || !f || f.state !== "running") return;
  if (how === "pointer") socket.send({ type: "pointer", xy: pointer });
  else if (how === "intent") {
    socket.send({ type: "intent", pose_rad: [pointer[0], pointer[1], axial(boards.get(), intentLayer ?? f.layer)] });
  }
}, 33);

let markedBoard: BoardMsg | null = null;

function hud(f: PlayFrame): void {
  $("score").textContent = f.score.toFixed(0);
  $("layer").textContent = `${f.layer + 1} / ${f.n_layers}`;
  const bar = $("layer-bar");
  bar.style.setProperty("--pos", layerMarkPos(f.layer, f.n_layers));
  const b = boards.get();
  const cells: number[] = b?.layer_cells ?? [];  // a server from before 2026-12-18 sends none: no marks
  if (b && b !== markedBoard && cells.length === f.n_layers) {
    markedBoard = b;
    markLayerBar(bar, cells);
  }
  const laptopish = driving(f) !== "none";
  $("layer-up").hidden = !laptopish;
  $("layer-down").hidden = !laptopish;
  // On a layer without purple the patient needs to know that other layers have some, and where.
  const elsewhere = b !== null && b.layer === f.layer && !b.allowed.some((row) => row.includes(1))
    && cells.some((c) => c > 0);
  $("hint").textContent = elsewhere
    ? (laptopish ? "No purple on this layer · ↑ ↓ to a purple mark on the layer bar"
      : "No purple on this layer · turn your arm towards a purple mark on the layer bar")
    : driving(f) === "pointer"
      ? "Move the pointer to steer · ↑ ↓ change layer · stay in purple, avoid red, catch green"
      : driving(f) === "intent" ? "Move the pointer to guide your arm · ↑ ↓ change layer"
        : "Move your arm to steer · stay in purple, avoid red, catch green";
}

let offlineSince: number | null = null;

function states(f: PlayFrame | null, now: number): void {
  if (ended) {
    rating.hide();
    show("Well done!", `The game is over. Your score: ${ended.score.toFixed(0)}. You can close this tab.`);
    return;
  }
  if (!f) return;
  // A device that stutters for a moment should not flash "Paused": only after a second away.
  offlineSince = f.device_online || f.mode === "laptop" ? null : offlineSince ?? now;
  const away = offlineSince !== null && now - offlineSince > 1000;
  if (f.rating_due && now - ratedAt > 3000) rating.show();
  else if (!f.rating_due && rating.open) rating.hide();
  if (["completed", "stopped", "safety_stop", "interrupted"].includes(f.state)) {
    show("Well done!", `The game is over. Your score: ${f.score.toFixed(0)}. You can close this tab.`);
  } else if (away || (f.state === "paused" && !f.device_online && f.mode !== "laptop")) {
    show("Paused", "Waiting for the device to reconnect…");
  } else if (f.state === "paused") {
    show("Paused", "Your therapist paused the game. It will go on shortly.");
  } else if (f.state === "created") {
    show("Get ready", "Your therapist will start the game in a moment.");
  } else {
    overlay.hidden = true;
  }
}

let shownBoard: BoardMsg | null = null;
let lastHud = 0;
animate((now) => {
  const b = boards.get();
  if (b && b !== shownBoard) { renderer.setBoard(b); shownBoard = b; }
  const f = frames.get();
  renderer.draw(f ? { player_xy: f.player_xy, enemy_xy: f.enemy_xy, bonus_xy: f.bonus_xy, layer: f.layer,
                      n_layers: f.n_layers, score: f.score } : null, now);
  if (now - lastHud > 100) {
    lastHud = now;
    if (f) hud(f);
    states(f, now);
  }
});

if (!token) show("This link does not work", "The game link is incomplete. Ask your therapist for a new one.");
