"""collabassess: task-level performance assessment of collaborative robot systems.

Describe a task, its agents, actions, strategies and coordination in a YAML
spec; collabassess checks it, reduces each task plan to a chain of
equivalent sub-plans, solves the CTMC and reports the Average Product Rate
(APR, good products per second), money and rankings.

>>> import collabassess
>>> spec = collabassess.load("specs/rrc-internal.yaml")
>>> round(collabassess.variant_results(collabassess.evaluate(spec))[0].apr, 6)
0.103651

Importing the package is cheap: the functions and types below are loaded on
first use.  The statistics on arrays live in :mod:`collabassess.stats`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from collabassess._version import __version__
from collabassess.diagnostics import Diagnostic, Severity
from collabassess.exception import (
    AnalysisError,
    BagError,
    ChainError,
    CollabassessError,
    CollabassessWarning,
    DataError,
    DataWarning,
    DesignError,
    ExactUnavailable,
    ExportError,
    InputError,
    InternalError,
    LimitError,
    NumericalWarning,
    OutputError,
    OutputExists,
    OutputRefused,
    ParameterError,
    ParameterTypeError,
    SchedulerError,
    SelectionError,
    SpecInvalid,
    SpecUnusable,
    StateSpaceTooLarge,
    StructureError,
    UsageProblem,
)

if TYPE_CHECKING:
    from collabassess import stats
    from collabassess.api import (
        EvaluationOptions,
        ValidationOutcome,
        evaluate,
        evaluation_document,
        export_variant,
        from_dict,
        from_model,
        input_draws,
        load,
        plan_more_trials,
        select,
        sensitivities,
        spec_files,
        sweep,
        validate_files,
        variant_results,
        whatif_action,
        whatif_for_spec,
        whatif_strategy,
    )
    from collabassess.engine.evaluate import Evaluation, PlanEvaluation
    from collabassess.engine.select import SelectedVariant
    from collabassess.engine.verdict import Verdict, decide
    from collabassess.results import SubPlanResult, VariantResult, WhatIf
    from collabassess.taskspec.spec import Spec

__all__ = [
    "AnalysisError",
    "BagError",
    "ChainError",
    "CollabassessError",
    "CollabassessWarning",
    "DataError",
    "DataWarning",
    "DesignError",
    "Diagnostic",
    "Evaluation",
    "EvaluationOptions",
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
    "PlanEvaluation",
    "SchedulerError",
    "SelectedVariant",
    "SelectionError",
    "Severity",
    "Spec",
    "SpecInvalid",
    "SpecUnusable",
    "StateSpaceTooLarge",
    "StructureError",
    "SubPlanResult",
    "UsageProblem",
    "ValidationOutcome",
    "VariantResult",
    "Verdict",
    "WhatIf",
    "__version__",
    "decide",
    "evaluate",
    "evaluation_document",
    "export_variant",
    "from_dict",
    "from_model",
    "input_draws",
    "load",
    "plan_more_trials",
    "select",
    "sensitivities",
    "spec_files",
    "stats",
    "sweep",
    "validate_files",
    "variant_results",
    "whatif_action",
    "whatif_for_spec",
    "whatif_strategy",
]

#: Where each lazily loaded public name lives.
_LAZY = {
    **dict.fromkeys(
        (
            "EvaluationOptions",
            "ValidationOutcome",
            "evaluate",
            "evaluation_document",
            "export_variant",
            "from_dict",
            "from_model",
            "input_draws",
            "load",
            "plan_more_trials",
            "select",
            "sensitivities",
            "spec_files",
            "sweep",
            "validate_files",
            "variant_results",
            "whatif_action",
            "whatif_for_spec",
            "whatif_strategy",
        ),
        "collabassess.api",
    ),
    "Evaluation": "collabassess.engine.evaluate",
    "PlanEvaluation": "collabassess.engine.evaluate",
    "SelectedVariant": "collabassess.engine.select",
    "Verdict": "collabassess.engine.verdict",
    "decide": "collabassess.engine.verdict",
    "SubPlanResult": "collabassess.results",
    "VariantResult": "collabassess.results",
    "WhatIf": "collabassess.results",
    "Spec": "collabassess.taskspec.spec",
}


def __getattr__(name: str) -> Any:
    # The API pulls numpy, scipy and pydantic: load it when a name is first used.
    if name == "stats":
        return importlib.import_module("collabassess.stats")
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'collabassess' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    # The public names only (as pydantic does): not the imports this module needs itself.
    return sorted(__all__)
