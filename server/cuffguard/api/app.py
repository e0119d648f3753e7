"""The FastAPI app. Its lifespan opens the Zenoh session, the sqlite store and the device hub, and
closes all three on shutdown (an unclosed Zenoh session would hang the process)."""

from __future__ import annotations

import contextlib
from collections.abc import AsyncIterator
from pathlib import Path
from urllib.parse import urlencode

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles

from cuffguard import __version__
from cuffguard.api.errors import ERROR_RESPONSES, out_of_range_id
from cuffguard.api.routes import audit, auth, devices, health, login_form, patients, play, users, viz
from cuffguard.api.routes import calibrations as calibration_routes
from cuffguard.api.routes import sessions as sessions_routes
from cuffguard.api.security import LoginRateLimiter, signed_in
from cuffguard.api.settings import Settings
from cuffguard.bus.connection import open_connection
from cuffguard.session.device_hub import DeviceHub
from cuffguard.session.manager import SessionManager
from cuffguard.session.models import ModelStore
from cuffguard.store.db import Database
from cuffguard.store.devices import DeviceRepository

_NO_WEB = """<!doctype html><title>CuffGuard</title><p>The web UI is not built: run <code>make run</code>
(or <code>cd web &amp;&amp; npm ci &amp;&amp; npm run build</code>).
The API is at <a href="/docs">/docs</a>.</p>"""


def _start_viz(settings: Settings) -> object | None:
    """The 3D view's viser server (imported here: viser is a heavy import), or None when disabled."""
    if not settings.viz:
        return None
    from cuffguard.viz.server import VizServer

    return VizServer(host="127.0.0.1", port=0).start()


#: The web app's routes (history API): each answers its surface's HTML, the page routes itself.
_DASHBOARD_ROUTES = ("/login", "/patients", "/patients/{patient_id}", "/sessions/{session_id}",
                     "/sessions/{session_id}/report", "/devices")


def _add_spa_routes(app: FastAPI, web_dir: Path) -> None:
    """Serve ``index.html`` (dashboard) or ``play.html`` (patient game) for the app's routes, so a
    reload or a shared link works; /api/* and the built assets are left to their own routes."""
    headers = {"Cache-Control": "no-cache"}

    def dashboard(request: Request) -> Response:
        # A clinician page without a valid sign-in goes to /login (and back afterwards) before any
        # script runs; the app still handles a sign-in that expires while a page is open.
        if request.url.path != "/login" and not signed_in(request):
            here = request.url.path + (f"?{request.url.query}" if request.url.query else "")
            return RedirectResponse("/login?" + urlencode({"next": here}), status_code=303,
                                    headers={"Cache-Control": "no-store"})
        return FileResponse(web_dir / "index.html", headers=headers)

    def play_page() -> FileResponse:
        page = web_dir / "play.html"
        return FileResponse(page if page.is_file() else web_dir / "index.html", headers=headers)

    for path in _DASHBOARD_ROUTES:
        app.add_api_route(path, dashboard, methods=["GET"], include_in_schema=False)
    app.add_api_route("/play/{token}", play_page, methods=["GET"], include_in_schema=False)


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        db = Database(settings.db_path)
        try:
            with open_connection(settings.bus) as session:
                hub = DeviceHub(session, DeviceRepository(db), silence_s=settings.device_silence_s)
                hub.start()
                models = ModelStore(settings.grid_resolution_deg)
                models.start()  # the static force grid loads (or builds) in the background
                sessions = SessionManager(db, hub, models)
                sessions.recover()  # running/paused sessions of a dead server → interrupted
                app.state.settings, app.state.db, app.state.hub = settings, db, hub
                app.state.sessions = sessions
                app.state.viz = _start_viz(settings)  # 3D view (issue 14): loopback viser, proxied at /viz/
                try:
                    yield
                finally:
                    if app.state.viz is not None:
                        app.state.viz.stop()
                    sessions.close()
                    hub.close()
        finally:
            db.close()

    app = FastAPI(title="CuffGuard", version=__version__, lifespan=lifespan)
    app.add_exception_handler(OverflowError, out_of_range_id)
    app.include_router(health.router, prefix="/api/v1")
    app.include_router(devices.router, prefix="/api/v1", responses=ERROR_RESPONSES)
    for router in (auth.router, users.router, patients.router, audit.router):  # accounts (issue 9)
        app.include_router(router, prefix="/api/v1", responses=ERROR_RESPONSES)
    for router in (sessions_routes.router, play.router):  # live sessions (issue 10)
        app.include_router(router, prefix="/api/v1", responses=ERROR_RESPONSES)
    app.include_router(calibration_routes.router, prefix="/api/v1", responses=ERROR_RESPONSES)  # issue 15
    app.state.login_limiter = LoginRateLimiter()  # in memory, per process
    app.include_router(viz.router)  # /viz/<session_id>/ (issue 14), before the web mount
    app.include_router(login_form.router)  # POST /login: the sign-in page's native form post
    if (settings.web_dir / "index.html").is_file():
        _add_spa_routes(app, settings.web_dir)
        app.mount("/", StaticFiles(directory=settings.web_dir, html=True), name="web")
    else:
        @app.get("/", response_class=HTMLResponse, include_in_schema=False)
        def no_web() -> str:
            return _NO_WEB
    return app
