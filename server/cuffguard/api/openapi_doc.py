"""The API's OpenAPI document, built from the app without starting it (issue 11).

``shared/openapi.json`` is a committed snapshot of :func:`openapi_text`; the web app's REST types
(``web/src/lib/rest.gen.ts``) are generated from it by ``web/scripts/gen-rest.mjs``. Building the
document needs neither Zenoh nor the database: the app's lifespan does not run for ``app.openapi()``.
Refresh the snapshot with ``cuffguard openapi`` (then ``npm run gen`` in web/);
``tests/api/test_openapi_contract.py`` fails when it is stale.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from cuffguard.api.settings import REPO_ROOT, Settings

#: Where the snapshot lives in a source checkout.
SNAPSHOT = REPO_ROOT / "shared" / "openapi.json"


def openapi_document() -> dict[str, Any]:
    """``create_app().openapi()`` with fixed settings: the environment, a built web UI and the 3D view
    do not change the document (their routes are outside the schema anyway)."""
    from cuffguard.api.app import create_app

    settings = Settings(web_dir=Path("/nonexistent/cuffguard-web"), viz=False)
    return create_app(settings).openapi()


def openapi_text(document: dict[str, Any] | None = None) -> str:
    """The document as deterministic text: sorted keys, two-space indent, UTF-8, trailing newline."""
    doc = openapi_document() if document is None else document
    return json.dumps(doc, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
