"""The web app over a real server, a real ``kuka-sim --patient input`` device and Debian's chromium:
routes, sign-in, patients, a robot session from creation to report, and the patient's game.

Screenshots of each surface go to docs/screenshots/ (shown in docs/clinician-guide.md)."""

from __future__ import annotations

import contextlib
import json
import re
import subprocess
import threading
from pathlib import Path
from urllib.parse import urlencode

import httpx
import pytest
from playwright.sync_api import Error as PlaywrightError
from websockets.sync.client import connect

from tests.browser.conftest import DEVICE, ConsoleLog, WebServer, shot, sign_in
from tests.conftest import CUFFGUARD
from tests.helpers import stop_process, wait_for

pytestmark = pytest.mark.browser
DESKTOP = {"width": 1280, "height": 800}
TABLET = {"width": 1024, "height": 768}
PATIENT = {"code": "WEB-7", "side": "right", "sex": "female", "mass_kg": 64.0, "upper_arm_m": 0.28,
           "forearm_m": 0.25, "hand_m": 0.18}


def _resume_if_paused(page) -> None:
    """A device that stutters on a loaded machine pauses the session (device lost); resume it."""
    resume = page.get_by_role("button", name="Resume")
    if resume.count():
        with contextlib.suppress(PlaywrightError):  # it went away meanwhile, or the device is offline
            resume.click(timeout=2_000)


def _changes(locator, what: str, page=None, timeout_s: float = 90) -> None:
    """Wait until the element looks different from now (a canvas that is being redrawn)."""
    first = locator.screenshot()

    def changed() -> bool:
        if page is not None:
            _resume_if_paused(page)
        return locator.screenshot() != first

    wait_for(changed, timeout_s=timeout_s, interval_s=0.3, what=what)


def _press_until(page, button: str, until, timeout_s: float = 60) -> None:
    """Press ``button`` until the ``until`` button shows (a loaded machine may answer 409 "did not answer
    in time"; the page shows that and the clinician presses again)."""

    def done() -> bool:
        if page.get_by_role("button", name=until).count():
            return True
        with contextlib.suppress(PlaywrightError):
            target = page.get_by_role("button", name=button)
            if target.count() and target.is_enabled(timeout=1_000):
                target.click(timeout=2_000)
        return False

    wait_for(done, timeout_s=timeout_s, interval_s=1.0, what=f"{button} to take effect")


def _start(page, timeout_s: float = 240) -> None:
    """Press Start until the session runs: the first start of a server may wait for its muscle models
    (answered 409 "still loading" after 30 s; the page shows it, and Start is pressed again)."""

    def running() -> bool:
        if page.get_by_role("button", name="Pause").count():
            return True
        _resume_if_paused(page)
        start = page.get_by_role("button", name="Start")
        with contextlib.suppress(PlaywrightError):
            if start.count() and start.is_enabled(timeout=1_000):
                start.click(timeout=2_000)
        return False

    wait_for(running, timeout_s=timeout_s, interval_s=1.0, what="the session to run")


def test_app_routes_answer_their_page_and_api_is_untouched(web_server: WebServer) -> None:
    base = web_server.base_url
    r = httpx.get(base + "/login")
    assert r.status_code == 200 and "/dashboard.js" in r.text
    for path in ("/patients", "/patients/1", "/sessions/1", "/sessions/1/report?x=1", "/devices"):
        # signed in: the page; not signed in: the server sends the browser to /login and back
        r = web_server.api.get(base + path)
        assert r.status_code == 200 and "/dashboard.js" in r.text, path
        r = httpx.get(base + path)
        assert r.status_code == 303 and r.headers["location"] == "/login?" + urlencode({"next": path}), path
    r = httpx.get(base + "/play/some-token")
    assert r.status_code == 200 and "/play.js" in r.text and "/dashboard.js" not in r.text
    assert httpx.get(base + "/dashboard.js").headers["content-type"].startswith("text/javascript")
    assert httpx.get(base + "/api/v1/patients").status_code == 401  # the API keeps its own answers
    assert httpx.get(base + "/api/v1/no-such-route").status_code == 404
    assert httpx.get(base + "/patients/1/extra").status_code == 404


def test_a_bad_play_link_says_so(chromium, web_server: WebServer) -> None:
    log = ConsoleLog()
    ctx = chromium.new_context(viewport=TABLET)
    try:
        page = log.watch(ctx.new_page())
        page.goto(web_server.base_url + "/play/not-a-real-token")
        page.get_by_role("heading", name="This link does not work").wait_for(timeout=15_000)
    finally:
        ctx.close()
    assert not log.errors


def test_devices_page_shows_a_device_moving(chromium, web_server: WebServer) -> None:
    adapter = subprocess.Popen([*CUFFGUARD, "adapter", "synthetic", "--id", "synth-web", "--connect",
                                web_server.zenoh_endpoint, "--rate-hz", "50", "--period-s", "4"])
    log = ConsoleLog()
    ctx = chromium.new_context(viewport=DESKTOP)
    try:
        page = log.watch(ctx.new_page())
        page.goto(web_server.base_url + "/devices")
        page.wait_for_url(re.compile(r"/login\?next=%2Fdevices"))
        sign_in(page, web_server)
        page.wait_for_url(re.compile(r"/devices$"))
        page.get_by_role("button", name="Check synth-web").click(timeout=30_000)
        page.wait_for_function("() => document.getElementById('board')?.dataset.x !== undefined", timeout=15_000)
        seen = set()

        def moved() -> bool:
            seen.add(page.locator("#board").get_attribute("data-x"))
            return len(seen) >= 4

        wait_for(moved, timeout_s=15, interval_s=0.1, what="the device's dot to move")
        assert page.locator("#pe").inner_text().endswith("°")
        assert "online" in page.locator('tr[data-device="synth-web"]').inner_text()
        # The robot's row says whether its set-up (which turns its pose into angles) was reported.
        robot_row = page.locator(f'tr[data-device="{DEVICE}"]')
        wait_for(lambda: "reported by the robot" in robot_row.inner_text(), timeout_s=15, what="the robot's set-up")
        assert "reported" not in page.locator('tr[data-device="synth-web"]').inner_text()  # no set-up to report
        shot(page, "devices")
    finally:
        ctx.close()
        stop_process(adapter)
    assert not log.errors


@pytest.mark.timeout(600)  # the first start of a server may wait for its muscle models on a busy machine
def test_a_robot_without_a_reported_set_up_is_flagged_on_the_devices_page_and_in_the_live_view(
        chromium, web_server: WebServer) -> None:
    api, device = web_server.api, "web-kuka-mute"
    adapter = subprocess.Popen([*CUFFGUARD, "adapter", "kuka-sim", "--id", device, "--patient", "input",
                                "--no-report-setup", "--connect", web_server.zenoh_endpoint])
    log = ConsoleLog()
    ctx = chromium.new_context(viewport=DESKTOP)
    sid = None
    try:
        wait_for(lambda: any(d["id"] == device and d["online"] and d["setup"] == "none"
                             for d in api.get("/api/v1/devices").json()), timeout_s=120, what="the mute robot online")
        page = log.watch(ctx.new_page())
        page.goto(web_server.base_url + "/devices")
        page.wait_for_url(re.compile(r"/login\?next=%2Fdevices"))
        sign_in(page, web_server)
        row = page.locator(f'tr[data-device="{device}"]')
        wait_for(lambda: "not reported: sessions use the lab defaults" in row.inner_text(), timeout_s=15,
                 what="the devices page's set-up column")
        pid = api.post("/api/v1/patients", json={**PATIENT, "code": "WEB-MUTE"}).json()["id"]
        sid = api.post("/api/v1/sessions", json={"patient_id": pid, "device_id": device, "mode": "robot",
                                                 "targets": {"infraspinatus": 0.6, "supraspinatus": 0.6},
                                                 "max_duration_s": 300}).json()["id"]
        wait_for(lambda: api.post(f"/api/v1/sessions/{sid}/start", timeout=60).status_code == 200, timeout_s=240,
                 interval_s=1.0, what="the robot session to start")
        page.goto(web_server.base_url + f"/sessions/{sid}")
        alert = page.locator("#setup-alert")
        alert.wait_for(timeout=30_000)
        assert "lab defaults (the robot reported none)" in alert.inner_text()
    finally:
        if sid is not None:
            api.post(f"/api/v1/sessions/{sid}/stop")
        ctx.close()
        stop_process(adapter)
    assert not log.errors, log.errors


# Session controls the helpers above press again when refused on a loaded machine: Start while the
# models load or the device is not yet online, Resume while the device is still stale after a stutter,
# any control that "did not answer in time". The page shows these; any other refusal fails the test.
RETRIED_CONTROLS = ((409, r"/api/v1/sessions/\d+/(start|pause|resume|stop)$"),)


def test_clinician_runs_a_robot_session_from_sign_in_to_report(chromium, web_server: WebServer) -> None:
    log = ConsoleLog(refusals=RETRIED_CONTROLS)
    clinician = chromium.new_context(viewport=DESKTOP, accept_downloads=True)
    patient = chromium.new_context(viewport=TABLET)
    try:
        page = log.watch(clinician.new_page(), "clinician")
        # An unauthenticated visit lands on /login and comes back after signing in.
        page.goto(web_server.base_url + "/patients")
        page.wait_for_url(re.compile(r"/login\?next=%2Fpatients"))
        page.get_by_role("heading", name="Sign in").wait_for()
        shot(page, "login")
        page.get_by_label("Email").fill(web_server.email)
        page.get_by_label("Password").fill("not the password")
        page.get_by_role("button", name="Sign in").click()
        page.get_by_role("alert").filter(has_text="not right").wait_for()
        log.errors.clear()  # the browser logs the refused sign-in (401) itself
        sign_in(page, web_server)
        page.wait_for_url(re.compile(r"/patients$"))

        # New patient (a bad value first: the server's 422 shows next to its field).
        page.get_by_role("button", name="New patient").click()
        page.get_by_label("Code").fill(PATIENT["code"])
        for label, key in (("Body mass [kg]", "mass_kg"), ("Upper arm [m]", "upper_arm_m"),
                           ("Forearm [m]", "forearm_m"), ("Hand [m]", "hand_m")):
            page.get_by_label(label).fill(str(PATIENT[key]))
        page.get_by_role("button", name="Create patient").click()
        page.wait_for_url(re.compile(r"/patients/\d+$"))
        patient_id = int(page.url.rsplit("/", 1)[1])
        page.get_by_role("heading", name=re.compile(PATIENT["code"])).wait_for()
        assert page.locator("p.crumbs [aria-current=page]").inner_text() == PATIENT["code"]
        page.goto(web_server.base_url + "/patients")
        page.get_by_label("Search patients").fill("web-7")
        page.get_by_role("link", name=PATIENT["code"]).wait_for()
        shot(page, "patients")
        page.get_by_role("link", name=PATIENT["code"]).click()

        # New session: a target above 0.5 warns; a bad margin is refused inline by the server.
        page.get_by_role("button", name="New session").click()
        page.get_by_label("Device").select_option(DEVICE)
        page.get_by_label("Target: infraspinatus").fill("0.6")
        page.get_by_text("Above 0.5").wait_for()
        page.get_by_label("Target: infraspinatus").fill("0.45")  # high: the clinician stops it, not the targets
        page.get_by_label("Target: supraspinatus").fill("0.45")
        page.get_by_label("Maximum duration [s]").fill("600")
        shot(page, "patient", full_page=True)
        page.get_by_role("button", name="Create session").click()
        page.wait_for_url(re.compile(r"/sessions/\d+$"))
        session_id = int(page.url.rsplit("/", 1)[1])
        # The trail ends on this page: Patients › the patient › this session.
        crumbs = page.locator("p.crumbs")
        crumbs.get_by_role("link", name=PATIENT["code"]).wait_for()
        assert crumbs.locator("[aria-current=page]").inner_text() == f"Session #{session_id}"

        # Live view: the patient link, Start, the 3D view on request (software WebGL costs a core).
        assert page.locator("iframe").count() == 0
        assert page.get_by_role("link", name="Open the 3D view in a new tab").get_attribute("href") == \
            f"/viz/{session_id}/"
        page.get_by_role("button", name="Make patient link").click()
        link = page.get_by_label(re.compile("Send this to the patient")).input_value()
        assert re.search(r"/play/[\w-]+$", link)
        _start(page)
        # The board holds only poses the robot can take the arm to; the side card says how many.
        page.locator("dl.facts dd").filter(has_text=re.compile(r"^\d+ % of the poses$")).wait_for(timeout=30_000)
        # Under the mirror, the layer bar the patient sees: the layers that have purple now.
        page.locator(".layer-marks[data-purple]").wait_for(timeout=30_000)

        # The patient opens the link in another context and steers the virtual patient with the pointer.
        play = log.watch(patient.new_page(), "patient")
        play.goto(link + "?intent=1")
        game = play.locator("#game")
        play.wait_for_function("() => document.getElementById('game').dataset.x !== undefined", timeout=20_000)
        box = game.bounding_box()
        assert box is not None
        for i in range(30):
            play.mouse.move(box["x"] + box["width"] * (0.3 + 0.01 * i), box["y"] + box["height"] * (0.7 - 0.01 * i))
            play.wait_for_timeout(50)
        _changes(game, "the patient's game canvas to change", page)
        shot(play, "play")

        # The clinician's plots and the mirror move.
        _changes(page.locator("figure.plot canvas").first, "the live fatigue plot to move", page)
        _changes(page.locator("canvas.mirror"), "the game mirror to move", page)
        wait_for(lambda: page.get_by_text("Plane of elevation").count() > 0 and
                 page.locator("dl.readout dd").first.inner_text().endswith("°"), timeout_s=10, what="pose readout")
        shot(page, "live")
        page.set_viewport_size(TABLET)
        shot(page, "live-1024")
        page.set_viewport_size(DESKTOP)
        # Opened again mid-session (another clinician, a reload), the page loads the stored history:
        # any refused request would be a console error, checked at the end.
        with page.expect_response(lambda r: "/samples?" in r.url) as history:
            page.reload()
        assert history.value.status == 200, history.value.status
        page.locator("figure.plot canvas").first.wait_for()

        # Pause (a stuttering device may have paused it already); what is stored so far can be exported.
        _press_until(page, "Pause", until="Resume")
        with page.expect_download(timeout=30_000) as so_far:
            page.get_by_role("button", name="Download CSV so far").click()
        rows_so_far = Path(so_far.value.path()).read_text().splitlines()
        assert rows_so_far[0].startswith("t_s,") and len(rows_so_far) > 10
        # Stop: the page becomes the review.
        _press_until(page, "Stop", until=re.compile("^Download CSV$"))
        page.get_by_role("heading", name=re.compile(r"review")).wait_for(timeout=30_000)
        play.get_by_role("heading", name="Well done!").wait_for(timeout=20_000)
        shot(play, "play-end")
        page.locator("figure.plot canvas").first.wait_for()
        assert page.locator("figure.plot canvas").count() >= 3
        with page.expect_download(timeout=30_000) as dl:
            page.get_by_role("button", name="Download CSV", exact=True).click()
        lines = Path(dl.value.path()).read_text().splitlines()
        assert lines[0].startswith("t_s,") and "fatigue_infraspinatus" in lines[0]
        assert len(lines) >= len(rows_so_far)
        with page.expect_download(timeout=30_000) as dl_json:
            page.get_by_role("button", name="Download JSON").click()
        assert dl_json.value.suggested_filename.endswith(".json")
        shot(page, "review", full_page=True)

        # The printable report renders its plot.
        page.get_by_role("link", name="Printable report").click()
        page.wait_for_url(re.compile(rf"/sessions/{session_id}/report$"))
        page.get_by_role("heading", name="CuffGuard session report").wait_for()
        page.locator("figure.plot canvas").first.wait_for(timeout=20_000)
        # The patient's record loads on its own request (until then the report names the patient "#id").
        page.locator("main dd").filter(has_text=PATIENT["code"]).first.wait_for(timeout=20_000)
        assert PATIENT["code"] in page.locator("main").inner_text()
        page.emulate_media(media="print")
        shot(page, "report", full_page=True)
        page.emulate_media(media="screen")

        stored = web_server.api.get(f"/api/v1/sessions/{session_id}").json()
        assert stored["patient_id"] == patient_id and stored["state"] == "stopped"
        # Sign out: the clinician routes send the browser back to /login.
        page.goto(web_server.base_url + "/patients")
        page.get_by_role("button", name="Sign out").click()
        page.wait_for_url(re.compile(r"/login"))
        page.goto(web_server.base_url + f"/sessions/{session_id}")
        page.wait_for_url(re.compile(r"/login\?next="))
    finally:
        patient.close()
        clinician.close()
    assert not log.errors, log.errors


@pytest.mark.timeout(600)
def test_laptop_game_pointer_layer_keys_and_exertion_prompt(chromium, web_server: WebServer) -> None:
    api = web_server.api
    pid = api.post("/api/v1/patients", json={**PATIENT, "code": "WEB-LAPTOP"}).json()["id"]
    sid = api.post("/api/v1/sessions", json={"patient_id": pid, "device_id": None, "mode": "laptop",
                                             "targets": {"infraspinatus": 0.3, "supraspinatus": 0.3},
                                             "max_duration_s": 300, "rating_period_s": 3}).json()["id"]
    token = api.post(f"/api/v1/sessions/{sid}/join").json()["token"]
    log = ConsoleLog()
    ctx = chromium.new_context(viewport=TABLET)
    try:
        play = log.watch(ctx.new_page(), "patient")
        play.goto(f"{web_server.base_url}/play/{token}")
        play.get_by_role("heading", name="Get ready").wait_for(timeout=20_000)
        wait_for(lambda: api.post(f"/api/v1/sessions/{sid}/start", timeout=60).status_code == 200, timeout_s=240,
                 interval_s=1.0, what="the laptop session to start")
        play.wait_for_function("() => document.getElementById('game').dataset.x !== undefined", timeout=30_000)
        # The layer bar marks the layers that have purple now, so the patient knows where to turn.
        bar = play.locator("#layer-bar")
        marks = wait_for(lambda: bar.get_attribute("data-purple"), timeout_s=20, what="the layer bar's marks")
        n_layers = int(play.locator("#layer").inner_text().split("/")[1])
        assert all(0 <= int(k) < n_layers for k in marks.split())
        assert "gradient" in bar.evaluate("b => getComputedStyle(b).backgroundImage")
        game = play.locator("#game")
        box = game.bounding_box()
        assert box is not None
        start_x = float(game.get_attribute("data-x") or 0)
        # A hand moves in many small steps (one pointermove each), towards the top right.
        play.mouse.move(box["x"] + box["width"] * 0.9, box["y"] + box["height"] * 0.2, steps=20)
        wait_for(lambda: float(game.get_attribute("data-x") or 0) > start_x + 20, timeout_s=30,
                 what="the player to follow the pointer")
        layer_before = play.locator("#layer").inner_text()
        play.keyboard.press("ArrowUp")
        wait_for(lambda: play.locator("#layer").inner_text() != layer_before, timeout_s=10, what="layer change")
        prompt = play.get_by_role("dialog", name=re.compile("How much effort"))
        prompt.wait_for(timeout=20_000)
        assert play.get_by_role("button", name=re.compile("^10: as much effort")).is_visible()
        shot(play, "play-rating")
        play.wait_for_timeout(300)
        play.keyboard.press("1")
        play.keyboard.press("0")
        prompt.wait_for(state="hidden", timeout=10_000)
        ratings = lambda: [e for e in api.get(f"/api/v1/sessions/{sid}/events").json() if e["kind"] == "rating"]  # noqa: E731
        first = wait_for(ratings, timeout_s=10, what="the rating event")
        assert first[0]["detail"]["value"] == 10
        api.post(f"/api/v1/sessions/{sid}/stop")
        play.get_by_role("heading", name="Well done!").wait_for(timeout=20_000)
    finally:
        ctx.close()
    assert not log.errors, log.errors


def test_a_session_that_gets_nowhere_shows_the_no_progress_alert_until_a_group_gains_again(
        chromium, web_server: WebServer) -> None:
    """The patient keeps the arm low (nothing loads): after the progress watch's 30 s the live view shows
    the yellow alert; once the arm goes to loading poses and fatigue rises, the alert goes away."""
    api = web_server.api
    pid = api.post("/api/v1/patients", json={**PATIENT, "code": "WEB-STALL"}).json()["id"]
    sid = api.post("/api/v1/sessions", json={"patient_id": pid, "device_id": None, "mode": "laptop",
                                             "targets": {"infraspinatus": 0.3, "supraspinatus": 0.3},
                                             "max_duration_s": 300}).json()["id"]
    token = api.post(f"/api/v1/sessions/{sid}/join").json()["token"]
    ws = web_server.base_url.replace("http://", "ws://") + f"/api/v1/play/{token}"
    log = ConsoleLog()
    ctx = chromium.new_context(viewport=DESKTOP)
    with connect(ws, open_timeout=10, max_size=2**23) as play:
        # the patient's game keeps receiving frames; read them so the socket never backs up
        threading.Thread(target=lambda: [None for _ in play], daemon=True).start()
        try:
            wait_for(lambda: api.post(f"/api/v1/sessions/{sid}/start", timeout=60).status_code == 200,
                     timeout_s=240, interval_s=1.0, what="the laptop session to start")
            # the arm low and in front (20° elevation): nothing fatigues there. Not at 0°: hanging straight
            # down, the solver keeps the humeral head in the glenoid with ≈ 250 N of infraspinatus.
            play.send(json.dumps({"type": "pointer", "xy": [0.0, 0.35]}))
            page = log.watch(ctx.new_page())
            page.goto(web_server.base_url + f"/sessions/{sid}")
            page.wait_for_url(re.compile(r"/login\?next="))
            sign_in(page, web_server)
            page.wait_for_url(re.compile(rf"/sessions/{sid}$"))
            alert = page.locator("#progress-alert")
            alert.wait_for(timeout=120_000)
            assert re.match(r"No progress since \d\d:\d\d", alert.inner_text())
            page.locator("li").filter(has_text=re.compile(r"no progress since \d\d:\d\d$")).wait_for(timeout=10_000)
            kinds = lambda: [e["kind"] for e in api.get(f"/api/v1/sessions/{sid}/events").json()]  # noqa: E731
            # the socket shows an event at once; the store writes it with the second's samples
            wait_for(lambda: "no_progress" in kinds(), timeout_s=10, interval_s=0.2,
                     what="the stored no_progress event")
            assert "progress" not in kinds()
            assert api.get(f"/api/v1/sessions/{sid}").json()["state"] == "running"  # an alert, not a stop
            shot(page, "live-no-progress")
            play.send(json.dumps({"type": "pointer", "xy": [0.4, 1.3]}))  # toward the loading poses
            alert.wait_for(state="detached", timeout=120_000)
            page.locator("li").filter(has_text=re.compile(r"progress again after \d+ s$")).wait_for(timeout=10_000)
            stored = wait_for(lambda: "progress" in kinds() and kinds(), timeout_s=10, interval_s=0.2,
                              what="the stored progress event")
            assert stored.index("no_progress") < stored.index("progress")
            assert api.get(f"/api/v1/sessions/{sid}").json()["state"] == "running"
            assert api.post(f"/api/v1/sessions/{sid}/stop").status_code == 200
            # the first frame too is solved (it once failed in every laptop session that started fast)
            assert api.get(f"/api/v1/sessions/{sid}").json()["solver_failures"] == 0
        finally:
            api.post(f"/api/v1/sessions/{sid}/stop")
            ctx.close()
    assert not log.errors, log.errors
