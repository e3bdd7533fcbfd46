"""The Python API: load, validate and evaluate specs without the command line."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from collabassess.diagnostics import Diagnostic, SpecInvalid, SpecUnusable
from collabassess.engine import Evaluation, evaluate_spec
from collabassess.spec.load import Spec, load_spec

if TYPE_CHECKING:
    from collabassess.analysis.whatif import WhatIf


@dataclass
class ValidationOutcome:
    diagnostics: list[Diagnostic] = field(default_factory=list)
    unusable: bool = False


def validate_files(paths: Sequence[str | Path]) -> ValidationOutcome:
    """Check several spec files; collect every finding rather than stopping at the first."""
    outcome = ValidationOutcome()
    for path in paths:
        try:
            load_spec(path)
        except SpecUnusable as exc:
            outcome.unusable = True
            outcome.diagnostics.extend(exc.diagnostics)
        except SpecInvalid as exc:
            outcome.diagnostics.extend(exc.diagnostics)
    return outcome


def load(path: str | Path) -> Spec:
    """Load and fully check a spec file (raises SpecUnusable / SpecInvalid)."""
    return load_spec(path)


def evaluate(spec: Spec | str | Path, task_plans: list[str] | None = None,
             variant: Mapping[str, bool] | None = None) -> Evaluation:
    """Evaluate a spec (or the spec at a path)."""
    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    return evaluate_spec(spec, task_plans, variant)


def whatif_for_spec(spec: Spec | str | Path, task_plan: str, subplan_index: int, *,
                    variant: str | Mapping[str, bool] | None = None,
                    success: float | None = None, max_delta: float | None = None) -> WhatIf:
    """The new-strategy estimate on one variant of a task plan (unnamed factors are off)."""
    from collabassess.analysis.ttest import AnalysisError
    from collabassess.analysis.whatif import whatif
    from collabassess.engine import parse_variant_filter

    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    if task_plan not in spec.model.task_plans:
        raise AnalysisError(f"no task plan {task_plan!r}; task plans: "
                            f"{', '.join(spec.model.task_plans)}")
    try:
        chosen = parse_variant_filter(variant) if isinstance(variant, str) else dict(
            variant or {})
    except ValueError as exc:
        raise AnalysisError(f"--variant: {exc}") from None
    factors = spec.model.task_plans[task_plan].factors
    unknown = [f for f in chosen if f not in factors]
    if unknown:
        raise AnalysisError(f"{unknown[0]!r} is not a factor of {task_plan!r} "
                            f"(factors: {', '.join(factors) or 'none'})")
    full = {f: chosen.get(f, False) for f in factors}
    evaluation = evaluate_spec(spec, [task_plan], full or None)
    plan = evaluation.plans[0]
    group, k = plan.group_of(0)
    return whatif(group.tau[k], group.r[k], float(group.setup_time[k]),
                  float(group.troubleshooting_time[k]), subplan_index, success, max_delta,
                  task_plan=task_plan, variant=full)
