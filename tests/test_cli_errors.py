"""The command line's one error layer: library keywords become flags, warnings one line.

A library error names its argument by keyword (``max_states``); the CLI user
typed a flag (``--max-states``) and must read that.  Each case raises the
library's own error at its real raise site and runs it through
``run_command``, the layer every command goes through.
"""

from __future__ import annotations

import contextlib
import io
import re
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from collabassess.cli.errors import (
    EXIT_FINDINGS,
    EXIT_INTERNAL,
    EXIT_UNUSABLE,
    FLAGS,
    run_command,
)
from collabassess.exception import InternalError, NumericalWarning
from tests.conftest import SPECS, run_cli


def _through_cli(raise_it: Callable[[], object]) -> tuple[int, str]:
    def body() -> int:
        raise_it()
        return 0

    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        code = run_command(body)
    return code, stderr.getvalue()


def _options(**given: object) -> Callable[[], object]:
    from collabassess.engine.concurrent import EvaluationOptions

    return lambda: EvaluationOptions(**given)  # type: ignore[arg-type]


def _simulate_once() -> object:
    from collabassess.markov.montecarlo import simulate_attempts

    return simulate_attempts(None, 1, 0)  # type: ignore[arg-type]


def _runner() -> object:
    from collabassess.parallel import LocalRunner

    return LocalRunner(0)


def _too_many_states() -> object:
    from collabassess.exception import StateSpaceTooLarge

    # The concurrent chain builder's own refusal (markov/concurrent.py) words it so.
    raise StateSpaceTooLarge(
        "the concurrent chain has more than 10 states; raise max_states, use fewer "
        "phases (a larger cv), or estimate the APR by Monte Carlo"
    )


def _goal(**given: float) -> Callable[[], object]:
    from collabassess.engine.trials import TrialGoal

    return lambda: TrialGoal(**given)


def _compare() -> object:
    from collabassess.analysis.compare import compare_groups

    return compare_groups([{"g": "a"}], [1.0], "g", "y", cost_ratio=0.0)


def _anova_ss_type() -> object:
    from collabassess.analysis.linear_anova import least_squares_anova

    return least_squares_anova(np.zeros(4), None, ss_type=4)  # type: ignore[arg-type]


CASES = [
    (_options(max_states=2), "max_states", "--max-states 2: must be at least 3"),
    (_options(method="fast"), "method", "--method fast: is not one of"),
    (_options(precision=2.0), "precision", "--precision 2.0: must lie in (0, 1)"),
    (_options(seed=-1), "seed", "--seed -1: must be >= 0"),
    (_options(cv=1e300), "cv", "--cv 1e+300: must lie in"),
    (
        _options(time_budget=0.0),
        "time_budget",
        "--budget 0.0: must be a finite number of seconds > 0",
    ),
    (_options(monte_carlo=1), "monte_carlo", "--monte-carlo 1: takes 2 to"),
    (_options(semantics="x"), "semantics", "--semantics x: is not one of"),
    (_simulate_once, "episodes", "--monte-carlo 1 is too few"),
    (_runner, "jobs", "--jobs 0 must be at least 1"),
    (_too_many_states, "max_states", "raise --max-states, use fewer phases"),
    (_goal(margin=1.5), "margin", "--margin 1.5 must lie in [0, 1)"),
    (_goal(ci_level=1.0), "ci_level", "--ci-level 1.0 must lie in (0, 1)"),
    (_compare, "cost_ratio", "--cost-ratio 0.0 must be > 0"),
    (_anova_ss_type, "ss_type", "--ss-type 4 must be 1, 2 or 3"),
]


@pytest.mark.parametrize(("raise_it", "keyword", "said"), CASES, ids=[c[1] for c in CASES])
def test_a_library_keyword_reaches_the_user_as_the_flag(
    raise_it: Callable[[], object], keyword: str, said: str
) -> None:
    code, stderr = _through_cli(raise_it)
    assert code == EXIT_UNUSABLE
    assert said in stderr, stderr
    assert not re.search(rf"(?<![\w-]){keyword}\b", stderr.replace(FLAGS[keyword], "")), stderr


def test_every_mapped_flag_is_an_option_of_the_command_line() -> None:
    from collabassess.cli.app import cli_reference_markdown

    reference = cli_reference_markdown()
    missing = [flag for flag in FLAGS.values() if f"{flag} " not in reference]
    assert missing == []


def test_a_keyword_without_a_flag_and_plain_words_stay_as_written() -> None:
    from collabassess.exception import ChainError, LimitError

    plain = LimitError(
        "episodes=10 is too many (the interval narrows as 1/sqrt(episodes))", parameter="episodes"
    )
    assert _through_cli(lambda: (_ for _ in ()).throw(plain))[1].endswith(
        "--monte-carlo 10 is too many (the interval narrows as 1/sqrt(episodes))\n"
    )
    unmapped = ChainError("max_phases=5 is too few", parameter="max_phases")
    assert "max_phases=5 is too few" in _through_cli(lambda: (_ for _ in ()).throw(unmapped))[1]


def test_an_internal_error_is_reported_as_a_bug() -> None:
    def broken() -> object:
        raise InternalError("two parts disagree")

    code, stderr = _through_cli(broken)
    assert code == EXIT_INTERNAL and "internal error" in stderr and "Please report" in stderr


def test_a_warning_is_one_line_without_a_source_path() -> None:
    def warns() -> object:
        warnings.warn("a rate\n  near overflow", NumericalWarning, stacklevel=1)
        with np.errstate(divide="warn"):
            np.float64(1.0) / np.float64(0.0)  # numpy's own warning, not ours
        return None

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        code, stderr = _through_cli(warns)
    assert code == 0
    assert stderr.splitlines() == [
        "warning: a rate near overflow",
        "warning: divide by zero encountered in scalar divide",
    ]
    assert ".py" not in stderr


def test_warnings_as_errors_still_stop_a_command() -> None:
    """run_command only changes how a warning is shown, never the filters.

    One of the library's warnings made an error is a finding (exit 1, its
    text); any other (numpy's, say) escaping a command is still a bug.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code, stderr = _through_cli(lambda: warnings.warn("x y", NumericalWarning, stacklevel=1))
        assert code == EXIT_FINDINGS
        assert "collabassess: error (a warning made an error): x y" in stderr
        code, stderr = _through_cli(lambda: warnings.warn("z", RuntimeWarning, stacklevel=1))
    assert code == EXIT_INTERNAL and "RuntimeWarning" in stderr


ZERO_TIME_LANES = """
version: 1
task: {name: zero-time-lanes}
agents: {R: {type: robot, manipulators: [a, b]}}
actions:
  setup: {kind: setup, time: 1}
  fix: {kind: troubleshooting, time: 10}
  a1: {time: 0}
  a2: {time: 2, cv: 1.0e-9}
  b1: {time: 0}
  b2: {time: 1, success: 0.8, detection: true, cv: 100000}
task_plans:
  P: {agent: R, lanes: {a: [a1, a2], b: [b1, b2]}}
"""


def _edge_runs(tmp_path: Path) -> list[tuple[str, ...]]:
    spec = tmp_path / "zero.yaml"
    spec.write_text(ZERO_TIME_LANES)
    constant = tmp_path / "constant.csv"
    constant.write_text("A,B,y\n" + "0,0,1\n1,0,1\n0,1,1\n1,1,1\n" * 2)
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("g,y\na,1\na,1\nb,1\nb,1\n")
    return [
        ("validate", str(spec)),
        ("evaluate", str(spec), "--semantics", "concurrent", "-q"),
        ("evaluate", str(SPECS / "pih.yaml"), "--semantics", "concurrent", "--cv", "1e-9"),
        ("evaluate", str(SPECS / "pih.yaml"), "--semantics", "concurrent", "--cv", "1e9"),
        ("ttest", "--stats", "1,0,2", "--stats", "1,0,2"),
        ("ttest", "--stats", "1,0,2", "--stats", "2,0,2", "--welch"),
        ("ttest", "--stats", "1e-320,1e-320,3", "--stats", "0,1e-320,3"),
        ("ttest", str(pairs), "--response", "y", "--group", "g", "--a", "a", "--b", "b"),
        ("anova", str(constant), "--factors", "A,B", "--response", "y"),
    ]


def test_edge_inputs_raise_no_warning_at_all(tmp_path: Path) -> None:
    """Zero-time lanes, cv at both ends, constant samples: with warnings as errors no
    run becomes an internal error (exit 3), so no numpy or scipy warning was raised."""
    for args in _edge_runs(tmp_path):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            result = run_cli(*args)
        assert result.returncode in (0, 1, 2), (args, result.stderr)
        assert "Warning" not in result.stderr and "Traceback" not in result.stderr, args
