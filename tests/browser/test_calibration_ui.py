"""Calibrating a patient for camera sessions in the browser, over a real server and a real
``cuffguard adapter camera --source synthetic:hold`` process (real Zenoh) and Debian's chromium.

The clinician signs in, opens the patient, opens "Calibrate for camera sessions" and runs the strength
test through the page: the held weight defaults by sex; a Stop before 10 s of holding is refused with
the server's reason; a second test is held past 10 s and stopped by the clinician ("the patient could
not hold any longer") and shows T_max and the endurance time, which are listed as a new calibration
and become the patient's Tmax. Then the dynamometer form (Fmax → T_max,D). The synthetic hold keeps
the straight arm horizontal for ever, so the clinician's Stop ends it (in real time: the elapsed time
on the page and the hold time agree in the screenshot).

Screenshot: docs/screenshots/calibrate.png (shown in docs/clinician-guide.md).
"""

from __future__ import annotations

import json
import re
import subprocess
import time
from collections.abc import Iterator

import pytest

from tests.browser.conftest import SCREENSHOTS, ConsoleLog, WebServer, shot, sign_in
from tests.conftest import CUFFGUARD
from tests.helpers import stop_process, wait_for

pytestmark = pytest.mark.browser
CAMERA = "cal-cam"
DESKTOP = {"width": 1280, "height": 800}
# The synthetic protocols' body (recordings.synthetic.Body): the patient's segments match it.
PATIENT = {"code": "CAL-1", "side": "right", "sex": "male", "mass_kg": 75.0, "upper_arm_m": 0.33,
           "forearm_m": 0.26, "hand_m": 0.19}


@pytest.fixture(scope="module")
def camera(web_server: WebServer) -> Iterator[str]:
    proc = subprocess.Popen([*CUFFGUARD, "adapter", "camera", "--id", CAMERA, "--source", "synthetic:hold",
                             "--connect", web_server.zenoh_endpoint], stdout=subprocess.DEVNULL)
    try:
        wait_for(lambda: any(d["id"] == CAMERA and d["online"] for d in web_server.api.get("/api/v1/devices").json()),
                 timeout_s=60, interval_s=0.2, what="the camera adapter online")
        yield CAMERA
    finally:
        stop_process(proc)


def _hold_s(page) -> float:
    return float(page.get_by_label("Strength test live readout").get_attribute("data-hold-s") or 0)


def _test_id(page) -> str:
    readout = page.get_by_label("Strength test live readout")
    return (readout.get_attribute("data-test-id") or "") if readout.count() else ""


def _state(page) -> str:
    readout = page.get_by_label("Strength test live readout")
    return (readout.get_attribute("data-state") or "") if readout.count() else ""


def _full_test(page, attempts: int = 3) -> str:
    """Start a test, hold 11 s, Stop: the result's text. A test refused because no frame arrived for a
    second (a stalled, overloaded machine: "tracking lost") is started again, as a clinician would."""
    reasons = []
    for _ in range(attempts):
        before = _test_id(page)
        page.get_by_role("button", name="Start a new strength test").click()
        wait_for(lambda before=before: _test_id(page) != before, timeout_s=15, interval_s=0.1, what="the new test")
        wait_for(lambda: _state(page) == "refused" or (_state(page) == "holding" and _hold_s(page) >= 11.0),
                 timeout_s=40, interval_s=0.1, what="11 s of holding")
        if _state(page) == "holding":
            readout = page.get_by_label("Strength test live readout").inner_text()
            assert re.search(r"\d+\.\d N·m", readout) and "°" in readout
            shot(page, "calibrate-live")
            page.get_by_role("button", name="Stop", exact=True).click()
            wait_for(lambda: _state(page) in ("done", "refused"), timeout_s=15, interval_s=0.1, what="the result")
        if _state(page) == "done":
            return page.get_by_label("Strength test result").inner_text()
        reason = page.get_by_role("alert").filter(has_text="refused").inner_text()
        assert "tracking lost" in reason, reason
        reasons.append(reason)
    raise AssertionError(f"every strength test was refused: {reasons}")


def _signed_in_page(ctx, log: ConsoleLog, web_server: WebServer, path: str):
    """A watched page on ``path``, which first sends the browser to the sign-in page."""
    page = log.watch(ctx.new_page())
    page.goto(f"{web_server.base_url}{path}")
    page.wait_for_url(re.compile(r"/login\?next="))
    sign_in(page, web_server)
    return page


@pytest.mark.timeout(180)
def test_clinician_calibrates_a_patient_through_the_page(chromium, web_server: WebServer, camera: str) -> None:
    api = web_server.api
    r = api.post("/api/v1/patients", json=PATIENT)
    assert r.status_code == 201, r.text
    pid = r.json()["id"]
    log = ConsoleLog()
    ctx = chromium.new_context(viewport=DESKTOP)
    try:
        page = _signed_in_page(ctx, log, web_server, f"/patients/{pid}")
        page.wait_for_url(re.compile(rf"/patients/{pid}$"))
        page.get_by_role("heading", name=re.compile(PATIENT["code"])).wait_for()
        page.get_by_role("button", name="Calibrate for camera sessions").click()

        # The form: a camera device, the held weight by sex (male 2.27 kg), the instructions in plain words.
        assert page.get_by_label("Held weight [kg]").input_value() == "2.27"
        page.get_by_label("Camera device").select_option(camera)
        assert page.get_by_text("hold the straight arm out in front").count() == 1

        # Stopped before 10 s of holding → refused, with the server's reason.
        page.get_by_role("button", name="Start strength test").click()
        wait_for(lambda: _state(page) == "holding", timeout_s=20, interval_s=0.1, what="the hold to begin")
        assert page.get_by_text("Arm horizontal.").count() == 1
        # Closing the panel does not lose a running test: reopened, it shows the same test again.
        first = _test_id(page)
        toggle = page.get_by_role("button", name="Calibrate for camera sessions")
        toggle.click()
        page.get_by_label("Strength test live readout").wait_for(state="detached")
        toggle.click()
        wait_for(lambda: _test_id(page) == first and _state(page) == "holding", timeout_s=10, interval_s=0.1,
                 what="the running test shown again")
        page.get_by_role("button", name="Stop", exact=True).click()
        # (a machine so loaded that no frame came for 1 s refuses with "tracking lost", also the server's words)
        page.get_by_role("alert").filter(has_text=re.compile("hold too short|tracking lost")).wait_for(timeout=15_000)

        # A full test: held past 10 s, then the clinician calls failure with Stop.
        text = _full_test(page)
        tmax = float(re.search(r"T_max\s+([\d.]+) N·m", text).group(1))
        endurance = float(re.search(r"Endurance time\s+([\d.]+) s", text).group(1))
        assert 10.0 <= endurance < 60.0 and "stopped by the clinician" in text

        # Stored: the calibration list shows it, and it is the patient's Tmax now.
        cal = next(c for c in api.get(f"/api/v1/patients/{pid}/calibrations").json()
                   if c["values"].get("method") == "hold")
        assert cal["values"]["tmax_nm"] == pytest.approx(tmax, abs=0.05)
        assert 10.0 < tmax < 150.0
        calibrations = page.get_by_role("region", name="Calibrations", exact=True)
        wait_for(lambda: "method hold" in calibrations.inner_text(), timeout_s=10, what="the new calibration listed")
        assert "evidence" not in calibrations.inner_text()  # the evidence series are not printed
        anthro = page.get_by_role("region", name="Anthropometrics", exact=True)
        wait_for(lambda: f"{tmax:.1f} N·m" in anthro.inner_text(), timeout_s=10, what="the patient's new Tmax")

        # The dynamometer route: Fmax → T_max,D, stored without changing the patient's Tmax.
        page.get_by_label("Fmax [N]").fill("60")
        dyn_form = page.get_by_role("form", name="Dynamometer (Tmax,D)")
        dyn_form.get_by_label("Use the result as the patient's Tmax").uncheck()
        page.get_by_role("button", name="Compute Tmax,D").click()
        page.get_by_role("status").filter(has_text="Tmax,D =").wait_for(timeout=15_000)
        wait_for(lambda: "method dynamometer" in calibrations.inner_text(), timeout_s=10,
                 what="the dynamometer calibration listed")
        assert api.get(f"/api/v1/patients/{pid}").json()["tmax_nm"] == pytest.approx(tmax, abs=0.05)

        # The F/R fit needs ended camera sessions with ratings: this patient has none yet, and the page says so.
        page.get_by_text("No ended camera session with exertion ratings yet").wait_for()
        shot(page, "calibrate", full_page=True)
    finally:
        ctx.close()
    assert not log.errors, log.errors


def _play_and_rate(url: str, ratings: tuple[int, ...], every_s: float, resume, timeout_s: float = 90) -> None:
    """On the patient's socket: a rating every ``every_s`` of session time, then ``every_s`` more of play
    (the fit needs camera samples around each rating). A session paused by a starved device (a loaded
    machine) is resumed, as the clinician would."""
    from websockets.sync.client import connect

    deadline = time.monotonic() + timeout_s
    last_resume = 0.0
    with connect(url, open_timeout=10) as ws:
        sent = 0
        while time.monotonic() < deadline:
            try:
                msg = json.loads(ws.recv(timeout=5))
            except TimeoutError:  # a paused session may send nothing
                resume()
                continue
            if msg.get("type") != "play_frame":
                continue
            if msg["state"] == "paused" and time.monotonic() - last_resume > 1.0:
                last_resume = time.monotonic()
                resume()
            if msg["state"] != "running":
                continue
            if sent < len(ratings) and msg["t_s"] >= every_s * (sent + 1):
                ws.send(json.dumps({"type": "rating", "value": ratings[sent]}))
                sent += 1
            elif sent == len(ratings) and msg["t_s"] >= every_s * (sent + 1):
                return
    raise AssertionError("the camera session did not run long enough for the ratings")


@pytest.mark.timeout(300)  # the first session start of a server loads the muscle models
def test_camera_session_review_plots_both_levels_and_fits_f_and_r(chromium, web_server: WebServer,
                                                                     camera: str) -> None:
    api = web_server.api
    pid = api.post("/api/v1/patients", json={**PATIENT, "code": "CAL-2", "tmax_nm": 50.0}).json()["id"]
    body = {"patient_id": pid, "device_id": camera, "mode": "camera", "max_duration_s": 300, "rating_period_s": 600,
            "targets": {"infraspinatus": 0.8, "supraspinatus": 0.8}}
    r = api.post("/api/v1/sessions", json=body)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    wait_for(lambda: api.post(f"/api/v1/sessions/{sid}/start", timeout=60).status_code == 200, timeout_s=240,
             interval_s=1.0, what="the camera session to start")
    token = api.post(f"/api/v1/sessions/{sid}/join").json()["token"]
    _play_and_rate(web_server.base_url.replace("http", "ws") + f"/api/v1/play/{token}", (3, 5), every_s=2.0,
                   resume=lambda: api.post(f"/api/v1/sessions/{sid}/resume", timeout=30))
    api.post(f"/api/v1/sessions/{sid}/stop")
    wait_for(lambda: api.get(f"/api/v1/sessions/{sid}").json()["state"] == "stopped", timeout_s=20, interval_s=0.2,
             what="the session stopped")
    log = ConsoleLog()
    ctx = chromium.new_context(viewport=DESKTOP)
    try:
        page = _signed_in_page(ctx, log, web_server, f"/sessions/{sid}")
        page.get_by_role("heading", name=re.compile(r"review")).wait_for(timeout=30_000)

        # Review: the torque-level M_F against the muscle-level fatigue, with a caption naming each line.
        card = page.get_by_role("region", name="Camera session: torque-level against muscle-level fatigue")
        card.locator("figure.plot canvas").first.wait_for(timeout=20_000)
        caption = card.locator("figcaption").inner_text()
        assert "torque-level fatigue M_F" in caption and "%MVC ÷ 100" in caption and "infraspinatus" in caption
        card.scroll_into_view_if_needed()
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        card.screenshot(path=str(SCREENSHOTS / "review-camera.png"))

        # F/R fit from the patient page on this session's two ratings.
        page.goto(f"{web_server.base_url}/patients/{pid}")
        page.get_by_role("button", name="Calibrate for camera sessions").click()
        page.get_by_label(re.compile(rf"Session #{sid} .* 2 ratings")).check()
        page.get_by_role("button", name="Fit F and R").click()
        fit = page.get_by_label("F and R fit")
        fit.wait_for(timeout=30_000)
        text = fit.inner_text()
        assert re.search(r"\bF\s+\d+\.\d+ /s", text) and re.search(r"RMSE\s+\d+\.\d+", text), text
        calibrations = page.get_by_role("region", name="Calibrations", exact=True)
        wait_for(lambda: "fr_fit" in calibrations.inner_text(), timeout_s=10, what="the F/R fit listed")
    finally:
        ctx.close()
    stored = [c for c in api.get(f"/api/v1/patients/{pid}/calibrations").json() if c["kind"] == "fr_fit"]
    assert len(stored) == 1 and stored[0]["values"]["sessions"] == [sid] and stored[0]["values"]["n_ratings"] == 2
    assert not log.errors, log.errors
