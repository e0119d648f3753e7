"""Starting and stopping child processes (adapters, servers) the same way everywhere."""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Sequence
from typing import Any


def start_child(cmd: Sequence[str], **kw: Any) -> subprocess.Popen:
    """A child that does not outlive its parent: where util-linux's ``setpriv`` is installed (Debian,
    the docker images), it sets the parent-death signal and execs the command in place (same pid),
    so a parent killed with SIGKILL, whose own clean-up never runs, takes the child with it. (A
    ``preexec_fn`` would do the same but is unsafe in a process that already runs threads.)"""
    setpriv = shutil.which("setpriv")
    argv = [setpriv, "--pdeathsig", "TERM", "--", *cmd] if setpriv else list(cmd)
    return subprocess.Popen(argv, **kw)


def stop_all(procs: Sequence[subprocess.Popen], timeout_s: float = 5.0) -> None:
    """SIGTERM every running child (newest first) so all shut down in parallel, then wait; kill stragglers."""
    for proc in reversed(procs):
        if proc.poll() is None:
            proc.terminate()
    for proc in procs:
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
