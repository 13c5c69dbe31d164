"""The one-line reason of a failed RQ job (service.rq_failures): a work-horse that exited by
itself (a planner calling ``os._exit``) is said in words, RQ's own text kept."""

from __future__ import annotations

import os
from typing import Any

import pytest

from service.rq_failures import failure_reason, last_failure


class _Result:
    def __init__(self, text: str) -> None:
        self.exc_string = text


class _Job:
    def __init__(self, text: str) -> None:
        self._text = text

    def latest_result(self) -> Any:
        return _Result(self._text)


def _died(status: int) -> str:
    return f"Work-horse terminated unexpectedly; waitpid returned {status}; "


@pytest.mark.parametrize("code", [1, 9, 70])
def test_a_work_horse_that_exited_by_itself_is_said_in_words(code: int) -> None:
    status = code << 8  # what waitpid reports for exit(code)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == code
    assert last_failure(_Job(_died(status))) == (
        f"Work-horse terminated unexpectedly; waitpid returned {status} "
        f"(the process running it exited with status {code}: os._exit or a crash)")


def test_a_signal_and_other_failures_are_left_as_rq_says_them() -> None:
    assert last_failure(_Job("Work-horse terminated unexpectedly; waitpid returned 9 (signal 9); ")) == (
        "Work-horse terminated unexpectedly; waitpid returned 9 (signal 9)")
    assert last_failure(_Job("Traceback ...\nRuntimeError: no")) == "RuntimeError: no"
    assert last_failure(_Job("")) == "unknown reason"


def test_the_reason_a_worker_hands_over_is_said_in_words_too() -> None:
    # the worker passes RQ's text as the job fails (the reason the job record and a sweep's
    # rows get): a work-horse that exited by itself is explained there as well
    assert failure_reason(_Job("ignored"), reason=_died(9 << 8)) == (
        f"Work-horse terminated unexpectedly; waitpid returned {9 << 8} "
        "(the process running it exited with status 9: os._exit or a crash)")
    assert failure_reason(_Job("Traceback ...\nRuntimeError: no")) == "RuntimeError: no"
    assert failure_reason(_Job("RuntimeError: no"), reason="  ") == "RuntimeError: no"
