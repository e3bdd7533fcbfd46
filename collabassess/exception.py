"""The one family of errors the library raises on purpose.

Every error derives from :class:`CollabassessError`.  Errors about a user's
file carry located :class:`~collabassess.diagnostics.Diagnostic` findings
(:class:`InputError` and its subclasses); the others name the parameter and
the value that cannot be used, in the library's own terms (the command line
turns parameter names into its flags).

::

    CollabassessError
    +-- InputError            located findings about a file
    |   +-- SpecUnusable      the file cannot be read as a YAML mapping
    |   +-- SpecInvalid       the spec was read but has findings
    |   +-- DataError         an experiment CSV that cannot be used
    |   +-- BagError          a ROS bag, or its topic map, that cannot be used
    +-- StructureError        a plan shape or structural effect (located by key path)
    +-- SelectionError        a parameter names something the spec does not have
    +-- ChainError            parameters that do not describe a valid chain
    +-- AnalysisError         input an analysis cannot use
    +-- ExportError           an export that cannot be made
    +-- OutputError           an output that cannot be written
    +-- LimitError            a job refused before it starts: too large for a limit
    +-- SchedulerError        a Dask scheduler that cannot be reached or used
"""

from __future__ import annotations

from collections.abc import Sequence

from collabassess.diagnostics import Diagnostic, KeyPath

__all__ = [
    "AnalysisError",
    "BagError",
    "ChainError",
    "CollabassessError",
    "DataError",
    "ExactUnavailable",
    "ExportError",
    "InputError",
    "LimitError",
    "OutputError",
    "ParameterError",
    "SchedulerError",
    "SelectionError",
    "SpecInvalid",
    "SpecUnusable",
    "StateSpaceTooLarge",
    "StructureError",
]


class CollabassessError(Exception):
    """Base of every error the library raises on purpose."""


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


class SelectionError(CollabassessError, ValueError):
    """A parameter names something the spec does not have (a task plan, factor, sub-plan).

    ``parameter`` is the library's name of the argument (``task_plan``,
    ``variant``, ...), ``value`` what was given and ``reason`` what is wrong,
    with what exists: ``task_plan='RD-T3' is not a task plan of this spec; it has ...``.
    """

    def __init__(self, parameter: str, value: object, reason: str):
        super().__init__(f"{parameter}={value!r} {reason}")
        self.parameter, self.value, self.reason = parameter, value, reason


class ChainError(CollabassessError, ValueError):
    """Parameters that do not describe a valid chain (named, with the value given)."""


class StateSpaceTooLarge(ChainError):
    """A chain with more reachable states than allowed (refused before it is built)."""


class ExactUnavailable(ChainError):
    """No exact method answers a variant (its times, or a chain above the state limit).

    ``where`` names the task plan and variant, ``reason`` says why and, when
    the state limit is the cause, ``limit`` is that limit.  The message
    offers the route that works: the Monte Carlo method.
    """

    def __init__(self, where: str, reason: str, limit: int | None = None):
        self.where, self.reason, self.limit = where, reason, limit
        route = "raise max_states, or " if limit is not None else ""
        super().__init__(
            f"no exact answer for {where or 'this variant'}: {reason}; {route}"
            "use method='monte-carlo' (simulated to a stated precision)"
        )


class AnalysisError(CollabassessError, ValueError):
    """Input that an analysis cannot use, said in its terms (what was expected, given)."""


class ExportError(CollabassessError, ValueError):
    """An export that cannot be made (an unknown target or graph)."""


class OutputError(CollabassessError):
    """An output that cannot be written (it exists, or the place cannot take it)."""


class LimitError(CollabassessError, ValueError):
    """A job that would exceed a size, memory or time limit, refused before it starts.

    The message says how large the job is and which option makes it fit.
    """


class SchedulerError(CollabassessError):
    """A Dask scheduler that cannot be reached (or the package to reach it is missing)."""


class ParameterError(CollabassessError, ValueError):
    """An argument outside what a library function accepts.

    For example an interest rate at or below -1, or a button the current phase
    ignores; the message names the argument and its value.
    """
