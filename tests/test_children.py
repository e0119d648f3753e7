"""Child processes started by `run` and the benches do not outlive a parent killed with SIGKILL."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import wait_for


def _state(pid: int) -> str:
    """The process state letter from /proc (Z = exited, not reaped yet), or "gone"."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return "gone"


@pytest.mark.skipif(not sys.platform.startswith("linux") or shutil.which("setpriv") is None,
                    reason="the parent-death signal needs Linux and util-linux's setpriv")
def test_a_child_dies_with_its_killed_parent() -> None:
    code = ("import time; from cuffguard.commands._children import start_child; "
            "p = start_child(['sleep', '120']); print(p.pid, flush=True); time.sleep(120)")
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())  # type: ignore[union-attr]
    try:
        wait_for(lambda: Path(f"/proc/{child}/cmdline").read_bytes().startswith(b"sleep"), what="sleep exec'd")
        os.kill(parent.pid, signal.SIGKILL)  # no clean-up runs in the parent
        parent.wait()
        wait_for(lambda: _state(child) in ("Z", "gone"), timeout_s=10, what="the orphaned child to end")
    finally:
        if _state(child) not in ("Z", "gone"):
            os.kill(child, signal.SIGKILL)
