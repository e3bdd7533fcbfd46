"""The Python API: load, validate and evaluate specs without the command line."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from collabassess.diagnostics import Diagnostic, SpecInvalid, SpecUnusable
from collabassess.engine import Evaluation, StructureGroup, evaluate_spec
from collabassess.spec.load import Spec, load_spec

if TYPE_CHECKING:
    from collabassess.analysis.whatif import WhatIf
    from collabassess.spec.models import SpecModel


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


def from_dict(data: Mapping[str, Any], name: str = "<python>") -> Spec:
    """Build and fully check a spec from plain Python data (the YAML's structure).

    >>> import collabassess
    >>> spec = collabassess.from_dict({
    ...     "version": 1, "task": {"name": "demo"},
    ...     "agents": {"R": {"type": "robot", "manipulators": ["arm"]}},
    ...     "actions": {"setup": {"kind": "setup", "time": 1.0},
    ...                 "fix": {"kind": "troubleshooting", "time": 5.0},
    ...                 "pick": {"time": 2.0, "success": 0.9, "detection": True},
    ...                 "place": {"time": 1.0}},
    ...     "task_plans": {"P": {"agent": "R", "sequence": ["pick", "place"]}}})
    >>> round(collabassess.evaluate(spec).results()[0].apr, 6)
    0.257143
    """
    from collabassess.spec.checks import check_spec
    from collabassess.spec.load import spec_from_document
    from collabassess.spec.yamlsource import YamlDocument

    spec = spec_from_document(YamlDocument(file=name, data=dict(data)))
    findings = check_spec(spec)
    if findings:
        raise SpecInvalid(findings)
    return spec


def from_model(model: SpecModel, name: str = "<python>") -> Spec:
    """Build and check a spec from the typed models (``collabassess.spec.models``)."""
    return from_dict(model.model_dump(by_alias=True, exclude_none=True), name)


def load(path: str | Path) -> Spec:
    """Load and fully check a spec file (raises SpecUnusable / SpecInvalid)."""
    return load_spec(path)


def evaluate(spec: Spec | str | Path, task_plans: list[str] | None = None,
             variant: Mapping[str, bool] | None = None) -> Evaluation:
    """Evaluate a spec (or the spec at a path)."""
    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    return evaluate_spec(spec, task_plans, variant)


@dataclass(frozen=True)
class SelectedVariant:
    """One task-plan variant with its reduction and chain parameters."""

    spec: Spec
    task_plan: str
    variant: dict[str, bool]
    group: StructureGroup
    row: int

    @property
    def tau(self) -> Any:
        return self.group.tau[self.row]

    @property
    def r(self) -> Any:
        return self.group.r[self.row]

    @property
    def setup_time(self) -> float:
        return float(self.group.setup_time[self.row])

    @property
    def troubleshooting_time(self) -> float:
        return float(self.group.troubleshooting_time[self.row])


def select_variant(spec: Spec | str | Path, task_plan: str | None = None,
                   variant: str | Mapping[str, bool] | None = None) -> SelectedVariant:
    """One variant of one task plan; factors not named are off.

    ``task_plan`` may be omitted when the spec has a single task plan.
    """
    from collabassess.analysis.ttest import AnalysisError
    from collabassess.engine import parse_variant_filter

    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    plans = list(spec.model.task_plans)
    if task_plan is None:
        if len(plans) != 1:
            raise AnalysisError(f"the spec has several task plans; name one with --task-plan "
                                f"({', '.join(plans)})")
        task_plan = plans[0]
    if task_plan not in spec.model.task_plans:
        raise AnalysisError(f"no task plan {task_plan!r}; task plans: {', '.join(plans)}")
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
    plan = evaluate_spec(spec, [task_plan], full or None).plans[0]
    group, k = plan.group_of(0)
    return SelectedVariant(spec, task_plan, full, group, k)


def whatif_for_spec(spec: Spec | str | Path, task_plan: str, subplan_index: int, *,
                    variant: str | Mapping[str, bool] | None = None,
                    success: float | None = None, max_delta: float | None = None) -> WhatIf:
    """The new-strategy estimate on one variant of a task plan (unnamed factors are off)."""
    from collabassess.analysis.whatif import whatif

    chosen = select_variant(spec, task_plan, variant)
    return whatif(chosen.tau, chosen.r, chosen.setup_time, chosen.troubleshooting_time,
                  subplan_index, success, max_delta, task_plan=chosen.task_plan,
                  variant=chosen.variant)


def export_variant(spec: Spec | str | Path, target: str, *, task_plan: str | None = None,
                   variant: str | Mapping[str, bool] | None = None,
                   graph: str = "plan") -> str:
    """PRISM model, or DOT / Mermaid of the plan graph or of the CTMC, of one variant."""
    from collabassess.analysis.ttest import AnalysisError
    from collabassess.export import diagrams
    from collabassess.export.prism import prism_model
    from collabassess.markov.chain import state_meanings

    chosen = select_variant(spec, task_plan, variant)
    model = chosen.spec.model
    reduction = chosen.group.reduction
    title = chosen.task_plan + "".join(f" {f}={'on' if v else 'off'}"
                                       for f, v in chosen.variant.items())
    actions = [list(seg.actions) for seg in reduction.segments]
    meanings = state_meanings([f"SP{j + 1}" for j in range(len(actions))])
    args = (chosen.tau.tolist(), chosen.r.tolist(), chosen.setup_time,
            chosen.troubleshooting_time)
    if target == "prism":
        return prism_model(*args, title=title, subplan_actions=actions)
    if graph not in {"plan", "chain"}:
        raise AnalysisError(f"--graph takes plan or chain, got {graph!r}")
    if target == "dot":
        return (diagrams.plan_dot(model, reduction, title) if graph == "plan"
                else diagrams.chain_dot(*args, meanings, title))
    if target == "mermaid":
        return (diagrams.plan_mermaid(model, reduction) if graph == "plan"
                else diagrams.chain_mermaid(*args, meanings))
    raise AnalysisError(f"--to takes prism, dot or mermaid, got {target!r}")
