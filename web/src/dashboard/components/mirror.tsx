// The game mirror: the same BoardRenderer the patient's page uses, fed by the clinician's frames, and
// the same layer bar (the layers that have purple now, and the patient's layer on it).
import { useEffect, useRef } from "preact/hooks";
import { BoardRenderer, type BoardData, layerMarkPos, markLayerBar, type Pieces } from "../../lib/board";
import { animate } from "../../lib/store";

export interface MirrorSource { board: () => BoardData | null; pieces: () => Pieces | null }

export function Mirror({ source, label, id }: { source: MirrorSource; label: string; id?: string }) {
  const ref = useRef<HTMLCanvasElement>(null);
  const bar = useRef<HTMLDivElement>(null);
  useEffect(() => {
    const canvas = ref.current;
    if (!canvas) return;
    const r = new BoardRenderer(canvas);
    let shown: BoardData | null = null;
    return animate((now) => {
      const b = source.board(), p = source.pieces(), marks = bar.current;
      if (b && b !== shown) {
        r.setBoard(b);
        shown = b;
        // a stored session's boards from before 2026-12-18 have no layer_cells: no bar then
        const cells = (b as Partial<BoardData>).layer_cells;
        if (marks) {
          marks.hidden = !cells;
          if (cells) markLayerBar(marks, cells);
        }
      }
      if (marks && p) marks.style.setProperty("--pos", layerMarkPos(p.layer, p.n_layers));
      r.draw(p, now);
    });
  }, [source]);
  return (
    <>
      <canvas ref={ref} id={id} class="mirror" role="img" aria-label={label} />
      <div ref={bar} class="layer-marks" hidden title="Layers with purple areas now; the dot is the patient's layer"><i /></div>
    </>
  );
}
