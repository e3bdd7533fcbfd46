"""Result types: plain, frozen data with no behaviour.

Every number a command reports lives in one of these types.  They are made
by the engine, the data path and the analyses, and read by the renderers and
serialisers in :mod:`collabassess.report`; none of them computes anything, so
that what a value means is decided in one place, by its producer.

Units: times in s, rates in 1/s (APR: good products per second), money in
the spec's currency.

The types live in five modules by subject (``evaluation``, ``statistics``,
``money``, ``measured``, ``decision``) and are loaded on first use: a
dataclass costs about 2 ms to create, and the statistics on arrays need 14
of the 36.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from collabassess.results.decision import (
        AgentShare,
        OeeSplit,
        PartsInHorizon,
        TimeShares,
        VariantDecision,
    )
    from collabassess.results.evaluation import (
        BestVariant,
        Dominance,
        MonteCarloSummary,
        PlanSummary,
        RankedVariant,
        SubPlanResult,
        VariantResult,
    )
    from collabassess.results.measured import (
        ActionCv,
        EpisodeSubPlanTime,
        ExperimentResult,
        InputChances,
        MeasuredStudy,
        MeasuredSubPlan,
    )
    from collabassess.results.money import (
        ActionChange,
        MoneyFigures,
        StrategyWhatIf,
        VariantWhatIf,
    )
    from collabassess.results.statistics import (
        AnovaResult,
        AnovaTerm,
        Comparison,
        DesignCell,
        ErrorRow,
        FactorCoding,
        GroupSummary,
        LenthEffect,
        LenthSummary,
        PosthocComparison,
        SumOfSquares,
        TestedRow,
        TTestResult,
        WhatIf,
    )

__all__ = [
    "ActionChange",
    "ActionCv",
    "AgentShare",
    "AnovaResult",
    "AnovaTerm",
    "BestVariant",
    "Comparison",
    "DesignCell",
    "Dominance",
    "EpisodeSubPlanTime",
    "ErrorRow",
    "ExperimentResult",
    "FactorCoding",
    "GroupSummary",
    "InputChances",
    "LenthEffect",
    "LenthSummary",
    "MeasuredStudy",
    "MeasuredSubPlan",
    "MoneyFigures",
    "MonteCarloSummary",
    "OeeSplit",
    "PartsInHorizon",
    "PlanSummary",
    "PosthocComparison",
    "RankedVariant",
    "StrategyWhatIf",
    "SubPlanResult",
    "SumOfSquares",
    "TTestResult",
    "TestedRow",
    "TimeShares",
    "VariantDecision",
    "VariantResult",
    "VariantWhatIf",
    "WhatIf",
]

#: The module of each type.
_MODULE = {
    "SubPlanResult": "evaluation",
    "MonteCarloSummary": "evaluation",
    "VariantResult": "evaluation",
    "RankedVariant": "evaluation",
    "BestVariant": "evaluation",
    "PlanSummary": "evaluation",
    "Dominance": "evaluation",
    "TTestResult": "statistics",
    "AnovaTerm": "statistics",
    "SumOfSquares": "statistics",
    "ErrorRow": "statistics",
    "TestedRow": "statistics",
    "LenthEffect": "statistics",
    "LenthSummary": "statistics",
    "FactorCoding": "statistics",
    "PosthocComparison": "statistics",
    "DesignCell": "statistics",
    "AnovaResult": "statistics",
    "GroupSummary": "statistics",
    "Comparison": "statistics",
    "WhatIf": "statistics",
    "MoneyFigures": "money",
    "ActionChange": "money",
    "StrategyWhatIf": "money",
    "VariantWhatIf": "money",
    "MeasuredSubPlan": "measured",
    "ActionCv": "measured",
    "ExperimentResult": "measured",
    "EpisodeSubPlanTime": "measured",
    "MeasuredStudy": "measured",
    "InputChances": "measured",
    "PartsInHorizon": "decision",
    "TimeShares": "decision",
    "OeeSplit": "decision",
    "AgentShare": "decision",
    "VariantDecision": "decision",
}


def __getattr__(name: str) -> Any:
    module = _MODULE.get(name)
    if module is None:
        raise AttributeError(f"module 'collabassess.results' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"collabassess.results.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
