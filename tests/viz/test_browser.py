"""Headless Chromium (software WebGL) opens a running session's live page, finds the 3D view's iframe,
and sees a non-blank canvas that changes when the patient moves the arm."""

from __future__ import annotations

import json
import tempfile
from collections.abc import Iterator

import numpy as np
import pytest
from websockets.sync.client import connect

from tests.browser.conftest import chromium_path
from tests.helpers import TEST_PASSWORD, wait_for
from tests.viz.conftest import OWNER

#: Software WebGL in headless Debian chromium (ECOSYSTEM-NOTES): without these the canvas stays blank.
GL_ARGS = ["--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
           "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def browser() -> Iterator:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(profile, executable_path=chromium_path(), headless=True,
                                                        args=GL_ARGS, viewport={"width": 1100, "height": 800})
        try:
            yield context
        finally:
            context.close()


#: Grey levels of the WebGL canvas, downscaled to 160 × 120 in the page (viser renders with
#: preserveDrawingBuffer, so the canvas can be read back; cheaper than a screenshot on a busy machine).
_READ_CANVAS = """() => {
  const gl = [...document.querySelectorAll('canvas')].sort((a, b) => b.width * b.height - a.width * a.height)[0];
  if (!gl || !gl.width) return null;
  const c = document.createElement('canvas'); c.width = 160; c.height = 120;
  const ctx = c.getContext('2d'); ctx.drawImage(gl, 0, 0, 160, 120);
  const d = ctx.getImageData(0, 0, 160, 120).data, out = [];
  for (let i = 0; i < d.length; i += 4) out.push((d[i] + d[i + 1] + d[i + 2]) / 3);
  return out;
}"""


def _pixels(frame) -> np.ndarray | None:
    values = frame.evaluate(_READ_CANVAS)
    return None if values is None else np.asarray(values, dtype=float).reshape(120, 160)


@pytest.mark.browser
@pytest.mark.timeout(600)  # software WebGL is slow when the machine is busy
def test_live_page_shows_a_3d_view_that_moves_with_the_arm(viz_server, browser):
    sid, token = viz_server.running_session()
    page = browser.new_page()
    page.goto(f"{viz_server.base_url}/login?next=/sessions/{sid}")  # signed in through the dashboard
    page.get_by_label("Email").fill(OWNER)
    page.get_by_label("Password").fill(TEST_PASSWORD)
    page.get_by_role("button", name="Sign in").click()
    page.wait_for_url(f"**/sessions/{sid}", timeout=30_000)
    page.get_by_role("button", name="Show 3D view").click()  # on request; remembered in this browser
    iframe = page.locator("iframe[src*='/viz/']")
    iframe.wait_for(state="attached", timeout=30_000)
    assert iframe.get_attribute("src") == f"/viz/{sid}/"
    frame = iframe.element_handle().content_frame()
    assert frame is not None
    frame.locator("canvas").first.wait_for(timeout=120_000)

    def rendered() -> list[np.ndarray] | None:
        px = _pixels(frame)
        return [px] if px is not None and px.std() > 8.0 and px.max() - px.min() > 60 else None  # not blank

    before = wait_for(rendered, timeout_s=180, interval_s=1.0, what="a non-blank WebGL canvas")[0]
    with connect(f"ws://127.0.0.1:{viz_server.port}/api/v1/play/{token}") as play:
        for k in range(25):  # drag the laptop pointer far across the board: the arm swings up and across
            play.send(json.dumps({"type": "pointer", "xy": [-0.2 + 0.06 * k, 0.3 + 0.05 * k]}))
            page.wait_for_timeout(80)

        def moved() -> float | None:
            px = _pixels(frame)
            diff = 0.0 if px is None else float(np.abs(px - before).mean())
            return diff if diff > 0.5 else None

        wait_for(moved, timeout_s=120, interval_s=1.0, what="the canvas to change as the arm moves")
    page.close()
