"""The whole OpenAPI document fuzzed with schemathesis against a running server, signed in as a
clinician with a patient and a session in the store: no 5xx, every response as documented (status
code, content type, schema). ``make test`` sends a few examples per operation; the figure in
docs/reliability.md comes from ``CUFFGUARD_SCHEMATHESIS_EXAMPLES=100`` (command there)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from cuffguard.bench._stack import Stack
from tests.reliability.test_kill9 import FAST

pytestmark = [pytest.mark.integration, pytest.mark.reliability]
EXAMPLES = os.environ.get("CUFFGUARD_SCHEMATHESIS_EXAMPLES", "3")
CHECKS = "not_a_server_error,status_code_conformance,content_type_conformance,response_schema_conformance"
ST = shutil.which("st", path=str(Path(sys.executable).parent))
#: Found by this test in routes owned elsewhere and reported (not fixed here); anything else fails.
KNOWN: set[str] = set()


@pytest.mark.skipif(ST is None, reason="schemathesis is not installed (pip install -e '.[dev]')")
def test_openapi_fuzz_finds_no_server_errors_and_no_schema_violations(tmp_path) -> None:
    stack = Stack(tmp_path / "stack")
    (tmp_path / "stack").mkdir()
    try:
        stack.start_server(env=FAST)
        stack.create_session(None, "laptop", max_duration_s=60.0)  # ids 1 exist for patients and sessions
        cookie, csrf = stack.cookie_header(), stack.client.headers["X-CSRF-Token"]
        report = tmp_path / "report"
        run = subprocess.run(
            [ST, "run", stack.base_url + "/openapi.json", "-H", f"Cookie: {cookie}", "-H", f"X-CSRF-Token: {csrf}",
             "--checks", CHECKS, "-n", EXAMPLES, "--phases", "examples,coverage,fuzzing", "--seed", "1",
             "--request-timeout", "30", "--exclude-path-regex", "auth/logout|/disable$",
             "--report", "junit", "--report-dir", str(report)],
            capture_output=True, text=True, timeout=1200)
        assert stack.server.poll() is None, "the server survived the fuzzing"
    finally:
        stack.close()
    failures = _failures(report)
    generated = re.search(r"(\d+) generated", run.stdout)
    print(f"\nschemathesis: {generated.group(1) if generated else '?'} test cases, {len(failures)} failures "
          f"({sorted(set(failures) & KNOWN)} known and reported)")
    assert set(failures) <= KNOWN, "\n".join(failures) + "\n" + run.stdout[-3000:]
    assert "Server error" not in run.stdout
    assert run.returncode == 0 or failures, run.stdout[-3000:] + run.stderr[-2000:]


def _failures(report: Path) -> list[str]:
    out = []
    for path in report.glob("junit-*.xml"):
        for case in ET.parse(path).iter("testcase"):
            for bad in (*case.findall("failure"), *case.findall("error")):
                codes = sorted(set(re.findall(r"- (ST\d+ [^\n]+|Server error[^\n]*)", bad.text or "")))
                out.append(f"{case.get('name')}: {'; '.join(codes) or (bad.get('message') or '')[:200]}")
    return out
