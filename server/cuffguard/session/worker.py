"""Run one long computation in a child process (edge: processes).

A set-up's robot-reach map (≈ 16 s of Python loops) and a force grid's first build (about a minute)
would share the GIL with every running session if they ran in a server thread: the sessions' 1 kHz
muscle steps and sockets would wait on them. :func:`run_in_process` runs the function in a fresh
``spawn`` process at a lower CPU priority and blocks only the calling thread (the job's own). The
child is a daemon: a server that exits does not wait for it.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any, TypeVar

T = TypeVar("T")

#: Added to the child's nice value: the live sessions keep the CPU when both want it.
NICENESS = 10


class WorkerError(RuntimeError):
    """The child process ended without a result (killed, or out of memory)."""


def _child(send: Connection, fn: Callable[..., Any], args: tuple, kwargs: dict, niceness: int) -> None:
    with contextlib.suppress(OSError):  # not permitted here: run at the parent's priority, not at all
        os.nice(niceness)
    try:
        result: tuple[bool, Any] = (True, fn(*args, **kwargs))
    except Exception as exc:
        result = (False, exc)
    try:
        send.send(result)
    except Exception as exc:  # an exception or a result that does not pickle still reaches the parent
        send.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        send.close()


def run_in_process(fn: Callable[..., T], *args: Any, niceness: int = NICENESS, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)`` computed in a child process; its exception is raised here as it was
    raised there. ``fn`` and its arguments must pickle (a module-level function). Blocks the caller
    until the child is done; :class:`WorkerError` if it ends without a result."""
    ctx = multiprocessing.get_context("spawn")  # no fork of a threaded server (locks, Zenoh, sockets)
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, fn, args, kwargs, niceness), daemon=True,
                       name=f"cuffguard-{getattr(fn, '__name__', 'worker')}")
    proc.start()
    send.close()  # the child holds the only writer: its death ends recv() with EOFError
    try:
        ok, value = recv.recv()
    except EOFError:
        proc.join()
        raise WorkerError(f"the worker process for {getattr(fn, '__name__', fn)!s} ended with exit code "
                          f"{proc.exitcode} and no result") from None
    finally:
        recv.close()
    proc.join()
    if ok:
        return value
    raise value


__all__ = ["NICENESS", "WorkerError", "run_in_process"]
