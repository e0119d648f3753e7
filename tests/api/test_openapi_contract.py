"""The committed OpenAPI snapshot and the web app's REST types derived from it are current (issue 11).

``shared/openapi.json`` is ``create_app().openapi()`` as deterministic text (``cuffguard openapi`` writes
it); ``web/src/lib/rest.gen.ts`` is generated from it by ``web/scripts/gen-rest.mjs`` (``npm run gen``).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from cuffguard.api.openapi_doc import SNAPSHOT, openapi_document, openapi_text
from cuffguard.cli import main

ROOT = Path(__file__).resolve().parents[2]
REFRESH = "run `.venv/bin/cuffguard openapi` (repository root), then `npm run gen` in web/, and commit both files"


@pytest.fixture(scope="module")
def document() -> dict:
    return openapi_document()


def test_snapshot_is_the_apps_document(document: dict) -> None:
    assert SNAPSHOT == ROOT / "shared" / "openapi.json"
    assert SNAPSHOT.is_file(), f"shared/openapi.json is missing: {REFRESH}"
    committed = SNAPSHOT.read_text(encoding="utf-8")
    assert committed == openapi_text(document), f"shared/openapi.json is stale: {REFRESH}"


def test_text_is_deterministic(document: dict) -> None:
    text = openapi_text(document)
    assert text.endswith("}\n") and not text.endswith("\n\n")
    assert text == openapi_text(json.loads(text))  # sorted keys, fixed indent: a round trip changes nothing
    assert text == openapi_text()  # a second build of the app gives the same document


def test_document_describes_the_rest_models(document: dict) -> None:
    schemas = document["components"]["schemas"]
    for name in ("UserOut", "SessionOut", "PatientOut", "PatientIn", "SessionIn", "Device", "ErrorOut"):
        assert name in schemas
    # The enums the server's database enforces are in the document, so the web types keep them.
    assert schemas["PatientOut"]["properties"]["sex"]["enum"] == ["male", "female"]
    assert schemas["UserOut"]["properties"]["role"]["enum"] == ["clinician", "admin"]


def test_cli_check_and_write(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "openapi.json"
    assert main(["openapi", "--out", str(out), "--check"]) == 1  # missing counts as stale
    assert "is stale" in capsys.readouterr().err
    assert main(["openapi", "--out", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == SNAPSHOT.read_text(encoding="utf-8")
    assert main(["openapi", "--out", str(out), "--check"]) == 0
    out.write_text(out.read_text(encoding="utf-8").replace('"CuffGuard"', '"Other"'), encoding="utf-8")
    assert main(["openapi", "--out", str(out), "--check"]) == 1
    capsys.readouterr()
    assert main(["openapi", "--out", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["info"]["title"] == "CuffGuard"


def test_every_schema_has_a_generated_type(document: dict) -> None:
    generated = (ROOT / "web" / "src" / "lib" / "rest.gen.ts").read_text(encoding="utf-8")
    marked = set(re.findall(r"^ \* openapi: (\w+)$", generated, flags=re.M))
    assert marked == set(document["components"]["schemas"]), f"web/src/lib/rest.gen.ts is stale: {REFRESH}"


@pytest.mark.skipif(shutil.which("node") is None, reason="node is not on PATH (npm run typecheck runs this check)")
def test_rest_gen_is_current() -> None:
    proc = subprocess.run(["node", str(ROOT / "web" / "scripts" / "gen-rest.mjs"), "--check"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, f"{proc.stderr.strip()} ({REFRESH})"
