"""The Python API: load, validate and evaluate specs without the command line."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from collabassess.diagnostics import Diagnostic, SpecInvalid, SpecUnusable
from collabassess.engine import Evaluation, evaluate_spec
from collabassess.spec.load import Spec, load_spec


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
