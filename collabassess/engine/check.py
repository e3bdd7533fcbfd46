"""The whole check of a spec (schema, references, every plan's structure, warnings).

Errors come first: a spec with an error gets no warnings.  Warnings (see
:mod:`collabassess.plan.warnings`) are findings of severity ``warning``; the
``semantics-gap`` warning compares, per distinct structure of each plan and
with every information factor off, the thesis APR with the concurrent one
(each action's cv): exactly where that chain has at most GAP_MAX_STATES
states, else by a seeded Monte Carlo, warning only when the difference
exceeds 2 % by more than the simulation's 95 % half-width.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from collabassess.diagnostics import Diagnostic, Severity
from collabassess.engine.concurrent import solve_variant, timed_network
from collabassess.exception import ChainError, SpecInvalid
from collabassess.levels import variant_words
from collabassess.markov.chain import apr_closed_form
from collabassess.markov.montecarlo import simulate_attempts
from collabassess.plan.checks import StructureVariant, plan_findings
from collabassess.plan.information import variant_information
from collabassess.plan.reduce import segment_information
from collabassess.plan.variants import ResolvedPlan
from collabassess.plan.warnings import PlanShapes, model_warnings, plan_shapes
from collabassess.taskspec.checks import sort_findings
from collabassess.taskspec.load import read_spec, read_spec_text, spec_from_data
from collabassess.taskspec.spec import Spec

__all__ = [
    "GAP_MAX_STATES",
    "GAP_THRESHOLD",
    "check_spec",
    "errors_of",
    "load_spec",
    "load_spec_data",
    "load_spec_text",
    "semantics_gaps",
]

#: Relative difference of thesis and concurrent APR above which ``semantics-gap`` warns.
GAP_THRESHOLD = 0.02
#: The gap is checked where the concurrent chain has at most this many states.
GAP_MAX_STATES = 20_000
#: ... and for at most this many distinct structures per plan.
GAP_MAX_SHAPES = 32
#: Larger chains are simulated instead, with this many attempts and this seed.
GAP_EPISODES = 40_000
GAP_SEED = 2026


def _gap(spec: Spec, resolved: ResolvedPlan, shape: StructureVariant) -> Diagnostic | None:
    if len(shape.structure.lanes) == 1:
        # One lane: the two semantics are the same chain (tested to 1e-12), so
        # there is no gap to look for and no chain to build.
        return None
    model = spec.model
    row = np.array([[shape.levels.get(f, False) for f in resolved.factors]], dtype=bool)
    times, succ = variant_information(model, resolved, shape.structure.actions(), row)
    tau, r = segment_information(shape.reduction, times, succ)
    thesis = float(
        apr_closed_form(tau[0], r[0], times[resolved.setup][0], times[resolved.troubleshooting][0])
    )
    net = timed_network(
        model,
        shape.reduction,
        {a: float(v[0]) for a, v in times.items()},
        {a: float(v[0]) for a, v in succ.items()},
        resolved.setup,
        resolved.troubleshooting,
    )
    how = "the concurrent semantics"
    try:
        concurrent, margin = solve_variant(net, GAP_MAX_STATES).solution.apr, 0.0
    except ChainError:  # too many Erlang phases, or a deterministic time: simulate instead
        # Each action by its own cv: those with cv 0 keep their mean, the others are gamma.
        estimate = simulate_attempts(net, GAP_EPISODES, GAP_SEED, "gamma")
        concurrent, margin = estimate.apr, (estimate.ci_high - estimate.ci_low) / 2
        how = f"a Monte Carlo of the concurrent semantics ({GAP_EPISODES:,} attempts)"
    if thesis <= 0 or abs(concurrent - thesis) - margin <= GAP_THRESHOLD * thesis:
        return None
    words = variant_words(dict(zip(resolved.factors, map(bool, row[0]), strict=True)))
    where = f" in variant {words}" if words else ""
    change = 100 * (concurrent - thesis) / thesis
    finding = spec.diagnostic(
        ("task_plans", resolved.plan_id),
        "semantics-gap",
        f"task plan {resolved.plan_id!r}{where}: the thesis semantics gives APR {thesis:.6g} 1/s, "
        f"{how} {concurrent:.6g} 1/s ({change:+.1f} %) with the actions' "
        "time variability (cv): the thesis form takes parallel lanes at the critical path of "
        "mean times and lets absorbed checks fail late",
        "the thesis form is exact for deterministic times with every check on a checkpoint; "
        "otherwise evaluate with --semantics concurrent (and give each action's cv)",
    )
    return dataclasses.replace(finding, severity=Severity.WARNING)


def semantics_gaps(spec: Spec, shapes: PlanShapes | None = None) -> list[Diagnostic]:
    """``semantics-gap`` warnings, one per structure where the two APRs differ by > 2 %."""
    out = []
    for resolved, structures in plan_shapes(spec) if shapes is None else shapes:
        for shape in structures[:GAP_MAX_SHAPES]:
            finding = _gap(spec, resolved, shape)
            if finding is not None:
                out.append(finding)
    return out


def errors_of(findings: list[Diagnostic]) -> list[Diagnostic]:
    """The findings of severity error."""
    return [d for d in findings if d.severity is Severity.ERROR]


def check_spec(spec: Spec, warnings: bool = True) -> list[Diagnostic]:
    """Findings about the plans of a spec that passed :func:`read_spec`, in file order.

    Errors first decide; only an error-free spec is searched for warnings, and
    only when ``warnings`` (the semantics-gap search solves chains: 0.3 s on the
    peg-in-hole spec, which a simulation that never shows warnings skips).
    """
    shapes: PlanShapes = []  # built and reduced once, for the errors and both warnings
    errors = plan_findings(spec, shapes)
    if errors_of(errors) or not warnings:
        return sort_findings(errors)
    return sort_findings(errors + model_warnings(spec, shapes) + semantics_gaps(spec, shapes))


def _checked(spec: Spec, warnings: bool = True) -> Spec:
    findings = check_spec(spec, warnings)
    if errors_of(findings):
        raise SpecInvalid(findings)
    return dataclasses.replace(spec, warnings=tuple(findings))


def load_spec(path: str | Path, display_name: str | None = None, warnings: bool = True) -> Spec:
    """Read a spec file and run every check; a spec returned can be evaluated.

    Its warnings are kept in ``spec.warnings`` (none are searched for when
    ``warnings`` is false: errors are always checked).

    Raises
    ------
    SpecUnusable, SpecInvalid
        With located diagnostics.
    """
    return _checked(read_spec(path, display_name), warnings)


def load_spec_text(text: str, file: str = "<string>") -> Spec:
    """Like :func:`load_spec` for YAML text."""
    return _checked(read_spec_text(text, file))


def load_spec_data(data: dict[str, Any], name: str = "<python>") -> Spec:
    """Like :func:`load_spec` for plain Python data with the YAML's structure."""
    return _checked(spec_from_data(data, name))
