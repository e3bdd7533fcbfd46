"""The one family of errors, and of warnings, the library raises on purpose.

Every error derives from :class:`CollabassessError`.  Errors about a user's
file carry located :class:`~collabassess.diagnostics.Diagnostic` findings
(:class:`InputError` and its subclasses); the others name the parameter and
the value that cannot be used, in the library's own terms.  An error about
one argument says which in ``parameter`` (the library's keyword, such as
``"max_states"``): the command line turns that keyword into the flag its
user typed (``--max-states``), so its messages never name a keyword.

Errors that callers (and Python's protocols) rely on being a ``ValueError``
or ``TypeError`` subclass them too, so ``except ValueError`` keeps working.

::

    CollabassessError
    +-- InputError            located findings about a file
    |   +-- SpecUnusable      the file cannot be read as a YAML mapping
    |   +-- SpecInvalid       the spec was read but has findings
    |   +-- DataError         an experiment CSV that cannot be used
    |   +-- BagError          a ROS bag, or its topic map, that cannot be used
    +-- StructureError        a plan shape or structural effect (located by key path)
    +-- ParameterError        an argument a function cannot use (ValueError)
    |   +-- SelectionError    a parameter names something the spec does not have
    |   +-- ChainError        parameters that do not describe a valid chain
    |   |   +-- StateSpaceTooLarge   more states than max_states allows
    |   |   +-- ExactUnavailable     no exact method answers the variant
    |   +-- AnalysisError     input an analysis cannot use
    |   |   +-- DesignError   a factor value that cannot be coded (row, column)
    |   +-- ExportError       an export that cannot be made
    |   +-- LimitError        a job refused before it starts: too large for a limit
    +-- ParameterTypeError    an argument of the wrong kind (TypeError)
    +-- OutputError           an output that cannot be written
    |   +-- OutputExists      it exists and force was not given
    |   +-- OutputRefused     the place cannot take it
    +-- SchedulerError        a Dask scheduler that cannot be reached or used
    +-- UsageProblem          a command-line flag value that cannot be used
    +-- InternalError         two parts of the library disagree: a bug, never bad input

    CollabassessWarning (UserWarning)
    +-- NumericalWarning      a result computed, but at the edge of floating point
    +-- DataWarning           a located finding in a data file that did not stop the reading

Every error pickles with its attributes (a worker process's error reaches
the parent whole), whatever its ``__init__`` takes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from collabassess.diagnostics import Diagnostic, KeyPath

__all__ = [
    "AnalysisError",
    "BagError",
    "ChainError",
    "CollabassessError",
    "CollabassessWarning",
    "DataError",
    "DataWarning",
    "DesignError",
    "ExactUnavailable",
    "ExportError",
    "InputError",
    "InternalError",
    "LimitError",
    "NumericalWarning",
    "OutputError",
    "OutputExists",
    "OutputRefused",
    "ParameterError",
    "ParameterTypeError",
    "SchedulerError",
    "SelectionError",
    "SpecInvalid",
    "SpecUnusable",
    "StateSpaceTooLarge",
    "StructureError",
    "UsageProblem",
]


def _rebuilt(cls: type[CollabassessError], args: tuple[Any, ...], state: dict[str, Any]) -> Any:
    """An error made again from its arguments and attributes, without its ``__init__``."""
    error = cls.__new__(cls)
    error.args = args
    error.__dict__.update(state)
    return error


class CollabassessError(Exception):
    """Base of every error the library raises on purpose.

    Parameters
    ----------
    *args
        The message (and anything else ``Exception`` takes).
    parameter
        The library's keyword of the argument at fault (``"max_states"``),
        or None when no one argument is.

    Examples
    --------
    >>> error = CollabassessError("max_states=2 must be at least 3", parameter="max_states")
    >>> error.parameter, str(error)
    ('max_states', 'max_states=2 must be at least 3')
    """

    #: The library's keyword of the argument at fault, or None.
    parameter: str | None = None

    def __init__(self, *args: object, parameter: str | None = None) -> None:
        super().__init__(*args)
        if parameter is not None:
            self.parameter = parameter

    def __reduce__(self) -> tuple[Any, ...]:
        # The default rebuilds by calling cls(*self.args), which fails for every
        # error whose __init__ takes other arguments than its message.
        return _rebuilt, (type(self), self.args, dict(self.__dict__))


class InputError(CollabassessError):
    """The input cannot be used; carries the located diagnostics."""

    def __init__(self, diagnostics: Sequence[Diagnostic]):
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(d.render() for d in self.diagnostics))


class SpecUnusable(InputError):
    """The file could not be read as a YAML mapping at all."""


class SpecInvalid(InputError):
    """The file was read, but the spec has findings (validation errors)."""


class DataError(InputError):
    """A CSV that cannot be used; every diagnostic names file, row (line) and column."""


class BagError(InputError):
    """A ROS bag or its topic map that cannot be used.

    Findings about the map name its file, line and column; findings about the
    bag name the bag, the topic and when (seconds into the recording) in the message.
    """


class StructureError(CollabassessError):
    """A structural effect or plan shape that cannot be applied, located by key path.

    The plan layer knows key paths, not files; the caller turns the error
    into a located diagnostic of the spec it came from.
    """

    def __init__(self, path: KeyPath, code: str, message: str, hint: str = ""):
        super().__init__(message)
        self.path, self.code, self.message, self.hint = path, code, message, hint


class ParameterError(CollabassessError, ValueError):
    """An argument that a library function cannot use: what it is and what it must be.

    The message names the argument by its keyword (``jobs=0 must be at least
    1``) and ``parameter`` holds that keyword.
    """


class ParameterTypeError(CollabassessError, TypeError):
    """An argument of the wrong kind (a table that was not read by the library's reader)."""


class SelectionError(ParameterError):
    """A parameter names something the spec does not have (a task plan, factor, sub-plan).

    ``parameter`` is the library's name of the argument (``task_plan``,
    ``variant``, ...), ``value`` what was given and ``reason`` what is wrong,
    with what exists: ``task_plan='RD-T3' is not a task plan of this spec; it has ...``.
    """

    def __init__(self, parameter: str, value: object, reason: str):
        super().__init__(f"{parameter}={value!r} {reason}", parameter=parameter)
        self.value, self.reason = value, reason


class ChainError(ParameterError):
    """Parameters that do not describe a valid chain (named, with the value given)."""


class StateSpaceTooLarge(ChainError):
    """A chain with more reachable states (or more work) than allowed, refused before it is built.

    ``reason`` says what is too large, ``advice`` what to do instead; the
    message is both.  ``parameter`` is the limit that refused it:
    ``"max_states"`` unless said otherwise.

    Examples
    --------
    >>> error = StateSpaceTooLarge("the chain has more than 3 states")
    >>> error.reason, error.parameter
    ('the chain has more than 3 states', 'max_states')
    >>> str(error)
    'the chain has more than 3 states; raise max_states, or estimate the APR by Monte Carlo'
    """

    parameter: str | None = "max_states"

    def __init__(
        self,
        reason: str,
        advice: str = "raise max_states, or estimate the APR by Monte Carlo",
        *,
        parameter: str | None = None,
    ) -> None:
        self.reason, self.advice = reason, advice
        super().__init__(f"{reason}; {advice}", parameter=parameter)


class ExactUnavailable(ChainError):
    """No exact method answers a variant (its times, or a chain above the state limit).

    ``where`` names the task plan and variant, ``reason`` says why and, when
    the state limit is the cause, ``limit`` is that limit (and ``parameter``
    is ``"max_states"``).  The message offers the route that works: the
    Monte Carlo method.
    """

    def __init__(self, where: str, reason: str, limit: int | None = None):
        self.where, self.reason, self.limit = where, reason, limit
        route = "raise max_states, or " if limit is not None else ""
        super().__init__(
            f"no exact answer for {where or 'this variant'}: {reason}; {route}"
            "use method='monte-carlo' (simulated to a stated precision)",
            parameter="max_states" if limit is not None else "method",
        )


class AnalysisError(ParameterError):
    """Input that an analysis cannot use, said in its terms (what was expected, given)."""


class DesignError(AnalysisError):
    """A factor value that cannot be coded, with the row (index into the data) and column.

    Parameters
    ----------
    row : int
        The row's index into the data (0-based).
    column : str
        The factor's column.
    code : str
        A short name of the finding, such as ``"one-level"``.
    message : str
        What is wrong.
    hint : str
        How to fix it.

    Attributes
    ----------
    row, column, code, hint
        As given.

    Examples
    --------
    >>> from collabassess.analysis.design import code_design
    >>> try:
    ...     code_design({"A": ["1", "1"]}, ["A"])
    ... except DesignError as error:
    ...     print(error.row, error.column, error.code)
    0 A one-level
    """

    def __init__(self, row: int, column: str, code: str, message: str, hint: str) -> None:
        super().__init__(message)
        self.row, self.column, self.code, self.hint = row, column, code, hint


class ExportError(ParameterError):
    """An export that cannot be made (an unknown target or graph)."""


class LimitError(ParameterError):
    """A job that would exceed a size, memory or time limit, refused before it starts.

    The message says how large the job is and which option makes it fit.
    """


class OutputError(CollabassessError):
    """An output that cannot be written (it exists, or the place cannot take it)."""


class OutputExists(OutputError):
    """The output exists and ``force`` was not given."""


class OutputRefused(OutputError):
    """The output cannot be written there (with the path and the reason)."""


class SchedulerError(CollabassessError):
    """A Dask scheduler that cannot be reached (or the package to reach it is missing)."""


class UsageProblem(CollabassessError):
    """Bad command-line input (a flag value), reported with the fix."""


class InternalError(CollabassessError):
    """Two parts of the library disagree: a bug to report, never the user's input."""


class CollabassessWarning(UserWarning):
    """Base of every warning the library issues; the command line shows it as one line."""


class NumericalWarning(CollabassessWarning):
    """A result was computed, but floating point limits its meaning (said in plain words)."""


class DataWarning(CollabassessWarning):
    """A data file was read, but a part of it looks wrong.

    Its text is the located finding as written (``file:line:col: column:
    warning[code]: message`` and the hint on the next line), so a warning
    raised again in another process stays whole.
    """
