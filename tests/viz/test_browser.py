"""Headless Chromium (software WebGL) opens a running session's live page, finds the 3D view's iframe,
and sees a non-blank canvas that changes when the patient moves the arm."""

from __future__ import annotations

import json
import os
import stat
import tempfile
import threading
import time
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


def _niced(executable: str, directory: str) -> str:
    """A wrapper that runs the browser at a lower priority: software WebGL can take every core, and
    the server under test (its play socket, its 3D-view thread) must not starve behind it."""
    wrapper = os.path.join(directory, "chromium-niced")
    with open(wrapper, "w") as f:
        f.write(f'#!/bin/sh\nexec nice -n 10 "{executable}" "$@"\n')
    os.chmod(wrapper, os.stat(wrapper).st_mode | stat.S_IXUSR)
    return wrapper


@pytest.fixture(scope="module")
def browser() -> Iterator:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as profile, tempfile.TemporaryDirectory() as bin_dir, \
            sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(profile, executable_path=_niced(chromium_path(), bin_dir),
                                                        headless=True, args=GL_ARGS,
                                                        viewport={"width": 1100, "height": 800})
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


class _Patient(threading.Thread):
    """The patient's play socket in a thread of its own: it reads every game frame (an unread socket
    stops answering keepalive pings and is dropped) and sweeps the laptop pointer back and forth
    across the board, so the arm keeps moving however slowly the canvas is drawn."""

    def __init__(self, url: str) -> None:
        super().__init__(name="patient", daemon=True)
        self.url = url
        self.player_xy: list[list[float]] = []
        self.frames = 0
        self.error: BaseException | None = None
        self._halt = threading.Event()

    def run(self) -> None:
        try:
            with connect(self.url) as play:
                k, next_move = 0, 0.0
                while not self._halt.is_set():
                    if time.monotonic() >= next_move:  # a sweep of 25 steps up and across, then back
                        s = k % 50 if k % 50 < 25 else 49 - k % 50
                        play.send(json.dumps({"type": "pointer", "xy": [-0.2 + 0.06 * s, 0.3 + 0.05 * s]}))
                        k, next_move = k + 1, time.monotonic() + 0.08
                    try:
                        msg = json.loads(play.recv(timeout=0.05))
                    except TimeoutError:
                        continue
                    if msg.get("type") == "play_frame":
                        self.frames += 1
                        self.player_xy.append(msg["player_xy"])
        except BaseException as exc:  # reported by the test, not lost in the thread
            self.error = exc

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=10)

    def state(self) -> str:
        return f"{self.frames} game frames, last player_xy {self.player_xy[-1:]}, socket error {self.error!r}"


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
    patient = _Patient(f"ws://127.0.0.1:{viz_server.port}/api/v1/play/{token}")
    patient.start()
    try:
        def player_moved() -> bool:  # the server turned the pointer into arm motion
            xy = np.asarray(patient.player_xy, float).reshape(-1, 2)
            return len(xy) > 1 and float(np.ptp(xy, axis=0).max()) > 0.1

        wait_for(player_moved, timeout_s=120, interval_s=0.5,
                 what=f"the game to move the player with the pointer ({patient.state()})")

        def moved() -> float | None:
            px = _pixels(frame)
            diff = 0.0 if px is None else float(np.abs(px - before).mean())
            return diff if diff > 0.5 else None

        wait_for(moved, timeout_s=180, interval_s=1.0,
                 what=f"the canvas to change as the arm moves (the player did move: {patient.state()})")
        assert patient.error is None, patient.state()
    finally:
        patient.stop()
    page.close()
