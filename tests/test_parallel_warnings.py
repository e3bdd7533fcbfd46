"""Warnings raised in worker processes are shown by the caller, the way the caller shows them."""

from __future__ import annotations

import warnings

import pytest

from collabassess.exception import CollabassessWarning
from collabassess.parallel import LocalRunner


def warn_and_double(x: int) -> int:
    """A task that warns (module level: spawned workers import it by name)."""
    warnings.warn(f"task {x} is odd", CollabassessWarning, stacklevel=1)
    return 2 * x


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_worker_s_warnings_reach_the_caller(jobs: int) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        doubled = list(LocalRunner(jobs).map(warn_and_double, [1, 2, 3]))
    assert doubled == [2, 4, 6]
    assert [str(w.message) for w in caught] == ["task 1 is odd", "task 2 is odd", "task 3 is odd"]
    assert {w.category for w in caught} == {CollabassessWarning}


def test_the_command_line_shows_a_worker_s_warning_as_one_plain_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from collabassess.cli.errors import run_command

    def body() -> int:
        assert list(LocalRunner(2).map(warn_and_double, [5])) == [10]
        return 0

    assert run_command(body) == 0
    err = capsys.readouterr().err
    assert "warning: task 5 is odd" in err
    assert ".py" not in err and "CollabassessWarning" not in err


def test_an_error_filter_of_the_caller_applies_to_a_worker_s_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", CollabassessWarning)
        with pytest.raises(CollabassessWarning, match="task 7 is odd"):
            list(LocalRunner(2).map(warn_and_double, [7]))
