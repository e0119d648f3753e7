// The clinician dashboard (every route but /play): Preact + signals, uPlot for plots.
import { render } from "preact";
import "uplot/dist/uPlot.min.css";
import { App } from "./app";

const root = document.getElementById("app");
if (!root) throw new Error("missing #app");
render(<App />, root);
