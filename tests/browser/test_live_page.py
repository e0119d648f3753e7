"""End to end: adapter process → Zenoh → server process → browser page with a moving dot."""

from __future__ import annotations

import pytest

from tests.helpers import stop_process, wait_for
from tests.integration.conftest import server  # noqa: F401 - the shared server fixture

pytestmark = pytest.mark.browser


def test_page_lists_the_device_and_the_dot_moves(server, browser) -> None:  # noqa: F811
    adapter = server.start_adapter("synthetic", "synth-browser", "--rate-hz", "50", "--period-s", "4")
    try:
        wait_for(lambda: server.devices().get("synth-browser", {}).get("online"), timeout_s=20,
                 what="device online")
        # Devices need a signed-in user: reuse the fixture's API session cookie in the browser.
        browser.add_cookies([{"name": "cg_session", "value": server.client.cookies["cg_session"],
                              "url": server.base_url, "httpOnly": True, "sameSite": "Strict"}])
        page = browser.new_page()
        page.goto(server.base_url + "/?device=synth-browser")
        item = page.locator('#devices li[data-device="synth-browser"]')
        item.wait_for(timeout=15_000)
        assert "online" in item.inner_text()
        canvas = page.locator("#board")
        page.wait_for_function("() => document.getElementById('board').dataset.x !== undefined", timeout=15_000)
        positions = set()

        def moved() -> bool:
            positions.add((canvas.get_attribute("data-x"), canvas.get_attribute("data-y")))
            return len(positions) >= 5

        wait_for(moved, timeout_s=15, interval_s=0.05, what="the dot to move")
        assert page.locator("#pe").inner_text().endswith("°")
        page.close()
    finally:
        stop_process(adapter)
