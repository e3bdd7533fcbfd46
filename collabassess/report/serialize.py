"""Results as plain JSON-ready data: one free function per result type.

Only the plain result types of :mod:`collabassess.results` are read here, so
the statistics' renderers load no engine; the documents that walk a whole
evaluation live in :mod:`collabassess.report.documents`.

Key order is part of the output contract (scripts diff these documents), so
every function lists its keys explicitly.
"""

from __future__ import annotations

from dataclasses import asdict, is_dataclass
from typing import Any

from collabassess.results import (
    AnovaResult,
    Comparison,
    Dominance,
    ExperimentResult,
    PlanSummary,
    RankedVariant,
    TTestResult,
    VariantResult,
    WhatIf,
)

__all__ = [
    "DECISION_KEYS",
    "DETAILED_VARIANTS",
    "EXPERIMENT_KEYS",
    "anova_dict",
    "comparison_dict",
    "detail_flags",
    "dominance_dict",
    "experiment_dict",
    "ranking_list",
    "summary_dict",
    "ttest_dict",
    "variant_dict",
    "whatif_dict",
]

#: The keys of a result that ``evaluate --horizon/--shares`` fills (null otherwise).
DECISION_KEYS = ("horizon", "time_shares", "oee", "agents")

#: Above this many variants, JSON omits Q and takes pi from the closed form.
DETAILED_VARIANTS = 1000

_VARIANT_KEYS = (
    "task_plan",
    "variant",
    "applied",
    "pattern",
    "systems",
    "subplans",
    "setup_time",
    "troubleshooting_time",
    "states",
    "state_meanings",
    "stationary",
    "stationary_method",
    "apr",
    "economics",
)


def variant_dict(result: VariantResult, *, with_generator: bool = False) -> dict[str, Any]:
    """One variant of ``evaluate --format json`` (``results[i]``)."""
    out = {key: _plain(getattr(result, key)) for key in _VARIANT_KEYS}
    out["generator"] = result.generator if with_generator else None
    out["apr_per_hour"] = result.apr_per_hour
    out["success"] = result.success
    out["total_time"] = result.total_time
    out["semantics"] = result.semantics
    out["method"] = result.method
    out["method_detail"] = result.method_detail
    out["apr_ci"] = list(result.apr_ci) if result.apr_ci is not None else None
    out["state_count"] = result.state_count
    # The same keys under either semantics: null (or empty) where a key does not apply.
    out["phase_notes"] = list(result.phase_notes)
    out["failure_flows"] = result.failure_flows
    out["monte_carlo"] = asdict(result.monte_carlo) if result.monte_carlo is not None else None
    # ``sensitivity`` is filled by ``evaluate --sensitivity`` (report/levers.py), null otherwise.
    return out | dict.fromkeys(DECISION_KEYS) | {"sensitivity": None}


def ranking_list(ranked: list[RankedVariant]) -> list[dict[str, Any]]:
    """``ranking`` of the JSON document."""
    return [asdict(r) for r in ranked]


def dominance_dict(result: Dominance) -> dict[str, Any]:
    """``dominance`` of the JSON document."""
    return {
        "rank_by": result.rank_by,
        "best": {
            k: {"apr": b.apr, "npv": b.npv, "variant": b.variant} for k, b in result.best.items()
        },
        "leader": result.leader,
        "ratio_to_best": result.ratio_to_best,
    }


def summary_dict(summaries: dict[str, PlanSummary]) -> dict[str, Any]:
    """``summary`` of the JSON document: per task plan, what the sweep saw."""
    return {
        plan_id: {
            "variants": s.variants,
            "shown": s.shown,
            "best": {"apr": s.best.apr, "variant": s.best.variant},
            "worst": {"apr": s.worst.apr, "variant": s.worst.variant},
            "apr_quartiles": list(s.quartiles),
            "quartiles_exact": s.quartiles_exact,
            "quartiles_relative_error": s.quartiles_relative_error,
        }
        for plan_id, s in summaries.items()
    }


def detail_flags(variants: int, with_generator: bool, explicit: bool) -> tuple[bool, bool]:
    """(with_generator, explicit) for a document listing ``variants`` variants."""
    if variants > DETAILED_VARIANTS:
        # A sweep: per-variant generators would dwarf the answer; the closed form gives pi.
        return False, False
    return with_generator, explicit


_TTEST_KEYS = (
    "test",
    "alternative",
    "alpha",
    "n_a",
    "n_b",
    "mean_a",
    "mean_b",
    "sd_a",
    "sd_b",
    "t",
    "df",
    "p",
    "ci",
    "cohen_d",
    "verdict",
    "label_a",
    "label_b",
)


def ttest_dict(result: TTestResult) -> dict[str, Any]:
    """A t-test as JSON-ready data."""
    out: dict[str, Any] = {key: getattr(result, key) for key in _TTEST_KEYS}
    out["ci"] = list(result.ci)
    out["difference"] = result.mean_a - result.mean_b
    out["significant"] = result.significant
    return out


def _row_dict(row: Any) -> dict[str, Any] | None:
    """A row of an ANOVA table (a frozen dataclass, or None) as JSON-ready data."""
    return None if row is None else asdict(row)


def anova_dict(result: AnovaResult) -> dict[str, Any]:
    """An ANOVA table as JSON-ready data."""
    return {
        "response": result.response,
        "factors": result.factors,
        "replicates": result.replicates,
        "runs": result.runs,
        "terms": [asdict(t) for t in result.terms],
        "error": _row_dict(result.error),
        "total": _row_dict(result.total),
        "alpha": result.alpha,
        "f_critical": result.f_critical,
        "pooled_into_error": result.pooled,
        "error_source": result.error_source,
        "lenth": _row_dict(result.lenth),
        "notes": result.notes,
        "rounded_to": result.rounded_to,
        "method": result.method,
        "ss_type": result.ss_type,
        "block": _row_dict(result.block),
        "confounded": result.confounded,
        "defining_relation": result.defining_relation,
        "aliases": result.aliases,
        "curvature": _row_dict(result.curvature),
        "lack_of_fit": _row_dict(result.lack_of_fit),
        "pure_error": _row_dict(result.pure_error),
        "coefficients": result.coefficients,
        "natural_coefficients": result.natural_coefficients,
        "coding": {name: asdict(c) for name, c in result.coding.items()},
        "level_means": result.level_means,
        "posthoc": [asdict(row) for row in result.posthoc],
        "cells": [asdict(cell) for cell in result.cells],
        "centre_points": result.centre_points,
        "averaged_by": result.averaged_by,
    }


def comparison_dict(result: Comparison) -> dict[str, Any]:
    """A comparison of groups as JSON-ready data."""
    return {
        "response": result.response,
        "by": result.by,
        "reference": result.reference,
        "groups": [asdict(g) for g in result.groups],
        "percent_difference": result.percent_difference,
        "best_ratio": result.best_ratio,
        "cost_ratio": result.cost_ratio,
        "verdicts": result.verdicts,
        "probability_best": result.probability_best,
        "row_probability_best": result.row_probability_best,
        "winner": result.winner,
        "level": result.level,
        "group_value": result.group_value,
        "notes": result.notes,
    }


def whatif_dict(result: WhatIf) -> dict[str, Any]:
    """A what-if estimate as JSON-ready data."""
    return asdict(result)


#: The keys of an experiment object, in output order (the JSON schema reads them too).
EXPERIMENT_KEYS = (
    "experiment",
    "metadata",
    "task_plan",
    "variant",
    "episodes",
    "setup_time",
    "troubleshooting_time",
    "action_times",
    "action_success",
    "attempts",
    "apr",
    "apr_ci",
    "ci_level",
    "states",
    "state_meanings",
    "stationary",
    "unmeasured",
    "good_products",
    "observed_time",
    "subplans",
    "success",
    "total_time",
    "apr_per_hour",
    "throughput",
    "semantics",
    "action_cv",
)


def experiment_dict(result: ExperimentResult) -> dict[str, Any]:
    """One measured experiment as JSON-ready data."""
    return {key: _plain(getattr(result, key)) for key in EXPERIMENT_KEYS}


def _plain(value: Any) -> Any:
    if isinstance(value, list) and value and hasattr(value[0], "__dataclass_fields__"):
        return [asdict(v) for v in value]
    if isinstance(value, dict) and value and is_dataclass(next(iter(value.values()))):
        return {k: asdict(v) for k, v in value.items()}
    return value
