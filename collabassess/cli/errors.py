"""The one place where errors and warnings become exit codes and messages.

A library error that names its argument (``parameter``, the library's
keyword) is shown with the flag the user typed instead: ``max_states`` in a
message becomes ``--max-states``.  A warning, the library's or another
package's, is one line ``warning: ...`` on stderr, without a source path.
"""

from __future__ import annotations

import ast
import contextlib
import dataclasses
import functools
import re
import shlex
import sys
import warnings
from collections.abc import Callable, Iterator
from typing import TextIO

from collabassess.cli.terminal import diagnostic_line, paint
from collabassess.diagnostics import Diagnostic
from collabassess.exception import (
    CollabassessError,
    CollabassessWarning,
    DataError,
    DataWarning,
    ExactUnavailable,
    InputError,
    InternalError,
    SelectionError,
    UsageProblem,
)

__all__ = [
    "EXIT_FINDINGS",
    "EXIT_INTERNAL",
    "EXIT_OK",
    "EXIT_UNUSABLE",
    "FLAGS",
    "UsageProblem",
    "as_flags",
    "flagged_message",
    "quiet_data_warnings",
    "run_command",
    "show_warning",
]

EXIT_OK = 0
EXIT_FINDINGS = 1
EXIT_UNUSABLE = 2
EXIT_INTERNAL = 3

#: The command line's flag for each library keyword an error names as its ``parameter``.
FLAGS = {
    "task_plan": "--task-plan",
    "variant": "--variant",
    "target": "--to",
    "graph": "--graph",
    "subplan": "--subplan",
    "rank_by": "--rank-by",
    "strategy": "--strategy",
    "action": "--action",
    "max_states": "--max-states",
    "method": "--method",
    "precision": "--precision",
    "seed": "--seed",
    "cv": "--cv",
    "episodes": "--monte-carlo",
    "jobs": "--jobs",
    "replicates": "--replicates",
    "top": "--top",
    "time_budget": "--budget",
    "monte_carlo": "--monte-carlo",
    "distribution": "--distribution",
    "semantics": "--semantics",
    "ci_level": "--ci-level",
    "margin": "--margin",
    "assurance": "--assurance",
    "max_extra": "--max-extra",
    "cost_ratio": "--cost-ratio",
    "ss_type": "--ss-type",
    "force": "--force",
    "input_draws": "--input-draws",
    "where": "--where",
    "scheduler": "--scheduler",
    "level": "--level",
    "levels": "--levels",
    "factors": "--factors",
    "categorical": "--categorical",
    "continuous": "--continuous",
    "average_by": "--average-by",
    "response": "--response",
    "by": "--by",
    "block": "--block",
    "pool": "--pool",
    "welch": "--welch",
    "round_digits": "--round",
    "controls": "--control",
    "terms": "--terms",
    "posthoc": "--posthoc",
    "ttests": "--ttest",
    "whatifs": "--whatif",
    "success_new": "--success",
    "max_delta": "--max-delta",
    "alpha": "--alpha",
}


@functools.cache
def _keywords(bare: bool = True) -> re.Pattern[str]:
    """Every keyword of :data:`FLAGS` as a whole word followed by ``=`` or ``='...'``.

    Alone only a keyword with a ``_``: a bare ``max_states`` is code wherever it
    appears, but a bare ``episodes`` or ``seed`` is an ordinary word of the
    sentence ("1/sqrt(episodes)").  ``force=True`` is the flag alone.  With
    ``bare`` False only assignments are keywords (a CSV finding names columns
    such as ``task_plan``).  One pattern for all, read left to right, so a
    quoted value (``where='subplan=SP1'``) is never read again as a keyword.
    """

    def names(found: list[str]) -> str:  # (?!) matches nothing: no keyword of the kind
        return "|".join(re.escape(k) for k in sorted(found, key=len, reverse=True)) or "(?!)"

    def assignment(n: int) -> str:
        return rf"=(?:'(?P<quoted{n}>[^']*)'|(?P<true{n}>True)\b|(?=\S))"

    alone = [k for k in FLAGS if bare and "_" in k]
    assigned = [k for k in FLAGS if k not in alone]
    # After a "/" it is part of a path (/runs/max_states/out.json exists), not a keyword.
    return re.compile(
        rf"(?<![\w/-])(?:(?P<alone>{names(alone)})\b(?:{assignment(1)})?"
        rf"|(?P<assigned>{names(assigned)})\b{assignment(2)})"
    )


def _unescaped(inner: str) -> str:
    """The string whose single-quoted ``repr`` has ``inner`` between the quotes."""
    try:
        value = ast.literal_eval(f"'{inner}'")
    except (SyntaxError, ValueError):  # not a repr after all: keep the text as written
        return inner
    return value if isinstance(value, str) else inner


def _as_flag(match: re.Match[str]) -> str:
    n = 1 if match.group("alone") else 2
    flag = FLAGS[match.group("alone") or match.group("assigned")]
    quoted = match.group(f"quoted{n}")
    if quoted is not None:
        # The value (its repr's escapes undone), quoted as a shell needs it: pasted back,
        # the hint gives the library the same text.
        return f"{flag} {shlex.quote(_unescaped(quoted))}"
    if match.group(f"true{n}") is not None:  # force=True
        return flag
    return f"{flag} " if match.group(0).endswith("=") else flag


def as_flags(message: str, bare: bool = True) -> str:
    r"""A library message with every keyword of :data:`FLAGS` written as the user's flag.

    ``max_states=2 must be at least 3`` reads ``--max-states 2 must be at least
    3``; ``method='monte-carlo'`` reads ``--method monte-carlo``; ``force=True``
    reads ``--force``.  Words that are no keyword are left as they are.

    Examples
    --------
    >>> as_flags("raise max_states, or use method='monte-carlo'")
    'raise --max-states, or use --method monte-carlo'
    >>> as_flags("pass force=True to overwrite it; the seed is kept")
    'pass --force to overwrite it; the seed is kept'
    >>> as_flags("keep the task_plan column: by='task_plan'", bare=False)
    'keep the task_plan column: --by task_plan'

    A quoted value is quoted again where a shell needs it:

    >>> as_flags("terms=' , ' names no term; terms='B*A' would work")
    "--terms ' , ' names no term; --terms 'B*A' would work"
    >>> value = "C:" + chr(92) + "runs"  # one backslash
    >>> print(as_flags(f"cannot read where={value!r}"))
    cannot read --where 'C:\runs'

    A value is the user's text, never read again as a keyword:

    >>> as_flags("keep one with where='subplan=SP1'")
    'keep one with --where subplan=SP1'
    """
    return _keywords(bare).sub(_as_flag, message)


def flagged_message(exc: BaseException) -> str:
    """The error's message with the library's keywords written as the user's flags.

    Examples
    --------
    >>> from collabassess.exception import ChainError
    >>> flagged_message(ChainError("max_states=2 must be at least 3", parameter="max_states"))
    '--max-states 2 must be at least 3'
    """
    return as_flags(str(exc))


def _selection_message(exc: SelectionError) -> str:
    flag = FLAGS.get(str(exc.parameter), str(exc.parameter))
    if exc.value is None:
        return f"{flag} {exc.reason}"
    return f"{flag} {exc.value!r} {exc.reason}"


def _exact_message(exc: ExactUnavailable) -> str:
    route = "raise --max-states, or " if exc.limit is not None else ""
    return (
        f"no exact answer for {exc.where or 'this variant'}: {as_flags(exc.reason)}; {route}"
        "use --method monte-carlo (simulated to --precision) or --method auto"
    )


def _flagged_finding(exc: InputError, diagnostic: Diagnostic) -> Diagnostic:
    """A CSV finding with its keyword assignments (``where='COLUMN=VALUE'``) as flags.

    Only a CSV's findings are rewritten, and only assignments: a spec's
    findings name its own keys, and a CSV's name columns (``task_plan``).
    """
    if not isinstance(exc, DataError):
        return diagnostic
    return dataclasses.replace(
        diagnostic,
        message=as_flags(diagnostic.message, bare=False),
        hint=as_flags(diagnostic.hint, bare=False),
    )


def _error(message: str) -> None:
    """An error line on stderr: red where colour is on."""
    print(paint(message, "red", sys.stderr), file=sys.stderr)


def show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    """Show a warning as one line ``warning: ...`` (a drop-in for ``warnings.showwarning``).

    The source file and line of the code that warned mean nothing to a user
    of the command line, so they are left out; so is the category, which the
    message says in words.  A :class:`DataWarning` is a located finding and
    keeps its own form (``file:line:col: column: warning[code]: ...`` and its
    hint).
    """
    stream = sys.stderr if file is None else file
    if issubclass(category, DataWarning):  # a located finding, written as the errors are
        print(paint(str(message), "yellow", stream), file=stream)
        return
    text = as_flags(" ".join(str(message).split()))
    print(paint(f"warning: {text}", "yellow", stream), file=stream)


@contextlib.contextmanager
def quiet_data_warnings(quiet: bool) -> Iterator[None]:
    """With ``-q``, leave a data file's warnings (``DataWarning``) unshown, as the spec's are.

    They stay in the results (an experiment's ``findings``, the verdict's
    warnings).  Where the filters make them errors (``python -W error``),
    ``-q`` leaves that as it is: quiet hides what is shown, not what fails.
    """
    with warnings.catch_warnings():
        if quiet and not _raised_as_errors(DataWarning):
            warnings.simplefilter("ignore", DataWarning)
        yield


def _raised_as_errors(category: type[Warning]) -> bool:
    """Whether the first filter that takes every warning of ``category`` makes it an error."""
    for action, message, of, module, _ in warnings.filters:
        if issubclass(category, of) and message is None and module is None:
            return action == "error"
    return False


def _internal(what: str) -> int:
    """Report a bug (never the user's input) and give its exit code."""
    _error(f"collabassess: internal error {what}. Please report it with the input that caused it.")
    return EXIT_INTERNAL


def run_command(body: Callable[[], int]) -> int:
    """Run a command body; map library errors to messages on stderr and exit codes.

    Findings in a spec that is otherwise readable give 1 for ``validate``; every
    other command cannot go on with an invalid spec, so those give 2.  Warnings
    raised meanwhile are shown by :func:`show_warning`; the filters stay as
    they were (``-W error`` still turns a warning into an error: one of the
    library's gives exit 1, as a finding does under ``validate --strict``).
    """
    with warnings.catch_warnings():
        warnings.showwarning = show_warning
        return _mapped(body)


def _mapped(body: Callable[[], int]) -> int:
    try:
        return body()
    except InputError as exc:
        for diagnostic in exc.diagnostics:
            print(diagnostic_line(_flagged_finding(exc, diagnostic), sys.stderr), file=sys.stderr)
        return EXIT_UNUSABLE
    except SelectionError as exc:
        _error(f"collabassess: error: {_selection_message(exc)}")
        return EXIT_UNUSABLE
    except ExactUnavailable as exc:
        _error(f"collabassess: error: {_exact_message(exc)}")
        return EXIT_UNUSABLE
    except InternalError as exc:
        return _internal(f"({type(exc).__name__}): {exc}")
    except CollabassessError as exc:
        _error(f"collabassess: error: {flagged_message(exc)}")
        return EXIT_UNUSABLE
    except KeyboardInterrupt:
        print("collabassess: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except Exception as exc:  # the one catch-all: internal errors never show a traceback
        return _unexpected(exc)


def _unexpected(exc: Exception) -> int:
    """A library warning that ``-W error`` made an error (exit 1), or else a bug (exit 3)."""
    if isinstance(exc, CollabassessWarning):
        _error(f"collabassess: error (a warning made an error): {as_flags(str(exc))}")
        return EXIT_FINDINGS
    where = ""
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    if tb is not None:
        where = f" at {tb.tb_frame.f_code.co_filename.rsplit('/', 1)[-1]}:{tb.tb_lineno}"
    return _internal(f"({type(exc).__name__}{where}): {exc}")
