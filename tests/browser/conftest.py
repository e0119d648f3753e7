"""Headless Debian chromium driven by Playwright (no browser download: the system binary is used), and
a real server with a real ``kuka-sim --patient input`` device for the web-app tests."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from tests.conftest import CUFFGUARD, REPO_ROOT, free_port
from tests.helpers import TEST_PASSWORD, create_user, login, stop_process, wait_for

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SCREENSHOTS = REPO_ROOT / "docs" / "screenshots"
CLINICIAN = "web-clinician@clinic.test"
DEVICE = "web-kuka"


def chromium_path() -> str:
    path = os.environ.get("CUFFGUARD_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    if not path:
        pytest.fail("chromium is not installed: `make test` installs Debian's chromium; install it or set "
                    "CUFFGUARD_CHROMIUM")
    return path


@pytest.fixture(scope="module")
def browser() -> Iterator:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(profile, executable_path=chromium_path(), headless=True,
                                                        args=CHROMIUM_ARGS)
        try:
            yield context
        finally:
            context.close()


@pytest.fixture(scope="module")
def chromium() -> Iterator:
    """A chromium instance for tests that need several independent contexts (clinician + patient)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        br = pw.chromium.launch(executable_path=chromium_path(), headless=True, args=CHROMIUM_ARGS)
        try:
            yield br
        finally:
            br.close()


@dataclass
class WebServer:
    base_url: str
    zenoh_endpoint: str
    api: httpx.Client  # signed in as CLINICIAN (for set-up and checks the page does not show)
    email: str = CLINICIAN
    password: str = TEST_PASSWORD


@pytest.fixture(scope="module")
def web_server(tmp_path_factory) -> Iterator[WebServer]:
    """A real server (coarse 15° grid so the first session starts in seconds) and a simulated KUKA whose
    virtual patient follows the intents sent through the play link."""
    db = tmp_path_factory.mktemp("web") / "web.db"
    create_user(db, CLINICIAN, name="Dr Web")
    port, zport = free_port(), free_port()
    endpoint = f"tcp/127.0.0.1:{zport}"
    env = {**os.environ, "CUFFGUARD_GRID_RESOLUTION_DEG": "15"}
    server = subprocess.Popen([*CUFFGUARD, "server", "--port", str(port), "--listen", endpoint, "--db", str(db),
                               "--log-level", "warning"], env=env)
    base = f"http://127.0.0.1:{port}"
    kuka = None
    api = None
    try:
        wait_for(lambda: httpx.get(base + "/api/v1/health", timeout=2).status_code == 200, timeout_s=90,
                 what="server health")
        kuka = subprocess.Popen([*CUFFGUARD, "adapter", "kuka-sim", "--id", DEVICE, "--patient", "input",
                                 "--connect", endpoint], stdout=subprocess.DEVNULL)
        api = login(base, CLINICIAN)
        wait_for(lambda: any(d["id"] == DEVICE and d["online"] for d in api.get("/api/v1/devices").json()),
                 timeout_s=180, what="kuka-sim online")  # generous: a loaded machine
        yield WebServer(base, endpoint, api)
    finally:
        if api is not None:
            api.close()
        if kuka is not None:
            stop_process(kuka)
        stop_process(server)


class ConsoleLog:
    """Console errors and uncaught exceptions of every page it watches (the app must log none).

    The browser itself logs every refused request as an error, even one the page handles. ``refusals``
    names the ones a test provokes on purpose or retries on purpose, as (HTTP status, URL regex): those
    go to ``refused`` instead of ``errors``, with their URL, so a test can still assert on them.
    """

    def __init__(self, refusals: tuple[tuple[int, str], ...] = ()) -> None:
        self.errors: list[str] = []
        self.refused: list[str] = []
        self._refusals = [(f"status of {code} ", re.compile(url)) for code, url in refusals]

    def watch(self, page, name: str = "page"):
        page.on("console", lambda m: self._console(name, m))
        page.on("pageerror", lambda e: self.errors.append(f"{name}: uncaught {e}"))
        return page

    def _console(self, name: str, message) -> None:
        if message.type != "error":
            return
        url = (message.location or {}).get("url", "")
        text = f"{name}: {message.text} ({url})"
        expected = message.text.startswith("Failed to load resource") and any(
            code in message.text and pattern.search(url) for code, pattern in self._refusals)
        (self.refused if expected else self.errors).append(text)


def shot(page, name: str, full_page: bool = False) -> Path:
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=full_page)
    return path


def sign_in(page, server: WebServer) -> None:
    page.get_by_label("Email").fill(server.email)
    page.get_by_label("Password").fill(server.password)
    page.get_by_role("button", name="Sign in").click()
