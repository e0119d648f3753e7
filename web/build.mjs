// Bundles the two surfaces into dist/ with esbuild and copies the static files:
//   src/dashboard/main.tsx → dist/dashboard.js (+ .css)   served for every clinician route
//   src/play/main.ts       → dist/play.js                  served for /play/{token}
// The server (api/app.py) answers index.html or play.html for the app's routes (history API).
import { build } from "esbuild";
import { cpSync, mkdirSync, rmSync } from "node:fs";

rmSync("dist", { recursive: true, force: true });
mkdirSync("dist", { recursive: true });
await build({
  entryPoints: { dashboard: "src/dashboard/main.tsx", play: "src/play/main.ts" },
  bundle: true,
  format: "esm",
  target: "es2022",
  jsx: "automatic",
  jsxImportSource: "preact",
  sourcemap: true,
  minify: true,
  outdir: "dist",
  logLevel: "warning",
});
cpSync("static", "dist", { recursive: true });
