// The game mirror: the same BoardRenderer the patient's page uses, fed by the clinician's frames.
import { useEffect, useRef } from "preact/hooks";
import { BoardRenderer, type BoardData, type Pieces } from "../../lib/board";
import { animate } from "../../lib/store";

export interface MirrorSource { board: () => BoardData | null; pieces: () => Pieces | null }

export function Mirror({ source, label, id }: { source: MirrorSource; label: string; id?: string }) {
  const ref = useRef<HTMLCanvasElement>(null);
  useEffect(() => {
    const canvas = ref.current;
    if (!canvas) return;
    const r = new BoardRenderer(canvas);
    let shown: BoardData | null = null;
    return animate((now) => {
      const b = source.board();
      if (b && b !== shown) { r.setBoard(b); shown = b; }
      r.draw(source.pieces(), now);
    });
  }, [source]);
  return <canvas ref={ref} id={id} class="mirror" role="img" aria-label={label} />;
}
