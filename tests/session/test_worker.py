"""One long computation in a child process: its result or its exception comes back, it runs at a lower
priority in another process, and a child that dies says so instead of hanging its caller."""

from __future__ import annotations

import os

import pytest

from cuffguard.session.worker import NICENESS, WorkerError, run_in_process


def test_the_result_is_computed_in_another_process_at_a_lower_priority() -> None:
    pid, niceness = run_in_process(_pid_and_niceness)
    assert pid != os.getpid()
    assert niceness == min(19, os.nice(0) + NICENESS)


def test_arguments_go_in_and_the_result_comes_back() -> None:
    assert run_in_process(divmod, 17, 5) == (3, 2)
    assert run_in_process(sorted, [3, 1, 2], reverse=True) == [3, 2, 1]


def test_the_childs_exception_is_raised_in_the_caller() -> None:
    with pytest.raises(ValueError, match="invalid literal"):
        run_in_process(int, "not a number")


def test_a_child_that_dies_without_a_result_raises_instead_of_hanging() -> None:
    with pytest.raises(WorkerError, match="exit code 3"):
        run_in_process(os._exit, 3)


def _pid_and_niceness() -> tuple[int, int]:
    return os.getpid(), os.nice(0)
